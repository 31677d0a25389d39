"""The entry points by output format: an image by name, or a file by its suffix.

:func:`board_image` picks the PNG or SVG renderer for the API and the
viewer; :func:`render_file` is what ``tilt render`` calls, and sends a
``.png`` or ``.svg`` name to a picture and a ``.gif`` or ``.mp4`` name to
an animation. It sits on top of the other modules and draws nothing itself.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

from ..model import Instance
from ..moves import Move, expand
from .video import Progress, write_animation
from .plans import check_range, plan_of
from .raster import board_png
from .style import RenderError
from .svg import board_svg


def board_image(instance: Instance, format: str = "png", xy: Sequence[Sequence[int]] | None = None,
                width: int | None = None) -> bytes:
    """A configuration as ``png`` or ``svg`` bytes (for the API and the viewer's export buttons)."""
    if format == "png":
        return board_png(instance, xy, width)
    if format == "svg":
        return board_svg(instance, xy, width).encode()
    raise RenderError("format", f"{format!r}: images are png or svg")


def render_file(instance: Instance, out: str | os.PathLike, moves: str | Sequence[Move] = "",
                full_tilt: bool = False, width: int | None = None, fps: float = 4.0, smooth: int = 0,
                start: int | None = None, end: int | None = None, progress: Progress | None = None) -> dict:
    """Write ``out`` by its suffix: a picture (.png, .svg) of the configuration after
    the moves (up to ``end``), or an animation (.gif, .mp4) of the plan."""
    fmt = Path(out).suffix.lstrip(".").lower()
    if fmt in ("gif", "mp4"):
        return write_animation(instance, moves, out, fmt, fps=fps, width=width, smooth=smooth, start=start,
                               end=end, full_tilt=full_tilt, progress=progress)
    if fmt not in ("png", "svg"):
        raise RenderError("output", f"{str(out)!r}: the name must end in .png, .svg, .gif or .mp4")
    steps = expand(moves) if isinstance(moves, str) else list(moves)
    _, e = check_range(len(steps), 0, end)
    plan = plan_of(instance, steps, full_tilt, e)
    xy = plan.frames[-1].xy
    data = board_image(instance, fmt, xy, width)
    Path(out).write_bytes(data)
    return {"format": fmt, "frames": 1, "steps": [e, e], "bytes": len(data)}
