"""Making ``auto``'s plan shorter: shortening to a fixed point, exact searches, other planners' plans.

One plan's shortening (shorten.py) stops where its windows stop finding
shortcuts, and plans of one planner share its habits: incremental
construction brings tiles one at a time where a shortest plan moves them
together. So, in this order, while time allows and the plan is not proved
shortest:

1. a short plan gets an exact search from the start, capped at its length
   (A* on the consistent h_GD): on small instances it finds a shortest plan
   or proves the one at hand shortest within a fraction of a second;
2. where it does not, weighted A* from the start (f = g + w * h, first a
   large w, then a smaller one under the first one's length) finds a plan
   near the shortest in a fraction of the time A* needs to prove one;
3. the shortening passes are repeated while they find something;
4. cheap planners of another kind plan again (greedy search, the other
   incremental variants, RRT), each plan is shortened in turn, and the
   shortest of all is kept.

That is what ``auto`` does within the nodes it gives refinement
(portfolio.py). With ``improve`` it goes on until its limits end: the
window searches get more nodes whenever a round finds nothing, and exact
searches of twice the nodes of the one before (the last one all that is
left) follow each round; every shorter plan is sent as a progress report
of phase ``improve`` with its ``length``.
"""

from __future__ import annotations

import time
from typing import Callable

from ..model import Instance
from ..sim import verify
from .base import Limits, Result
from .shorten import Shortener, Workers

#: Plans longer than this get no exact search from the start: on the
#: instances where plans are that long, A* on h_GD does not finish in time.
EXACT_MAX = 300
#: Nodes of the first exact search; an improving run doubles them each round.
EXACT_FIRST = 1_000_000
#: Weights on h of the weighted A* searches from the start that follow the
#: first exact one, and the nodes each may store: each finds a plan near
#: the shortest long before A* would, and caps the next search lower.
WEIGHTS = (3.0, 1.5)
WEIGHTED_NODES = 1_000_000
#: Planners (as the schedule names them) whose plans are shortened besides
#: the first one (of at most EXACT_MAX steps), in this order, and the
#: nodes each may take. On p1, greedy search's plans shorten best most
#: often, the incremental variants' cost least to shorten, RRT's most.
ALTERNATIVES = ("ggd", "mmpt:multi", "mmp", "rrt")
ALTERNATIVE_NODES = 200_000
#: An improving run multiplies the window searches' node budget by this
#: whenever a round finds nothing, up to WINDOW_NODES_MAX.
WIDEN = 4
WINDOW_NODES_MAX = 1_280_000

#: Runs a planner (``name`` or ``name:variant``) on the instance within the limits.
RunFn = Callable[[str, Limits], Result]


class Refiner:
    """Keeps the shortest plan of one solved result and what has been proved about it."""

    def __init__(self, instance: Instance, result: Result, limits: Limits, report: bool = False,
                 workers: Workers = 1):
        self.instance = instance
        self.result = result
        self.limits = limits
        self.report = report
        self.sh = Shortener(instance, workers=workers)
        self.sh.start_bound()
        self.sh.raise_bound(result.lower_bound)
        self.found = 0
        result.extra["length_before"] = len(result.moves)
        if report:
            self._send()

    # -- the plan kept --------------------------------------------------------------------------
    @property
    def length(self) -> int:
        return len(self.result.moves)

    def done(self, limits: Limits) -> bool:
        """True when the limits are used up or the plan is proved shortest."""
        return limits.check() is not None or self.sh.optimal(self.result.moves)

    def offer(self, moves: str) -> bool:
        """Keep ``moves`` if it is shorter and replays to the target; True if kept."""
        if len(moves) >= self.length or not verify(self.instance, moves):
            return False
        self.result.moves = moves
        self.found += 1
        if self.report:
            self._send()
        return True

    def _send(self) -> None:
        self.limits.report(self.sh.searches, 0, None, phase="improve", force=True, length=self.length)

    # -- the steps --------------------------------------------------------------------------------
    def polish(self, moves: str, limits: Limits) -> str:
        """``moves`` shortened again and again while the passes find something."""
        while limits.check() is None:
            shorter = self.sh.shorten(moves, limits)
            if len(shorter) >= len(moves):
                break
            moves = shorter
        return moves

    def exact(self, nodes: int | None, limits: Limits) -> None:
        """An exact search from the start of ``nodes`` nodes (all there are: None) if the plan is short enough."""
        if self.length <= EXACT_MAX and not self.done(limits):
            self.offer(self.sh.from_start(self.result.moves, limits.sub(nodes)))

    def weighted(self, limits: Limits) -> None:
        """The weighted A* searches from the start (WEIGHTS) if the plan is short enough."""
        for w in WEIGHTS:
            if self.length > EXACT_MAX or self.done(limits):
                return
            self.offer(self.sh.from_start(self.result.moves, limits.sub(WEIGHTED_NODES), weight=w))

    def alternatives(self, run: RunFn, skip: str, limits: Limits) -> None:
        """Plans of the ALTERNATIVES (but ``skip``), each shortened, the shortest kept."""
        for name in ALTERNATIVES:
            if name == skip or self.length > EXACT_MAX or self.done(limits):
                continue
            other = run(name, limits.sub(ALTERNATIVE_NODES))
            if other.status == "solved" and other.moves and verify(self.instance, other.moves):
                self.sh.raise_bound(other.lower_bound)
                self.offer(self.polish(other.moves, limits))

    def finish(self, t0: float) -> None:
        """Record the lower bound and the figures of the refinement in the result."""
        keep_bound(self.result, self.sh.lower_bound)
        self.result.extra["length_after"] = self.length
        self.result.extra["shorten_seconds"] = round(time.perf_counter() - t0, 3)  # report
        if self.report:
            self.result.extra["improvements"] = self.found


def refine(
    instance: Instance, result: Result, limits: Limits, run: RunFn, used: str, budget: int | None,
    improve: bool = False, others: bool = True, workers: Workers = 1,
) -> None:
    """Shorten a solved ``result`` in place (module docstring, steps 1-4) within ``budget`` nodes (None: no cap).

    ``run`` plans with another planner, ``used`` names the one that made the
    plan; ``others`` False leaves out step 4. With ``improve``, the steps go
    on until ``limits`` ends (``budget`` is then ignored) and every shorter
    plan is reported. ``workers`` processes share the window searches
    (ahead.py), which changes when the plan comes, never which. Sets
    ``lower_bound`` and records ``length_before``, ``length_after``,
    ``shorten_seconds`` (and with ``improve`` ``improvements``) in
    ``result.extra``.
    """
    if result.status != "solved" or not result.moves:
        return
    t0 = time.perf_counter()  # report
    ref = Refiner(instance, result, limits, report=improve, workers=workers)
    sub = limits.sub(None if improve else budget)
    ref.exact(EXACT_FIRST, sub)
    ref.weighted(sub)
    ref.offer(ref.polish(result.moves, sub))
    if others:
        ref.alternatives(run, used, sub)
    nodes = EXACT_FIRST
    stuck = False  # the widest windows found nothing: only exact searches are left
    while improve and not ref.done(sub):
        if stuck and ref.length > EXACT_MAX:
            break  # nothing left to try
        if not stuck:
            before = ref.length
            ref.offer(ref.polish(result.moves, sub))
            if ref.length == before:
                stuck = ref.sh.window_nodes >= WINDOW_NODES_MAX
                ref.sh.window_nodes = min(WIDEN * ref.sh.window_nodes, WINDOW_NODES_MAX)
        nodes = None if nodes is None else 2 * nodes
        left = sub.nodes_left()
        if nodes is not None and left is not None and 2 * nodes > left:
            nodes = None  # the next one would not fit: this one takes all
        ref.exact(nodes, sub)
        if ref.sh.exact_status == "budget":
            break  # out of memory: a longer search would get no further
    ref.finish(t0)


def keep_bound(result: Result, bound: int | None) -> None:
    """Raise ``result.lower_bound`` to ``bound`` (a proved lower bound, never above a plan)."""
    if bound is None:
        return
    if result.moves:
        bound = min(bound, len(result.moves))
    if result.lower_bound is None or bound > result.lower_bound:
        result.lower_bound = bound
