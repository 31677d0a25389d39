"""The viewer in a real headless Chromium: links open boards and plans, the
drawing shows walls and tiles where the simulator puts them, buttons and arrow
keys tilt, plans play to the assembled notice, tabs stay apart, big boards load.
"""

from __future__ import annotations

import io
import math
import time
from typing import Any

import numpy as np
import pytest
from PIL import Image

from tiltcore import formats
from tiltcore.generate import generate
from tiltcore.sim import Simulator

from app.viewer.scene import FLOOR, HALO, WALL

from viewer_support import close_notices, domino_doc, wait_for

pytestmark = [
    pytest.mark.browser,
    # A closed tab's last frame of motion is dropped by viser with a warning; that is expected.
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning"),
]


def screenshot(page: Any) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def near(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 12) -> np.ndarray:
    """Mask of pixels within ``tol`` of ``rgb`` in every channel."""
    return (np.abs(img - np.array(rgb)) <= tol).all(axis=-1)


def control(page: Any, label: str) -> Any:
    """The input of the GUI row labelled ``label`` (viser's labels point at no input id)."""
    return page.get_by_text(label, exact=True).locator("xpath=ancestor::div[2]//input").first


def cell_pixel(session: Any, x: float, y: float) -> tuple[int, int]:
    """Where the top of a tile on cell (x, y) appears on screen (column, row)."""
    cam = session.client.camera
    px, py, pz = (float(c) for c in cam.position)
    dist = pz - 3 * session.scene.layer
    world_per_px = 2 * dist * math.tan(cam.fov / 2) / cam.image_height
    col = cam.image_width / 2 + (x + 0.5 - px) / world_per_px
    row = cam.image_height / 2 - (-(y + 0.5) - py) / world_per_px
    return int(round(col)), int(round(row))


def tile_color(session: Any, i: int) -> tuple[int, int, int]:
    """The colour tile ``i`` is drawn in (colouring by glue type)."""
    return session.scene.kind_colors[session.instance.tiles[i].glues]


def tiles_drawn_at(page: Any, session: Any, xy: tuple) -> bool:
    """True if the screenshot shows every tile's colour at the centre of its cell."""
    img = screenshot(page)
    for i, (x, y) in enumerate(xy):
        col, row = cell_pixel(session, x, y)
        # Sample a little off the centre: the seed dot and glue marks sit elsewhere.
        patch = img[row - 3 : row + 4, col - 3 : col + 4]
        if not near(patch, tile_color(session, i)).mean() > 0.5:
            return False
    return True


def test_board_link_opens_the_board_with_walls_and_tiles_visible(service, tabs):
    board = service.board(domino_doc())
    assert board["viewer_url"].endswith(f"/viewer/board/{board['id']}")
    page, s = tabs.open_ok(board["viewer_url"])
    assert s.page == ("board", str(board["id"]))
    assert page.get_by_text(f"Board {board['id']} · domino").is_visible()

    inst = s.instance
    wait_for(lambda: tiles_drawn_at(page, s, tuple(t.cell for t in inst.tiles)), 30, "the tiles on screen")
    img = screenshot(page)
    walls = near(img, WALL, 4).sum()
    floor = near(img, FLOOR, 4).sum()
    # The board's 26 wall cells and 14 open cells are each about 100 px wide here.
    assert walls > 26 * 60 * 60, walls
    assert floor > 6 * 60 * 60, floor
    for i in range(len(inst.tiles)):
        assert near(img, tile_color(s, i)).sum() > 60 * 60, f"tile {i} not visible"
    # A blocked cell is drawn as wall, an open one as floor.
    col, row = cell_pixel(s, 2, 2)
    assert near(img[row - 2 : row + 3, col - 2 : col + 3], WALL, 4).all()
    col, row = cell_pixel(s, 4, 2)
    assert near(img[row - 2 : row + 3, col - 2 : col + 3], FLOOR, 4).all()


def test_click_on_E_moves_the_tiles_as_the_simulator_says(service, tabs):
    board = service.board(domino_doc())
    page, s = tabs.open_ok(board["viewer_url"])
    sim = Simulator(formats.from_data(domino_doc()))
    assert sim.step("E")
    expected = sim.xy()

    page.get_by_role("button", name="E", exact=True).click()
    wait_for(lambda: s.configuration() == expected, 10, "the step E")
    assert s.hand.current.path == "E"
    wait_for(lambda: s.shown() is not None and s.shown().xy == expected, 10, "the step drawn")
    wait_for(lambda: tiles_drawn_at(page, s, expected), 15, "the tiles on their new cells")
    assert control(page, "Steps so far").input_value() == "E"

    # Full tilt: E until nothing moves; the domino forms and the target is assembled.
    control(page, "Full tilt").check()
    wait_for(lambda: s.full_tilt, 5, "full tilt switched on")
    page.get_by_role("button", name="E", exact=True).click()
    while sim.step("E"):
        pass
    wait_for(lambda: s.configuration() == sim.xy(), 10, "the full tilt E")
    assert s.hand.current.frame.assembled
    wait_for(lambda: page.get_by_text("Target assembled", exact=True).first.is_visible(), 15, "the assembled notice")

    page.get_by_role("button", name="Undo", exact=True).click()
    wait_for(lambda: s.configuration() == expected, 10, "undo")
    page.get_by_role("button", name="Redo", exact=True).click()
    wait_for(lambda: s.configuration() == sim.xy(), 10, "redo")
    page.get_by_role("button", name="Reset", exact=True).click()
    wait_for(lambda: s.configuration() == tuple(t.cell for t in s.instance.tiles), 10, "reset")


def test_an_arrow_key_tilts_without_turning_the_camera(service, tabs):
    board = service.board(domino_doc())
    page, s = tabs.open_ok(board["viewer_url"])
    wait_for(lambda: s.shown() is not None, 10, "the board drawn")
    time.sleep(0.5)  # let the camera report its pose
    before = np.array(s.client.camera.position), np.array(s.client.camera.look_at)
    sim = Simulator(s.instance)
    sim.step("S")

    col, row = cell_pixel(s, 4, 2)
    page.mouse.click(col, row)  # focus the scene, as a person would
    page.keyboard.press("ArrowDown")
    wait_for(lambda: s.configuration() == sim.xy(), 10, "the step S from the arrow key")
    assert s.hand.current.path == "S"
    wait_for(s.idle, 10, "the motion to end")
    page.keyboard.down("ArrowRight")  # held: the camera would move for as long as it is down
    time.sleep(0.6)
    page.keyboard.up("ArrowRight")
    sim.step("E")
    wait_for(lambda: s.configuration() == sim.xy(), 10, "the step E")
    assert s.hand.current.path == "SE"
    time.sleep(0.5)
    after = np.array(s.client.camera.position), np.array(s.client.camera.look_at)
    assert np.allclose(before[0], after[0], atol=1e-3) and np.allclose(before[1], after[1], atol=1e-3)


def test_a_jobs_plan_played_to_the_end_shows_the_assembled_notice(service, tabs):
    board = service.board(domino_doc())
    job = service.solved_job(board["id"])
    assert job["viewer_url"].endswith(f"/viewer/job/{job['id']}")
    page, s = tabs.open_ok(job["viewer_url"])
    assert s.page == ("job", str(job["id"]))
    plan = wait_for(lambda: s.plan, 30, "the job's plan")
    moves = service.http.get(f"/jobs/{job['id']}/solution").json()["moves"]
    assert plan.moves == moves and plan.assembles
    close_notices(page)  # "Plan ready"

    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: s.playing or plan.index > 0, 10, "playback to start")
    wait_for(lambda: plan.index == plan.last and s.idle(), 30, "the plan played to its end")
    wait_for(lambda: page.get_by_text("Target assembled", exact=True).first.is_visible(), 15, "the assembled notice")
    assert page.get_by_text("✔ target assembled").first.is_visible()
    final = plan.frames[-1].xy
    assert s.configuration() == final
    wait_for(lambda: tiles_drawn_at(page, s, final), 15, "the final configuration on screen")

    page.get_by_role("button", name="Start", exact=True).click()
    wait_for(lambda: plan.index == 0 and s.configuration() == plan.frames[0].xy, 10, "jump to start")
    page.get_by_role("button", name="Next", exact=True).click()
    wait_for(lambda: plan.index == 1, 10, "one step forward")


def test_solve_from_here_submits_a_job_and_plays_its_plan(service, tabs):
    board = service.board(domino_doc())
    page, s = tabs.open_ok(board["viewer_url"])
    page.get_by_role("button", name="S", exact=True).click()
    wait_for(lambda: s.hand.current.path == "S", 10, "the step S")
    here = s.configuration()

    page.get_by_text("Solve from here", exact=True).first.click()  # open the folder
    page.get_by_role("button", name="Solve from here").click()
    job_id = wait_for(lambda: s.job_id, 15, "the job to be submitted")
    job = service.http.get(f"/jobs/{job_id}").json()
    assert job["board_id"] == board["id"] and [tuple(c) for c in job["tiles"]] == list(here)
    plan = wait_for(lambda: s.plan if s.plan and s.plan.job_id == job_id else None, 90, "the plan from here")
    assert plan.frames[0].xy == here and plan.prefix == "S"
    page.get_by_role("button", name="End", exact=True).click()
    wait_for(lambda: s.configuration() == plan.frames[-1].xy and s.idle(), 15, "the plan's end")
    assert s.shown().assembled


def test_two_tabs_stay_independent(service, tabs):
    a = service.board(domino_doc("left"))
    b = service.board(domino_doc("right"))
    page_a, sa = tabs.open_ok(a["viewer_url"])
    page_b, sb = tabs.open_ok(b["viewer_url"])
    assert sa is not sb and sa.board_id == str(a["id"]) and sb.board_id == str(b["id"])
    start = tuple(t.cell for t in sa.instance.tiles)

    page_a.get_by_role("button", name="E", exact=True).click()
    wait_for(lambda: sa.hand.current.path == "E", 10, "tab A's step")
    page_b.get_by_role("button", name="S", exact=True).click()
    wait_for(lambda: sb.hand.current.path == "S", 10, "tab B's step")
    time.sleep(0.5)
    assert sa.hand.current.path == "E" and sb.hand.current.path == "S"
    assert sa.configuration() != sb.configuration() != start
    assert control(page_a, "Steps so far").input_value() == "E"
    assert control(page_b, "Steps so far").input_value() == "S"

    page_b.reload()  # a reload is a new session; tab A keeps its own
    wait_for(lambda: sb.closed, 15, "the old session of tab B to close")
    assert sa.hand.current.path == "E" and not sa.closed


def test_a_120x120_board_loads_and_steps_under_software_rendering(service, tabs):
    # the waits are timeouts, not speed targets: how fast it draws is not this test's to judge
    inst = generate("maze", 120, 5, 3, 2, fixed=True, seed=3)
    board = service.board(formats.to_native(inst))
    page, s = tabs.open_ok(board["viewer_url"], timeout=60)

    def drawn() -> bool:
        img = screenshot(page)
        return near(img, WALL, 4).sum() > 100_000 and near(img, HALO, 12).sum() > 8 * 100

    wait_for(drawn, 60, "the 120x120 board with its tiles on screen")
    sim = Simulator(inst)
    d = next(d for d in "NESW" if Simulator(inst).step(d))
    sim.step(d)
    page.get_by_role("button", name=d, exact=True).click()
    wait_for(lambda: s.configuration() == sim.xy(), 10, f"a step {d} on the big board")


def test_a_running_job_shows_live_status_and_can_be_cancelled(service, tabs):
    # Plain breadth-first search on a 40x40 cave with nine tiles runs far past this test.
    inst = generate("cave", 40, 6, 3, 2, fixed=True, seed=1)
    board = service.board(formats.to_native(inst))
    r = service.http.post("/jobs", json={"board_id": board["id"], "planner": "bfs", "timeout_s": 120})
    assert r.status_code == 202, r.text
    job = r.json()
    page, s = tabs.open_ok(job["viewer_url"])
    wait_for(lambda: s.job and s.job.get("status") == "running", 30, "the job to run")
    wait_for(lambda: page.get_by_text("running", exact=True).first.is_visible(), 10, "the live status")
    wait_for(lambda: (s.job.get("progress") or {}).get("nodes"), 30, "progress from the planner")
    wait_for(lambda: page.get_by_text("nodes").first.is_visible(), 10, "the node count on the page")
    page.get_by_role("button", name="Cancel job").click()
    wait_for(lambda: s.job.get("status") == "cancelled", 30, "the job to be cancelled")
    wait_for(lambda: page.get_by_text("cancelled", exact=True).first.is_visible(), 10, "the cancelled status")
    assert s.plan is None


def test_a_link_to_a_missing_board_says_so(service, tabs):
    page, s = tabs.open(f"{service.url}/viewer/board/987654")
    assert s.error and "404" in s.error
    wait_for(lambda: page.get_by_text("Cannot open", exact=True).first.is_visible(), 10, "the error")
