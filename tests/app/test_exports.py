"""Pictures and animations through the API, and move scripts in simulate."""

from __future__ import annotations

import io
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app.api import exports
from service_support import create_board, submit, tiny_doc, wait_job
from tiltcore import formats, render
from tiltcore.sim import Simulator, verify
from tiltcore.sim import replay as sim_replay

SVG = "{http://www.w3.org/2000/svg}"
#: A plan of the tiny board that assembles its target: E, then W twice.
PLAN = "EWW"


@pytest.fixture(scope="module")
def board(shared_client) -> int:
    return create_board(shared_client, tiny_doc("exports"))


def solved_job(client, board_id: int, moves: str = PLAN, tiles: list | None = None) -> dict:
    """A solved job of the tiny board.

    The job is submitted as any other; if no worker has finished it yet it is
    recorded as solved with ``moves`` (a plan checked here), so these tests do
    not wait on planners. Either way the answer is read back from the API.
    """
    inst = formats.from_data(tiny_doc())
    if tiles is not None:
        inst = inst.with_positions([tuple(c) for c in tiles])
    assert verify(inst, moves)
    job = submit(client, board_id, planner="bfs", timeout_s=30, **({"tiles": tiles} if tiles is not None else {}))
    store = client.app.state.ctx.store
    store.finish_job(job["id"], "solved", None, {"status": "solved", "moves": moves, "length": len(moves),
                                                 "seconds": 0.0, "nodes": 0, "peak_mb": 0.0, "verified": True})
    job = wait_job(client, job["id"])
    assert job["status"] == "solved", job
    return job


def error(r, code: int, field: str) -> dict:
    assert r.status_code == code, r.text
    body = r.json()
    assert body["field"] == field and body["problem"], body
    return body


# -- board pictures ----------------------------------------------------------------------------


def test_board_svg_is_valid_svg_with_a_group_per_tile(shared_client, board) -> None:
    r = shared_client.get(f"/api/boards/{board}/image", params={"format": "svg"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    root = ET.fromstring(r.content)
    assert root.tag == f"{SVG}svg" and root.get("viewBox") == "0 0 4 3"
    tiles = [g for g in root.iter(f"{SVG}g") if g.get("class") == "tile"]
    assert len(tiles) == 2
    assert [t.get("transform") for t in tiles] == ["translate(0 0)", "translate(2 0)"]


def test_board_png_is_the_board_drawn(shared_client, board) -> None:
    r = shared_client.get(f"/api/boards/{board}/image", params={"format": "png", "width": 200})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert r.content[:8] == b"\x89PNG\r\n\x1a\n"
    im = Image.open(io.BytesIO(r.content))
    inst = formats.from_data(tiny_doc())
    renderer = render.Renderer(inst, width=200)
    assert im.size == (renderer.width, renderer.height) == (4 * 50, 3 * 50)
    assert r.content == render.board_png(inst, width=200)
    # the default is a PNG too
    assert shared_client.get(f"/api/boards/{board}/image").content[:4] == b"\x89PNG"


def test_board_picture_after_a_move_script(shared_client, board) -> None:
    r = shared_client.get(f"/api/boards/{board}/image", params={"moves": "E Wx2", "width": 200})
    assert r.status_code == 200
    inst = formats.from_data(tiny_doc())
    sim = Simulator(inst)
    for m in PLAN:
        sim.step(m)
    assert r.content == render.board_png(inst, sim.xy(), width=200)
    root = ET.fromstring(shared_client.get(f"/api/boards/{board}/image",
                                           params={"format": "svg", "moves": "W", "mode": "tilt"}).content)
    assert len([g for g in root.iter(f"{SVG}g") if g.get("class") == "bonds"][0]) == 1


@pytest.mark.parametrize("params, field", [
    ({"format": "jpg"}, "format"),
    ({"width": 5}, "width"),
    ({"width": 100000}, "width"),
    ({"width": "wide"}, "width"),
    ({"moves": "NQ"}, "moves[1]"),
    ({"moves": "(N"}, "moves[0]"),
    ({"moves": "N", "mode": "roll"}, "mode"),
])
def test_bad_picture_parameters_are_422(shared_client, board, params, field) -> None:
    error(shared_client.get(f"/api/boards/{board}/image", params=params), 422, field)


def test_picture_of_an_unknown_board_is_404(shared_client) -> None:
    error(shared_client.get("/api/boards/999999/image"), 404, "board_id")


# -- animations -------------------------------------------------------------------------------


def test_gif_of_a_solved_job_has_one_frame_per_step_and_one(shared_client, board) -> None:
    job = solved_job(shared_client, board)
    length = shared_client.get(f"/api/jobs/{job['id']}/solution").json()["length"]
    r = shared_client.get(f"/api/jobs/{job['id']}/animation", params={"format": "gif"})
    assert r.status_code == 200 and r.headers["content-type"] == "image/gif"
    im = Image.open(io.BytesIO(r.content))
    assert im.format == "GIF" and im.n_frames == length + 1
    r = shared_client.get(f"/api/jobs/{job['id']}/animation", params={"smooth": 2, "fps": 12, "width": 120})
    assert Image.open(io.BytesIO(r.content)).n_frames == 3 * length + 1
    r = shared_client.get(f"/api/jobs/{job['id']}/animation", params={"start": 1, "end": length})
    assert Image.open(io.BytesIO(r.content)).n_frames == length


def test_the_gif_ends_on_the_assembled_target(shared_client, board) -> None:
    job = solved_job(shared_client, board)
    sol = shared_client.get(f"/api/jobs/{job['id']}/solution").json()
    im = Image.open(io.BytesIO(shared_client.get(f"/api/jobs/{job['id']}/animation", params={"width": 200}).content))
    im.seek(im.n_frames - 1)
    last = np.asarray(im.convert("RGB"))
    inst = formats.from_data(tiny_doc())
    sim = Simulator(inst)
    for m in sol["moves"]:
        sim.step(m)
    assert sim.assembled()
    r = render.Renderer(inst, width=200, caption=True)
    colours = render.Colours.of(inst)
    for i, (x, y) in enumerate(sim.xy()):
        c, row = r.center(x, y)
        assert tuple(int(v) for v in last[row, c]) == colours.kind_rgb[i]


def test_a_job_solved_from_a_given_configuration_starts_there(shared_client, board) -> None:
    start = [[0, 0], [3, 2]]
    job = solved_job(shared_client, board, "NNWW", tiles=start)
    sol = shared_client.get(f"/api/jobs/{job['id']}/solution").json()
    assert sol["tiles"] == start
    im = Image.open(io.BytesIO(shared_client.get(f"/api/jobs/{job['id']}/animation", params={"width": 200}).content))
    assert im.n_frames == sol["length"] + 1
    first = np.asarray(im.convert("RGB"))
    inst = formats.from_data(tiny_doc())
    r = render.Renderer(inst, width=200, caption=True)
    c, row = r.center(3, 2)
    assert tuple(int(v) for v in first[row, c]) == render.Colours.of(inst).kind_rgb[1]


def test_mp4_of_a_solved_job_plays(shared_client, board, tmp_path: Path) -> None:
    import imageio_ffmpeg

    job = solved_job(shared_client, board)
    length = shared_client.get(f"/api/jobs/{job['id']}/solution").json()["length"]
    r = shared_client.get(f"/api/jobs/{job['id']}/animation", params={"format": "mp4", "fps": 10})
    assert r.status_code == 200 and r.headers["content-type"] == "video/mp4"
    path = tmp_path / "plan.mp4"
    path.write_bytes(r.content)
    frames, _secs = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == length + 1
    run = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-f", "null", "-"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and not run.stderr.strip()


@pytest.mark.parametrize("params, field", [
    ({"format": "webm"}, "format"),
    ({"fps": 0}, "fps"),
    ({"fps": 500}, "fps"),
    ({"smooth": -1}, "smooth"),
    ({"smooth": 99}, "smooth"),
    ({"width": 1}, "width"),
    ({"start": -1}, "start"),
    ({"end": 99}, "end"),
    ({"start": 3, "end": 1}, "start"),
])
def test_bad_animation_parameters_are_422(shared_client, board, params, field) -> None:
    job = solved_job(shared_client, board)
    error(shared_client.get(f"/api/jobs/{job['id']}/animation", params=params), 422, field)


def test_too_large_an_animation_is_refused(shared_client, board, monkeypatch) -> None:
    job = solved_job(shared_client, board)
    monkeypatch.setattr(exports, "MAX_PIXEL_FRAMES", 10_000)
    body = error(shared_client.get(f"/api/jobs/{job['id']}/animation"), 422, "frames")
    assert "million pixels" in body["problem"]


def test_busy_renderers_answer_429_with_retry_after(shared_client, board, monkeypatch) -> None:
    from app.api.slots import Slots

    slots = Slots(1, 0.05, "render", "1 picture is being drawn")
    monkeypatch.setattr(exports, "RENDERS", slots)
    with slots.held():  # someone else is drawing
        r = shared_client.get(f"/api/boards/{board}/image")
        error(r, 429, "render")
        assert r.headers["retry-after"] == "5"
    assert shared_client.get(f"/api/boards/{board}/image").status_code == 200


def test_animation_of_a_job_without_a_plan_is_409(shared_client, board) -> None:
    job = submit(shared_client, board, planner="bfs", timeout_s=30)
    shared_client.app.state.ctx.store.finish_job(job["id"], "timeout", "time limit", None)
    body = error(shared_client.get(f"/api/jobs/{job['id']}/animation"), 409, "status")
    assert "solved" in body["problem"]
    error(shared_client.get("/api/jobs/999999/animation"), 404, "job_id")


def test_the_routes_document_their_answers(shared_client) -> None:
    paths = shared_client.get("/openapi.json").json()["paths"]
    image = paths["/api/boards/{board_id}/image"]["get"]["responses"]
    anim = paths["/api/jobs/{job_id}/animation"]["get"]["responses"]
    assert {"200", "404", "422", "429"} <= set(image)
    assert {"200", "404", "409", "422", "429"} <= set(anim)
    assert {"image/png", "image/svg+xml"} <= set(image["200"]["content"])
    assert {"image/gif", "video/mp4"} <= set(anim["200"]["content"])


# -- move scripts in simulate -----------------------------------------------------------------


def test_simulate_takes_repeats_and_full_tilts(shared_client, board) -> None:
    r = shared_client.post(f"/api/boards/{board}/simulate", json={"moves": "E W*"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["moves"] == "EW*" and body["assembled"] is True
    assert [f["move"] for f in body["frames"]] == [None, "E", "W*"]
    assert body["frames"][-1]["tiles"] == [[0, 0], [1, 0]]
    body = shared_client.post(f"/api/boards/{board}/simulate", json={"moves": "(SE)x2 N"}).json()
    assert body["moves"] == "SESEN" and len(body["frames"]) == 6
    expected = sim_replay(formats.from_data(tiny_doc()), "SESEN")
    assert [f["tiles"] for f in body["frames"]] == [[list(c) for c in f.xy] for f in expected]
    assert [f["moved"] for f in body["frames"]] == [f.moved for f in expected]


def test_simulate_plain_strings_are_unchanged(shared_client, board) -> None:
    body = shared_client.post(f"/api/boards/{board}/simulate", json={"moves": "e, w w", "mode": "step"}).json()
    assert body["moves"] == "EWW" and [f["move"] for f in body["frames"]] == [None, "E", "W", "W"]
    body = shared_client.post(f"/api/boards/{board}/simulate", json={"moves": "Ex2 W", "mode": "tilt"}).json()
    assert body["moves"] == "EEW" and [f["move"] for f in body["frames"][1:]] == ["E", "E", "W"]


@pytest.mark.parametrize("moves, field, words", [
    ("N(", "moves[1]", "never closed"),
    ("Nx0", "moves[2]", "at least 1"),
    ("N**", "moves[2]", "full tilt"),
    ("(NESW)x100000", "moves", "expand to more than"),
])
def test_simulate_script_errors_name_the_position(shared_client, board, moves, field, words) -> None:
    body = error(shared_client.post(f"/api/boards/{board}/simulate", json={"moves": moves}), 422, field)
    assert words in body["problem"]


# -- tilt render --job ---------------------------------------------------------------------------


def test_tilt_render_fetches_a_jobs_plan_and_board(shared_client, board, monkeypatch, tmp_path: Path) -> None:
    """``--job URL`` reads the solution (and, without FILE, the board) from the service."""
    import httpx

    from tiltcore.cli import main

    job = solved_job(shared_client, board)
    asked = []

    def get(url: str, headers=None, timeout=None):
        asked.append((url, dict(headers or {})))
        r = shared_client.get(httpx.URL(url).raw_path.decode())
        return httpx.Response(r.status_code, content=r.content, headers=r.headers)

    monkeypatch.setattr(httpx, "get", get)
    out = tmp_path / "job.gif"
    assert main(["render", "--job", f"http://testserver/api/jobs/{job['id']}", "--token", "secret-token-0123",
                 "-o", str(out), "-q"]) == 0
    length = shared_client.get(f"/api/jobs/{job['id']}/solution").json()["length"]
    assert Image.open(out).n_frames == length + 1
    assert [u for u, _ in asked] == [f"http://testserver/api/jobs/{job['id']}/solution",
                                     f"http://testserver/api/boards/{board}/instance"]
    assert all(h.get("Authorization") == "Bearer secret-token-0123" for _, h in asked)
    # the viewer's job page works as well, and a job without a plan is a one-line error
    out = tmp_path / "viewer.png"
    assert main(["render", "--job", f"http://testserver/viewer/job/{job['id']}", "-o", str(out), "-q"]) == 0
    assert Image.open(out).format == "PNG"
    pending = submit(shared_client, board, planner="bfs", timeout_s=30)
    shared_client.app.state.ctx.store.finish_job(pending["id"], "failed", "test", None)
    assert main(["render", "--job", f"http://testserver/api/jobs/{pending['id']}", "-o", str(out), "-q"]) == 2
