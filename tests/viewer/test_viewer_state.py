"""The viewer's state without a browser: hand history, plan playhead, the page
it serves, and what the scene draws (walls, target, bonds)."""

from __future__ import annotations

import numpy as np
import pytest

from tiltcore import formats
from tiltcore.sim import MoveError, Simulator, replay

from app.viewer.api import _instance_doc, base_url, job_board_id
from app.viewer.page import PAGE_KEY, page_html, parse_page
from app.viewer.scene import FLOOR, TARGET_FILL, WALL, Bond, bonds_of, floor_image, target_outline
from app.viewer.tracks import HandTrack, PlanTrack

from viewer_support import domino_doc


@pytest.fixture
def domino():
    return formats.from_data(domino_doc())


def test_a_hand_step_moves_the_tiles_as_the_simulator_does(domino):
    hand = HandTrack(domino)
    sim = Simulator(domino)
    for d in "ESEN":
        moved = sim.step(d)
        tr = hand.move(d, full_tilt=False)
        assert (tr is not None) == moved
        assert hand.current.frame.xy == sim.xy()
    assert hand.current.path == "ESEN"


def test_a_move_that_moves_nothing_is_not_recorded(domino):
    hand = HandTrack(domino)
    hand.move("W", full_tilt=True)
    path = hand.current.path
    assert hand.move("W", full_tilt=False) is None  # everything rests against the west wall
    assert hand.index == 1 and hand.current.path == path == "W"


def test_a_full_tilt_records_every_step_and_assembles_the_domino(domino):
    hand = HandTrack(domino)
    tr = hand.move("E", full_tilt=True)
    frames = replay(domino, "EEEEE")
    assert [f.xy for f in frames] == list(tr.path)
    assert hand.current.path == "EEEEE" and hand.current.frame.assembled
    assert hand.current.label == "tilt E"


def test_undo_walks_back_through_the_steps_and_redo_replays_them(domino):
    hand = HandTrack(domino)
    hand.move("S", full_tilt=False)
    full = hand.move("E", full_tilt=True)
    back = hand.undo()
    assert back.path == tuple(reversed(full.path))
    assert hand.current.path == "S" and hand.can_redo
    again = hand.redo()
    assert again.path == full.path and not hand.can_redo
    hand.undo()
    hand.move("N", full_tilt=False)  # a new move drops what could be redone
    assert not hand.can_redo and hand.current.path == "SN"


def test_reset_and_typed_steps_start_from_the_initial_configuration(domino):
    hand = HandTrack(domino)
    hand.move("E", full_tilt=True)
    hand.reset()
    assert hand.current.frame.xy == tuple(t.cell for t in domino.tiles) and hand.index == 0
    hand.apply_path("e, e s")
    assert hand.current.path == "EES" and hand.index == 3
    assert hand.current.frame.xy == replay(domino, "EES")[-1].xy
    with pytest.raises(MoveError):
        hand.apply_path("EX")


def test_rebase_counts_steps_from_the_plan_frame(domino):
    plan = PlanTrack.of(domino, "EEEE")
    plan.go(2)
    hand = HandTrack(domino)
    hand.rebase(plan.frame, plan.path)
    hand.move("S", full_tilt=False)
    assert hand.current.path == "EES"
    assert hand.current.frame.xy == replay(domino, "EES")[-1].xy


def test_the_playhead_steps_jumps_and_stays_in_range(domino):
    plan = PlanTrack.of(domino, "EEEE", prefix="")
    assert plan.last == 4 and plan.assembles and not plan.frame.assembled
    tr = plan.go(1)
    assert tr.path == (plan.frames[0].xy, plan.frames[1].xy)
    tr = plan.go(99)
    assert plan.index == 4 and tr.path == (plan.frames[1].xy, plan.frames[4].xy)
    assert plan.frame.assembled and plan.go(4) is None
    plan.go(-3)
    assert plan.index == 0
    assert PlanTrack.of(domino, "EE", prefix="S").path == "S"


def test_bonds_are_drawn_between_stuck_tiles_of_one_polyomino(domino):
    frames = replay(domino, "EEEE")
    assert bonds_of(domino, frames[0]) == set()
    assert bonds_of(domino, frames[-1]) == {Bond(0, 1)}


def test_the_floor_image_shows_walls_floor_and_target(domino):
    img = floor_image(domino)
    ppc = img.shape[1] // domino.board.width
    assert img.shape[:2] == (5 * ppc, 8 * ppc)

    def cell(x, y):
        return tuple(img[y * ppc + ppc // 2, x * ppc + ppc // 2])

    assert cell(0, 0) == WALL and cell(2, 2) == WALL
    assert cell(3, 3) == FLOOR and cell(5, 1) == TARGET_FILL
    segs = target_outline(domino)
    assert len(segs) == 6  # a domino's outline: two long sides of two edges each, two short ends


def test_a_120x120_board_is_one_texture_of_bounded_size():
    from tiltcore.generate import generate

    img = floor_image(generate("maze", 120, 5, 3, 2, fixed=True, seed=3))
    assert img.shape[0] <= 2048 and img.shape[1] <= 2048


def test_viewer_pages_name_their_board_or_job():
    assert parse_page("/viewer/board/12") == ("board", "12")
    assert parse_page("/viewer/job/7/") == ("job", "7")
    assert parse_page("/viewer") is None and parse_page(None) is None
    html = page_html(8123, "tilt · board 3")
    assert "/viewer/ws" in html and "port 8123" in html and PAGE_KEY in html and "<title>tilt · board 3</title>" in html
    assert html.index("Storage.prototype.getItem") < html.index('<script data-p=')  # before viser's client


def test_replies_of_the_service_are_read_leniently():
    doc = domino_doc()
    assert base_url("http://h:1/api/") == "http://h:1" and base_url("http://h:1") == "http://h:1"
    assert _instance_doc({"id": 3, "format": "native", "instance": doc}) is doc
    assert _instance_doc(doc) is doc
    assert job_board_id({"board_id": 5}) == "5"
    assert np.array_equal(formats.from_data(_instance_doc({"instance": doc})).board.blocked,
                          formats.from_data(doc).board.blocked)
