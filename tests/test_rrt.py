"""The rrt planner: verified plans, deadlines, little memory."""

from __future__ import annotations

import pytest
from test_planners import line_instance

from tiltcore import formats, planners
from tiltcore.sim import verify


@pytest.mark.parametrize("seed", [False, True])
@pytest.mark.parametrize("extra", [False, True])
def test_rrt_finds_verified_plans_on_small_boards(seed: bool, extra: bool) -> None:
    inst = line_instance(extra=extra, seed=seed)
    r = planners.solve(inst, "rrt", timeout=20)
    assert r.status == "solved" and r.verified and verify(inst, r.moves)


@pytest.mark.parametrize("file", ["maze_3_30_0_3_notfixed_1", "cave_5_20_0_2_fixed_1", "maze_4_20_1_3_notfixed_1"])
def test_rrt_on_p1_keeps_memory_small(instances_dir, file: str) -> None:
    inst = formats.load(instances_dir / "p1" / f"{file}.json")
    r = planners.solve(inst, "rrt", timeout=20)
    assert r.status == "solved" and r.verified
    assert 0 < r.peak_mb < 8
    assert r.extra["tree"] >= 1


def test_rrt_stops_at_its_deadline_with_a_small_tree(instances_dir) -> None:
    inst = formats.load(instances_dir / "p1" / "cave_6_20_1_1_fixed_1.json")
    r = planners.solve(inst, "rrt", timeout=1.5)
    assert r.status == "timeout" and r.seconds < 3.0
    assert r.peak_mb < 8


def test_rrt_is_repeatable_for_one_random_seed(instances_dir) -> None:
    inst = formats.load(instances_dir / "p1" / "maze_3_40_0_1_fixed_1.json")
    one = planners.solve(inst, "rrt", timeout=20, options={"seed": 3})
    two = planners.solve(inst, "rrt", timeout=20, options={"seed": 3})
    assert one.status == two.status == "solved"
    assert one.moves == two.moves


def test_rrt_reports_a_start_that_cannot_reach_the_target() -> None:
    from tiltcore.model import Board, GlueRules, Instance, Tile

    inst = Instance(Board.open(4, 3), (Tile(0, 0),), GlueRules(), ((1, 1), (2, 1)))
    assert planners.solve(inst, "rrt", timeout=5).status == "infeasible"
