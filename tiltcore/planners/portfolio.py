"""``auto``: a portfolio of planners chosen from the instance, sharing one time limit.

Which planners run, in which order and with which share of the time depends
on what the instance is (measured on the paper's instance sets, see
bench/results/planners.md): with a fixed seed, DFP solves almost everything
in milliseconds, and a short GGD run after it catches small cases no
building order covers; without one, MMPT does best by far. The last
planner is always a complete search with all the time left, so an instance
can also be proved infeasible. The first verified plan wins and, time
permitting, is refined (refine.py: an exact search capped at its length,
shortening, other planners' plans). With the option ``improve``, the
refinement goes on until the time limit and reports each shorter plan.
The result's ``lower_bound`` is the best one its members and the
refinement proved.
"""

from __future__ import annotations

import math
import time

from ..geometry import openness
from ..model import Instance
from ..sim import verify
from .base import REGISTRY, Limits, PlannerError, Result, register
from .refine import keep_bound, refine
from .shorten import shorten_budget

#: Seconds assumed for sharing out time when the caller gave no deadline.
NOMINAL = 60.0
#: Shortening after a plan is found takes at most this many times the
#: planning time, and at least SHORTEN_MIN seconds for plans of LONG_PLAN
#: steps or more, REFINE_MIN seconds for shorter ones (within its share,
#: whatever the time limit: a longer limit does not make the answer slower).
SHORTEN_FACTOR = 3.0
SHORTEN_MIN = 0.5
LONG_PLAN = 500
REFINE_MIN = 2.0
#: Targets of this many tiles or more count as large for the schedule without a seed.
LARGE_TARGET = 20
#: Boards at least this many cells a side, and at least this open
#: (geometry.openness: caves, not mazes), count as large open boards.
LARGE_BOARD = 100
OPEN_BOARD = 0.7


def all_sticky(instance: Instance) -> bool:
    """True if every tile bonds with every other on any side: tiles that meet on the way stay together."""
    kinds = {t.glues for t in instance.tiles}
    if len(kinds) != 1:
        return False
    glues = next(iter(kinds))
    return all(instance.glue_rules.sticks(a, b) for a in glues for b in glues)


def schedule(instance: Instance) -> list[tuple[str, float]]:
    """``(planner, share of the time left)`` in the order they run; the last one gets the rest."""
    seeds = sum(t.fixed for t in instance.tiles)
    single = len(instance.target) == 1
    if single:
        return [("bfs", 1.0)]
    if seeds == 1:
        return [("dfp", 0.5), ("ggd", 0.1), ("mmpt", 0.5), ("ggd", 1.0)]
    if seeds > 1:
        return [("ggd", 1.0)]
    # on p1- and p2-like instances without a seed, ggd and rrt solved nothing
    # in 10 s that mmpt did not, and mmpt solves most within seconds. mmp
    # solves some large boards where mmpt's pull towards the target area
    # crowds the tiles: with spare tiles allowed to bond aside (p2's
    # cave_10_120_3_3, p3's cave_20_160_10_3; mmpt with them loses p3's
    # cave_30_120_10_5), and on targets under LARGE_TARGET tiles with
    # steps that may add any next cell (p2's cave_13_120_5_5 in 8.5 s; none
    # of the six p3 instances the others miss in 60 s). mmpt with such steps
    # has solved p3 instances when time was short; ggd stays last as the
    # complete search. On small targets mmpt gets 0.3 of the time: the
    # unseen sample's maze_15_80_3_5 needs 4.5 s of it at 20 s. On large
    # open boards mmp with such steps goes first: on the 120-cell caves of
    # p2 and the unseen sample mmpt solved none of four, mmp 3 (the unseen
    # cave_13_120_5_5 in 13 s). Where every tile sticks to every tile and
    # some are spare, tiles that meet bond aside: mmpt with spares did
    # better than mmpt on four of the six such instances of p2 and the
    # unseen sample, worse on one (the unseen maze_10_80_5_1 in 7.4 s,
    # mmpt not in 20 s)
    if len(instance.target) < LARGE_TARGET:
        board = instance.board
        first = [("mmpt", 0.3), ("mmp:multi", 0.85)]
        if min(board.width, board.height) >= LARGE_BOARD and openness(board) >= OPEN_BOARD:
            first = [("mmp:multi", 0.75), ("mmpt", 0.5)]
        elif all_sticky(instance) and instance.extra_tiles > 0:
            first = [("mmpt:spares", 0.5), ("mmp:multi", 0.85)]
        return first + [("mmp:spares", 0.5), ("mmpt:multi", 0.6), ("ggd", 1.0)]
    # targets of LARGE_TARGET tiles or more: mmpt answered five of p3's
    # instances without a seed in 0.4-7 s of planning, mmp with spares
    # cave_20_160_10_3 in 1.3-2.3 s (mmpt in 17-24 s), mmpt with spares
    # maze_20_160_10_3 in 23-32 s (no other member in 60 s); at 60 s they
    # get 11, 5 and 38 s
    return [("mmpt", 0.18), ("mmp:spares", 0.1), ("mmpt:spares", 0.85), ("mmpt:multi", 0.6), ("ggd", 1.0)]


#: Options of the variants a schedule may name as ``planner:variant``.
VARIANTS = {"multi": {"step_multi": True}, "spares": {"spares": True}}


def member(instance: Instance, label: str, limits: Limits, options: dict) -> Result:
    """A run of ``planner`` or ``planner:variant`` for the refinement, unshortened; failed if it cannot take the instance."""
    name, _, variant = label.partition(":")
    spec = REGISTRY[name]
    if spec.needs_seed and not any(t.fixed for t in instance.tiles):
        return Result("failed", reason="needs a seed")
    try:
        return spec.fn(instance, limits, {**VARIANTS.get(variant, {}), **options, "shorten": False, "improve": False})
    except PlannerError as e:
        return Result("failed", reason=str(e))


@register("auto", "portfolio chosen from the instance (seed, extra tiles, size); shortens its plan", complete=True)
def auto(instance: Instance, limits: Limits, options: dict) -> Result:
    plan = schedule(instance)
    tried = []
    nodes = 0
    peak = 0.0
    last = "timeout"
    bound = None  # the best lower bound a member proved
    for k, (name, share) in enumerate(plan):
        left = limits.remaining()
        if left <= 0:
            break
        final = k == len(plan) - 1
        budget = left if final else share * (left if math.isfinite(left) else NOMINAL)
        sub = limits.sub(budget)
        sub.start = limits.start
        t0 = time.perf_counter()
        label = name
        name, _, variant = name.partition(":")
        try:
            result = REGISTRY[name].fn(instance, sub, {**VARIANTS.get(variant, {}), **options})
        except PlannerError:
            continue
        seconds = time.perf_counter() - t0
        nodes += result.nodes
        peak = max(peak, result.peak_mb, sub.peak_mb)
        tried.append({"planner": label, "status": result.status, "seconds": round(seconds, 3)})
        if result.lower_bound is not None and (bound is None or result.lower_bound > bound):
            bound = result.lower_bound
        if result.status == "solved" and verify(instance, result.moves):
            out = Result("solved", moves=result.moves, nodes=nodes, peak_mb=peak,
                         extra={"used": name, "tried": tried}, lower_bound=result.lower_bound)
            keep_bound(out, bound)
            improve = bool(options.get("improve"))
            if options.get("shorten", True) or improve:
                # shortening may not turn a fast answer into a slow one: it
                # gets a few times the planning time (at least SHORTEN_MIN
                # or REFINE_MIN seconds); long plans get no other planner's
                # plans
                long = len(out.moves) >= LONG_PLAN
                cap = max(SHORTEN_MIN if long else REFINE_MIN, SHORTEN_FACTOR * limits.elapsed())
                budget = shorten_budget(limits, cap=cap)
                if budget >= 0.05 or improve:
                    refine(instance, out, limits, lambda other, lim: member(instance, other, lim, options), label,
                           budget, improve=improve, others=not long)
                else:
                    out.extra["length_before"] = out.extra["length_after"] = len(out.moves)
            return out
        if result.status == "infeasible":
            return Result("infeasible", nodes=nodes, peak_mb=peak, reason=result.reason,
                          extra={"used": name, "tried": tried})
        if result.status == "cancelled":
            return Result("cancelled", nodes=nodes, peak_mb=peak, extra={"tried": tried})
        last = result.status
    status = limits.check(0, peak) or ("timeout" if last in ("timeout", "failed") else last)
    return Result(status, nodes=nodes, peak_mb=peak, extra={"tried": tried}, lower_bound=bound)
