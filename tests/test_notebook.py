"""In a notebook: an instance shows as its board's SVG, and `render.animation`
returns a GIF or an MP4 that plays inline."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import pytest
from test_render import small

from tiltcore import render


def inline_bytes(html: str, mime: str) -> bytes:
    """The file inside the ``data:`` URL of ``html``."""
    m = re.search(rf'src="data:{re.escape(mime)};base64,([A-Za-z0-9+/=]+)"', html)
    assert m, html[:200]
    return base64.b64decode(m.group(1))


def test_an_instance_shows_as_its_board_svg() -> None:
    inst = small()
    svg = inst._repr_svg_()
    assert "<svg" in svg and svg.rstrip().endswith("</svg>")
    assert svg == render.board_svg(inst)


def test_ipython_picks_the_svg_and_the_html() -> None:
    pytest.importorskip("IPython")
    from IPython.core.formatters import DisplayFormatter

    inst = small()
    data, _ = DisplayFormatter().format(inst)
    assert data["image/svg+xml"]
    data, _ = DisplayFormatter().format(render.animation(inst, "WN"))
    assert "data:image/gif;base64," in data["text/html"]


def test_gif_animation_plays_inline_and_saves(tmp_path: Path) -> None:
    inst = small()
    a = render.animation(inst, "WN")
    assert isinstance(a, render.Animation)
    assert a.format == "gif" and a.mime == "image/gif" and a.data.startswith(b"GIF89a")
    html = a._repr_html_()
    assert html.startswith("<img") and inline_bytes(html, "image/gif") == a.data
    out = a.save(tmp_path / "a.gif")
    assert out.read_bytes() == a.data


def test_mp4_animation_plays_as_html5_video() -> None:
    a = render.animation(small(), "WN", format="mp4")
    assert a.mime == "video/mp4" and a.data[4:8] == b"ftyp"
    html = a._repr_html_()
    assert html.startswith("<video") and inline_bytes(html, "video/mp4") == a.data


def test_bad_format_is_a_render_error() -> None:
    with pytest.raises(render.RenderError) as e:
        render.animation(small(), "WN", format="bmp")
    assert e.value.field == "format"
