"""The renderer: pictures show walls, tiles, bonds and the seed where they are;
animations have one frame per configuration; `tilt render` writes all four formats."""

from __future__ import annotations

import io
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from tiltcore import formats, render
from tiltcore.cli import main
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.moves import expand
from tiltcore.sim import Simulator

SVG = "{http://www.w3.org/2000/svg}"


def small() -> Instance:
    """A 6x4 board, a wall at (3, 1) and (3, 2); a seed at (0, 0) and two tiles that bond to it."""
    blocked = np.zeros((4, 6), dtype=bool)
    blocked[1:3, 3] = True
    tiles = (
        Tile(0, 0, (None, "a", "b", None), fixed=True),
        Tile(5, 0, (None, None, None, "b")),
        Tile(0, 3, ("a", None, None, None)),
    )
    return Instance(Board(6, 4, blocked), tiles, GlueRules.of([("a", "b")]), ((0, 0), (1, 0), (0, 1)), name="small")


def pixel(rgb: np.ndarray, at: tuple[int, int]) -> tuple[int, ...]:
    c, r = at
    return tuple(int(v) for v in rgb[r, c])


def decode(png: bytes) -> np.ndarray:
    im = Image.open(io.BytesIO(png))
    assert im.format == "PNG"
    return np.asarray(im.convert("RGB"))


# -- pictures ------------------------------------------------------------------------------


def test_png_has_the_size_and_shows_walls_floor_tiles_and_target() -> None:
    inst = small()
    png = render.board_png(inst, width=240)
    rgb = decode(png)
    r = render.Renderer(inst, width=240)
    assert r.cell == 40 and rgb.shape == (4 * 40, 6 * 40, 3)
    colours = render.Colours.of(inst)
    assert pixel(rgb, r.center(3, 1)) == render.WALL
    assert pixel(rgb, r.center(4, 3)) == render.FLOOR
    assert pixel(rgb, r.center(1, 0)) == render.TARGET_FILL  # empty target cell
    assert pixel(rgb, r.center(0, 0)) == render.SEED  # the seed's dot
    assert pixel(rgb, r.center(5, 0)) == colours.kind_rgb[1]
    assert pixel(rgb, r.center(0, 3)) == colours.kind_rgb[2]
    # the glue mark on the seed's east edge, the target outline on the target's north border
    cx, cy = r.center(0, 0)
    assert pixel(rgb, (cx + int(0.32 * 40), cy)) == colours.glue_rgb["a"]
    assert pixel(rgb, (r.center(1, 0)[0], 0)) == render.TARGET_LINE


def test_bonds_are_drawn_across_bonded_edges_only() -> None:
    inst = small()
    r = render.Renderer(inst, width=240)
    # Tile 1 slides west to (1, 0) and bonds to the seed; tile 2 goes up to (0, 1) and bonds too.
    sim = Simulator(inst)
    for m in "WWWWNN":
        sim.step(m)
    xy = sim.xy()
    assert xy[1] == (1, 0) and xy[2] == (0, 1) and sim.assembled()
    rgb = decode(render.board_png(inst, xy, width=240))
    between_e = (r.origin(1, 0)[0], r.center(0, 0)[1])  # the border between (0,0) and (1,0)
    between_s = (r.center(0, 0)[0], r.origin(0, 1)[1])
    assert pixel(rgb, between_e) == render.BOND
    assert pixel(rgb, between_s) == render.BOND
    before = decode(render.board_png(inst, width=240))
    assert pixel(before, between_e) != render.BOND


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_every_tile_shows_its_colour_wherever_it_stands(data) -> None:
    board = Board.open(7, 5)
    n = data.draw(st.integers(1, 6))
    cells = data.draw(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 4)), min_size=n, max_size=n, unique=True))
    glues = data.draw(st.lists(st.sampled_from([(None,) * 4, ("g", None, None, None), (None, "h", "g", None)]),
                               min_size=n, max_size=n))
    tiles = tuple(Tile(x, y, g) for (x, y), g in zip(cells, glues))
    inst = Instance(board, tiles, GlueRules(reflexive=True), tuple((x, 4) for x in range(n)))
    cell = data.draw(st.integers(4, 30))
    r = render.Renderer(inst, cell=cell)
    rgb = r.rgb(r.draw(np.array(cells)))
    colours = render.Colours.of(inst)
    for i, c in enumerate(cells):
        assert pixel(rgb, r.center(*c)) == colours.kind_rgb[int(colours.kind_of[i])]
    free = [(x, y) for x in range(7) for y in range(5) if (x, y) not in cells]
    for c in free:
        assert pixel(rgb, r.center(*c)) == (render.TARGET_FILL if c in inst.target_set else render.FLOOR)


def test_svg_is_valid_with_one_shape_per_wall_run_target_cell_tile_and_bond() -> None:
    inst = small()
    sim = Simulator(inst)
    for _ in range(4):
        sim.step("W")
    doc = render.board_svg(inst, sim.xy())
    root = ET.fromstring(doc)
    assert root.tag == f"{SVG}svg" and root.get("viewBox") == "0 0 6 4"
    groups = {g.get("class"): g for g in root.iter(f"{SVG}g")}
    tiles = [g for g in root.iter(f"{SVG}g") if (g.get("class") or "").split()[0] == "tile"]
    assert len(tiles) == 3 and [t.get("id") for t in tiles] == ["tile-0", "tile-1", "tile-2"]
    assert "seed" in tiles[0].get("class") and tiles[1].get("transform") == "translate(1 0)"
    walls = list(groups["walls"])
    assert sum(int(w.get("width")) for w in walls) == int(inst.board.blocked.sum())
    assert len(list(groups["target"])) == len(inst.target)
    assert len(list(groups["bonds"])) == 1  # the seed and tile 1
    # one rim, one top and a mark per glue in each tile group
    assert [len(t) for t in tiles] == [2 + 2 + 1, 2 + 1, 2 + 1]


def test_large_boards_ring_their_tiles() -> None:
    inst = Instance(Board.open(50, 50), (Tile(25, 25),), GlueRules(), ((25, 25),))
    r = render.Renderer(inst, cell=4)
    rgb = r.rgb(r.draw(np.array([[25, 25]])))
    cx, cy = r.center(25, 25)
    assert pixel(rgb, (cx + int(1.7 * 4), cy)) == render.HALO
    root = ET.fromstring(render.board_svg(inst))
    assert len(list(root.iter(f"{SVG}circle"))) == 1


def test_bad_parameters_name_the_field() -> None:
    inst = small()
    with pytest.raises(render.RenderError) as e:
        render.board_image(inst, "jpeg")
    assert e.value.field == "format"
    with pytest.raises(render.RenderError) as e:
        render.board_png(inst, width=0)
    assert e.value.field == "width"
    for kw, field in (({"fps": 0}, "fps"), ({"smooth": -1}, "smooth"), ({"end": 9}, "end"),
                      ({"start": 2, "end": 1}, "start"), ({"start": -1}, "start")):
        with pytest.raises(render.RenderError) as e:
            render.animation_bytes(inst, "WN", "gif", **kw)
        assert e.value.field == field


# -- animations -------------------------------------------------------------------------------


def gif_frames(data: bytes) -> list[np.ndarray]:
    im = Image.open(io.BytesIO(data))
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")))
    return out


def test_gif_has_one_frame_per_configuration_and_shows_each_one() -> None:
    inst = small()
    moves = "EWSWNN"  # includes moves that move nothing
    data = render.animation_bytes(inst, moves, "gif", width=240, fps=5)
    frames = gif_frames(data)
    assert len(frames) == len(moves) + 1
    r = render.Renderer(inst, width=240, caption=True)
    assert frames[0].shape == (r.height, r.width, 3)
    colours = render.Colours.of(inst)
    sim = Simulator(inst)
    for k, rgb in enumerate(frames):
        if k:
            sim.step(moves[k - 1])
        for i, c in enumerate(sim.xy()):
            if not inst.tiles[i].fixed:
                assert pixel(rgb, r.center(*c)) == colours.kind_rgb[i], (k, i, c)
    # the step counter changes from frame to frame, so no two neighbours are alike
    assert all(not np.array_equal(a[: r.band], b[: r.band]) for a, b in zip(frames, frames[1:]))


def test_gif_smooth_start_end_and_progress() -> None:
    inst = small()
    seen = []
    data = render.animation_bytes(inst, "WNE", "gif", smooth=3, progress=lambda d, t: seen.append((d, t)))
    assert Image.open(io.BytesIO(data)).n_frames == 3 * 4 + 1
    assert seen[-1] == (13, 13) and len(seen) == 13
    data = render.animation_bytes(inst, "WNES", "gif", start=1, end=3)
    assert Image.open(io.BytesIO(data)).n_frames == 3


def test_full_tilts_in_scripts_and_tilt_mode() -> None:
    inst = Instance(Board.open(8, 1), (Tile(0, 0),), GlueRules(), ((0, 0),))
    plan = render.plan_of(inst, "E*W")
    assert [f.xy for f in plan.frames] == [((0, 0),), ((7, 0),), ((6, 0),)]
    plan = render.plan_of(inst, "EW", full_tilt=True)
    assert plan.frames[-1].xy == ((0, 0),)
    assert Image.open(io.BytesIO(render.animation_bytes(inst, expand("E*x2"), "gif"))).n_frames == 3


def mp4_frames(path: Path) -> int:
    import imageio_ffmpeg

    frames, _secs = imageio_ffmpeg.count_frames_and_secs(str(path))
    return frames


def test_mp4_plays_with_one_frame_per_configuration(tmp_path: Path) -> None:
    inst = small()
    out = tmp_path / "plan.mp4"
    info = render.write_animation(inst, "WNES", out, fps=8)
    assert info["frames"] == 5
    assert out.read_bytes()[4:8] == b"ftyp"
    assert mp4_frames(out) == 5
    # ffmpeg decodes the whole file without complaint
    import imageio_ffmpeg

    run = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(out), "-f", "null", "-"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and not run.stderr.strip()
    assert render.animation_bytes(inst, "WN", "mp4")[4:8] == b"ftyp"


# -- the command -------------------------------------------------------------------------------


@pytest.fixture
def inst_file(tmp_path: Path) -> Path:
    path = tmp_path / "small.json"
    formats.save(small(), path, to="native")
    return path


@pytest.mark.parametrize("suffix", ["png", "svg", "gif", "mp4"])
def test_tilt_render_writes_each_format(inst_file: Path, tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"out.{suffix}"
    assert main(["render", str(inst_file), "--moves", "(WN)x2 E*", "-o", str(out), "-q"]) == 0
    data = out.read_bytes()
    if suffix == "png":
        assert Image.open(out).format == "PNG"
    elif suffix == "svg":
        assert ET.fromstring(data).tag == f"{SVG}svg"
    elif suffix == "gif":
        assert Image.open(out).n_frames == 5 + 1
    else:
        assert mp4_frames(out) == 6


def test_tilt_render_png_shows_the_configuration_at_end(inst_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "end.png"
    assert main(["render", str(inst_file), "--moves", "Wx4 N", "--end", "4", "-o", str(out), "-q"]) == 0
    r = render.Renderer(small())
    rgb = np.asarray(Image.open(out).convert("RGB"))
    assert pixel(rgb, r.center(1, 0)) == render.Colours.of(small()).kind_rgb[1]  # after the four W only
    assert pixel(rgb, r.center(0, 3)) == render.Colours.of(small()).kind_rgb[2]


def test_tilt_render_errors(inst_file: Path, tmp_path: Path, capsys) -> None:
    assert main(["render", str(inst_file), "-o", str(tmp_path / "x.jpg")]) == 2
    assert "-o" in capsys.readouterr().err
    assert main(["render", str(inst_file), "--moves", "NQ", "-o", str(tmp_path / "x.gif")]) == 2
    assert "moves[1]" in capsys.readouterr().err
    assert main(["render", str(inst_file), "--moves", "N", "--fps", "0", "-o", str(tmp_path / "x.gif")]) == 2
    assert "--fps" in capsys.readouterr().err
    assert main(["render", "-o", str(tmp_path / "x.png")]) == 2
    assert main(["render", str(inst_file), "--job", "not-a-url", "-o", str(tmp_path / "x.png")]) == 2
    assert "--job" in capsys.readouterr().err


@settings(max_examples=15, deadline=None)
@given(st.lists(st.sampled_from(["N", "E", "S", "W", "N*", "E*", "S*", "W*"]), min_size=1, max_size=12),
       st.integers(0, 2))
def test_any_script_animates_to_the_simulators_configurations(moves: list[str], smooth: int) -> None:
    """Frame counts follow the expanded script, and the last frame shows where the simulator puts every tile."""
    inst = small()
    script = "".join(moves)
    data = render.animation_bytes(inst, script, "gif", width=120, smooth=smooth)
    im = Image.open(io.BytesIO(data))
    assert im.n_frames == len(moves) * (smooth + 1) + 1
    im.seek(im.n_frames - 1)
    rgb = np.asarray(im.convert("RGB"))
    sim = Simulator(inst)
    for m in moves:
        (sim.tilt if m.endswith("*") else sim.step)(m[0])
    r = render.Renderer(inst, width=120, caption=True)
    colours = render.Colours.of(inst)
    for i, c in enumerate(sim.xy()):
        if not inst.tiles[i].fixed:
            assert pixel(rgb, r.center(*c)) == colours.kind_rgb[i]
