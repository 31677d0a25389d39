"""Pictures a notebook shows by itself: boards as SVG, plans as GIF or MP4.

Jupyter displays any object that has a ``_repr_*_`` method. An
:class:`~tiltcore.model.Instance` gets ``_repr_svg_`` from
:func:`show_in_notebooks`, so a cell ending in ``inst`` shows its board, and
:func:`animation` returns an :class:`Animation`, whose ``_repr_html_`` holds
the encoded file inline, so a cell ending in ``render.animation(inst, moves)``
plays the plan. Nothing here draws or encodes: that is :mod:`.svg` and
:mod:`.video`.
"""

from __future__ import annotations

import base64
import os
from pathlib import Path
from typing import Sequence

from ..model import Instance
from ..moves import Move
from .plans import Plan
from .style import RenderError
from .svg import board_svg
from .video import animation_bytes

#: The MIME type of each animation format.
MIMES = {"gif": "image/gif", "mp4": "video/mp4"}


class Animation:
    """An encoded animation (a GIF or MP4 file's bytes) that a notebook plays inline.

    A GIF shows as an ``<img>``, an MP4 as an HTML5 ``<video>``; both carry
    the file as a ``data:`` URL, so the notebook needs no file next to it.
    """

    def __init__(self, data: bytes, format: str) -> None:
        if format not in MIMES:
            raise RenderError("format", f"{format!r}: animations are gif or mp4")
        self.data = bytes(data)
        self.format = format

    @property
    def mime(self) -> str:
        """The file's MIME type: ``image/gif`` or ``video/mp4``."""
        return MIMES[self.format]

    def save(self, path: str | os.PathLike) -> Path:
        """Write the file to ``path`` (give it a ``.gif`` or ``.mp4`` name) and return the path."""
        out = Path(path)
        out.write_bytes(self.data)
        return out

    def _repr_html_(self) -> str:
        """The animation inline: an ``<img>`` for a GIF, a looping, muted ``<video>`` for an MP4."""
        src = f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"
        if self.format == "gif":
            return f'<img src="{src}" alt="animation">'
        return f'<video controls autoplay loop muted playsinline src="{src}"></video>'

    def __repr__(self) -> str:
        return f"<Animation {self.format}, {len(self.data)} bytes>"


def animation(instance: Instance, moves: str | Sequence[Move] | Plan, format: str = "gif", **kw) -> Animation:
    """The plan ``moves`` on ``instance`` as an :class:`Animation` a notebook plays.

    ``format`` is ``"gif"`` or ``"mp4"``; the keywords are those of
    :func:`~.video.write_animation` (``fps``, ``width``, ``smooth``, ``start``,
    ``end``, ...). Bad values raise :class:`~.style.RenderError`, as there.
    """
    data = animation_bytes(instance, moves, format, **kw)
    return Animation(data, format.lower())


def instance_svg(instance: Instance) -> str:
    """The start configuration of ``instance`` as an SVG document: what a notebook shows for it."""
    return board_svg(instance)


def _repr_svg_(self: Instance) -> str:
    """The board, its tiles and the target as SVG (Jupyter's display hook)."""
    return instance_svg(self)


def show_in_notebooks() -> None:
    """Give :class:`~tiltcore.model.Instance` its notebook picture (``_repr_svg_``).

    The model stays free of drawing code (the renderer imports the model, so
    the model cannot import the renderer); instead the package facade
    :mod:`tiltcore`, which every import of tiltcore passes through, calls this
    once to attach the picture to the class.
    """
    Instance._repr_svg_ = _repr_svg_  # type: ignore[attr-defined]
