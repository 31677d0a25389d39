"""The compiled deconstruction and drawn tilings agree with plain searches."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from tiltcore.building import BuildingOrders, drawn_tilings, tilings
from tiltcore.engine.orders import BUDGET, FOUND, Deconstructor
from tiltcore.model import GlueRules, is_connected

LABELS = ("a", "b", "c")


@st.composite
def tiled_shapes(draw, most: int = 7):
    """A connected shape of up to ``most`` cells in a 4x4 box, glues per cell, rules, maybe a seed and walls."""
    cells = [(draw(st.integers(0, 3)), draw(st.integers(0, 3)))]
    size = draw(st.integers(1, most))
    for _ in range(3 * size):
        if len(cells) >= size:
            break
        x, y = draw(st.sampled_from(cells))
        dx, dy = draw(st.sampled_from([(0, 1), (1, 0), (0, -1), (-1, 0)]))
        c = (x + dx, y + dy)
        if c not in cells:
            cells.append(c)
    # mostly glue "a", which always sticks to itself, so most shapes bond whole
    glue = st.sampled_from(("a", "a", "a", "a", "b", "c", None))
    tiling = {c: (draw(glue), draw(glue), draw(glue), draw(glue)) for c in cells}
    pairs = draw(st.lists(st.tuples(st.sampled_from(LABELS), st.sampled_from(LABELS)), max_size=3))
    rules = GlueRules.of([("a", "a")] + pairs)
    seed = draw(st.sampled_from(cells)) if draw(st.booleans()) else None
    walls = None
    if seed is not None:
        blocked = set(draw(st.lists(st.tuples(st.integers(-2, 6), st.integers(-2, 6)), max_size=8))) - set(cells)
        walls = blocked.__contains__
    return tiling, rules, seed, walls


def slow(bo: BuildingOrders) -> BuildingOrders:
    """The same building orders through the plain Python search upwards."""
    bo._fast = None
    return bo


def all_orders(bo: BuildingOrders, most: int = 3000) -> set[tuple]:
    return set(tuple(o) for o in itertools.islice(bo.orders(), most))


@settings(max_examples=150, deadline=None)
@given(tiled_shapes(), st.booleans())
def test_compiled_orders_are_the_plain_search_orders(shape, pairs) -> None:
    tiling, rules, seed, walls = shape
    fast = BuildingOrders(tiling, rules, seed, walls, pairs=pairs)
    plain = slow(BuildingOrders(tiling, rules, seed, walls, pairs=pairs))
    assert fast.starts() == plain.starts()
    assert all_orders(fast) == all_orders(plain)
    for mask in range(1, fast.full + 1):
        for i in range(len(fast.cells)):
            if mask >> i & 1:
                assert fast.removable(mask, i) == plain.removable(mask, i)


@settings(max_examples=100, deadline=None)
@given(tiled_shapes())
def test_every_compiled_order_grows_one_polyomino(shape) -> None:
    tiling, rules, seed, walls = shape
    bo = BuildingOrders(tiling, rules, seed, walls)
    for order in itertools.islice(bo.orders(), 200):
        assert sorted(order) == sorted(tiling)
        if seed is not None:
            assert order[0] == seed
        for k in range(1, len(order) + 1):
            assert is_connected(order[:k])
            mask = sum(1 << bo.index[c] for c in order[:k])
            assert bo.connected(mask)


def test_a_search_past_its_budget_says_so() -> None:
    cells = [(x, y) for x in range(5) for y in range(5)]
    sticky = ("a",) * 4
    bo = BuildingOrders({c: sticky for c in cells}, GlueRules.of([("a", "a")]))
    assert isinstance(bo._fast, Deconstructor)
    code, _ = bo._fast.down_to(1, bo.priorities(1), budget=3)
    assert code == BUDGET
    code, removals = bo._fast.down_to(1, bo.priorities(1))
    assert code == FOUND and len(removals) == len(cells) - 1


def test_a_spiral_is_peeled_from_its_open_end() -> None:
    # a spiral of sticky tiles: only the outer end can leave at each stage
    spiral = [(2, 2), (3, 2), (3, 3), (2, 3), (1, 3), (1, 2), (1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (4, 4)]
    sticky = ("a",) * 4
    bo = BuildingOrders({c: sticky for c in spiral}, GlueRules.of([("a", "a")]), seed=(2, 2))
    orders = list(itertools.islice(bo.orders(), 50))
    assert orders and all(o[0] == (2, 2) for o in orders)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 6), st.integers(1, 3), st.integers(0, 10**6))
def test_drawn_tilings_are_every_tiling_once(length, nkinds, seed) -> None:
    kinds = [tuple(LABELS[(k + d) % 3] for d in range(4)) for k in range(nkinds)]
    rules = GlueRules.of([("a", "b"), ("b", "c"), ("c", "c")])
    cells = [(x, 0) for x in range(length)] + [(0, 1)]
    counts = [length] * nkinds
    every = [tuple(sorted(t.items())) for t in tilings(cells, kinds, counts, rules)]
    drawn = [tuple(sorted(t.items())) for t in drawn_tilings(cells, kinds, counts, rules, seed=seed)]
    assert len(drawn) == len(set(drawn))
    assert set(drawn) == set(every)
