"""Incremental construction (paper, Sec. III-B): ``mmp``, ``mmpt``, ``dfp``.

The target is built one tile at a time along a building order
(tiltcore.building): each step is a best-first search of the compiled
engine whose goal is the next prefix of the order (engine/goals.py), guided
by h_MMP, h_MMPT or h_DFP. When a step fails, the next cell for the same
prefix is tried, then a shorter prefix (so orders sharing a failed prefix
are skipped), then the next tiling. When the tilings run out, or a round
of steps at one node budget has used up its nodes (ROUND_BUILDS), it all
starts over with steps of four times the budget. Without a seed, cells
that fail last are built first on the tiling's next try, and the finished
polyomino finally slides onto X.

Tiles of one kind are interchangeable, so a step adds *any* tile of the
needed kind; its heuristic is the smallest over the candidates. Without a
seed and with tiles to spare, option ``spares`` lets tiles bond aside
while enough single tiles of every kind are left (engine/goals.py,
``spare_value``), instead of pruning every second polyomino.

With option ``workers``, helper processes search the steps a build may
try next while it searches the one it is at (steps_ahead.py): the same
plan and nodes, sooner.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..building import BuildingOrders, drawn_tilings
from ..engine import goals as Gl
from ..engine.grid import reaches_mask
from ..engine.heuristics import PRUNED
from ..engine.kernels import labels_of
from ..engine.search import Search, evaluate_root, make_problem, make_work, new_caches, projected
from ..model import Cell, Instance
from .ahead import Window, may_fork
from .base import NODES_PER_SECOND, Limits, Result, register, work_left
from .shorten import maybe_shorten
from .fitting import StepSearches, fit_build
from .steps_ahead import StepsAhead
from .step_goals import THRESHOLD, no_distance_rows  # noqa: F401 -- THRESHOLD: importable from here too

#: Most cells one step without a seed may grow S at (the likeliest first).
MULTI_MOST = 8
#: Nodes a tiling drawn is charged besides its step searches: drawing it and
#: its building orders is work too, so a planner that finds tiling after
#: tiling and no order to build still comes to the end of its budget.
TILING_COST = 1_000
#: Share of the nodes left that the orders of one tiling may take since it
#: last built more of X, and the least it may take.
TILING_SHARE = 0.4
TILING_MIN = 400_000
#: The work a tiling's share is taken of when there is neither a node budget nor a deadline.
NOMINAL_WORK = 150 * NODES_PER_SECOND
#: Nodes one step search may store before the next cell or order is tried
#: (all of them again with four times as many once a round ends), and
#: the weight on h in its f = g + weight * h. Small steps that give up early
#: beat long ones: measured on p2-like instances without a seed. Which
#: order a tiling ends up on turns on which steps give up, so a budget of
#: 70,000 answers other instances than 50,000 (bench/results/p3_large.md).
STEP_NODES = 50_000
STEP_WEIGHT = 2
#: Without a seed, when every way to add the last this-many cells fails, the
#: tiling's build starts over with those cells added as early as its orders
#: allow. The orders do not see walls without a seed, but S ends held among
#: them: a cell walled in on one side must join before its other sides
#: close (maze_25_160_5_5's last cell, open only from below once S is in
#: place, can be reached while its neighbours are still missing).
LATE_CELLS = 2
#: A round of steps at one budget that has built nothing ends once it has
#: stored as many nodes as this many whole builds of X could at that budget;
#: the next round starts over with four times the budget. A small target on
#: a large board may need bigger steps than thousands of tilings can make up
#: for (the unseen maze_5_120_3_5: 1,607 tilings at 50,000 nodes, 2 at 200,000).
ROUND_BUILDS = 16


class Reorder(Exception):
    """The last cells of a build failed: build again with them first."""


class Escalate(Exception):
    """The round at this step budget has used its nodes: start over with bigger steps."""


class Stop(Exception):
    """A limit (deadline, stop flag, memory) ended the planner."""

    def __init__(self, status: str):
        super().__init__(status)
        self.status = status


@dataclass
class Stats:
    steps: int = 0
    nodes: int = 0
    tilings: int = 0
    capped: int = 0
    stranded: int = 0
    peak_mb: float = 0.0
    extra: dict = field(default_factory=dict)


class Builder(StepSearches):
    """The step searches of incremental construction on one instance.

    ``heuristic`` is ``mmp``, ``mmpt`` or ``dfp``; ``mode`` the search of each
    step (``greedy`` or ``astar``).
    """

    def __init__(
        self, instance: Instance, heuristic: str, mode: str = "astar", step_nodes: int = STEP_NODES,
        max_mb: float = 4096.0, scale: int = STEP_WEIGHT,
    ):
        super().__init__(instance, heuristic, max_mb, scale)
        a = self.a
        self.mode = mode
        self.max_mb = max_mb
        self.step_nodes = step_nodes
        self.P = make_problem(a, alt_stop=False, prune=True)
        self.W = make_work(a)
        self.C = new_caches(a, 8)
        #: One kind of free tile: the target has a single tiling.
        self.one_tiling = len(set(a.kind[a.fixed == 0].tolist())) == 1
        self.memo: dict = {}
        self.stats = Stats()
        self.round_end = 0  # nodes after which a capped step ends the round
        #: Tell a step's states apart by the tiles of the kinds it builds with
        #: alone (engine/search.py, ``projected``; option step_project).
        self.project = True
        #: Without a seed, let one step grow S at any of several cells
        #: (option step_multi; off, each step adds one given cell, as in the paper).
        self.multi = False
        #: With one kind of free tile, let a step grow S by any tiles that keep it part of X (option
        #: step_fit, fitting.py) instead of following building orders.
        self.fit = False
        #: Processes besides this one that search the steps a build may try next (option workers).
        self.helpers = 0
        self.ahead: StepsAhead | None = None
        self.no_rows = no_distance_rows()

    # -- one step ---------------------------------------------------------------------------------
    def root_h(self, state: np.ndarray, goal: Gl.Goal) -> int:
        """The step heuristic at the step's start (PRUNED if the step cannot begin)."""
        done, h, _, term = evaluate_root(state, self.P, goal, self.W, self.C)
        if term:
            return 0
        return int(h)

    def step(self, state: np.ndarray, goal: Gl.Goal, key: tuple, limits: Limits, phase: str) -> tuple[str, str, np.ndarray | None]:
        """Run one step search: ``(status, moves, final state)``; memoised per start and goal."""
        memo_key = (state.tobytes(),) + key
        hit = self._known(memo_key)
        if hit is not None:
            return hit[0], hit[1], hit[2]
        sub = limits.sub(self.step_nodes)
        got = self.ahead.take((memo_key, self.step_nodes), limits) if self.ahead is not None else None
        if got is not None and got.holds(int(sub.max_nodes)):
            sub.charge(got.nodes)
            sub.note_mb(got.mb)
            out = got
        else:
            out = self.search_step(state, goal, sub, phase)
        self.stats.steps += out.searches
        self.stats.nodes += out.nodes
        self.stats.peak_mb = max(self.stats.peak_mb, out.mb)
        parent = limits.check(0, out.mb)
        if parent is not None:
            raise Stop(parent)
        if out.status == "solved":
            result = ("solved", out.moves, out.final)
        elif out.status in ("infeasible", "budget"):
            if out.status == "budget":
                self.stats.capped += 1
                if self.stats.nodes > self.round_end:
                    raise Escalate
            result = (out.status, "", None)
        else:  # timeout, cancelled or memory on the step's own limits
            raise Stop(out.status if out.status != "budget" else "budget")
        self.memo[memo_key] = result + (self.step_nodes,)
        return result

    def search_step(self, state: np.ndarray, goal: Gl.Goal, limits: Limits, phase: str = "") -> Window:
        """One step's search from ``state`` within ``limits``, as an outcome a helper could send."""
        # a search told apart by fewer tiles is no longer complete: having
        # seen all its states proves nothing, so the step is searched again
        # in full
        problems = [projected(self.P, step_kinds(goal)), self.P] if self.project else [self.P]
        nodes, mb = 0, 0.0
        for k, problem in enumerate(problems):
            search = Search(self.a, self.mode, goal=goal, problem=problem, work=self.W, caches=self.C, start=state)
            out = search.run(limits, phase)
            nodes += out.nodes
            mb = max(mb, out.peak_mb)
            if out.status != "infeasible" or problem is self.P:
                break
        final = search.final_state() if out.status == "solved" else None
        return Window(out.status, out.moves, nodes, mb, int(limits.max_nodes), final, k + 1)

    def ask_ahead(self, state: np.ndarray, steps: list[tuple[tuple, Gl.Goal]]) -> None:
        """Hand the steps (key, goal) from ``state`` that the build may try next to the helpers.

        Only while every step search so far kept within its share of the
        memory cap: the searches under way at once stay within the cap.
        """
        if self.ahead is None:
            return
        if (self.helpers + 1) * self.stats.peak_mb > self.max_mb:
            self.ahead.ask([])
            return
        ship = {"dmaps": self.no_rows[0], "dkeys": self.no_rows[1]}  # the helpers keep distance rows of their own
        start = state.tobytes()
        keys = [(start,) + key for key, _ in steps]
        self.ahead.ask([((memo_key, self.step_nodes), state, goal._replace(**ship), self.step_nodes)
                        for memo_key, (_, goal) in zip(keys, steps) if self._known(memo_key) is None])

    def _known(self, memo_key: tuple) -> tuple | None:
        """The memo's outcome of a step where it stands at the current step budget (one that ran out of a
        smaller budget does not), else None."""
        hit = self.memo.get(memo_key)
        if hit is None or (hit[0] == "budget" and hit[3] < self.step_nodes):
            return None
        return hit

    def _helper_search(self, state: np.ndarray, goal: Gl.Goal, limits: Limits) -> Window:
        """A helper's step search: the goal with the helper's own distance rows."""
        return self.search_step(state, goal._replace(dmaps=self.dmaps, dkeys=self.dkeys), limits)

    # -- building orders --------------------------------------------------------------------------
    def orders(self, assignment: dict[Cell, int], limits: Limits, pairs: bool = False) -> BuildingOrders:
        """The building orders of one tiling; ``pairs`` lets two tiles join at once (seed only)."""
        inst = self.instance
        glues = {c: self.a.kind_glues[k] for c, k in assignment.items()}
        seed = inst.seed.cell if inst.seed else None
        walls = (lambda c: not inst.board.is_open(*c)) if seed else None
        return BuildingOrders(glues, inst.glue_rules, seed, walls, limits.past_deadline, pairs=pairs)

    def build(self, assignment: dict[Cell, int], orders: BuildingOrders, limits: Limits) -> str | None:
        """Moves that build X along some building order of one tiling, or None."""
        a = self.a
        cells = [a.cell(*c) for c in orders.cells]
        kinds = self.kinds_of(assignment)
        n = len(cells)
        dead: set[int] = set()  # masks of this tiling from which every way on failed

        # one tiling may not take all the work: others may be easier. Its
        # nodes count from the last time it built more of X than before, so
        # a tiling that keeps growing is not cut short in a small budget.
        # With one kind of free tile there is no other tiling to turn to.
        left = work_left(limits)
        left = NOMINAL_WORK if left is None else left  # neither budget nor deadline
        grace = float("inf") if self.one_tiling else max(TILING_MIN, TILING_SHARE * left)
        until = self.stats.nodes + grace
        deepest = 0
        early: list[int] = []  # cells (indices) that failed last, in the order found: built first

        def rank(group: tuple[int, ...]) -> int:
            return min((early.index(i) for i in group if i in early), default=len(early))

        def extend(mask: int, placed: list[int], state: np.ndarray, moves: str) -> str | None:
            nonlocal until, deepest
            if len(placed) > deepest:
                deepest = len(placed)
                until = self.stats.nodes + grace
            if self.stats.nodes > until:
                self.stats.capped += 1
                return None
            if len(placed) == n:
                if self.seed:
                    return moves
                goal = self.goal(placed, (), kinds, state)
                status, more, _ = self.step(state, goal, (frozenset(placed), None), limits, "slide onto X")
                return moves + more if status == "solved" else None
            dead_key = mask
            if dead_key in dead:
                return None
            options = []
            for group in orders.extensions(mask):
                new = tuple(cells[i] for i in group)
                goal = self.goal(placed, new, kinds, state)
                h = self.root_h(state, goal)
                if h != PRUNED:
                    options.append((len(group), h, group, new, goal))
            options.sort(key=lambda o: (rank(o[2]),) + o[:3])
            if self.multi and options and rank(options[0][2]) < len(early):
                options = [o for o in options if rank(o[2]) < len(early)]  # a step for the early cells alone
            if not self.seed and self.multi and len(options) > 1:
                done = grow_any(mask, placed, state, moves, options)
                if done is not None:
                    return done
                reorder(mask)
                dead.add(dead_key)
                return None
            on = frozenset((c, kinds[c]) for c in placed)
            keys = [(on, o[3], tuple(kinds[c] for c in o[3])) for o in options]
            for k, (_, _, group, new, goal) in enumerate(options):
                key = keys[k]
                if self.ahead is not None:
                    self.ask_ahead(state, [(keys[j], options[j][4]) for j in range(k + 1, len(options))])
                phase = f"tile {len(placed) + len(new)}/{n}"
                status, more, after = self.step(state, goal, key, limits, phase)
                if status != "solved":
                    continue
                grown = mask | orders.bits(group)
                if self.seed and self._stranded(after, [cells[i] for i in range(n) if not grown >> i & 1], kinds):
                    self.stats.stranded += 1
                    continue
                done = extend(mask | orders.bits(group), placed + list(new), after, moves + more)
                if done is not None:
                    return done
            # Every way on from these tiles failed. Another order of the same
            # tiles would stand in another configuration, but usually fails
            # alike: skip it (otherwise the orders of a prefix explode).
            reorder(mask)
            dead.add(dead_key)
            return None

        def reorder(mask: int) -> None:
            """Start over with the missing cells first if they are the last few and new."""
            if self.seed or n - mask.bit_count() > LATE_CELLS:
                return
            missing = [i for i in range(n) if not mask >> i & 1 and i not in early]
            if missing:
                early.extend(missing)
                raise Reorder

        def grow_any(mask: int, placed: list[int], state: np.ndarray, moves: str, options: list) -> str | None:
            """One step that may add any of the options' cells (no seed): S grows
            wherever a fitting tile reaches it first; if the order fails on from
            there, the same step again without that cell."""
            left = [o for o in options if len(o[2]) == 1][:MULTI_MOST]
            while left:
                goal = self.multi_goal(placed, [o[3] for o in left], [o[4] for o in left])
                key = (frozenset((c, kinds[c]) for c in placed), frozenset(o[3] for o in left),
                       tuple(kinds[o[3][0]] for o in left))
                phase = f"tile {len(placed) + 1}/{n}"
                status, more, after = self.step(state, goal, key, limits, phase)
                if status != "solved":
                    return None
                k = self._grown_at(after, len(placed) + 1, goal)
                if k < 0:  # cannot happen: the step ends only on one of them
                    return None
                _, _, group, new, _ = left.pop(k)
                done = extend(mask | orders.bits(group), placed + list(new), after, moves + more)
                if done is not None:
                    return done
            return None

        start = a.initial_state()
        while True:
            try:
                for s in self._ranked_starts(orders, cells, kinds, start):
                    done = extend(1 << s, [cells[s]], start, "")
                    if done is not None:
                        return done
                return None
            except Reorder:
                dead.clear()
                until = self.stats.nodes + grace

    def _grown_at(self, state: np.ndarray, size: int, goal: Gl.Goal) -> int:
        """Which alternative of a multi-cell goal the polyomino of ``size`` tiles in ``state`` is (-1: none)."""
        a, sc = self.a, self.scratch
        labels_of(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, sc.occ, sc.labels, sc.stack)
        labels = sc.labels[: a.n]
        values, counts = np.unique(labels, return_counts=True)
        big = values[counts == size]
        if len(big) != 1:
            return -1
        members = np.nonzero(labels == big[0])[0]
        order = np.argsort(state[members], kind="stable")
        cells = state[members][order].astype(np.int64)
        rel = cells - cells[0]
        kinds = a.kind[members][order].astype(np.int64)
        for j in range(goal.n_alt):
            if np.array_equal(rel, goal.alt_rel[j]) and np.array_equal(kinds, goal.alt_kinds[j]):
                return j
        return -1

    def _stranded(self, state: np.ndarray, left: list[int], kinds: dict[int, int]) -> bool:
        """True if some cell still to build has no free tile of its kind that can get there.

        With a seed, the seed's polyomino and the cells where it would catch
        a tile only grow, and walls stay: a tile cut off from its cell now
        stays cut off, so the order cannot be finished from ``state``.
        """
        a, sc = self.a, self.scratch
        labels_of(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, sc.occ, sc.labels, sc.stack)
        labels = sc.labels.copy()
        free = labels[: a.n] != labels[0]
        one = np.zeros(1, np.int64)  # a one-cell shape: the search stops at the first free tile it meets
        seen = np.zeros(a.blocked.shape[0], np.uint8)
        queue = np.empty(a.blocked.shape[0], np.int64)
        for c in left:
            lo, hi = self.groups.get(kinds[c], (0, 0))
            blocked = a.blocked.copy()
            Gl.catching_cells(state, labels, labels[0], a.kind, kinds[c], a.stick, a.offs, a.blocked, c, blocked)
            tiles = np.zeros(blocked.shape[0], np.uint8)
            tiles[state[lo:hi][free[lo:hi]]] = True
            if blocked[c] or not reaches_mask(one, 1, c, blocked, tiles, a.offs, seen, queue)[0]:
                return True
        return False

    def _ranked_starts(self, orders: BuildingOrders, cells: list[int], kinds: dict[int, int], state: np.ndarray) -> list[int]:
        """The cells a building order may start with, the easiest first pair first.

        Without a seed the first step pairs two free tiles anywhere on the
        board; the start whose best first pair has the smallest step
        heuristic goes first (starts with no feasible pair go last).
        """
        starts = orders.starts()
        if self.seed or len(starts) < 2:
            return starts
        best = {}
        for s in starts:
            hs = [1 << 62]
            for group in orders.extensions(1 << s):
                goal = self.goal([cells[s]], tuple(cells[i] for i in group), kinds, state)
                h = self.root_h(state, goal)
                if h != PRUNED:
                    hs.append(h)
            best[s] = min(hs)
        return sorted(starts, key=lambda s: (best[s], s))

    def solve(self, limits: Limits) -> Result:
        """Try tilings and their building orders until one is realised (or limits end it)."""
        a, inst = self.a, self.instance
        counts = [0] * len(a.kind_glues)
        for k in a.kind:
            counts[int(k)] += 1
        fixed = {inst.seed.cell: int(a.kind[0])} if self.seed else None
        kinds = [g for g in a.kind_glues]
        if self.helpers and may_fork():
            self.ahead = StepsAhead(self._helper_search, self.helpers, limits)
        try:
            while True:
                self.round_end = self.stats.nodes + ROUND_BUILDS * self.step_nodes * len(inst.target)
                try:
                    if self.fit:
                        found_any = fit_build(self, limits)
                    else:
                        found_any = self._tilings(inst, kinds, counts, fixed, limits)
                except Escalate:
                    self.stats.capped = 0
                    self.step_nodes *= 4
                    continue
                if isinstance(found_any, str):
                    return self._result("solved", found_any)
                if not found_any:
                    why = "by tiles that can reach their cells " if self.seed else ""
                    return self._result("infeasible", reason=f"no tiling of the target {why}bonds")
                if not self.stats.capped:
                    return self._result("failed", reason="no building order could be realised on this board")
                # some step ran out of nodes: try everything again with more
                self.stats.capped = 0
                self.step_nodes *= 4
        except Stop as e:
            return self._result(e.status)
        except TimeoutError:
            return self._result(limits.check(0, self.stats.peak_mb) or "timeout")
        finally:
            if self.ahead is not None:
                self.ahead.close()
                self.ahead = None

    def _tilings(self, inst: Instance, kinds: list, counts: list[int], fixed: dict | None, limits: Limits) -> str | bool:
        """Build along the tilings' orders: the moves, or whether any tiling existed.

        Orders of single tiles come first. With a seed, tilings that only have
        orders in which two tiles join at once wait in a queue that gets a
        third of the nodes, so neither kind starves the other.
        """
        found_any = False
        queue: deque = deque()
        spent = [0, 0]
        source = iter(drawn_tilings(inst.target, kinds, counts, inst.glue_rules, fixed, self.preference(), limits.past_deadline))
        exhausted = False
        while not (exhausted and not queue):
            before = self.stats.nodes
            if queue and (exhausted or 2 * spent[1] < spent[0]):
                waiting = queue.popleft()
                moves = self.build(waiting, self.orders(waiting, limits, pairs=True), limits)
                which = 1
            else:
                which = 0
                assignment = next(source, None)
                if assignment is None:
                    exhausted = True
                    continue
                found_any = True
                self.stats.tilings += 1
                limits.charge(TILING_COST)
                orders = self.orders(assignment, limits)
                moves = None
                if orders.starts():
                    moves = self.build(assignment, orders, limits)
                elif self.seed:
                    queue.append(assignment)
            # a build counts one node at least: tilings that start no search still take turns
            spent[which] += self.stats.nodes - before + 1
            if moves is not None:
                return moves
            status = limits.check(0, self.stats.peak_mb)
            if status is not None:
                raise Stop(status)
        return found_any

    def _result(self, status: str, moves: str = "", reason: str | None = None) -> Result:
        s = self.stats
        extra = {"steps": s.steps, "tilings": s.tilings, "step_nodes": self.step_nodes}
        if self.ahead is not None:
            extra["steps_ahead"] = self.ahead.taken  # steps searched ahead, by a helper or while waiting for one
        return Result(status, moves=moves, nodes=s.nodes, peak_mb=s.peak_mb, reason=reason, extra=extra)


def step_kinds(goal: Gl.Goal) -> np.ndarray:
    """The kinds of the tiles a step goal builds with: S's and those it may add."""
    parts = [goal.sub_kinds, goal.next_kinds, goal.alt_kinds[: goal.n_alt].reshape(-1)]
    return np.unique(np.concatenate([np.asarray(p, np.int64) for p in parts]))


def run_incremental(instance: Instance, limits: Limits, options: dict, heuristic: str) -> Result:
    """One incremental planner as a planner result; single-cell targets go to a plain search."""
    if len(instance.target) == 1:
        from .simultaneous import run_search

        result = run_search(instance, limits, "greedy", options)
        maybe_shorten(instance, result, limits, options)
        return result
    builder = Builder(
        instance, heuristic, mode=str(options.get("step_search", "astar")),
        step_nodes=int(options.get("step_nodes", STEP_NODES)), max_mb=limits.max_mb,
        scale=int(options.get("step_weight", STEP_WEIGHT)),
    )
    builder.multi = bool(options.get("step_multi", False))
    builder.fit = bool(options.get("step_fit", False)) and builder.fit_kind() is not None and not builder.seed
    builder.project = bool(options.get("step_project", True))
    builder.helpers = max(0, int(options.get("workers", 1)) - 1)
    spare_tiles = builder.a.n > len(builder.a.target_cells)
    builder.spares = bool(options.get("spares", False) and not builder.seed and spare_tiles)
    result = builder.solve(limits)
    maybe_shorten(instance, result, limits, options)
    return result


@register("mmp", "incremental construction, one best-first search per tile on h_MMP", parallel=True)
def mmp(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_incremental(instance, limits, options, "mmp")


@register("mmpt", "incremental construction on h_MMPT (h_MMP near the target area, threshold 4)", parallel=True)
def mmpt(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_incremental(instance, limits, options, "mmpt")


@register("dfp", "incremental construction on a fixed seed, distance to each tile's fixed place", needs_seed=True,
          parallel=True)
def dfp(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_incremental(instance, limits, options, "dfp")
