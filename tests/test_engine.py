"""The engine's building blocks: canonical states, hashing, table, heap, geometry."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltcore.engine import grid, kernels, store
from tiltcore.engine.arrays import compile_instance
from tiltcore.engine.search import Search
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.planners.base import Limits
from tiltcore.sim import Simulator

A = ("A", "A", "A", "A")
B = ("B", None, None, None)


def two_kind_instance() -> Instance:
    tiles = (Tile(0, 0, A), Tile(2, 0, B), Tile(4, 0, A), Tile(0, 2, B))
    return Instance(Board.open(5, 3), tiles, GlueRules.of([("A", "B")]), ((1, 1), (2, 1)))


def test_interchangeable_tiles_hash_alike() -> None:
    a = compile_instance(two_kind_instance())
    s = Search(a, "bfs")
    one = a.initial_state()
    # swap the two A tiles' cells and the two B tiles' cells
    two = one.copy()
    two[[0, 1]] = two[[1, 0]]
    two[[2, 3]] = two[[3, 2]]
    for st_ in (one, two):
        kernels.canonicalize(st_, a.group_start)
    assert np.array_equal(one, two)
    z = s.P.zobrist
    assert kernels.zobrist_hash(one, a.kind, z) == kernels.zobrist_hash(two, a.kind, z)


def test_tiles_of_different_kinds_do_not_hash_alike() -> None:
    a = compile_instance(two_kind_instance())
    z = Search(a, "bfs").P.zobrist
    one = a.initial_state()
    two = one.copy()
    two[[1, 2]] = two[[2, 1]]  # an A tile and a B tile trade places
    assert kernels.zobrist_hash(one, a.kind, z) != kernels.zobrist_hash(two, a.kind, z)


def test_kinds_are_grouped_for_canonical_sorting() -> None:
    a = compile_instance(two_kind_instance())
    assert list(a.group_start) == [0, 2, 4]
    assert sorted(a.order.tolist()) == [0, 1, 2, 3]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 2**62), min_size=1, max_size=300))
def test_heap_pops_in_order(keys: list[int]) -> None:
    heap = np.zeros(len(keys), np.int64)
    size = 0
    for k in keys:
        size = store.heap_push(heap, size, np.int64(k))
    out = []
    while size:
        k, size = store.heap_pop(heap, size)
        out.append(int(k))
    assert out == sorted(keys)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 50), st.integers(0, 50)), min_size=1, max_size=200, unique=True))
def test_table_finds_exactly_what_was_stored(rows: list[tuple[int, int]]) -> None:
    states = np.array(rows, dtype=np.uint16)
    kind = np.zeros(2, np.int64)
    zobrist = np.random.default_rng(1).integers(-(2**63), 2**63 - 1, size=(1, 64), dtype=np.int64)
    table = np.zeros(512, np.uint32)
    bits = store.table_bits(table)
    assert bits == 9
    for node, row in enumerate(states):
        h = kernels.zobrist_hash(row, kind, zobrist)
        slot, found = store.table_find(table, bits, states, row, h)
        assert found == -1 or np.array_equal(states[found], row)
        if found == -1:
            table[slot] = store.slot_value(h, node, bits)
    for node, row in enumerate(states):
        _, found = store.table_find(table, bits, states, row, kernels.zobrist_hash(row, kind, zobrist))
        assert found == node
    bigger = np.zeros(4096, np.uint32)
    store.table_fill(bigger, states, kind, zobrist, 0, len(states))
    for node, row in enumerate(states):
        _, found = store.table_find(bigger, 12, states, row, kernels.zobrist_hash(row, kind, zobrist))
        assert found == node
    absent = np.array([51, 51], np.uint16)  # outside the drawn range: never stored
    assert store.table_find(bigger, 12, states, absent, kernels.zobrist_hash(absent, kind, zobrist))[1] == -1


def test_translation_distance_counts_slides_around_walls() -> None:
    blocked = np.zeros((3, 5), bool)
    blocked[1, 1:4] = True
    board = Board(5, 3, blocked)
    inst = Instance(board, (Tile(0, 0),), GlueRules(), ((4, 2),))
    a = compile_instance(inst)
    rel = np.zeros(1, np.int64)
    dist = grid.translation_distance(rel, 1, a.cell(4, 2), a.blocked, a.offs)
    assert dist[a.cell(0, 0)] == 6 and dist[a.cell(2, 1)] == -1
    path = grid.slide_path(dist, a.cell(0, 0), a.offs)
    assert len(path) == 6


def test_bfs_distance_ignores_blocked_cells() -> None:
    blocked = np.zeros((1, 5), bool)
    blocked[0, 2] = True
    inst = Instance(Board(5, 1, blocked), (Tile(0, 0),), GlueRules(), ((0, 0),))
    a = compile_instance(inst)
    d = grid.bfs_distance(a.blocked, np.array([a.cell(0, 0)]), a.offs)
    assert d[a.cell(1, 0)] == 1 and d[a.cell(3, 0)] == -1


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_one_cell_shape_reaches_a_mask_where_the_distances_say(seed: int) -> None:
    rng = np.random.default_rng(seed)
    board = rng.random((9, 11)) < 0.35
    board[0, 0] = False
    inst = Instance(Board(11, 9, board), (Tile(0, 0),), GlueRules(), ((0, 0),))
    a = compile_instance(inst)
    start = int(rng.integers(0, a.blocked.shape[0]))
    goal = (rng.random(a.blocked.shape[0]) < 0.02).astype(np.uint8)
    dist = grid.bfs_distance(a.blocked, np.array([start]), a.offs)
    seen, queue = np.zeros(a.blocked.shape[0], np.uint8), np.empty(a.blocked.shape[0], np.int64)
    found, _ = grid.reaches_mask(np.zeros(1, np.int64), 1, start, a.blocked, goal, a.offs, seen, queue)
    assert a.blocked[start] or found == bool((dist[goal == 1] >= 0).any())
    assert not seen.any()


def test_stored_node_costs_are_compact(instances_dir) -> None:
    from tiltcore import formats
    from tiltcore.planners.base import Limits

    inst = formats.load(instances_dir / "p1" / "maze_6_40_3_2_fixed_1.json")
    s = Search(compile_instance(inst), "bfs")
    out = s.run(Limits(max_nodes=200_000))  # no deadline: the first run may compile the kernels
    assert out.nodes >= 200_000 and s.bytes_per_node() < 64


@pytest.mark.parametrize("mode", ["bfs", "astar", "greedy"])
def test_a_node_budget_ends_a_search_at_the_same_node_at_any_speed(instances_dir, monkeypatch, mode) -> None:
    """Chunks follow the clock (Limits.pace), but the kernel stops at the budget: slow and fast runs stop alike."""
    import itertools

    from tiltcore import formats
    from tiltcore.planners import base
    from tiltcore.planners.base import Limits

    inst = formats.load(instances_dir / "p1" / "cave_6_30_3_1_notfixed_1.json")
    a = compile_instance(inst)
    runs = []
    for tick in (0.0, 0.1):  # chunks that seem to take no time (they grow), or 0.1 s each (they shrink)
        clock = itertools.count()
        monkeypatch.setattr(base.time, "perf_counter", lambda: next(clock) * tick)
        s = Search(a, mode)
        out = s.run(Limits(max_nodes=20_000))
        runs.append((out.status, out.nodes, s.D.states[: out.nodes].copy()))
    assert runs[0][0] == runs[1][0] == "budget"
    assert runs[0][1] == runs[1][1] and 20_000 <= runs[0][1] < 20_000 + 4
    assert np.array_equal(runs[0][2], runs[1][2])


def test_reach_maps_agree_with_a_translation_search(instances_dir) -> None:
    """Each exact reach map bit equals a direct search for a slide into X."""
    from tiltcore import formats
    from tiltcore.planners.base import Limits

    inst = formats.load(instances_dir / "p1" / "cave_6_30_3_1_notfixed_1.json")
    a = compile_instance(inst)
    s = Search(a, "greedy")
    s.run(Limits(max_nodes=20_000))
    C, P = s.C, s.P
    used = int(C.shape_used[0])
    assert used >= 1
    seen = np.zeros(a.cells, np.uint8)
    queue = np.zeros(a.cells, np.int64)
    for k in range(used):
        size = int(C.shape_rel[k, 0])
        rel = C.shape_rel[k, :size].copy()
        rel[0] = 0
        for anchor in range(0, a.cells, 7):
            if not grid.fits(anchor, rel, size, P.blocked) or anchor + int(rel[-1]) >= a.cells:
                continue
            bit = bool((int(C.shape_reach[k, anchor >> 6]) >> (anchor & 63)) & 1)
            found, _ = grid.reaches_mask(rel, size, anchor, P.blocked, P.target_mask, P.offs, seen, queue)
            assert bit == found


def test_a_full_reach_map_pool_changes_nothing(instances_dir) -> None:
    """Shapes beyond the pool fall back to the lossy cache with the same values."""
    from tiltcore import formats
    from tiltcore.engine.search import new_caches
    from tiltcore.planners.base import Limits

    inst = formats.load(instances_dir / "p1" / "cave_6_30_3_1_notfixed_1.json")
    a = compile_instance(inst)
    runs = []
    for caches in (None, new_caches(a, 16, pool=1)):
        s = Search(a, "greedy", caches=caches)
        out = s.run(Limits(max_nodes=20_000))
        runs.append((out.nodes, out.best_h, s.D.states[: out.nodes].copy()))
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2], runs[1][2])


def test_tiling_table_lists_every_bonded_tiling() -> None:
    """The tiling table holds exactly the kind assignments of X whose tiles all bond."""
    import itertools
    import random

    from tiltcore.engine.search import tiling_table

    rng = random.Random(7)
    target = ((1, 1), (2, 1), (2, 2))
    for _ in range(20):
        tiles = tuple(Tile(x, 0, tuple(rng.choice(["A", "B", None]) for _ in range(4))) for x in range(4))
        rules = GlueRules.of([("A", "B")], rng.random() < 0.5)
        a = compile_instance(Instance(Board.open(4, 3), tiles, rules, target))
        cells = [a.xy(c) for c in a.target_cells]
        want = set()
        for pick in itertools.permutations(range(a.n), len(cells)):
            where = {c: int(a.kind[t]) for c, t in zip(cells, pick)}
            seen, todo = {cells[0]}, [cells[0]]
            while todo:
                x, y = todo.pop()
                for d, (dx, dy) in enumerate(((0, -1), (1, 0), (0, 1), (-1, 0))):
                    c = (x + dx, y + dy)
                    if c in where and c not in seen and a.stick[d, where[(x, y)], where[c]]:
                        seen.add(c)
                        todo.append(c)
            if len(seen) == len(cells):
                want.add(tuple(where[c] for c in cells))
        rows = tiling_table(a)
        got = {tuple(int(v) for v in r) for r in rows if r[0] >= 0}
        assert got == want


def test_moving_the_table_a_slice_at_a_time_loses_no_state(instances_dir, monkeypatch) -> None:
    """Growing the table a range of nodes at a time between chunks keeps every stored state findable."""
    from tiltcore import formats
    from tiltcore.engine import search as search_module
    from tiltcore.planners.base import Limits

    inst = formats.load(instances_dir / "p1" / "maze_5_30_0_2_notfixed_1.json")
    a = compile_instance(inst)
    runs = []
    for count in (1 << 12, 1 << 30):
        monkeypatch.setattr(search_module, "MOVE_SLOTS", count)
        s = Search(a, "bfs")
        out = s.run(Limits(max_nodes=300_000))
        runs.append((out.nodes, s.D.states[: out.nodes].copy()))
        moving = s.D.next_table.shape[0] > 1
        tables = [(s.D.table, out.nodes)] + ([(s.D.next_table, int(s.sc[search_module.MOVED]))] if moving else [])
        for table, held in tables:
            bits = store.table_bits(table)
            for node in range(0, out.nodes, 97):
                row = s.D.states[node]
                _, found = store.table_find(table, bits, s.D.states, row, kernels.zobrist_hash(row, s.P.kind, s.P.zobrist))
                assert found == (node if node < held else -1)
    # Chunks are sized by time, so the two runs stop at different counts past the budget; up to the
    # shorter one they store the same states in the same order.
    n = min(runs[0][0], runs[1][0])
    assert n >= 300_000 and np.array_equal(runs[0][1][:n], runs[1][1][:n])


@pytest.mark.parametrize("name", ["cave_6_20_0_1_notfixed_1.json", "cave_4_20_3_2_notfixed_1.json",
                                  "cave_3_20_3_3_fixed_1.json", "maze_6_40_0_1_fixed_1.json"])
def test_bfs_stores_only_states_a_full_evaluation_keeps(instances_dir, name: str) -> None:
    """bfs skips h_GD for children whose polyominoes are their parent's; evaluated from
    scratch, none of the states it stored is pruned, so it stores what evaluating every
    child would (the same states in the same order), and the planners' results stand."""
    from tiltcore import formats
    from tiltcore.engine.heuristics import PRUNED
    from tiltcore.engine.search import evaluate_root
    from tiltcore.planners.base import Limits

    a = compile_instance(formats.load(instances_dir / "p1" / name))
    s = Search(a, "bfs")
    out = s.run(Limits(max_nodes=60_000))
    assert out.nodes >= 60_000 or out.status == "solved"
    for node in range(out.nodes):
        _, h, _, _ = evaluate_root(s.D.states[node], s.P, s.G, s.W, s.C)
        assert h != PRUNED


@pytest.mark.parametrize("mode", ["astar", "greedy", "bfs"])
def test_a_projected_search_tells_states_apart_by_the_kept_kinds_alone(instances_dir, mode: str) -> None:
    """States that differ only in tiles of the left-out kinds count as one, and each
    stored state is still exactly where its moves lead."""
    from tiltcore import formats
    from tiltcore.engine.search import make_problem, projected
    from tiltcore.planners.base import Limits
    from tiltcore.sim import Simulator

    inst = formats.load(instances_dir / "p1" / "cave_4_20_3_2_notfixed_1.json")  # 7 tiles of 4 kinds
    a = compile_instance(inst)
    kinds = np.unique(a.kind)[:2]
    P = projected(make_problem(a), kinds)
    cols = P.cols
    assert 0 < len(cols) < a.n and np.all(np.isin(a.kind[cols], kinds))
    s = Search(a, mode, problem=P)
    out = s.run(Limits(max_nodes=3_000))
    full = Search(a, mode)
    m = full.run(Limits(max_nodes=3_000)).nodes
    assert len({tuple(full.D.states[i, cols]) for i in range(m)}) < m  # there, the kept tiles repeat
    n = out.nodes
    kept = {tuple(s.D.states[i, cols]) for i in range(n)}
    assert len(kept) == n  # no two stored states agree on the kept tiles
    sim = Simulator(inst, a)
    for node in range(0, n, max(1, n // 60)):
        sim.reset()
        for move in s.path(node):
            sim.step(move)
        here = sim.pos.copy()
        kernels.canonicalize(here, a.group_start)
        assert np.array_equal(here, s.D.states[node])


def test_a_search_over_more_polyominoes_than_a_mask_holds_stores_the_simulators_states() -> None:
    # 80 single tiles in a walled 12x12 box: more polyominoes than one int64 mask tells apart, so
    # the loop makes children through step_positions; every stored state is the replay of its path
    rows = ["#" * 12] + ["#" + "." * 10 + "#"] * 10 + ["#" * 12]
    board = Board(12, 12, [[c == "#" for c in row] for row in rows])
    cells = [(x, y) for y in range(1, 11) for x in range(1, 11)]
    rng = np.random.default_rng(5)
    picked = [cells[i] for i in rng.permutation(len(cells))[:80]]
    tiles = tuple(Tile(x, y, ("A" if i % 7 == 0 else None, None, None, None)) for i, (x, y) in enumerate(picked))
    # nothing bonds (no glue B), so the two-cell target is never assembled: nothing ends the search early
    inst = Instance(board, tiles, GlueRules.of([("A", "B")], False), ((1, 1), (2, 1)))
    assert len(tiles) > kernels.MASK_POLYS
    a = compile_instance(inst)
    search = Search(a, "bfs", prune=False)
    search.reset(a.initial_state())
    out = search.run(Limits(max_nodes=3_000))
    nodes = out.nodes
    assert nodes >= 3_000
    for node in range(0, nodes, 37):
        sim = Simulator(inst)
        for m in search.path(node):
            assert sim.step(m)
        xy = sim.xy()
        want = sorted((int(a.kind[i]), a.cell(*xy[a.order[i]])) for i in range(a.n))
        state = search.state(node)
        assert sorted((int(a.kind[i]), int(state[i])) for i in range(a.n)) == want
