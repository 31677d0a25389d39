"""The model's values: boards, glue rules, tiles, instances and their validation."""

from __future__ import annotations

import numpy as np
import pytest

from tiltcore.model import Board, GlueRules, Instance, InstanceError, Tile, is_connected, validate

A4 = ("A", "A", "A", "A")


def board(rows: list[str]) -> Board:
    return Board(len(rows[0]), len(rows), [[c == "#" for c in r] for r in rows])


# -- board ------------------------------------------------------------------------------


def test_board_indexes_blocked_cells_by_row_then_column() -> None:
    b = board(["..#", "..."])
    assert (b.width, b.height) == (3, 2)
    assert not b.is_open(2, 0) and b.is_open(2, 1)
    assert not b.is_open(3, 0) and not b.is_open(-1, 0)  # outside counts as blocked
    assert sorted(b.open_cells()) == [(0, 0), (0, 1), (1, 0), (1, 1), (2, 1)]


def test_board_is_immutable_and_copied() -> None:
    cells = np.zeros((2, 2), dtype=bool)
    b = Board(2, 2, cells)
    cells[0, 0] = True
    assert not b.blocked[0, 0]
    with pytest.raises(ValueError):
        b.blocked[0, 0] = True


def test_boards_compare_and_hash_by_content() -> None:
    assert board([".#"]) == board([".#"]) and hash(board([".#"])) == hash(board([".#"]))
    assert board([".#"]) != board(["#."])
    assert Board.open(2, 1) == board([".."])


@pytest.mark.parametrize(
    "args,field",
    [((0, 2, np.zeros((2, 0))), "board"), ((2, 2, np.zeros((3, 2))), "board.blocked"), ((2.0, 2, np.zeros((2, 2))), "board")],
    ids=["zero width", "wrong shape", "float width"],
)
def test_bad_boards_raise_instance_error(args, field: str) -> None:
    with pytest.raises(InstanceError) as e:
        Board(*args)
    assert e.value.field == field


# -- glue rules ------------------------------------------------------------------------------


def test_glue_rules_are_symmetric() -> None:
    r = GlueRules.of([("A", "B")])
    assert r.sticks("A", "B") and r.sticks("B", "A")
    assert not r.sticks("A", "A")


def test_null_never_sticks() -> None:
    r = GlueRules.of([("A", "A")], reflexive=True)
    assert not r.sticks(None, "A") and not r.sticks("A", None) and not r.sticks(None, None)


def test_reflexive_rules_make_equal_labels_stick() -> None:
    r = GlueRules.of([], reflexive=True)
    assert r.sticks("C", "C") and not r.sticks("C", "D")


def test_sorted_pairs_are_stable_and_keep_self_pairs() -> None:
    r = GlueRules.of([("B", "A"), ("C", "C"), ("A", "B")])
    assert r.sorted_pairs() == [["A", "B"], ["C", "C"]]


def test_malformed_rule_names_its_index() -> None:
    with pytest.raises(InstanceError) as e:
        GlueRules.of([("A", "B"), ("A",)])
    assert e.value.field == "glue_rules[1]"


# -- tiles and instances ------------------------------------------------------------------------


def test_tiles_with_equal_glues_are_of_one_kind() -> None:
    assert Tile(0, 0, A4).kind == Tile(3, 1, A4).kind
    assert Tile(0, 0, A4).kind != Tile(0, 0, A4, fixed=True).kind
    assert Tile(2, 5).cell == (2, 5)


def make(tiles, target=((0, 0),), rows=("....", "....")) -> Instance:
    return Instance(board(list(rows)), tuple(tiles), GlueRules.of([("A", "A")]), tuple(target))


def test_instance_reports_seed_and_extra_tiles() -> None:
    inst = make([Tile(0, 0, A4, fixed=True), Tile(2, 1, A4), Tile(3, 1)], target=[(0, 0), (1, 0)])
    assert inst.has_seed and inst.seed == inst.tiles[0]
    assert inst.extra_tiles == 1
    assert inst.target_set == frozenset({(0, 0), (1, 0)})
    assert not make([Tile(1, 1)]).has_seed and make([Tile(1, 1)]).seed is None


def test_with_positions_moves_tiles_and_validates() -> None:
    inst = make([Tile(0, 0, A4), Tile(2, 1)])
    moved = inst.with_positions([(1, 0), (3, 1)])
    assert [t.cell for t in moved.tiles] == [(1, 0), (3, 1)]
    assert moved.tiles[0].glues == A4
    with pytest.raises(InstanceError):
        inst.with_positions([(1, 0), (1, 0)])


def test_instances_compare_by_content_not_name_or_target_order() -> None:
    a = make([Tile(1, 1)], target=[(0, 0), (1, 0)])
    b = Instance(a.board, a.tiles, a.glue_rules, ((1, 0), (0, 0)), name="other")
    assert a == b and hash(a) == hash(b)
    assert a != make([Tile(2, 1)], target=[(0, 0), (1, 0)])


@pytest.mark.parametrize(
    "tiles,target,rows,field,words",
    [
        ([Tile(0, 0), Tile(0, 0)], [(0, 0)], ("..",), "tiles[1]", "overlaps tiles[0]"),
        ([Tile(1, 0)], [(0, 0)], (".#",), "tiles[0]", "blocked"),
        ([Tile(2, 0)], [(0, 0)], ("..",), "tiles[0]", "off the 2x1 board"),
        ([Tile(0, 0)], [], ("..",), "target", "no cells"),
        ([Tile(0, 0)], [(0, 0), (0, 0)], ("..",), "target", "twice"),
        ([Tile(0, 0)], [(5, 0)], ("..",), "target", "off the"),
        ([Tile(0, 0)], [(1, 0)], (".#",), "target", "blocked"),
        ([Tile(0, 0)], [(0, 0), (2, 0)], ("...",), "target", "not connected"),
        ([Tile(0, 0, fixed=True)], [(1, 0)], ("..",), "tiles[0]", "outside the target"),
        ([Tile(0, 0, ("A", "B", "C"))], [(0, 0)], ("..",), "tiles[0].glues", "exactly four"),
        ([Tile(0, 0, ("A", 3, None, None))], [(0, 0)], ("..",), "tiles[0].glues", "neither"),
        ([Tile(0.0, 0)], [(0, 0)], ("..",), "tiles[0]", "integers"),
    ],
    ids=["overlap", "on blocked", "off board", "empty target", "repeated target cell", "target off board",
         "target on blocked", "target not connected", "seed outside target", "three glues", "numeric glue",
         "float position"],
)
def test_validation_names_field_and_problem(tiles, target, rows, field: str, words: str) -> None:
    with pytest.raises(InstanceError) as e:
        make(tiles, target=target, rows=rows)
    assert e.value.field == field
    assert words in e.value.problem
    assert str(e.value) == f"{field}: {e.value.problem}"


def test_validate_accepts_a_valid_instance() -> None:
    validate(make([Tile(0, 0, A4, fixed=True), Tile(3, 1)], target=[(0, 0), (0, 1)]))


@pytest.mark.parametrize(
    "cells,expected",
    [([], False), ([(0, 0)], True), ([(0, 0), (1, 0), (1, 1)], True), ([(0, 0), (1, 1)], False)],
    ids=["empty", "single", "L", "diagonal"],
)
def test_is_connected_uses_four_neighbours(cells, expected: bool) -> None:
    assert is_connected(cells) is expected
