"""h_GD and its pruning rules (tiltcore/engine/heuristics.py) against plain computations.

Values are read the way every search reads them: the configuration becomes
a search's root and ``evaluate_root`` gives ``(assembled, h, aux, terminal)``.
The naive side (tests/naive.py) explores every configuration of a small
instance with the naive simulator and knows each one's true distance to the
goal, so admissibility, consistency and the soundness of every pruning rule
are checked exactly, not sampled along one plan.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from naive import distances, random_target, state_graph

from tiltcore.engine.arrays import compile_instance
from tiltcore.engine.heuristics import PRUNED
from tiltcore.engine.search import Search, evaluate_root
from tiltcore.model import Board, GlueRules, Instance, InstanceError, Tile

ALL_A = ("A", "A", "A", "A")
BARE = (None, None, None, None)


class GD:
    """h_GD of configurations of one instance, as the A* search of ``gd`` evaluates them."""

    def __init__(self, inst: Instance, alt_stop: bool = True, prune: bool = True):
        self.a = compile_instance(inst)
        self.search = Search(self.a, "astar", alt_stop=alt_stop, prune=prune)

    def __call__(self, xy) -> tuple[bool, int, int, bool]:
        """``(assembled, h, aux, terminal)`` with the tiles at ``xy`` (instance order)."""
        a, s = self.a, self.search
        s.reset(np.array([a.cell(*xy[i]) for i in a.order], dtype=a.dtype))
        done, h, aux, term = evaluate_root(s.root, s.P, s.G, s.W, s.C)
        return bool(done), int(h), int(aux), bool(term)


def small_instance(seed: int) -> Instance:
    """A random instance small enough for the naive state graph: <= 15 cells, <= 3 tiles (4 on <= 8 cells)."""
    rng = random.Random(seed)
    while True:
        w, h = rng.randint(2, 5), rng.randint(2, 3)
        board = Board(w, h, np.array([[rng.random() < 0.15 for _ in range(w)] for _ in range(h)]))
        cells = board.open_cells()
        k = rng.randint(1, 3)
        n = rng.randint(k, 4 if w * h <= 8 else 3)
        if len(cells) < n + 1:
            continue
        target = random_target(rng, board, cells, k, 30)
        if target is None:
            continue
        pos = rng.sample(cells, n)
        seeded = rng.random() < 0.3
        if seeded and rng.random() < 0.7 and target[0] not in pos[1:]:
            pos[0] = target[0]
        tiles = tuple(
            Tile(x, y, tuple(rng.choice(["A", "B", None]) for _ in range(4)), fixed=seeded and i == 0)
            for i, (x, y) in enumerate(pos)
        )
        rules = GlueRules.of(rng.sample([("A", "A"), ("A", "B"), ("B", "B")], rng.randint(1, 3)), rng.random() < 0.3)
        try:
            return Instance(board, tiles, rules, tuple(target), name=f"small{seed}")
        except InstanceError:
            continue


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31))
def test_h_gd_is_admissible_consistent_and_prunes_only_dead_ends(seed: int) -> None:
    inst = small_instance(seed)
    graph = state_graph(inst)
    gd = GD(inst)
    h = []
    for xy, left in zip(graph.states, graph.goal):
        done, value, _, term = gd(xy)
        assert done == (left == 0), (xy, left)
        if done:
            h.append(0)
            continue
        if value == PRUNED:
            assert left is None, f"pruned {xy}, which is {left} steps from the goal"
        elif left is not None:
            assert 0 <= value <= left, (xy, value, left)
            if term:  # the alternative stop: a lone polyomino of X's shape, h its exact slides
                assert value == left, (xy, value, left)
        h.append(value)
    for u, v in graph.edges:
        if h[u] != PRUNED and h[v] != PRUNED:
            assert h[u] <= h[v] + 1, (graph.states[u], h[u], graph.states[v], h[v])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 4))
def test_h_gd_of_single_tiles_is_the_nth_smallest_distance_to_x(seed: int, extra: int) -> None:
    # without glue rules every tile stays single: h_GD is plainly the n-th nearest tile's distance
    rng = random.Random(seed)
    w, hgt = rng.randint(3, 7), rng.randint(3, 6)
    blocked = np.array([[rng.random() < 0.25 for _ in range(w)] for _ in range(hgt)])
    board = Board(w, hgt, blocked)
    cells = board.open_cells()
    if len(cells) < 2 + extra:
        return
    target = [cells[0]]
    for c in cells[1:]:
        if len(target) < 2 and any(abs(c[0] - t[0]) + abs(c[1] - t[1]) == 1 for t in target):
            target.append(c)
    pos = rng.sample(cells, min(len(cells), len(target) + extra))
    inst = Instance(board, tuple(Tile(x, y, ALL_A) for x, y in pos), GlueRules(), tuple(target))
    dist = distances(inst, target, open_sources=False)
    near = sorted(dist[p] for p in pos if p in dist)
    n = len(target)
    done, h, aux, term = GD(inst)(pos)
    if set(pos) >= set(target) and n == 1:
        assert done
    elif len(near) < n:
        assert h == PRUNED
    else:
        assert (done, h, aux, term) == (False, near[n - 1], sum(near[:n]), False)


def test_h_gd_counts_the_nth_nearest_available_tile() -> None:
    # 7x1 corridor, X at the west end; the tiles are 2, 3 and 5 steps from X (none bonds)
    tiles = (Tile(3, 0, ALL_A), Tile(4, 0, BARE), Tile(6, 0, ALL_A))
    inst = Instance(Board.open(7, 1), tiles, GlueRules.of([("A", "A")]), ((0, 0), (1, 0)))
    done, h, aux, term = GD(inst)([(3, 0), (4, 0), (6, 0)])
    assert (done, h, aux, term) == (False, 3, 2 + 3, False)


def test_h_gd_measures_around_walls() -> None:
    #   ....      X = (0,0); the tile at (0,2) must go round the wall row:
    #   ###.      (0,2) -> (3,2) -> (3,0) -> (0,0) is 3 + 2 + 3 = 8 steps
    #   ....
    blocked = np.array([[0, 0, 0, 0], [1, 1, 1, 0], [0, 0, 0, 0]], bool)
    inst = Instance(Board(4, 3, blocked), (Tile(0, 2),), GlueRules(), ((0, 0),))
    assert GD(inst)([(0, 2)])[:2] == (False, 8)


def test_a_polyomino_that_cannot_fit_in_x_is_not_available() -> None:
    # a horizontal domino cannot be part of a vertical X: only the single tile is available
    tiles = (Tile(0, 3, ALL_A), Tile(1, 3, ALL_A), Tile(4, 3, ALL_A))
    inst = Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((4, 0), (4, 1)))
    assert GD(inst)([(0, 3), (1, 3), (4, 3)])[1] == PRUNED
    # stood upright below an upright X, the domino counts with both tiles (1 and 2 steps), the single 6
    inst = Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((0, 0), (0, 1)))
    done, h, aux, _ = GD(inst)([(0, 2), (0, 3), (4, 3)])
    assert (done, h, aux) == (False, 2, 1 + 2)


def test_a_polyomino_walled_off_from_x_is_not_available() -> None:
    # the vertical domino in the west pocket fits X's shape but can never slide out
    #   .#..
    #   .#..
    #   ##..
    blocked = np.array([[0, 1, 0, 0], [0, 1, 0, 0], [1, 1, 0, 0]], bool)
    tiles = (Tile(0, 0, ALL_A), Tile(0, 1, ALL_A), Tile(3, 2, ALL_A), Tile(2, 2, BARE))
    inst = Instance(Board(4, 3, blocked), tiles, GlueRules.of([("A", "A")]), ((3, 0), (3, 1)))
    # available: the lone A tile (distance 1) and the bare tile (distance 2); the domino not
    done, h, aux, _ = GD(inst)([(0, 0), (0, 1), (3, 2), (2, 2)])
    assert (done, h, aux) == (False, 2, 1 + 2)


def test_the_seed_polyomino_must_stay_inside_x() -> None:
    glue = ALL_A
    tiles = (Tile(1, 1, glue, fixed=True), Tile(2, 1, glue), Tile(3, 3, glue))
    inst = Instance(Board.open(5, 5), tiles, GlueRules.of([("A", "A")]), ((1, 1), (1, 2)))
    # seed and its partner at (2,1) form a domino that leaves X: nothing can undo it
    assert GD(inst)([(1, 1), (2, 1), (3, 3)])[1] == PRUNED
    # partner away from the seed: the seed counts 0, the nearer free tile decides
    done, h, aux, _ = GD(inst)([(1, 1), (4, 4), (3, 3)])
    assert (done, h, aux) == (False, 3, 0 + 3)


def test_x_cannot_be_packed_from_two_dominoes_that_fit_only_alone() -> None:
    # X is a T; two horizontal dominoes each fit its top row, never both: no extra tiles, so pruned
    tiles = tuple(Tile(x, y, ALL_A) for x, y in ((0, 3), (1, 3), (3, 3), (4, 3)))
    inst = Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((1, 0), (2, 0), (3, 0), (2, 1)))
    assert GD(inst)([(0, 3), (1, 3), (3, 3), (4, 3)])[1] == PRUNED


def test_the_alternative_stop_gives_the_exact_slides_left() -> None:
    # no extra tiles, no seed: the domino of X's shape is terminal, h the slides to X
    tiles = (Tile(3, 2, ALL_A), Tile(4, 2, ALL_A))
    inst = Instance(Board.open(5, 3), tiles, GlueRules.of([("A", "A")]), ((0, 0), (1, 0)))
    done, h, aux, term = GD(inst)([(3, 2), (4, 2)])
    assert (done, h, aux, term) == (False, 3 + 2, 3 + 2, True)
    # without the alternative stop the same configuration is an ordinary h_GD node
    # (4 and 5 steps from X's nearer cell)
    done, h, aux, term = GD(inst, alt_stop=False)([(3, 2), (4, 2)])
    assert (done, h, aux, term) == (False, 5, 4 + 5, False)


def test_prune_false_turns_the_heuristic_off() -> None:
    tiles = (Tile(0, 3, ALL_A), Tile(1, 3, ALL_A), Tile(4, 3, ALL_A))
    inst = Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((4, 0), (4, 1)))
    assert GD(inst, prune=False)([(0, 3), (1, 3), (4, 3)]) == (False, 0, 0, False)


@pytest.mark.parametrize("xy", [[(0, 0), (1, 0)], [(1, 0), (0, 0)]])
def test_an_assembled_target_is_recognised_in_any_tile_order(xy) -> None:
    tiles = (Tile(2, 2, ALL_A), Tile(3, 2, ALL_A), Tile(0, 2, BARE))
    inst = Instance(Board.open(4, 3), tiles, GlueRules.of([("A", "A")]), ((0, 0), (1, 0)))
    assert GD(inst)(xy + [(0, 2)])[0] is True
