"""The workbench without a browser: scripts typed by hand, the editor's draft
(tools, problems, undo and redo), pointer geometry, the shipped examples, and
the service's record of boards made in the editor."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tiltcore import formats
from tiltcore.moves import expand, replay as replay_script
from tiltcore.sim import MoveError, replay

from app.viewer.editor import TOOLS, BoardDraft, cell_of_ray, cells_of_rect, parse_rules, type_name
from app.viewer.tracks import HandTrack
from app.viewer.workbench import example_documents, set_grid_text

from viewer_support import domino_doc


@pytest.fixture
def domino():
    return formats.from_data(domino_doc())


# -- scripts in "Steps so far" -----------------------------------------------------------


def test_a_typed_script_repeats_and_tilts_and_its_path_replays(domino):
    hand = HandTrack(domino)
    hand.apply_path("(S)x2 E*")
    assert hand.index == 3  # one history entry per move of the script
    assert hand.current.path == "SSEEEE"
    assert hand.current.frame.xy == replay(domino, "SSEEEE")[-1].xy
    assert hand.current.frame.xy == replay_script(domino, expand("(S)x2 E*"))[-1].xy
    hand.undo()
    assert hand.current.path == "SS"


def test_a_script_that_cannot_be_read_is_refused_with_its_position(domino):
    hand = HandTrack(domino)
    with pytest.raises(MoveError, match="never closed"):
        hand.apply_path("(NE")
    with pytest.raises(MoveError):
        hand.apply_path("N" * 5 + "x99999999")  # expands beyond the viewer's limit
    assert hand.current.path == ""


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from("NESW"), st.booleans(), st.integers(1, 3)), max_size=8))
def test_any_script_lands_where_the_simulator_says(domino, items):
    script = " ".join(f"({d}{'*' if t else ''})x{k}" for d, t, k in items)
    hand = HandTrack(domino)
    hand.apply_path(script)
    assert hand.current.frame.xy == replay_script(domino, expand(script))[-1].xy
    assert set(hand.current.path) <= set("NESW")
    assert hand.current.frame.xy == replay(domino, hand.current.path)[-1].xy


# -- the editor's draft ----------------------------------------------------------------------


def test_tools_change_walls_tiles_seed_and_target(domino):
    d = BoardDraft.of(domino)
    assert d.apply("Wall", [(4, 2)]) and d.is_wall(4, 2)
    assert not d.apply("Wall", [(4, 2)])  # already a wall: no undo step
    assert d.apply("Erase wall", [(4, 2)]) and not d.is_wall(4, 2)
    assert d.apply("Tile", [(6, 3)], ("A", None, None, None))
    assert d.tiles[-1] == {"x": 6, "y": 3, "glues": ["A", None, None, None]}
    assert d.apply("Set glues", [(6, 3)], (None, "B", None, None))
    assert d.tiles[-1]["glues"] == [None, "B", None, None]
    assert d.apply("Seed", [(5, 1)]) is False  # no tile there
    assert d.apply("Seed", [(1, 1)]) and d.tiles[0]["fixed"]
    assert d.apply("Seed", [(1, 1)]) and not any(t.get("fixed") for t in d.tiles)  # a second click clears it
    assert d.apply("Target cell", [(4, 1)]) and [4, 1] in d.target
    assert d.apply("Remove tile", [(6, 3)]) and d.tile_at(6, 3) is None
    assert type_name(("A", None, None, "B")) == "A·–·–·B"


def test_problems_are_found_and_saving_is_possible_once_fixed(domino):
    d = BoardDraft.of(domino)
    assert d.problems() == []
    d.apply("Wall", [(1, 3)])  # under the third tile
    d.apply("Target cell", [(1, 1)])  # apart from the domino target
    d.apply("Target cell", [(3, 3)])
    texts = " | ".join(t for t, _ in d.problems())
    assert "tile on a wall" in texts and "not connected" in texts and "4 target cells but only 3 tiles" in texts
    on_wall = next(cells for t, cells in d.problems() if "tile" in t and "wall" in t)
    assert on_wall == [(1, 3)]
    d.undo(), d.undo(), d.undo()
    assert d.problems() == [] and d.instance().board.width == 8
    d.apply("Tile", [(4, 3)])
    d.apply("Seed", [(4, 3)])
    assert any("seed" in t for t, _ in d.problems())


def test_a_blank_board_needs_tiles_and_a_target():
    d = BoardDraft.blank(6, 5)
    assert d.width == 6 and all(d.is_wall(x, 0) for x in range(6)) and not d.is_wall(2, 2)
    assert any("no target" in t for t, _ in d.problems())
    d.apply("Target cell", [(2, 2)])
    d.apply("Tile", [(3, 3)], ("A", None, None, None))
    assert d.problems() == []
    inst = d.instance()
    assert len(inst.tiles) == 1 and sorted(inst.target) == [(2, 2)]
    with pytest.raises(ValueError):
        BoardDraft.blank(2, 9)


def test_a_tile_type_is_changed_on_every_tile_of_it_in_one_edit():
    doc = domino_doc()
    doc["tiles"].append({"x": 4, "y": 3, "glues": [None, None, None, None]})
    d = BoardDraft(formats.to_native(formats.from_data(doc)))
    assert d.retype((None, None, None, None), ("C", None, None, None))
    assert [t["glues"] for t in d.tiles][2:] == [["C", None, None, None]] * 2
    assert ("C", None, None, None) in d.kinds() and (None, None, None, None) not in d.kinds()
    assert not d.retype((None, None, None, None), ("D", None, None, None))  # no tile of that type is left
    d.undo()
    assert [t["glues"] for t in d.tiles][2:] == [[None] * 4] * 2


def test_glue_rules_are_read_in_either_dash_and_refused_when_bad(domino):
    assert parse_rules("A-B, c – d;") == [("A", "B"), ("c", "d")]
    with pytest.raises(ValueError, match="glue rules"):
        parse_rules("A-B-C")
    d = BoardDraft.of(domino)
    assert d.set_rules([("A", "B"), ("B", "C")], True)
    assert d.instance().glue_rules.sticks("C", "B") and d.instance().glue_rules.sticks("C", "C")
    d.undo()
    assert not d.instance().glue_rules.sticks("C", "B")


_CELLS = st.tuples(st.integers(-1, 8), st.integers(-1, 5))
_EDIT = st.tuples(st.sampled_from(TOOLS), st.lists(_CELLS, min_size=1, max_size=4),
                  st.tuples(*[st.sampled_from([None, "A", "B"])] * 4))


@settings(max_examples=60, deadline=None)
@given(st.lists(_EDIT, max_size=12))
def test_undo_walks_back_every_edit_and_redo_replays_them(edits):
    d = BoardDraft(formats.to_native(formats.from_data(domino_doc())))
    start = copy.deepcopy(d.doc)
    docs = [copy.deepcopy(d.doc)]
    for tool, cells, glues in edits:
        if d.apply(tool, cells, glues):
            docs.append(copy.deepcopy(d.doc))
    assert len({d.tile_at(t["x"], t["y"]) for t in d.tiles}) == len(d.tiles)  # never two tiles on a cell
    assert sum(bool(t.get("fixed")) for t in d.tiles) <= 1  # at most one seed
    for doc in reversed(docs[:-1]):
        assert d.undo() and d.doc == doc
    assert not d.undo() and d.doc == start
    for doc in docs[1:]:
        assert d.redo() and d.doc == doc
    if not d.problems():  # a draft without problems is an instance
        d.instance()


# -- pointer geometry --------------------------------------------------------------------------


def test_a_pointer_ray_and_a_screen_rectangle_name_their_cells():
    assert cell_of_ray((2.5, -1.5, 10.0), (0.0, 0.0, -1.0)) == (2, 1)
    assert cell_of_ray((0.0, 0.0, 10.0), (0.1, -0.2, -1.0)) == (1, 2)
    assert cell_of_ray((0.0, 0.0, 10.0), (0.0, 0.0, 1.0)) is None
    # A camera 10 units up over (4, -3) seeing 8 units of height on 800 px: 1 cell = 100 px.
    import math

    cam = SimpleNamespace(position=(4.0, -3.0, 10.0), fov=2 * math.atan(0.4), image_width=800, image_height=800)
    assert cells_of_rect(cam, (0.5, 0.5), (0.5, 0.5)) == [(4, 3)]
    assert cells_of_rect(cam, (0.45, 0.45), (0.66, 0.56)) == [(3, 2), (4, 2), (5, 2), (3, 3), (4, 3), (5, 3)]


# -- examples and presets ----------------------------------------------------------------------


def test_the_shipped_examples_are_small_and_large_instances():
    docs = example_documents()
    assert 4 <= len(docs) <= 6
    insts = [formats.from_data(d) for d in docs]
    widths = [i.board.width for i in insts]
    assert widths == sorted(widths) and widths[0] <= 20 and widths[-1] >= 80
    assert any(i.has_seed for i in insts) and any(not i.has_seed for i in insts)
    assert "boards 40/80/120" in set_grid_text("instanceset2")


# -- the service's record ----------------------------------------------------------------------


def test_the_service_records_boards_made_in_the_editor_with_their_origin(service):
    origin = service.board(domino_doc())
    r = service.http.post("/boards", params={"source": "editor", "origin": origin["id"]}, json=domino_doc("edited"))
    assert r.status_code == 201, r.text
    made = r.json()
    assert made["source"] == "editor" and made["origin"] == origin["id"]
    assert service.http.get(f"/boards/{made['id']}").json()["origin"] == origin["id"]
    blank = service.http.post("/boards", params={"source": "editor"}, json=domino_doc("from blank")).json()
    assert blank["source"] == "editor" and blank["origin"] is None
    assert origin["origin"] is None and origin["source"] == "upload"

    for params, field in (({"origin": origin["id"]}, "origin"), ({"source": "editor", "origin": 10**9}, "origin"),
                          ({"source": "elsewhere"}, "source")):
        r = service.http.post("/boards", params=params, json=domino_doc())
        assert r.status_code == 422 and r.json()["field"].endswith(field), (params, r.text)
    r = service.http.post("/boards", params={"source": "editor"},
                          json={"generate": {"board": "cave", "size": 20, "target_size": 3, "extra": 0, "glues": 1,
                                             "fixed": False, "seed": 1}})
    assert r.status_code == 422 and r.json()["field"] == "source"
