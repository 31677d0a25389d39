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


#: What a notebook cell runs: an instance and an animation handed to ``display``.
CELL = """
from tiltcore import formats, render
inst = formats.loads({doc!r})
display(inst)
display(render.animation(inst, "WN"))
"""


def test_a_notebook_kernel_displays_an_instance_as_svg_and_an_animation_as_html() -> None:
    manager = pytest.importorskip("jupyter_client.manager")
    pytest.importorskip("ipykernel")
    from tiltcore import formats

    km, kc = manager.start_new_kernel(kernel_name="python3", startup_timeout=120)
    try:
        msg_id = kc.execute(CELL.format(doc=formats.dumps(small())))
        shown, error = [], None
        while True:
            msg = kc.get_iopub_msg(timeout=120)
            if msg["parent_header"].get("msg_id") != msg_id:
                continue
            kind, content = msg["msg_type"], msg["content"]
            if kind == "display_data":
                shown.append(content["data"])
            elif kind == "error":
                error = "\n".join(content["traceback"])
            elif kind == "status" and content["execution_state"] == "idle":
                break
    finally:
        kc.stop_channels()
        km.shutdown_kernel(now=True)
    assert error is None, error
    assert len(shown) == 2
    assert shown[0]["image/svg+xml"] == render.board_svg(small())
    assert "data:image/gif;base64," in shown[1]["text/html"]
