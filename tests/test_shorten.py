"""Plan shortening never lengthens a plan and always keeps it verified."""

from __future__ import annotations

import random

import pytest
from naive import brute_force
from test_planners import TINY, line_instance

from tiltcore import formats, planners
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.planners.base import Limits
from tiltcore.planners.shorten import Shortener, shorten
from tiltcore.sim import final_positions, verify

SOLVABLE = [i for i in TINY[:30] if planners.solve(i, "ggd", timeout=10).status == "solved"]


def detour(inst, seed: int, walk: int = 25) -> str:
    """A valid but wasteful plan: a random walk, then a plan from where it ended.

    Walks that spoil the instance (a wrong bond) are drawn again.
    """
    rng = random.Random(seed)
    while True:
        moves = "".join(rng.choice("NESW") for _ in range(walk))
        sim = final_positions(inst, moves)
        if sim.assembled():
            return moves
        rest = planners.solve(inst.with_positions(sim.xy()), "ggd", timeout=10)
        if rest.status == "solved":
            return moves + rest.moves


@pytest.mark.parametrize("inst", SOLVABLE, ids=[i.name for i in SOLVABLE])
def test_shortened_plans_verify_and_are_never_longer(inst) -> None:
    for seed in range(3):
        plan = detour(inst, seed)
        assert verify(inst, plan)
        short = shorten(inst, plan, Limits(timeout=5))
        assert verify(inst, short) and len(short) <= len(plan)


def test_shortened_small_plans_are_mostly_optimal() -> None:
    hits = 0
    for inst in SOLVABLE[:12]:
        plan = detour(inst, 7, walk=12)
        short = shorten(inst, plan, Limits(timeout=5))
        best = brute_force(inst)
        assert best is not None and best <= len(short) <= len(plan)
        hits += len(short) == best
    assert hits >= len(SOLVABLE[:12]) // 2


def corridor() -> Instance:
    """One tile in a 5x1 corridor that must reach its fourth cell."""
    return Instance(Board.open(5, 1), (Tile(0, 0),), GlueRules(), ((3, 0),))


def test_moves_that_change_nothing_and_loops_are_cut() -> None:
    inst = corridor()
    # W and N at walls change nothing; E, W returns to the same configuration
    padded = "WN" + "EEW" + "EE"
    assert verify(inst, padded)
    assert Shortener(inst).cut_loops(padded) == "EEE"


def test_a_plan_is_cut_where_it_first_assembles() -> None:
    inst = corridor()
    assert Shortener(inst).cut_loops("EEE" + "EW") == "EEE"


def test_windows_turn_a_long_slide_into_a_short_one(instances_dir) -> None:
    inst = formats.load(instances_dir / "p1" / "maze_3_40_0_1_fixed_1.json")
    plan = planners.solve(inst, "dfp", timeout=10).moves
    short = shorten(inst, plan, Limits(timeout=10))
    assert verify(inst, short) and len(short) < len(plan)


def test_shortening_stops_at_its_deadline(instances_dir) -> None:
    inst = formats.load(instances_dir / "p1" / "maze_6_40_3_2_fixed_1.json")
    plan = planners.solve(inst, "dfp", timeout=10).moves
    short = shorten(inst, plan, Limits(timeout=0.2))
    assert verify(inst, short) and len(short) <= len(plan)


@pytest.mark.parametrize("nodes", [150_000, 800_000])
def test_helpers_change_when_the_plan_comes_never_which(instances_dir, nodes) -> None:
    # a dfp plan of about 1,700 steps: passes of dozens of windows, which
    # helpers search from the end back; at 150,000 nodes the budget ends
    # within a pass, where an outcome from a helper may no longer hold
    inst = formats.load(instances_dir / "p3" / "maze_25_80_10_3_fixed_1.json")
    plan = planners.solve(inst, "dfp", timeout=None, max_nodes=2_000_000, options={"shorten": False}).moves
    runs = []
    for workers in (1, 2):
        sh = Shortener(inst, workers=workers)
        limits = Limits(max_nodes=nodes)
        runs.append((sh.shorten(plan, limits), limits.spent, sh.searches, sh.helped))
    (one, spent1, searches1, helped1), (two, spent2, searches2, helped2) = runs
    assert verify(inst, two) and len(two) < len(plan)
    assert (one, spent1, searches1) == (two, spent2, searches2)
    assert helped1 == 0 < helped2
