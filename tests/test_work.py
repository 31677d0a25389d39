"""Work counted in nodes: the same plan at any speed, with any number of workers; time only a cap."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tiltcore import formats, planners, runs  # noqa: F401 -- runs: the members' way to a cluster
from tiltcore.planners.base import NODES_PER_SECOND, Limits
from tiltcore.planners.members import LATER_NICE, Forked, budgets
from tiltcore.planners.portfolio import schedule
from tiltcore.planners.speculate import Speculation
from tiltcore.result import Result

TILT = str(Path(sys.executable).parent / "tilt")
P1 = "p1/maze_4_20_1_3_notfixed_1.json"
#: An instance whose first member, mmpt with spare tiles, does not answer in its share (1.5 M
#: nodes at this budget); mmp with steps of several tiles, the second, does (with about 780,000
#: nodes), so members run side by side with two workers, and the second one's plan is refined
#: while the first one still runs (the second runs below the first, so the first's share must
#: leave it the time).
LATER = "p2_unseen/cave_15_80_5_1_notfixed_2.json"
LATER_NODES = 3_000_000


def test_limits_charge_the_work_of_their_parts() -> None:
    top = Limits(max_nodes=1_000)
    part = top.sub(300)
    assert part.nodes_left() == 300
    part.charge(250)
    assert (top.spent, top.nodes_left()) == (250, 750)
    assert top.sub(5_000).nodes_left() == 750
    assert Limits().sub(40).nodes_left() == 40 and Limits().sub().nodes_left() is None


def test_members_get_shares_of_what_those_before_them_leave() -> None:
    plan = [("mmpt", 0.5), ("mmp", 0.5), ("ggd", 1.0)]
    assert budgets(plan, 1_000, budgeted=True) == [500, 250, 250]
    assert budgets(plan, 1_000, budgeted=False) == [500, 250, None]


def test_capped_says_when_the_time_limit_cut_the_run(instances_dir) -> None:
    inst = formats.load(instances_dir / P1)
    budget = planners.solve(inst, "bfs", timeout=None, max_nodes=2_000)
    assert (budget.status, budget.capped) == ("budget", False) and budget.nodes >= 2_000
    timed = planners.solve(inst, "bfs", timeout=0.3)
    assert (timed.status, timed.capped) == ("timeout", True)


def slow_progress(_) -> None:
    """A progress callback that makes the run take longer, as on a busy machine."""
    time.sleep(0.05)


def test_auto_plans_alike_by_its_time_limit_or_by_nodes_and_at_any_speed(instances_dir) -> None:
    inst = formats.load(instances_dir / P1)
    timed = planners.solve(inst, "auto", timeout=30)
    assert timed.status == "solved" and not timed.capped
    by_nodes = planners.solve(inst, "auto", timeout=None, max_nodes=30 * NODES_PER_SECOND)
    slowed = planners.solve(inst, "auto", timeout=30, progress=slow_progress)
    for other in (by_nodes, slowed):
        assert not other.capped
        assert (other.moves, other.nodes) == (timed.moves, timed.nodes)


@pytest.fixture(scope="module")
def one_worker(instances_dir):
    """``auto`` on LATER with one worker, where a later member of the schedule answers: what every other way must give."""
    inst = formats.load(instances_dir / LATER)
    return inst, planners.solve(inst, "auto", timeout=300, max_nodes=LATER_NODES, options={"workers": 1})


def test_workers_give_the_plan_of_one_worker(one_worker) -> None:
    inst, one = one_worker
    two = planners.solve(inst, "auto", timeout=300, max_nodes=LATER_NODES, options={"workers": 2})
    assert one.status == two.status == "solved" and not one.capped and not two.capped
    assert [r["planner"] for r in one.extra["tried"]][:2] == ["mmpt:spares", "mmp:multi"]
    assert one.extra["length_after"] < one.extra["length_before"]
    first, second = two.extra["tried"][:2]  # a plan found while the first member runs is refined at once
    assert bool(two.extra.get("refined_ahead")) == (second["seconds"] < first["seconds"])
    assert (two.moves, two.nodes, two.lower_bound) == (one.moves, one.nodes, one.lower_bound)
    assert two.extra["tried"] == [{**r, "seconds": t["seconds"]} for r, t in zip(one.extra["tried"], two.extra["tried"])]


def test_tilt_solve_with_a_node_budget_alone_is_reproducible(instances_dir) -> None:
    cmd = [TILT, "solve", str(instances_dir / P1), "--planner", "ggd", "--nodes",
           "50000", "--json", "--quiet"]
    outs = [json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout) for _ in range(2)]
    for out in outs:
        assert out["capped"] is False and out["nodes"] <= 50_000
    assert outs[0]["moves"] == outs[1]["moves"] and outs[0]["nodes"] == outs[1]["nodes"]


def test_tilt_solve_refuses_no_workers_and_a_cluster_for_one_planner(instances_dir) -> None:
    cmd = [TILT, "solve", str(instances_dir / P1), "--workers", "0"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode != 0 and "--workers" in out.stderr
    cmd = [TILT, "solve", str(instances_dir / P1), "--planner", "ggd", "--dask", "local"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode != 0 and "--dask" in out.stderr


def test_a_dask_cluster_gives_the_plan_of_one_worker(one_worker) -> None:
    inst, local = one_worker
    remote = planners.solve(inst, "auto", timeout=300, max_nodes=LATER_NODES, options={"dask": "local", "workers": 2})
    assert remote.status == "solved" and remote.extra.get("dask") and not remote.capped
    assert (remote.moves, remote.nodes) == (local.moves, local.nodes)
    assert [r["nodes"] for r in remote.extra["tried"]] == [r["nodes"] for r in local.extra["tried"]]


def test_members_stopped_by_the_deadline_end_as_a_timeout(instances_dir) -> None:
    inst = formats.load(instances_dir / "p3" / "cave_25_80_10_1_notfixed_1.json")  # no member answers in seconds
    r = planners.solve(inst, "auto", timeout=3, options={"workers": 2})
    assert (r.status, r.capped) == ("timeout", True)


def test_members_that_find_no_room_on_the_cluster_run_here_with_the_same_plan(instances_dir) -> None:
    distributed = pytest.importorskip("distributed")
    inst = formats.load(instances_dir / P1)
    options = {"shorten": False}
    local = planners.solve(inst, "auto", timeout=None, max_nodes=2_000_000, options=options)
    with distributed.LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=":0") as empty:
        remote = planners.solve(inst, "auto", timeout=120, max_nodes=2_000_000,
                                options={**options, "dask": empty.scheduler_address})
    assert remote.extra.get("dask") and not remote.capped
    assert (remote.status, remote.moves, remote.nodes) == (local.status, local.moves, local.nodes)


def test_a_speculation_hands_over_what_it_found_and_ends_when_dropped() -> None:
    def polish(out: Result, lim: Limits, procs) -> None:
        lim.charge(7)
        out.moves, out.extra["length_after"] = out.moves[:1], 1

    out = Result("solved", moves="NE")
    spec = Speculation(polish, out, Limits(max_nodes=100).forked(40, None), ("NE", 40), 2)
    assert spec.holds(("NE", 40)) and not spec.holds(("NE", 41))
    limits = Limits(max_nodes=100)
    limits.charge(40)
    assert spec.take(out, limits)
    assert (out.moves, out.extra, limits.spent) == ("N", {"length_after": 1}, 47)

    def forever(out: Result, lim: Limits, procs) -> None:
        while lim.check() is None:
            time.sleep(0.01)

    spec = Speculation(forever, Result("solved", moves="N"), Limits().forked(0, None), (), 2)
    spec.drop()
    assert spec.proc.exitcode == 0  # it stopped when asked, not killed


def test_a_member_runs_below_those_before_it_and_takes_the_workers(instances_dir) -> None:
    # the first member's plan counts if it finds one: its processes get the cores first,
    # and an incremental member searches its steps ahead on the solve's workers
    inst = formats.load(instances_dir / "p2" / "cave_13_40_0_3_fixed_1.json")
    runner = Forked(inst, {"shorten": False}, 2048.0, 2)
    done = {}
    try:
        runner.start(0, "dfp", 3_000_000, None)
        runner.start(1, "bfs", 50_000_000, None)
        first, later = runner.procs[0][0].pid, runner.procs[1][0].pid
        ours = os.getpriority(os.PRIO_PROCESS, 0)
        seen = set()
        for _ in range(500):  # the member raises its niceness once it runs
            seen = {os.getpriority(os.PRIO_PROCESS, later)}
            if seen == {min(19, ours + LATER_NICE)}:
                break
            time.sleep(0.01)
        assert seen == {min(19, ours + LATER_NICE)} and os.getpriority(os.PRIO_PROCESS, first) == ours
        while 0 not in done:
            done.update(runner.wait(0.1))
    finally:
        for k in list(runner.running):
            runner.stop(k)
    assert done[0].result.status == "solved" and done[0].result.extra["steps_ahead"] > 0


def test_members_that_all_end_on_their_shares_charge_alike_in_turn_and_side_by_side(instances_dir) -> None:
    # each member stops a node or two past its share and is charged the share, so that a guess at
    # what the members before a plan charge holds (speculate.py); the last one gets what is left
    inst = formats.load(instances_dir / "p3" / "cave_25_80_10_1_notfixed_1.json")
    one, two = (planners.solve(inst, "auto", timeout=300, max_nodes=500_000, options={"workers": w})
                for w in (1, 2))
    assert one.status == two.status == "budget" and not one.capped and not two.capped
    assert [r["nodes"] for r in one.extra["tried"]] == [r["nodes"] for r in two.extra["tried"]]
    shares = budgets(schedule(inst), 500_000, budgeted=True)
    assert [r["nodes"] for r in one.extra["tried"]] == shares
    assert one.nodes == two.nodes == 500_000
