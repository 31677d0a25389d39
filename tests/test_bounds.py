"""Lower bounds on plan lengths: exact where a search proves the optimum, never above it."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from naive import brute_force
from test_planners import TINY

from tiltcore import formats, planners
from tiltcore.engine.arrays import compile_instance
from tiltcore.engine.search import Search
from tiltcore.planners.base import Limits
from tiltcore.planners.bounds import instance_bound, search_bound
from tiltcore.planners.shorten import Shortener
from tiltcore.result import Result
from tiltcore.sim import verify


def cases() -> list:
    """(instance, optimum) of 40 tiny instances, by brute force once they are asked for (not at collection)."""
    return [(i, brute_force(i)) for i in TINY[:40]]

#: p1 instances gd solves within a fraction of a second.
QUICK = ["maze_4_20_3_1_fixed_1", "cave_5_20_0_2_fixed_1", "cave_4_20_3_2_notfixed_1", "maze_3_20_1_2_fixed_1"]


@pytest.mark.parametrize("planner", ["bfs", "gd"])
def test_an_optimal_plan_is_its_own_lower_bound(planner: str) -> None:
    for inst, best in cases():
        r = planners.solve(inst, planner, timeout=30)
        if best is None:
            assert r.status == "infeasible" and r.lower_bound is None
        else:
            assert r.status == "solved" and r.length == best and r.lower_bound == best, (inst.name, r)


def test_the_greedy_search_bounds_by_the_start_heuristic() -> None:
    for inst, best in cases():
        r = planners.solve(inst, "ggd", timeout=30)
        if best is not None:
            assert r.lower_bound is not None and r.lower_bound <= best <= r.length
            assert r.lower_bound == instance_bound(compile_instance(inst))


@pytest.mark.parametrize("planner", ["bfs", "gd"])
@pytest.mark.parametrize("nodes", [2, 8, 40])
def test_a_search_stopped_early_bounds_below_the_optimum(planner: str, nodes: int) -> None:
    for inst, best in cases():
        r = planners.solve(inst, planner, timeout=30, max_nodes=nodes)
        if r.status == "budget" and best is not None:
            assert r.lower_bound is not None and r.lower_bound <= best, (inst.name, r)


@pytest.fixture(scope="module")
def quick_optima(instances_dir) -> dict:
    """The optima of QUICK, by gd."""
    out = {}
    for name in QUICK:
        inst = formats.load(instances_dir / "p1" / f"{name}.json")
        r = planners.solve(inst, "gd", timeout=30)
        assert r.status == "solved"
        out[name] = (inst, r.length)
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(QUICK), planner=st.sampled_from(["bfs", "gd"]), nodes=st.integers(1, 50_000))
def test_budgeted_searches_on_p1_never_bound_above_the_optimum(quick_optima, name: str, planner: str, nodes: int) -> None:
    inst, best = quick_optima[name]
    r = planners.solve(inst, planner, timeout=30, max_nodes=nodes)
    assert r.lower_bound is not None and r.lower_bound <= best
    if r.status == "solved":
        assert r.length == r.lower_bound == best


def test_auto_bounds_below_its_plan_and_the_optimum(quick_optima) -> None:
    for inst, best in quick_optima.values():
        r = planners.solve(inst, "auto", timeout=10)
        assert r.status == "solved" and r.lower_bound is not None and r.lower_bound <= best <= r.length


def test_the_exact_pass_finds_a_shortest_plan_and_proves_it(quick_optima) -> None:
    inst, best = quick_optima["maze_4_20_3_1_fixed_1"]
    long = planners.solve(inst, "ggd", timeout=10).moves
    sh = Shortener(inst)
    short = sh.from_start(long, Limits(timeout=30))
    assert verify(inst, short) and len(short) == best and sh.lower_bound == best
    # given a shortest plan, it can only prove it so
    again = Shortener(inst)
    assert again.from_start(short, Limits(timeout=30)) == short and again.lower_bound == best


@pytest.mark.parametrize("weight", [1.5, 3.0])
def test_weighted_a_star_plans_replay_and_prove_only_the_start_bound(weight: float) -> None:
    for inst, best in cases():
        a = compile_instance(inst)
        search = Search(a, "astar", weight=weight)
        out = search.run(Limits(timeout=30))
        if best is None:
            assert out.status == "infeasible", inst.name  # no cap: every configuration was reached
            continue
        assert out.status == "solved" and verify(inst, out.moves) and len(out.moves) >= best, inst.name
        assert search_bound(search, out) == instance_bound(a)


def test_a_weighted_pass_from_the_start_shortens_without_claiming_a_bound(quick_optima) -> None:
    for inst, best in quick_optima.values():
        long = planners.solve(inst, "ggd", timeout=10).moves
        sh = Shortener(inst)
        start = sh.start_bound()
        short = sh.from_start(long, Limits(timeout=30), weight=2.0)
        assert verify(inst, short) and best <= len(short) <= len(long)
        assert sh.lower_bound == start


@pytest.mark.parametrize("mode, weight", [("astar", 0.5), ("greedy", 2.0), ("bfs", 1.5)])
def test_a_weight_is_for_a_star_and_at_least_one(mode: str, weight: float) -> None:
    with pytest.raises(ValueError, match="weight"):
        Search(compile_instance(TINY[0]), mode, weight=weight)


def test_a_result_carries_its_lower_bound_in_its_record() -> None:
    assert Result("solved", moves="NE", length=2, lower_bound=2).to_dict()["lower_bound"] == 2
    assert Result("timeout").to_dict()["lower_bound"] is None
