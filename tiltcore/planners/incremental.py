"""Incremental construction (paper, Sec. III-B): ``mmp``, ``mmpt``, ``dfp``.

The target is built one tile at a time along a building order
(tiltcore.building): each step is a best-first search of the compiled
engine whose goal is the next prefix of the order (engine/goals.py), guided
by h_MMP, h_MMPT or h_DFP. When a step fails, the next cell for the same
prefix is tried, then a shorter prefix (so orders sharing a failed prefix
are skipped), then the next tiling. Without a seed, the finished polyomino
finally slides onto X.

Tiles of one kind are interchangeable, so a step adds *any* tile of the
needed kind; its heuristic is the smallest over the candidates.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..building import BuildingOrders, tilings
from ..engine import goals as Gl
from ..engine.arrays import Arrays, compile_instance
from ..engine.grid import bfs_distance, translation_distance
from ..engine.heuristics import PRUNED
from ..engine.kernels import labels_of
from ..engine.search import Search, evaluate_root, make_problem, make_work, new_caches
from ..model import Cell, Instance
from .base import Limits, PlannerError, Result, register
from .shorten import maybe_shorten

#: MMPT's threshold distance to the target area (paper, Sec. IV-C).
THRESHOLD = 4
#: Memory the pairwise-distance rows of MMP/MMPT may take.
DISTANCE_MB = 64.0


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
    peak_mb: float = 0.0
    extra: dict = field(default_factory=dict)


class Builder:
    """The step searches of incremental construction on one instance.

    ``heuristic`` is ``mmp``, ``mmpt`` or ``dfp``; ``mode`` the search of each
    step (``greedy`` or ``astar``).
    """

    def __init__(self, instance: Instance, heuristic: str, mode: str = "astar", step_nodes: int = 200_000):
        self.instance = instance
        self.a: Arrays = compile_instance(instance)
        a = self.a
        if int(a.fixed.sum()) > 1:
            raise PlannerError("incremental planners take at most one fixed seed tile")
        self.hmode = {"mmp": Gl.MMP, "mmpt": Gl.MMPT, "dfp": Gl.DFP}[heuristic]
        self.mode = mode
        self.step_nodes = step_nodes
        self.P = make_problem(a, alt_stop=False, prune=True)
        self.W = make_work(a)
        self.C = new_caches(8)
        self.seed = a.has_seed
        gs = a.group_start
        self.groups = {int(a.kind[gs[g]]): (int(gs[g]), int(gs[g + 1])) for g in range(len(gs) - 1)}
        xs = np.sort(a.target_cells)
        self.x_rel = (xs - xs[0]).astype(np.int64)
        self.x_anchor = int(xs[0])
        self._area()
        self._distance_rows()
        self.scratch = a.scratch()
        self.memo: dict = {}
        self.stats = Stats()

    # -- per-instance tables -----------------------------------------------------------------
    def _area(self) -> None:
        """Target area A: every open cell the final polyomino can cover (MMPT, Sec. III-B.2)."""
        a = self.a
        reach = translation_distance(self.x_rel, len(self.x_rel), self.x_anchor, a.blocked, a.offs)
        mask = np.zeros(a.cells, np.uint8)
        for anchor in np.nonzero(reach >= 0)[0]:
            mask[anchor + self.x_rel] = 1
        cells = np.nonzero(mask)[0]
        self.area_size = len(cells)
        dist = bfs_distance(a.blocked, cells.astype(np.int64), a.offs)
        self.d_area = Gl.distance_with_walls(dist, a.blocked, a.offs)

    def _distance_rows(self) -> None:
        """The cache of distance maps from destinations (MMP needs d(t, x) for every x it meets)."""
        a = self.a
        if self.hmode == Gl.DFP:
            self.dmaps, self.dkeys = np.zeros((1, 1), np.int16), np.full(1, -1, np.int64)
            return
        if self.hmode == Gl.MMPT:
            want = int(((self.d_area >= 0) & (self.d_area <= THRESHOLD)).sum())
        else:
            want = int((a.blocked == 0).sum()) + len(a.target_cells)
        slots = 1 << max(0, (2 * want - 1).bit_length())
        most = max(1, int(DISTANCE_MB * 2**20 // (2 * a.cells)))
        while slots > most:
            slots //= 2
        self.dmaps = np.zeros((slots, a.cells), np.int16)
        self.dkeys = np.full(slots, -1, np.int64)

    def kinds_of(self, assignment: dict[Cell, int]) -> dict[int, int]:
        """Padded cell -> kind for an X assignment."""
        return {self.a.cell(*c): k for c, k in assignment.items()}

    # -- goals ----------------------------------------------------------------------------------
    def goal(self, placed: list[int], new: int | None, kinds: dict[int, int], state: np.ndarray) -> Gl.Goal:
        """The goal of the step adding cell ``new`` to the cells ``placed`` (padded indices).

        ``new`` None is the final slide onto X.
        """
        a = self.a
        sub = np.sort(np.array(placed, np.int64))
        m = len(sub)
        anchor = int(sub[0])
        empty32 = np.zeros(1, np.int32)
        if new is None:
            rel = sub - anchor
            reach = translation_distance(rel, m, anchor, a.blocked, a.offs)
            return Gl.Goal(
                Gl.STEP, Gl.SLIDE, m, 0, 0, 0, 0, 0, rel, np.array([kinds[c] for c in sub], np.int64),
                empty32, reach, self.d_area, THRESHOLD, self.area_size, empty32, self.dmaps, self.dkeys,
                np.zeros(1, a.dtype), np.zeros((1, 1), np.int16), np.zeros((1, 1), np.int16), empty32, empty32, 1 << 40,
            )
        nxt = np.sort(np.append(sub, new))
        next_rel = nxt - nxt[0]
        next_kinds = np.array([kinds[c] for c in nxt], np.int64)
        need_lo, need_hi = self.groups.get(kinds[new], (0, 0))
        first_lo, first_hi = self.groups.get(kinds[int(sub[0])], (0, 0)) if m == 1 and not self.seed else (0, 0)
        if self.seed:
            sub_reach = next_reach = empty32
        else:
            sub_reach = translation_distance(sub - anchor, m, anchor, a.blocked, a.offs) if m > 1 else empty32
            next_reach = translation_distance(next_rel, m + 1, int(nxt[0]), a.blocked, a.offs)
        dfp = empty32
        if self.hmode == Gl.DFP:
            dfp = self._dfp_map(state, kinds[new], new)
        return Gl.Goal(
            Gl.STEP, self.hmode, m, need_lo, need_hi, first_lo, first_hi, new - anchor, next_rel, next_kinds,
            sub_reach, next_reach, self.d_area, THRESHOLD, self.area_size, dfp, self.dmaps, self.dkeys,
            np.zeros(1, a.dtype), np.zeros((1, 1), np.int16), np.zeros((1, 1), np.int16), empty32, empty32, 1 << 40,
        )

    def _dfp_map(self, state: np.ndarray, need: int, x: int) -> np.ndarray:
        """Distances to the fixed destination ``x`` around the seed's polyomino (DFP, Sec. III-B.3)."""
        a, s = self.a, self.scratch
        labels_of(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, s.occ, s.labels, s.stack)
        blocked = a.blocked.copy()
        Gl.catching_cells(state, s.labels, s.labels[0], a.kind, need, a.stick, a.offs, a.blocked, x, blocked)
        return bfs_distance(blocked, np.array([x], np.int64), a.offs)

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
        hit = self.memo.get(memo_key)
        if hit is not None and (hit[0] != "budget" or hit[3] >= self.step_nodes):
            return hit[0], hit[1], hit[2]
        sub = limits.sub(limits.remaining())
        sub.start = limits.start
        sub.max_nodes = self.step_nodes
        search = Search(self.a, self.mode, goal=goal, problem=self.P, work=self.W, caches=self.C, start=state)
        out = search.run(sub, phase)
        self.stats.steps += 1
        self.stats.nodes += out.nodes
        self.stats.peak_mb = max(self.stats.peak_mb, out.peak_mb)
        parent = limits.check(0, out.peak_mb)
        if parent is not None:
            raise Stop(parent)
        if out.status == "solved":
            result = ("solved", out.moves, search.final_state())
        elif out.status in ("infeasible", "budget"):
            if out.status == "budget":
                self.stats.capped += 1
            result = (out.status, "", None)
        else:  # timeout, cancelled or memory on the step's own limits
            raise Stop(out.status if out.status != "budget" else "budget")
        self.memo[memo_key] = result + (self.step_nodes,)
        return result

    # -- building orders --------------------------------------------------------------------------
    def build(self, assignment: dict[Cell, int], limits: Limits) -> str | None:
        """Moves that build X along some building order of one tiling, or None."""
        a, inst = self.a, self.instance
        glues = {c: a.kind_glues[k] for c, k in assignment.items()}
        seed = inst.seed.cell if inst.seed else None
        walls = (lambda c: not inst.board.is_open(*c)) if seed else None
        orders = BuildingOrders(glues, inst.glue_rules, seed, walls, limits.deadline)
        cells = [a.cell(*c) for c in orders.cells]
        kinds = self.kinds_of(assignment)
        n = len(cells)

        def extend(mask: int, placed: list[int], state: np.ndarray, moves: str) -> str | None:
            if len(placed) == n:
                if self.seed:
                    return moves
                goal = self.goal(placed, None, kinds, state)
                status, more, _ = self.step(state, goal, (frozenset(placed), None), limits, "slide onto X")
                return moves + more if status == "solved" else None
            options = []
            for i in orders.extensions(mask):
                goal = self.goal(placed, cells[i], kinds, state)
                h = self.root_h(state, goal)
                if h != PRUNED:
                    options.append((h, i, goal))
            options.sort(key=lambda o: (o[0], o[1]))
            for _, i, goal in options:
                key = (frozenset((c, kinds[c]) for c in placed), cells[i], kinds[cells[i]])
                phase = f"tile {len(placed) + 1}/{n}"
                status, more, after = self.step(state, goal, key, limits, phase)
                if status != "solved":
                    continue
                done = extend(mask | 1 << i, placed + [cells[i]], after, moves + more)
                if done is not None:
                    return done
            return None

        start = a.initial_state()
        for s in orders.starts():
            done = extend(1 << s, [cells[s]], start, "")
            if done is not None:
                return done
        return None

    def preference(self) -> callable:
        """Kinds to try per cell, nearest tiles first (DFP-like distances on the bare board)."""
        a = self.a
        by_kind = {}
        for k, (lo, hi) in self.groups.items():
            cells = np.array([a.cell(*self.instance.tiles[a.order[i]].cell) for i in range(lo, hi)], np.int64)
            by_kind[k] = bfs_distance(a.blocked, cells, a.offs)
        nk = len(a.kind_glues)

        def prefer(cell: Cell) -> list[int]:
            c = a.cell(*cell)
            avail = [k for k in range(nk) if k in by_kind]
            return sorted(avail, key=lambda k: (by_kind[k][c] if by_kind[k][c] >= 0 else 1 << 30, k))

        return prefer

    def solve(self, limits: Limits) -> Result:
        """Try tilings and their building orders until one is realised (or limits end it)."""
        a, inst = self.a, self.instance
        counts = [0] * len(a.kind_glues)
        for k in a.kind:
            counts[int(k)] += 1
        fixed = {inst.seed.cell: int(a.kind[0])} if self.seed else None
        kinds = [g for g in a.kind_glues]
        rounds = 0
        try:
            while True:
                rounds += 1
                found_any = False
                for assignment in tilings(inst.target, kinds, counts, inst.glue_rules, fixed, self.preference(), limits.deadline):
                    found_any = True
                    self.stats.tilings += 1
                    moves = self.build(assignment, limits)
                    if moves is not None:
                        return self._result("solved", moves)
                    status = limits.check(0, self.stats.peak_mb)
                    if status is not None:
                        return self._result(status)
                if not found_any:
                    return self._result("infeasible", reason="no tiling of the target with the available tiles bonds")
                if not self.stats.capped:
                    return self._result("failed", reason="no building order could be realised on this board")
                # some step ran out of nodes: try everything again with more
                self.stats.capped = 0
                self.step_nodes *= 4
        except Stop as e:
            return self._result(e.status)
        except TimeoutError:
            return self._result(limits.check(0, self.stats.peak_mb) or "timeout")

    def _result(self, status: str, moves: str = "", reason: str | None = None) -> Result:
        s = self.stats
        extra = {"steps": s.steps, "tilings": s.tilings, "step_nodes": self.step_nodes}
        return Result(status, moves=moves, nodes=s.nodes, peak_mb=s.peak_mb, reason=reason, extra=extra)


def run_incremental(instance: Instance, limits: Limits, options: dict, heuristic: str) -> Result:
    """One incremental planner as a planner result; single-cell targets go to a plain search."""
    if len(instance.target) == 1:
        from .simultaneous import run_search

        result = run_search(instance, limits, "greedy", options)
        maybe_shorten(instance, result, limits, options)
        return result
    builder = Builder(
        instance, heuristic, mode=str(options.get("step_search", "astar")),
        step_nodes=int(options.get("step_nodes", 200_000)),
    )
    result = builder.solve(limits)
    maybe_shorten(instance, result, limits, options)
    return result


@register("mmp", "incremental construction, one best-first search per tile on h_MMP")
def mmp(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_incremental(instance, limits, options, "mmp")


@register("mmpt", "incremental construction on h_MMPT (h_MMP near the target area, threshold 4)")
def mmpt(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_incremental(instance, limits, options, "mmpt")


@register("dfp", "incremental construction on a fixed seed, distance to each tile's fixed place", needs_seed=True)
def dfp(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_incremental(instance, limits, options, "dfp")
