"""Tilings and building orders (paper, Sec. III-B.4) on hand-made shapes."""

from __future__ import annotations

import itertools

import pytest

from tiltcore import formats
from tiltcore.building import BuildingOrders, building_orders, tilings
from tiltcore.model import Board, GlueRules, Instance, Tile, is_connected

STICKY = ("a", "a", "a", "a")
RULES = GlueRules.of([("a", "a")])


def sticky_orders(cells, **kw) -> list[list[tuple[int, int]]]:
    return list(BuildingOrders({c: STICKY for c in cells}, RULES, **kw).orders())


def assert_valid_order(order: list[tuple[int, int]], cells: list[tuple[int, int]]) -> None:
    assert sorted(order) == sorted(cells)
    for k in range(1, len(order) + 1):
        assert is_connected(order[:k]), order


def test_every_order_of_an_l_grows_one_connected_polyomino() -> None:
    ell = [(0, 0), (0, 1), (0, 2), (1, 2)]
    orders = sticky_orders(ell)
    assert orders
    for order in orders:
        assert_valid_order(order, ell)
    # an L has no pocket: every connected growth order is a building order
    connected = [p for p in itertools.permutations(ell) if all(is_connected(p[:k]) for k in range(1, 5))]
    assert len(orders) == len(connected)


def test_a_closed_square_needs_its_centre_before_the_ring_closes() -> None:
    square = [(x, y) for x in range(3) for y in range(3)]
    orders = list(itertools.islice(BuildingOrders({c: STICKY for c in square}, RULES).orders(), 5000))
    assert orders
    ring = [(1, 0), (0, 1), (2, 1), (1, 2)]
    for order in orders:
        assert_valid_order(order, square)
        assert order.index((1, 1)) < max(order.index(c) for c in ring), order


def test_glues_that_would_catch_a_tile_close_its_way_in() -> None:
    # a pocket two cells deep: the mouth cell is lined by glue that catches
    # the pocket's tile, so the pocket's tile must come before one of its walls
    cells = [(0, 0), (2, 0), (0, 1), (1, 1), (2, 1), (0, 2), (1, 2), (2, 2)]
    glues = {c: STICKY for c in cells}
    bo = BuildingOrders(glues, RULES)
    for order in itertools.islice(bo.orders(), 2000):
        assert order.index((1, 1)) < max(order.index((0, 0)), order.index((2, 0)))
    # a pocket tile that bonds only southwards is not caught at the mouth: it can come last
    plain = dict(glues)
    plain[(1, 1)] = (None, None, "a", None)
    assert any(o[-1] == (1, 1) for o in BuildingOrders(plain, RULES).orders())


def test_a_target_in_a_dead_end_behind_the_seed_has_no_order() -> None:
    # corridor (0,0)-(1,0)-(2,0) closed at its east end, open to the south at (0,1)
    blocked = [[False, False, False, True], [False, True, True, True], [False] * 4, [False] * 4]
    board = Board(4, 4, blocked)
    target = [(0, 0), (1, 0), (2, 0)]
    seed = (0, 0)
    bo = BuildingOrders({c: STICKY for c in target}, RULES, seed=seed, walls=lambda c: not board.is_open(*c))
    assert bo.starts() == []
    assert list(bo.orders()) == []
    # with the seed at the dead end the same corridor is built inward-out
    inner = BuildingOrders({c: STICKY for c in target}, RULES, seed=(2, 0), walls=lambda c: not board.is_open(*c))
    assert list(inner.orders()) == [[(2, 0), (1, 0), (0, 0)]]


def test_tilings_use_each_kind_at_most_as_often_as_it_exists() -> None:
    a, b = ("a",) * 4, ("b",) * 4
    rules = GlueRules.of([("a", "b")])  # only a-b sticks: kinds must alternate
    line = [(0, 0), (1, 0), (2, 0)]
    got = list(tilings(line, [a, b], [1, 2], rules))
    assert got == [{(0, 0): 1, (1, 0): 0, (2, 0): 1}]
    assert list(tilings(line, [a, b], [3, 0], rules)) == []


def test_no_tiling_when_no_glues_stick() -> None:
    a, b = ("a",) * 4, ("b",) * 4
    assert list(tilings([(0, 0), (1, 0)], [a, b], [1, 1], GlueRules.of([("a", "a")]))) == []


def test_preset_cells_keep_their_kind() -> None:
    a, b = ("a",) * 4, ("b",) * 4
    rules = GlueRules.of([("a", "b"), ("b", "b")])
    for t in tilings([(0, 0), (1, 0)], [a, b], [1, 2], rules, fixed={(0, 0): 0}):
        assert t[(0, 0)] == 0


def test_tiles_that_join_two_at_once(instances_dir) -> None:
    # a T whose top cell is only reachable through cells where glue catches:
    # its tile must wait on its cell while the middle one links both
    inst = formats.load(instances_dir / "p1" / "cave_4_30_1_1_fixed_1.json")
    tiling, order = next(iter(building_orders(inst)), (None, None))
    assert order is None
    glues = {c: inst.tiles[0].glues for c in inst.target}
    walls = lambda c: not inst.board.is_open(*c)  # noqa: E731
    bo = BuildingOrders(glues, inst.glue_rules, inst.seed.cell, walls, pairs=True)
    orders = list(bo.orders())
    assert orders and all(o[0] == inst.seed.cell for o in orders)
    assert any(len(g) == 2 for g in bo.extensions(1 << bo.seed))


def test_building_orders_of_an_instance_start_at_its_seed() -> None:
    glue = STICKY
    tiles = (Tile(3, 3, glue, fixed=True), Tile(6, 0, glue), Tile(0, 6, glue))
    inst = Instance(Board.open(7, 7), tiles, RULES, ((3, 3), (4, 3), (3, 4)))
    pairs = list(itertools.islice(building_orders(inst), 10))
    assert len(pairs) == 2  # the two free tiles in either order
    for tiling, order in pairs:
        assert order[0] == (3, 3) and set(tiling) == set(inst.target)


def test_enumeration_stops_at_its_deadline() -> None:
    square = [(x, y) for x in range(4) for y in range(4)]
    with pytest.raises(TimeoutError):
        list(BuildingOrders({c: STICKY for c in square}, RULES, expired=lambda: True).orders())


def test_a_search_down_from_x_tries_the_last_way_down_first_and_answers_alike() -> None:
    square = [(x, y) for x in range(7) for y in range(7)]  # 49 tiles: a large target's budget
    warm = BuildingOrders({c: STICKY for c in square}, RULES)
    order = next(warm.orders())
    assert_valid_order(order, square)
    mask = 0
    for c in order[:12]:
        mask |= 1 << warm.index[c]
        cold = BuildingOrders({c: STICKY for c in square}, RULES)
        assert warm.extensions(mask) == cold.extensions(mask)
