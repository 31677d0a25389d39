"""The simultaneous planners against a brute-force search, and their limits.

``brute_force`` (tests/naive.py) explores every configuration with the naive
simulator; bfs and gd must match its shortest plan length, every
planner must find a plan exactly when it finds one, and report
``infeasible`` exactly when it proves there is none.
"""

from __future__ import annotations

import random
import threading

import numpy as np
import pytest
from naive import brute_force

from tiltcore import formats, planners
from tiltcore.model import Board, GlueRules, Instance, InstanceError, Tile
from tiltcore.sim import verify


def tiny_instance(seed: int) -> Instance:
    """A random small instance: a few walls, 2-4 tiles, a 2-3 cell target."""
    rng = random.Random(seed)
    while True:
        w, h = rng.randint(3, 5), rng.randint(3, 4)
        blocked = np.array([[rng.random() < 0.15 for _ in range(w)] for _ in range(h)])
        board = Board(w, h, blocked)
        cells = board.open_cells()
        labels = ["A", "B", None]
        k = rng.randint(2, 3)
        target = [rng.choice(cells)]
        for _ in range(50):
            if len(target) == k:
                break
            x, y = rng.choice(target)
            dx, dy = rng.choice([(0, 1), (1, 0), (0, -1), (-1, 0)])
            if board.is_open(x + dx, y + dy) and (x + dx, y + dy) not in target:
                target.append((x + dx, y + dy))
        if len(target) < k:
            continue
        n = rng.randint(k, k + 1)
        if len(cells) < n + 2:
            continue
        pos = rng.sample(cells, n)
        seed_tile = rng.random() < 0.3
        if seed_tile:
            pos[0] = rng.choice(target)
            if len(set(pos)) < n:
                continue
        tiles = tuple(
            Tile(x, y, tuple(rng.choice(labels) for _ in range(4)), fixed=(seed_tile and i == 0))
            for i, (x, y) in enumerate(pos)
        )
        rules = GlueRules.of(rng.sample([("A", "A"), ("A", "B"), ("B", "B")], rng.randint(1, 3)), rng.random() < 0.3)
        try:
            return Instance(board, tiles, rules, tuple(target), name=f"tiny{seed}")
        except InstanceError:
            continue


TINY = [tiny_instance(s) for s in range(60)]


@pytest.mark.parametrize("inst", TINY, ids=[i.name for i in TINY])
def test_planners_agree_with_brute_force(inst: Instance) -> None:
    best = brute_force(inst)
    for name in ("bfs", "gd", "ggd"):
        r = planners.solve(inst, name, timeout=30)
        if best is None:
            assert r.status == "infeasible", (name, r)
        else:
            assert r.status == "solved" and r.verified, (name, r)
            assert verify(inst, r.moves)
            if name in ("bfs", "gd"):
                assert r.length == best, (name, r.moves, best)
            else:
                assert r.length >= best


def line_instance(extra: bool = False, seed: bool = False) -> Instance:
    """Two sticky tiles on an open 6x4 board that must meet at the target."""
    glue = ("A", "A", "A", "A")
    tiles = [Tile(0, 0, glue, fixed=False), Tile(5, 3, glue)]
    target = ((2, 1), (3, 1))
    if seed:
        tiles[0] = Tile(2, 1, glue, fixed=True)
    if extra:
        tiles.append(Tile(0, 3, (None, None, None, None)))
    return Instance(Board.open(6, 4), tuple(tiles), GlueRules.of([("A", "A")]), target)


@pytest.mark.parametrize("extra", [False, True])
@pytest.mark.parametrize("seed", [False, True])
def test_optimal_planners_find_shortest_plan_on_small_boards(extra: bool, seed: bool) -> None:
    inst = line_instance(extra, seed)
    best = brute_force(inst)
    assert best is not None
    for name in ("bfs", "gd"):
        r = planners.solve(inst, name, timeout=30)
        assert (r.status, r.length, r.verified) == ("solved", best, True)


def test_bfs_proves_an_unsolvable_instance_infeasible() -> None:
    # the two tiles carry glues that never stick, so no polyomino of two forms
    tiles = (Tile(0, 0, ("A",) * 4), Tile(3, 2, ("B",) * 4))
    inst = Instance(Board.open(4, 3), tiles, GlueRules.of([("A", "A")]), ((1, 1), (2, 1)))
    r = planners.solve(inst, "bfs", timeout=30)
    assert r.status == "infeasible" and r.moves == ""


def test_too_few_tiles_is_infeasible_at_once() -> None:
    inst = Instance(Board.open(4, 3), (Tile(0, 0),), GlueRules(), ((1, 1), (2, 1)))
    for name in ("bfs", "gd", "ggd"):
        r = planners.solve(inst, name, timeout=5)
        assert r.status == "infeasible"


def test_already_assembled_needs_no_moves() -> None:
    inst = Instance(Board.open(3, 3), (Tile(1, 1),), GlueRules(), ((1, 1),))
    r = planners.solve(inst, "gd", timeout=5)
    assert (r.status, r.moves, r.verified) == ("solved", "", True)


@pytest.fixture(scope="module")
def hard_instance(instances_dir) -> Instance:
    """A p1 instance that bfs cannot finish in a second."""
    return formats.load(instances_dir / "p1" / "maze_6_40_3_2_fixed_1.json")


def test_deadline_stops_the_search(hard_instance: Instance) -> None:
    r = planners.solve(hard_instance, "bfs", timeout=0.5)
    assert r.status == "timeout" and r.nodes > 0 and r.moves == ""


def test_stop_flag_cancels_the_search(hard_instance: Instance) -> None:
    flag = threading.Event()
    threading.Timer(0.3, flag.set).start()
    r = planners.solve(hard_instance, "bfs", timeout=60, stop=flag.is_set)
    assert r.status == "cancelled"


def test_memory_limit_stops_before_exceeding(hard_instance: Instance) -> None:
    r = planners.solve(hard_instance, "bfs", timeout=60, max_mb=24)
    assert r.status == "budget" and r.peak_mb <= 24


def test_node_limit(hard_instance: Instance) -> None:
    r = planners.solve(hard_instance, "gd", timeout=60, max_nodes=20_000)
    assert r.status == "budget" and r.nodes >= 20_000


def test_progress_reports_arrive(hard_instance: Instance) -> None:
    seen = []
    r = planners.solve(hard_instance, "bfs", timeout=1.2, progress=seen.append)
    assert r.status == "timeout" and seen and seen[0].nodes > 0
    # reports come in order: nodes and the planner's clock never go back
    assert [p.nodes for p in seen] == sorted(p.nodes for p in seen)
    assert [p.elapsed for p in seen] == sorted(p.elapsed for p in seen)
    assert all(0 <= p.frontier <= p.nodes <= r.nodes and p.phase == "" for p in seen)


@pytest.mark.parametrize("to", ["reference", "native"])
def test_solves_instances_read_from_both_formats(instances_dir, tmp_path, to: str) -> None:
    inst = formats.load(instances_dir / "p1" / "maze_3_20_1_2_fixed_1.json")
    path = tmp_path / "i.json"
    formats.save(inst, path, to=to)
    r = planners.solve(formats.load(path), "gd", timeout=30)
    assert r.status == "solved" and r.verified and verify(inst, r.moves)


def test_unknown_planner_is_refused() -> None:
    with pytest.raises(planners.PlannerError, match="unknown planner"):
        planners.solve(line_instance(), "dijkstra")


def test_no_extra_tiles_uses_the_alternative_stop_and_stays_optimal() -> None:
    inst = line_instance()
    best = brute_force(inst)
    r = planners.solve(inst, "gd", timeout=30)
    assert (r.status, r.length, r.verified) == ("solved", best, True)
    r = planners.solve(inst, "ggd", timeout=30)
    assert r.status == "solved" and r.verified
