"""The incremental planners mmp, mmpt and dfp: verified plans, sound infeasibility, refusals."""

from __future__ import annotations

import multiprocessing
import os

import numpy as np
import pytest
from naive import brute_force
from test_planners import TINY, line_instance

from tiltcore import formats, planners
from tiltcore.planners import incremental
from tiltcore.planners.ahead import Window
from tiltcore.planners.base import Limits
from tiltcore.planners.steps_ahead import StepsAhead
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.sim import verify

INCREMENTAL = ("mmp", "mmpt", "dfp")
#: Each planner as auto runs it: the three, and mmp with spare tiles bonding aside; and mmpt
#: growing S by whatever fits (option step_fit).
RUNS = [(name, {}) for name in INCREMENTAL] + [("mmp", {"spares": True}), ("mmpt", {"step_fit": True})]
SMALL = [i for i in TINY if len(i.target) > 1]


#: What the incremental planners honestly give up on (status ``failed``) among
#: the small instances: tiny14 has a plan (7 steps, ESWWENE) that no building
#: order realises, because a step may not let the tiles outside S bond; the
#: others have no plan, which no tiling test can prove (a tiling exists, the
#: board keeps it from forming).
GIVES_UP = {"tiny14", "tiny6", "tiny10", "tiny25", "tiny33", "tiny51", "tiny53", "tiny55", "tiny57"}
GIVE_UP_REASON = "no building order could be realised on this board"


@pytest.mark.parametrize("inst", SMALL, ids=[i.name for i in SMALL])
def test_plans_verify_and_infeasible_is_never_wrong(inst: Instance) -> None:
    best = brute_force(inst)
    for name, options in RUNS:
        if name == "dfp" and not inst.has_seed:
            continue
        r = planners.solve(inst, name, timeout=20, options=options)
        if inst.name in GIVES_UP:
            assert (r.status, r.reason, r.moves) == ("failed", GIVE_UP_REASON, ""), (name, r)
        elif best is None:
            assert r.status == "infeasible" and "no tiling" in r.reason, (name, r)
        else:
            assert r.status == "solved" and r.verified and verify(inst, r.moves), (name, r)
            assert r.length == len(r.moves) >= best


@pytest.mark.parametrize(("name", "seed"), [(n, s) for n in INCREMENTAL for s in (False, True) if s or n != "dfp"])
def test_two_sticky_tiles_meet_at_the_target(name: str, seed: bool) -> None:
    inst = line_instance(extra=True, seed=seed)
    r = planners.solve(inst, name, timeout=20)
    assert r.status == "solved" and r.verified
    assert r.extra["steps"] >= 1


def test_dfp_refuses_an_instance_without_a_seed() -> None:
    with pytest.raises(planners.PlannerError, match="fixed seed"):
        planners.solve(line_instance(), "dfp", timeout=5)


@pytest.mark.parametrize("name", ["mmpt", "dfp"])
@pytest.mark.parametrize(
    "file", ["maze_6_40_0_1_fixed_1", "cave_5_20_1_3_fixed_1", "maze_6_30_1_3_fixed_1"],
)
def test_seed_instances_of_p1(instances_dir, name: str, file: str) -> None:
    inst = formats.load(instances_dir / "p1" / f"{file}.json")
    r = planners.solve(inst, name, timeout=30)
    assert r.status == "solved" and r.verified


@pytest.mark.parametrize("file", ["cave_4_40_0_3_notfixed_1", "maze_5_20_1_1_notfixed_1", "cave_6_20_0_1_notfixed_1"])
def test_mmpt_builds_and_slides_into_place_without_a_seed(instances_dir, file: str) -> None:
    inst = formats.load(instances_dir / "p1" / f"{file}.json")
    r = planners.solve(inst, "mmpt", timeout=30)
    assert r.status == "solved" and r.verified


def test_dfp_lets_two_tiles_join_at_once_where_one_cannot(instances_dir) -> None:
    inst = formats.load(instances_dir / "p1" / "cave_4_30_1_1_fixed_1.json")
    r = planners.solve(inst, "dfp", timeout=30)
    assert r.status == "solved" and r.verified


#: A seed (S) whose target (X) ends in a pocket open only sideways, to
#: cells that also touch the pocket's link below S; every glue sticks. The
#: pocket's tile must get in before its link and wait there (cut from the
#: unseen sample's cave_5_120_5_1_fixed_2, whose plan needs the same).
POCKET = [
    "#############",
    "##...###.....",
    "##..###......",
    "##..###..##..",
    "##...##..###.",
    "##......###..",
    "##.......#...",
    "##.......####",
    "##..###..####",
    "#....#...####",
    "#....XSX.###.",
    "#.....X..##..",
    "#####.X.#####",
]


def test_dfp_lets_a_tile_wait_in_a_pocket_for_its_link() -> None:
    blocked = [[ch == "#" for ch in row] for row in POCKET]
    cells = {(x, y): ch for y, row in enumerate(POCKET) for x, ch in enumerate(row)}
    glue = ("A",) * 4
    seed = Tile(6, 10, glue, fixed=True)
    tiles = (seed, *(Tile(x, y, glue) for x, y in [(5, 7), (8, 8), (2, 1), (2, 9)]))
    target = tuple(sorted(c for c, ch in cells.items() if ch in "XS"))
    inst = Instance(Board(len(POCKET[0]), len(POCKET), blocked), tiles, GlueRules.of([("A", "A")]), target)
    r = planners.solve(inst, "dfp", timeout=30)
    assert r.status == "solved" and r.verified
    assert r.length >= 16  # the shortest plan (bfs)


def test_a_cell_no_tile_can_reach_proves_infeasibility(instances_dir) -> None:
    # the last cell of the target is a dead end behind a cell next to the seed,
    # where every tile's glue sticks: no tile can ever get in
    inst = formats.load(instances_dir / "p1" / "cave_6_20_1_1_fixed_1.json")
    r = planners.solve(inst, "dfp", timeout=30)
    assert r.status == "infeasible" and "reach" in r.reason


def test_no_tiling_proves_infeasibility() -> None:
    tiles = (Tile(0, 0, ("A",) * 4), Tile(3, 2, ("B",) * 4))
    inst = Instance(Board.open(4, 3), tiles, GlueRules.of([("A", "A")]), ((1, 1), (2, 1)))
    for name in ("mmp", "mmpt"):
        r = planners.solve(inst, name, timeout=5)
        assert r.status == "infeasible"


def test_a_round_that_used_its_nodes_starts_over_with_bigger_steps(instances_dir, monkeypatch) -> None:
    # with rounds of no nodes, every step that runs out of nodes ends its
    # round: no budget sees two of them, and the budget grows until X is built
    monkeypatch.setattr(incremental, "ROUND_BUILDS", 0)
    inst = formats.load(instances_dir / "p1" / "cave_4_40_0_3_notfixed_1.json")
    builder = incremental.Builder(inst, "mmpt", step_nodes=20)
    capped: dict[int, int] = {}
    step = builder.step

    def counted(*args):
        budget = builder.step_nodes
        try:
            return step(*args)
        except incremental.Escalate:
            capped[budget] = capped.get(budget, 0) + 1
            raise

    builder.step = counted
    r = builder.solve(planners.Limits(timeout=30))
    assert r.status == "solved" and verify(inst, r.moves)
    assert capped and set(capped.values()) == {1}
    assert r.extra["step_nodes"] == 20 * 4 ** len(capped)


@pytest.mark.slow
def test_small_steps_give_way_to_bigger_ones_before_the_tilings_run_out(instances_dir) -> None:
    # a 5-tile target on a 120x120 maze, with steps that tell states apart
    # by every tile: at 50,000 nodes a step, every one of its 1,607 tilings
    # fails before the steps grow; a round of 16 builds' nodes gives way to
    # 200,000-node steps, which build X from a few tilings
    inst = formats.load(instances_dir / "p2_unseen" / "maze_5_120_3_5_notfixed_2.json")
    r = planners.solve(inst, "mmpt", timeout=120, options={"step_project": False})
    assert r.status == "solved" and r.verified
    assert r.extra["step_nodes"] == 4 * incremental.STEP_NODES and r.extra["tilings"] < 100


@pytest.mark.slow
@pytest.mark.parametrize("file", ["maze_20_120_5_3_notfixed_1", "maze_25_160_5_5_notfixed_1"])
def test_cells_that_fail_last_are_built_first_where_walls_close_them(instances_dir, file: str) -> None:
    # without a seed the building orders do not see walls, but S ends held
    # among them: the last cells of these targets open only sideways once S
    # stands in place. Built first on a second try, they join (mmpt alone
    # answered neither in 120 s before)
    inst = formats.load(instances_dir / "p3" / f"{file}.json")
    r = planners.solve(inst, "mmpt", timeout=120)
    assert r.status == "solved" and r.verified


@pytest.mark.slow
def test_step_limits_are_respected(instances_dir) -> None:
    inst = formats.load(instances_dir / "p2" / "cave_13_120_5_5_notfixed_1.json")
    r = planners.solve(inst, "mmpt", timeout=1.0)
    assert r.status == "timeout" and r.seconds < 3.0
    r = planners.solve(inst, "mmp", timeout=5.0, max_mb=40)
    assert r.peak_mb <= 40 and r.seconds < 7.0


def test_shorten_option_reports_both_lengths() -> None:
    inst = line_instance(extra=True)
    r = planners.solve(inst, "mmpt", timeout=10, options={"shorten": True})
    assert r.status == "solved" and r.verified
    assert r.extra["length_after"] == r.length <= r.extra["length_before"]


TEST_PID = os.getpid()


def _toy_step(start, goal, limits):
    """A step search for the helpers' tests: ``die`` ends a helper, anything else is solved at once."""
    if goal == "die" and os.getpid() != TEST_PID:
        os._exit(3)
    return Window("solved", goal, 5, 0.1, int(limits.max_nodes))


def test_helpers_hand_back_the_steps_asked_and_a_dead_one_takes_no_more() -> None:
    ahead = StepsAhead(_toy_step, 1, Limits(timeout=30))
    try:
        start = np.zeros(1, np.int64)
        # one helper takes "a"; "b" waits for it, or the build searches it while it waits for "a"
        ahead.ask([("a", start, "NE", 100), ("b", start, "S", 100)])
        got = ahead.take("a", Limits())
        assert got.moves == "NE" and got.budget == 100 and got.holds(100) and not got.holds(5)
        assert ahead.take("b", Limits()).moves == "S" and ahead.asked + ahead.searched == 2
        ahead.ask([("c", start, "die", 100)])
        assert ahead.take("c", Limits()) is None and ahead.dead == {0}
        ahead.ask([("d", start, "W", 100)])  # no helper left: the build searches it at its turn
        assert ahead.take("d", Limits()) is None and ahead.taken == 2
    finally:
        procs = list(ahead.procs)
        ahead.close()
    assert not any(p.is_alive() for p in procs)


@pytest.mark.parametrize(("name", "file", "nodes"), [
    ("dfp", "p2/cave_13_40_0_3_fixed_1", 3_000_000),
    ("mmp", "p3/cave_20_160_10_3_notfixed_1", 3_000_000),
    ("mmpt", "p3/maze_20_120_5_3_notfixed_1", 800_000),  # ends on its node budget
])
def test_helpers_change_when_a_build_ends_never_how(instances_dir, name: str, file: str, nodes: int) -> None:
    # helpers search the cells a build may try next; it takes their outcome
    # only where its own search would have ended the same way
    inst = formats.load(instances_dir / f"{file}.json")
    one, two = (planners.solve(inst, name, timeout=None, max_nodes=nodes, options={"shorten": False, "workers": w})
                for w in (1, 2))
    assert (one.status, one.moves, one.nodes, one.extra["steps"]) == (two.status, two.moves, two.nodes,
                                                                      two.extra["steps"])
    assert "steps_ahead" not in one.extra and two.extra["steps_ahead"] > 0
    assert two.status != "solved" or two.verified


def _solve_in_a_daemon(path: str, conn) -> None:
    inst = formats.load(path)
    r = planners.solve(inst, "dfp", timeout=None, max_nodes=3_000_000, options={"shorten": False, "workers": 2})
    conn.send((str(r.status), r.moves, "steps_ahead" in r.extra))


def test_a_daemonic_process_builds_without_helpers(instances_dir) -> None:
    # a daemonic process (a Dask worker's) may not fork: the build goes on alone, with the same plan
    path = instances_dir / "p2" / "cave_13_40_0_3_fixed_1.json"
    alone = planners.solve(formats.load(path), "dfp", timeout=None, max_nodes=3_000_000, options={"shorten": False})
    ctx = multiprocessing.get_context("fork")
    here, there = ctx.Pipe()
    proc = ctx.Process(target=_solve_in_a_daemon, args=(str(path), there), daemon=True)
    proc.start()
    assert here.poll(120)
    assert here.recv() == ("solved", alone.moves, False)
    proc.join()
