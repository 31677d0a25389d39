"""Plan shortening: shorter step sequences through the same configurations.

A plan passes through configurations c_0 .. c_L. Three rewrites keep its
end and only ever shorten it:

1. cut at the first configuration that is assembled, and cut every loop
   (a configuration met twice; a step that moves nothing is the shortest
   loop);
2. for windows c_i .. c_j, an A* search for c_j itself (goal EXACT of the
   engine, guided by the Hausdorff bound, which never overestimates) that
   only accepts plans shorter than j - i; single-polyomino slides, detours
   and oscillations become shortest paths;
3. from configurations near the end, an A* search on h_GD for *any*
   assembled configuration, again only if shorter than what is left;
4. (:meth:`Shortener.from_start`) the same A* search from the start,
   capped at the plan's length: h_GD is consistent, so what it finds is a shortest plan, and
   running out of nodes under the cap proves the plan itself shortest.
   Weighted, it finds a plan near the shortest far sooner, and proves nothing.
   What it proves either way is kept as a lower bound (bounds.py).

Every rewrite is replayed by the caller's verification; this module never
returns a plan that does not end assembled when the input did.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Callable, Union

import numpy as np

from ..engine import goals as Gl
from ..engine.arrays import Arrays, compile_instance
from ..engine.kernels import replay_states
from ..engine.search import Search, make_problem, make_work, new_caches
from ..model import DIRECTIONS, Instance
from ..sim import verify
from .ahead import Ahead, helpers_for
from .base import Limits, work_left
from .bounds import h_gd, search_bound

if TYPE_CHECKING:
    from .base import Result

#: Processes a pass may use: a number, or a function asked when each pass starts.
Workers = Union[int, Callable[[], int]]
#: Window lengths tried, in this order.
WINDOWS = (8, 16, 32, 64, 128)
#: Nodes one window search may store.
WINDOW_NODES = 20_000


class Shortener:
    """Rewrites plans of one instance (see module docstring)."""

    def __init__(self, instance: Instance, a: Arrays | None = None, window_nodes: int = WINDOW_NODES,
                 workers: Workers = 1):
        self.a = a or compile_instance(instance)
        a = self.a
        self.window_nodes = window_nodes
        #: Processes a pass of window searches may use (ahead.py): the same plan with any number.
        #: A function gives the number when each pass starts (fewer while other work runs beside).
        self.workers = workers
        self.P = make_problem(a, alt_stop=False, prune=True)
        self.W = make_work(a)
        self.C = new_caches(a, 12)
        self.goal = Gl.config_goal(Gl.EXACT, a.n, a.cells, len(a.kind_glues), a.dtype)
        self.exact = Search(a, "astar", problem=self.P, work=self.W, caches=self.C, goal=self.goal, cap=1024)
        self.gd_problem = make_problem(a, alt_stop=True, prune=True)
        self.finish: Search | None = None
        self.scratch = a.scratch()
        self.searches = 0
        #: Window searches whose outcome came from the helpers (ahead.py).
        self.helped = 0
        #: The best lower bound on the plan length proved so far (None: none).
        self.lower_bound: int | None = None
        #: How the last exact search ended ("" before the first).
        self.exact_status = ""

    def raise_bound(self, bound: int | None) -> None:
        """Keep ``bound`` if it is better than the lower bound known."""
        if bound is not None and (self.lower_bound is None or bound > self.lower_bound):
            self.lower_bound = bound

    def start_bound(self) -> int | None:
        """h_GD of the start (admissible), kept as a lower bound."""
        h = h_gd(self.gd_problem, self.W, self.C, self.states("")[0][0])
        self.raise_bound(h)
        return h

    # -- configurations along a plan ----------------------------------------------------------
    def states(self, moves: str) -> tuple[np.ndarray, int]:
        """Canonical configurations c_0..c_L of a plan and the first assembled index (-1: none)."""
        a, s = self.a, self.scratch
        idx = np.array([DIRECTIONS.index(m) for m in moves], np.int64)
        out = np.zeros((len(moves) + 1, a.n), a.dtype)
        first = replay_states(
            a.initial_state(), idx, a.kind, a.fixed, a.has_seed, a.stick, a.blocked, a.offs, a.group_start,
            a.target_mask, len(a.target_cells), s.occ, s.labels, s.blocked_poly, s.stack, s.poly_start, s.poly_tiles,
            s.sizes, out,
        )
        return out, int(first)

    def cut_loops(self, moves: str) -> str:
        """Drop everything after the first assembled configuration and every loop."""
        states, first = self.states(moves)
        if first >= 0:
            states = states[: first + 1]
            moves = moves[:first]
        last = {}
        for k in range(len(states)):
            last[states[k].tobytes()] = k
        out = []
        k = 0
        while k < len(moves):
            j = last[states[k].tobytes()]
            if j > k:
                k = j
                continue
            out.append(moves[k])
            k += 1
        return "".join(out)

    # -- searches -----------------------------------------------------------------------------
    def between(self, start: np.ndarray, end: np.ndarray, shorter_than: int, limits: Limits) -> str | None:
        """The fewest steps from ``start`` to exactly ``end`` if fewer than ``shorter_than``."""
        out = self._exact_search(start, end, shorter_than, limits.sub(self.window_nodes))
        return self._accept(out.status, out.moves, shorter_than)

    def _exact_search(self, start: np.ndarray, end: np.ndarray, shorter_than: int, limits: Limits):
        """The engine's outcome of the search from ``start`` for exactly ``end`` (see :meth:`between`)."""
        Gl.load_config(self.goal, end, self.a, self.scratch, self.W.queue, reach=shorter_than)
        self.exact.reset(start, self.goal._replace(fcap=shorter_than))
        self.searches += 1
        return self.exact.run(limits)

    @staticmethod
    def _accept(status: str, moves: str, shorter_than: int) -> str | None:
        return moves if status == "solved" and len(moves) < shorter_than else None

    def to_target(self, start: np.ndarray, shorter_than: int, limits: Limits) -> str | None:
        """The fewest steps from ``start`` to X assembled if fewer than ``shorter_than`` (A* on h_GD)."""
        if self.finish is None:
            self.finish = Search(self.a, "astar", problem=self.gd_problem, work=self.W, caches=self.C, cap=1024)
        # a Goal (not a GoalGD) in GD mode: h_GD, with the length cap of A*
        goal = Gl.Goal(*Gl.empty_goal(Gl.GD, self.a.dtype))._replace(fcap=shorter_than)
        return self._run(self.finish, start, goal, limits)

    def _run(self, search: Search, start: np.ndarray, goal: Gl.Goal, limits: Limits) -> str | None:
        search.reset(start, goal)
        out = search.run(limits.sub(self.window_nodes))
        self.searches += 1
        return self._accept(out.status, out.moves, goal.fcap)

    def from_start(self, moves: str, limits: Limits, weight: float = 1.0) -> str:
        """A shortest plan if A* on h_GD from the start finds one shorter than ``moves``, else ``moves``.

        Whatever the search proves raises :attr:`lower_bound`: the length it
        found, the cap when it ran out of nodes under it (``moves`` is
        shortest), or its smallest open f when a limit stopped it. With a
        ``weight`` above 1 it is weighted A*: a shorter plan, not always the
        shortest, found sooner, and no bound.
        """
        if self.lower_bound is not None and self.lower_bound >= len(moves):
            return moves
        search = Search(self.a, "astar", problem=self.gd_problem, work=self.W, caches=self.C, cap=1 << 14,
                        weight=weight)
        goal = Gl.Goal(*Gl.empty_goal(Gl.GD, self.a.dtype))._replace(fcap=len(moves))
        search.reset(self.states("")[0][0], goal)
        out = search.run(limits)
        self.searches += 1
        self.exact_status = out.status
        self.raise_bound(search_bound(search, out))
        if out.status == "solved" and len(out.moves) < len(moves):
            return out.moves
        return moves

    # -- the passes -----------------------------------------------------------------------------
    def windows(self, moves: str, w: int, limits: Limits) -> str:
        """One pass of window searches of length ``w`` over the plan (helped ahead with more workers)."""
        states, _ = self.states(moves)
        L = len(moves)
        step = max(1, w // 2)
        spans = [(i, min(i + w, L)) for i in range(0, L, step) if min(i + w, L) - i >= 2]
        helpers = helpers_for(self.workers() if callable(self.workers) else self.workers, len(spans))
        ahead = None
        if helpers:
            def search(i: int, j: int, lim: Limits) -> tuple[str, str, int, float]:
                out = self._exact_search(states[i], states[j], j - i, lim)
                return out.status, out.moves, out.nodes, out.peak_mb

            ahead = Ahead(search, spans, helpers, self.window_nodes, limits)
        try:
            return self._walk(moves, states, w, limits, ahead)
        finally:
            if ahead is not None:
                ahead.close()

    def _walk(self, moves: str, states: np.ndarray, w: int, limits: Limits, ahead: Ahead | None) -> str:
        out = []
        i = 0
        L = len(moves)
        while i < L:
            if limits.check() is not None:
                return "".join(out) + moves[i:]
            j = min(i + w, L)
            if j - i < 2:
                out.append(moves[i:j])
                i = j
                continue
            better = self._window(states, i, j, limits, ahead)
            if better is not None:
                out.append(better)
                i = j
            else:
                step = max(1, w // 2)
                out.append(moves[i : i + step])
                i += step
        return "".join(out)

    def _window(self, states: np.ndarray, i: int, j: int, limits: Limits, ahead: Ahead | None) -> str | None:
        """:meth:`between` configurations ``i`` and ``j`` of the plan, from the helpers' outcome if it holds."""
        got = ahead.take(i) if ahead is not None else None
        if got is not None:
            sub = limits.sub(self.window_nodes)
            if got.holds(int(sub.max_nodes)):
                sub.charge(got.nodes)
                sub.note_mb(got.mb)
                self.searches += 1
                self.helped += 1
                return self._accept(got.status, got.moves, j - i)
        return self.between(states[i], states[j], j - i, limits)

    def tail(self, moves: str, limits: Limits) -> str:
        """Replace the end of the plan by a shortest finish from a configuration before it."""
        states, _ = self.states(moves)
        L = len(moves)
        best = moves
        for back in (8, 16, 32, 64, 128, 256):
            if back > L or limits.check() is not None:
                break
            i = L - back
            finish = self.to_target(states[i], back, limits)
            if finish is not None:
                best = moves[:i] + finish
        return best

    def shorten(self, moves: str, limits: Limits) -> str:
        """A plan no longer than ``moves`` reaching X (rewrites 1-3 of the module docstring)."""
        moves = self.cut_loops(moves)
        for w in WINDOWS:
            if limits.check() is not None or w > 2 * len(moves):
                break
            moves = self.cut_loops(self.windows(moves, w, limits))
        if limits.check() is None:
            moves = self.tail(moves, limits)
        return moves

    def optimal(self, moves: str) -> bool:
        """True once ``moves`` is proved a shortest plan."""
        return self.lower_bound is not None and self.lower_bound >= len(moves)


def shorten(instance: Instance, moves: str, limits: Limits) -> str:
    """A plan for ``instance`` no longer than ``moves`` (which must assemble X), within ``limits``."""
    return Shortener(instance).shorten(moves, limits)


def maybe_shorten(
    instance: Instance, result: "Result", limits: Limits, options: dict, default: bool = False, share: float = 0.25,
    cap: int | None = None,
) -> None:
    """Shorten a solved result in place when ``options["shorten"]`` (else ``default``) asks for it.

    Takes at most ``share`` of the run's work (base.work_left at its start;
    everything left when it has neither a node budget nor a deadline) and at
    most ``cap`` nodes, and records ``length_before`` and ``length_after``
    in ``result.extra``. A rewrite that would not verify is dropped (it
    never should).
    """
    want = options.get("shorten")
    if want is None:
        want = default
    if not want or result.status != "solved" or not result.moves:
        return
    whole = work_left(limits)
    budget = shorten_nodes(limits, None if whole is None else whole + limits.spent, share, cap)
    before = len(result.moves)
    result.extra["length_before"] = before
    result.extra["length_after"] = before
    if budget is not None and budget <= 0:
        return
    t0 = time.perf_counter()  # report
    moves = shorten(instance, result.moves, limits.sub(budget))
    if len(moves) < before and verify(instance, moves):
        result.moves = moves
        result.extra["length_after"] = len(moves)
    result.extra["shorten_seconds"] = round(time.perf_counter() - t0, 3)  # report


#: The fewest nodes a shortening is given when the work is sized at all.
SHORTEN_FLOOR = 200_000


def shorten_nodes(limits: Limits, total: int | None, share: float = 0.25, cap: int | None = None) -> int | None:
    """Nodes shortening may take: ``share`` of the run's ``total`` work (at least SHORTEN_FLOOR,
    never more than is left), at most ``cap``; None (no cap but the deadline) without either."""
    if total is None:
        return cap
    budget = min(total - limits.spent, max(SHORTEN_FLOOR, round(share * total)))
    return max(0, budget if cap is None else min(budget, cap))
