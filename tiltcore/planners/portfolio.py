"""``auto``: a portfolio of planners chosen from the instance, sharing one budget of work.

Which planners run, in which order and with which share of the nodes depends
on what the instance is (measured on the paper's instance sets, see
bench/results/planners.md): with a fixed seed, DFP solves almost everything
in milliseconds, and a short GGD run after it catches small cases no
building order covers; without one, MMPT does best by far. The last
planner is always a complete search with all the work left, so an instance
can also be proved infeasible. The first verified plan wins and is refined
(refine.py: an exact search capped at its length, shortening, other
planners' plans). With the option ``improve``, the
refinement goes on until the time limit and reports each shorter plan.
The result's ``lower_bound`` is the best one its members and the
refinement proved.

Shares are of nodes (base.work_left: the node budget, or the time limit at
a fixed number of nodes a second), so the plan is the same on any machine
as long as the time limit, only a cap, does not cut the run short.
"""

from __future__ import annotations

from ..geometry import openness
from ..model import Instance
from ..result import Status
from .base import NODES_PER_SECOND, Limits, Result, register, work_left
from .members import VARIANTS, Forked, Pooled, budgets, cluster_pool, in_turn, member_options, run_member, side_by_side
from .refine import keep_bound, refine
from .shorten import shorten_nodes

#: Nodes shared out when the caller gave neither a node budget nor a time limit.
NOMINAL = 60 * NODES_PER_SECOND
#: Shortening after a plan is found takes at most this many times the
#: nodes of planning, and at least SHORTEN_MIN nodes for plans of LONG_PLAN
#: steps or more, REFINE_MIN nodes for shorter ones (within its share,
#: whatever the limits: a larger budget does not make the answer slower).
SHORTEN_FACTOR = 3.0
SHORTEN_MIN = 200_000
LONG_PLAN = 500
REFINE_MIN = 800_000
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
    """``(planner, share of the nodes left)`` in the order they run; the last one gets the rest."""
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
    # complete search. On small targets mmpt gets 0.3 of the nodes: the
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


__all__ = ["VARIANTS", "auto", "schedule"]


def member(instance: Instance, label: str, limits: Limits, options: dict) -> Result:
    """A run of ``planner`` or ``planner:variant`` for the refinement, unshortened; failed if it cannot take the instance."""
    return run_member(instance, label, limits, {**options, "shorten": False, "improve": False})


@register("auto", "portfolio chosen from the instance (seed, extra tiles, size); shortens its plan", complete=True)
def auto(instance: Instance, limits: Limits, options: dict) -> Result:
    plan = schedule(instance)
    labels = [label for label, _ in plan]
    budgeted = limits.nodes_left() is not None
    total = work_left(limits)
    total = NOMINAL if total is None else total
    nodes = budgets(plan, total, budgeted)
    workers = max(1, int(options.get("workers", 1)))
    given = member_options(options)
    if options.get("dask"):  # the members on a cluster's workers
        with cluster_pool(str(options["dask"]), limits.max_mb, workers, options.get("dask_security")) as pool:
            runs, beside = side_by_side(instance, labels, nodes, limits, Pooled(instance, given, pool))
    elif workers > 1 and len(plan) > 1:
        runs, beside = side_by_side(instance, labels, nodes, limits, Forked(instance, given, limits.max_mb, workers))
    else:
        runs, beside = in_turn(instance, labels, nodes, limits, given), 0
    tried = [r.row() for r in runs]
    extra = {"tried": tried, **({"dask": True} if options.get("dask") else {"workers": workers})}
    if beside:
        extra["nodes_beside"] = beside  # work of members stopped or too late: not in nodes
    peak = max((r.result.peak_mb for r in runs), default=0.0)
    bounds = [r.result.lower_bound for r in runs if r.result.lower_bound is not None]
    bound = max(bounds, default=None)  # the best lower bound a member proved
    last = runs[-1] if runs else None
    if last is not None and last.result.status == Status.SOLVED:
        planning = limits.spent
        out = Result("solved", moves=last.result.moves, nodes=planning, peak_mb=peak,
                     extra={"used": last.label.partition(":")[0], **extra}, lower_bound=last.result.lower_bound)
        keep_bound(out, bound)
        improve = bool(options.get("improve"))
        if options.get("shorten", True) or improve:
            # shortening may not turn a fast answer into a slow one: it
            # gets a few times the nodes of planning (at least SHORTEN_MIN
            # or REFINE_MIN); long plans get no other planner's plans
            long = len(out.moves) >= LONG_PLAN
            cap = max(SHORTEN_MIN if long else REFINE_MIN, round(SHORTEN_FACTOR * planning))
            budget = shorten_nodes(limits, total, cap=cap)
            if budget > 0 or improve:
                refine(instance, out, limits, lambda other, lim: member(instance, other, lim, options), last.label,
                       budget, improve=improve, others=not long, workers=1 if options.get("dask") else workers)
            else:
                out.extra["length_before"] = out.extra["length_after"] = len(out.moves)
        out.nodes = limits.spent
        return out
    if last is not None and last.result.status in (Status.INFEASIBLE, Status.CANCELLED):
        return Result(last.result.status, nodes=limits.spent, peak_mb=peak, reason=last.result.reason,
                      extra={"used": last.label.partition(":")[0], **extra})
    end = last.result.status if last is not None else Status.TIMEOUT
    status = limits.check(0, peak) or (Status.TIMEOUT if end in (Status.TIMEOUT, Status.FAILED) else end)
    return Result(status, nodes=limits.spent, peak_mb=peak, extra=extra, lower_bound=bound)
