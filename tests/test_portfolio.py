"""auto: the default planner, its portfolio and its time limit."""

from __future__ import annotations

import threading

import pytest
from test_planners import line_instance

from tiltcore import formats, planners
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.planners.portfolio import all_sticky, schedule
from tiltcore.result import Progress


def test_auto_is_the_default_planner() -> None:
    assert planners.DEFAULT_PLANNER == "auto"
    assert "auto" in planners.names()


def test_the_portfolio_depends_on_the_instance() -> None:
    seeded, loose = line_instance(seed=True), line_instance()
    assert schedule(seeded)[0][0] == "dfp"
    assert schedule(loose)[0][0] == "mmpt"
    for plan in (schedule(seeded), schedule(loose)):
        name, share = plan[-1]  # a complete search comes last, with all the time left
        assert planners.REGISTRY[name].complete and share == 1.0


def test_steps_that_may_add_any_cell_run_on_small_targets_without_a_seed(instances_dir) -> None:
    small = formats.load(instances_dir / "p2" / "cave_13_120_5_5_notfixed_1.json")
    large = formats.load(instances_dir / "p3" / "cave_25_80_0_3_notfixed_1.json")
    assert "mmp:multi" in dict(schedule(small))
    assert "mmp:multi" not in dict(schedule(large)) and "mmp:spares" in dict(schedule(large))
    assert schedule(large)[0][0] == "mmpt" and "mmpt:spares" in dict(schedule(large))


def test_large_open_boards_without_a_seed_start_with_mmp(instances_dir) -> None:
    cave = formats.load(instances_dir / "p2" / "cave_13_120_5_5_notfixed_1.json")
    maze = formats.load(instances_dir / "p2" / "maze_15_120_0_3_notfixed_1.json")
    assert schedule(cave)[0][0] == "mmp:multi"
    assert schedule(maze)[0][0] == "mmpt"


def test_sticky_tiles_with_spares_start_with_mmpt_letting_them_bond_aside(instances_dir) -> None:
    sticky = formats.load(instances_dir / "p2" / "cave_15_80_5_1_notfixed_1.json")  # one glue, five spare tiles
    mixed = formats.load(instances_dir / "p2" / "maze_15_80_3_5_notfixed_1.json")
    assert all_sticky(sticky) and not all_sticky(mixed)
    assert schedule(sticky)[0][0] == "mmpt:spares"
    assert schedule(mixed)[0][0] == "mmpt"


@pytest.mark.parametrize("seed", [False, True])
@pytest.mark.parametrize("extra", [False, True])
def test_auto_solves_and_verifies(seed: bool, extra: bool) -> None:
    inst = line_instance(extra=extra, seed=seed)
    r = planners.solve(inst, "auto", timeout=20)
    assert r.status == "solved" and r.verified
    assert r.extra["used"] in planners.names()
    assert r.extra["length_after"] == r.length <= r.extra["length_before"]


@pytest.mark.parametrize("file", ["cave_4_30_1_1_fixed_1", "maze_5_30_0_2_notfixed_1", "maze_6_40_3_2_fixed_1"])
def test_auto_on_p1(instances_dir, file: str) -> None:
    inst = formats.load(instances_dir / "p1" / f"{file}.json")
    r = planners.solve(inst, "auto", timeout=10)
    assert r.status == "solved" and r.verified and r.seconds < 10 + 1.5


def test_auto_proves_an_unsolvable_instance_infeasible() -> None:
    tiles = (Tile(0, 0, ("A",) * 4), Tile(3, 2, ("B",) * 4))
    inst = Instance(Board.open(4, 3), tiles, GlueRules.of([("A", "A")]), ((1, 1), (2, 1)))
    r = planners.solve(inst, "auto", timeout=10)
    assert r.status == "infeasible"


@pytest.mark.parametrize("timeout", [1.0, 3.0])
def test_auto_returns_within_its_time_limit(instances_dir, timeout: float) -> None:
    inst = formats.load(instances_dir / "p2" / "maze_10_80_5_1_notfixed_1.json")
    # no planner of the portfolio solves this instance within 30 s, so auto must give up in time
    r = planners.solve(inst, "auto", timeout=timeout)
    assert r.seconds < timeout + 1.5
    assert r.status == "timeout" and r.moves == "" and not r.verified


def test_auto_can_be_cancelled(instances_dir) -> None:
    inst = formats.load(instances_dir / "p3" / "cave_25_80_10_1_notfixed_1.json")
    flag = threading.Event()
    threading.Timer(0.5, flag.set).start()
    r = planners.solve(inst, "auto", timeout=60, stop=flag.is_set)
    # unsolved within 60 s by any planner of the portfolio: only the stop flag can end it this soon
    assert r.status == "cancelled" and r.moves == "" and r.seconds < 5


def test_shortening_can_be_turned_off() -> None:
    inst = line_instance(extra=True)
    r = planners.solve(inst, "auto", timeout=10, options={"shorten": False})
    assert r.status == "solved" and "length_before" not in r.extra


def test_improve_reports_each_shorter_plan_until_it_is_proved_shortest(instances_dir) -> None:
    # mmpt's plan is more than twice the optimum (49), which gd proves in well under a second
    inst = formats.load(instances_dir / "p1" / "cave_3_40_1_2_notfixed_1.json")
    reports = []
    r = planners.solve(inst, "auto", timeout=10, options={"improve": True}, progress=reports.append)
    lengths = [p.length for p in reports if p.phase == "improve"]
    assert r.status == "solved" and r.verified
    assert lengths[0] == r.extra["length_before"] and lengths[-1] == r.length
    assert all(a > b for a, b in zip(lengths, lengths[1:]))
    assert r.extra["improvements"] == len(lengths) - 1 >= 1
    assert r.lower_bound == r.length == 49


def test_without_improve_auto_sends_no_improve_reports() -> None:
    reports = []
    r = planners.solve(line_instance(extra=True), "auto", timeout=10, progress=reports.append)
    assert r.status == "solved" and "improvements" not in r.extra
    assert not [p for p in reports if p.phase == "improve" or p.length is not None]


def test_a_progress_report_carries_the_plan_length_when_there_is_one() -> None:
    assert Progress(1, 0, None, 0.5, "improve", 12).to_dict()["length"] == 12
    assert "length" not in Progress(1, 0, None, 0.5).to_dict()


def test_every_schedule_row_names_its_measurements_and_ends_in_a_complete_search() -> None:
    from pathlib import Path

    from tiltcore.planners import REGISTRY
    from tiltcore.planners.portfolio import SCHEDULES

    record = (Path(__file__).resolve().parent.parent / "bench" / "results" / "schedule.md").read_text()
    for row in SCHEDULES:
        assert f"## {row.evidence}\n" in record, row.name
        last, share = row.members[-1]
        assert share == 1.0 and REGISTRY[last.partition(":")[0]].complete, row.name
        assert all(label.partition(":")[0] in REGISTRY for label, _ in row.members)
