"""``auto``: a portfolio of planners chosen from the instance, sharing one budget of work.

Which planners run, in which order and with which share of the nodes depends
on what the instance is: one table, :data:`SCHEDULES`, with the
measurements behind each row in bench/results/schedule.md. With a fixed
seed, DFP solves almost everything in milliseconds; without one, MMPT and
MMP do best by far. The last planner is always a complete search with all
the work left, so an instance can also be proved infeasible. The first
verified plan wins and is refined (refine.py: an exact search capped at its
length, shortening, other planners' plans). With the option ``improve``,
the refinement goes on until the time limit and reports each shorter plan.
The result's ``lower_bound`` is the best one its members and the
refinement proved.

Shares are of nodes (base.work_left: the node budget, or the time limit at
a fixed number of nodes a second), so the plan is the same on any machine
as long as the time limit, only a cap, does not cut the run short. On
several workers the members run side by side, and a later member's plan
may be refined while the members before it still run (speculate.py).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..geometry import openness
from ..model import Instance
from ..result import Status
from .base import NODES_PER_SECOND, Limits, Result, register, work_left
from .members import (
    VARIANTS, Forked, Run, budgets, cluster_runner, in_turn, member_options, run_member, side_by_side,
)
from .refine import keep_bound, refine
from .shorten import Workers, shorten_nodes
from .speculate import Speculation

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


@dataclass(frozen=True)
class Schedule:
    """One row of :data:`SCHEDULES`: which instances it is for, and its members in the order they run.

    ``members`` are ``(planner or planner:variant, share of the nodes left)``;
    the last one, a complete search, gets the rest. ``evidence`` names the
    section of bench/results/schedule.md with the measurements behind it.
    """

    name: str
    when: str
    members: tuple[tuple[str, float], ...]
    evidence: str


#: auto's schedules, the first whose ``name`` :func:`kind_of` gives an instance is its.
SCHEDULES = (
    Schedule("single", "a target of one tile", (("bfs", 1.0),), "one tile"),
    Schedule("seed", "one fixed seed tile", (("dfp", 0.5), ("ggd", 0.1), ("mmpt", 0.5), ("ggd", 1.0)), "a seed"),
    Schedule("seeds", "more than one fixed seed tile", (("ggd", 1.0),), "a seed"),
    Schedule("small open", f"no seed, under {LARGE_TARGET} tiles, a board {LARGE_BOARD} or more a side and open",
             (("mmp:multi", 0.75), ("mmpt", 0.5), ("mmp:spares", 0.5), ("mmpt:multi", 0.6), ("ggd", 1.0)),
             "small targets"),
    Schedule("small sticky", f"no seed, under {LARGE_TARGET} tiles, every tile sticks to every tile, spare tiles",
             (("mmpt:spares", 0.5), ("mmp:multi", 0.85), ("mmp:spares", 0.5), ("mmpt:multi", 0.6), ("ggd", 1.0)),
             "small targets"),
    Schedule("small", f"no seed, under {LARGE_TARGET} tiles",
             (("mmpt", 0.3), ("mmp:multi", 0.85), ("mmp:spares", 0.5), ("mmpt:multi", 0.6), ("ggd", 1.0)),
             "small targets"),
    Schedule("large", f"no seed, {LARGE_TARGET} tiles or more",
             (("mmpt", 0.18), ("mmp:spares", 0.1), ("mmpt:spares", 0.85), ("mmpt:multi", 0.6), ("ggd", 1.0)),
             "large targets"),
)


def all_sticky(instance: Instance) -> bool:
    """True if every tile bonds with every other on any side: tiles that meet on the way stay together."""
    kinds = {t.glues for t in instance.tiles}
    if len(kinds) != 1:
        return False
    glues = next(iter(kinds))
    return all(instance.glue_rules.sticks(a, b) for a in glues for b in glues)


def kind_of(instance: Instance) -> str:
    """The name of the schedule for ``instance`` (see :data:`SCHEDULES`)."""
    seeds = sum(t.fixed for t in instance.tiles)
    if len(instance.target) == 1:
        return "single"
    if seeds:
        return "seed" if seeds == 1 else "seeds"
    if len(instance.target) >= LARGE_TARGET:
        return "large"
    board = instance.board
    if min(board.width, board.height) >= LARGE_BOARD and openness(board) >= OPEN_BOARD:
        return "small open"
    if all_sticky(instance) and instance.extra_tiles > 0:
        return "small sticky"
    return "small"


def schedule(instance: Instance) -> list[tuple[str, float]]:
    """``(planner, share of the nodes left)`` in the order they run; the last one gets the rest."""
    kind = kind_of(instance)
    return list(next(row for row in SCHEDULES if row.name == kind).members)


__all__ = ["SCHEDULES", "VARIANTS", "Schedule", "auto", "kind_of", "schedule"]


def member(instance: Instance, label: str, limits: Limits, options: dict) -> Result:
    """A run of ``planner`` or ``planner:variant`` for the refinement, unshortened; failed if it cannot take the instance."""
    return run_member(instance, label, limits, {**options, "shorten": False, "improve": False})


def refine_nodes(out: Result, limits: Limits, total: int) -> int | None:
    """Nodes refining ``out`` may take once planning has charged its nodes to ``limits``."""
    # shortening may not turn a fast answer into a slow one: it gets a few
    # times the nodes of planning (at least SHORTEN_MIN or REFINE_MIN)
    floor = SHORTEN_MIN if len(out.moves) >= LONG_PLAN else REFINE_MIN
    return shorten_nodes(limits, total, cap=max(floor, round(SHORTEN_FACTOR * limits.spent)))


def refined_by(out: Result, limits: Limits, total: int) -> tuple:
    """All that refining ``out`` under ``limits`` depends on, but the instance and the options."""
    nodes = refine_nodes(out, limits, total)
    return out.moves, out.lower_bound, nodes if not nodes else limits.sub(nodes).nodes_left(), limits.capped


def polish(instance: Instance, out: Result, limits: Limits, options: dict, label: str, total: int,
           workers: Workers) -> None:
    """Refine the plan of ``out``, member ``label``'s, in place (refine.py) within its share of ``total``."""
    improve = bool(options.get("improve"))
    if not (options.get("shorten", True) or improve):
        return
    budget = refine_nodes(out, limits, total)
    if budget > 0 or improve:  # long plans get no other planner's plans
        refine(instance, out, limits, lambda other, lim: member(instance, other, lim, options), label, budget,
               improve=improve, others=len(out.moves) < LONG_PLAN, workers=workers)
    else:
        out.extra["length_before"] = out.extra["length_after"] = len(out.moves)


@register("auto", "portfolio chosen from the instance (seed, extra tiles, size); shortens its plan", complete=True,
          parallel=True)
def auto(instance: Instance, limits: Limits, options: dict) -> Result:
    plan = schedule(instance)
    labels = [label for label, _ in plan]
    budgeted = limits.nodes_left() is not None
    total = work_left(limits)
    total = NOMINAL if total is None else total
    nodes = budgets(plan, total, budgeted)
    workers = max(1, int(options.get("workers", 1)))
    given = member_options(options)
    ahead: list[Speculation] = []

    def answered(run: Run, ended: list[Run], spent: int) -> None:
        """A plan that counts if the members still running before it fail: refined on the free core."""
        for old in ahead:  # an answer earlier in the schedule: a guess about a later one no longer holds
            old.drop()
        ahead.clear()
        if options.get("shorten", True) and not options.get("improve") and runner.room() > 0:
            out = Result("solved", moves=run.result.moves, lower_bound=run.result.lower_bound)
            keep_bound(out, max((r.result.lower_bound for r in ended if r.result.lower_bound is not None),
                                default=None))
            guess = limits.forked(limits.spent + spent, None)

            def then(res: Result, lim: Limits, procs: Workers) -> None:
                polish(instance, res, lim, options, run.label, total, procs)

            ahead.append(Speculation(then, out, guess, refined_by(out, guess, total), workers))

    try:
        if options.get("dask"):  # the members on a cluster's workers
            with cluster_runner(str(options["dask"]), options.get("dask_security"), workers, limits.max_mb,
                                instance, given) as runner:
                runs, beside = side_by_side(instance, labels, nodes, limits, runner)
        elif workers > 1 and len(plan) > 1:
            runner = Forked(instance, given, limits.max_mb, workers)
            runs, beside = side_by_side(instance, labels, nodes, limits, runner, answered)
        else:
            runs, beside = in_turn(instance, labels, nodes, limits, {**given, "workers": workers}), 0
        return conclude(instance, runs, beside, limits, options, total, ahead)
    finally:
        for spec in ahead:
            spec.drop()


def conclude(instance: Instance, runs: list[Run], beside: int, limits: Limits, options: dict, total: int,
             ahead: list[Speculation]) -> Result:
    """auto's result from its members' runs: the last one's plan refined (by a speculation in
    ``ahead`` whose guess held, or here), its proof that there is none, or why it stopped."""
    workers = max(1, int(options.get("workers", 1)))
    tried = [r.row() for r in runs]
    extra = {"tried": tried, **({"dask": True} if options.get("dask") else {"workers": workers})}
    if beside:
        extra["nodes_beside"] = beside  # work of members stopped or too late: not in nodes
    peak = max((r.result.peak_mb for r in runs), default=0.0)
    bounds = [r.result.lower_bound for r in runs if r.result.lower_bound is not None]
    bound = max(bounds, default=None)  # the best lower bound a member proved
    last = runs[-1] if runs else None
    if last is not None and last.result.status == Status.SOLVED:
        out = Result("solved", moves=last.result.moves, nodes=limits.spent, peak_mb=peak,
                     extra={"used": last.label.partition(":")[0], **extra}, lower_bound=last.result.lower_bound)
        keep_bound(out, bound)
        due = refined_by(out, limits, total)
        spec = next((s for s in ahead if s.holds(due)), None)
        if spec is not None and spec.take(out, limits):
            out.extra["refined_ahead"] = True
        else:
            polish(instance, out, limits, options, last.label, total, 1 if options.get("dask") else workers)
        out.nodes = limits.spent
        return out
    if last is not None and last.result.status in (Status.INFEASIBLE, Status.CANCELLED):
        return Result(last.result.status, nodes=limits.spent, peak_mb=peak, reason=last.result.reason,
                      extra={"used": last.label.partition(":")[0], **extra})
    end = last.result.status if last is not None else Status.TIMEOUT
    status = limits.check(0, peak) or (Status.TIMEOUT if end in (Status.TIMEOUT, Status.FAILED) else end)
    return Result(status, nodes=limits.spent, peak_mb=peak, extra=extra, lower_bound=bound)
