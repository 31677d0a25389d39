"""The engine goals of incremental construction's steps, and the per-instance tables they read.

A step of a building order adds one cell (or, with a seed, two that join
together) to the subassembly S; its goal (engine/steps.py) carries the
shape S grows into, the kinds it needs, the target area and distance maps
of h_MMP, h_MMPT and h_DFP (paper, Sec. III-B). :class:`StepGoals` makes
them; incremental.py's Builder searches them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..engine import goals as Gl
from ..engine.arrays import Arrays, compile_instance
from ..engine.grid import bfs_distance, translation_distance
from ..engine.heuristics import group_cells
from ..engine.kernels import labels_of
from ..model import Cell, Instance
from .base import PlannerError

#: MMPT's threshold distance to the target area (paper, Sec. IV-C).
THRESHOLD = 4
#: Memory the pairwise-distance rows of MMP/MMPT may take.
DISTANCE_MB = 64.0


def no_distance_rows() -> tuple[np.ndarray, np.ndarray]:
    """An empty cache of distance maps (dmaps, dkeys): for h_DFP, which needs none, and for goals
    sent to another process, which keeps a cache of its own."""
    return np.zeros((1, 1), np.int16), np.full(1, -1, np.int64)


class StepGoals:
    """Goals of the steps of incremental construction on one instance, guided by ``heuristic``
    (``mmp``, ``mmpt`` or ``dfp``), h weighed by ``scale`` in a step's f."""

    def __init__(self, instance: Instance, heuristic: str, max_mb: float = 4096.0, scale: int = 2):
        self.instance = instance
        self.a: Arrays = compile_instance(instance)
        a = self.a
        if int(a.fixed.sum()) > 1:
            raise PlannerError("incremental planners take at most one fixed seed tile")
        self.hmode = {"mmp": Gl.MMP, "mmpt": Gl.MMPT, "dfp": Gl.DFP}[heuristic]
        self.scale = scale
        self.seed = a.has_seed
        gs = a.group_start
        self.groups = {int(a.kind[gs[g]]): (int(gs[g]), int(gs[g + 1])) for g in range(len(gs) - 1)}
        xs = np.sort(a.target_cells)
        self.x_rel = (xs - xs[0]).astype(np.int64)
        self.x_anchor = int(xs[0])
        self._area()
        self._distance_rows(min(DISTANCE_MB, max_mb / 4))
        self.scratch = a.scratch()
        #: Without a seed, let tiles X does not need bond aside while S grows
        #: (option spares; off, every second polyomino prunes, as in the paper).
        self.spares = False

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

    def _distance_rows(self, budget_mb: float) -> None:
        """The cache of distance maps from destinations (MMP needs d(t, x) for every x it meets)."""
        a = self.a
        if self.hmode == Gl.DFP:
            self.dmaps, self.dkeys = no_distance_rows()
            return
        if self.hmode == Gl.MMPT:
            want = int(((self.d_area >= 0) & (self.d_area <= THRESHOLD)).sum())
        else:
            want = int((a.blocked == 0).sum()) + len(a.target_cells)
        slots = 1 << max(0, (2 * want - 1).bit_length())
        most = max(1, int(budget_mb * 2**20 // (2 * a.cells)))
        while slots > most:
            slots //= 2
        self.dmaps = np.zeros((slots, a.cells), np.int16)
        self.dkeys = np.full(slots, -1, np.int64)

    def kinds_of(self, assignment: dict[Cell, int]) -> dict[int, int]:
        """Padded cell -> kind for an X assignment."""
        return {self.a.cell(*c): k for c, k in assignment.items()}

    def goal(self, placed: list[int], new: tuple[int, ...], kinds: dict[int, int], state: np.ndarray) -> Gl.Goal:
        """The goal of the step adding the cells ``new`` to the cells ``placed`` (padded indices).

        ``new`` holds one cell, or two that join together (seed instances);
        empty, it is the final slide onto X.
        """
        a = self.a
        sub = np.sort(np.array(placed, np.int64))
        m = len(sub)
        anchor = int(sub[0])
        base = Gl.empty_goal(Gl.STEP, a.dtype)._replace(
            m=m, d_area=self.d_area, thresh=THRESHOLD, weight=self.area_size, dmaps=self.dmaps, dkeys=self.dkeys,
            scale=self.scale, spare=bool(self.spares), left=self._left(placed, kinds), sub_rel=sub - anchor,
            sub_kinds=np.array([kinds[c] for c in sub], np.int64),
        )
        if not new:
            rel = sub - anchor
            reach = translation_distance(rel, m, anchor, a.blocked, a.offs)
            return base._replace(hmode=Gl.SLIDE, next_rel=rel, next_kinds=np.array([kinds[c] for c in sub], np.int64),
                                 next_reach=reach)
        nxt = np.sort(np.concatenate([sub, np.array(new, np.int64)]))
        next_rel = nxt - nxt[0]
        goal = base._replace(
            hmode=self.hmode, dest_off=np.int64(new[0] - anchor), next_rel=next_rel,
            next_kinds=np.array([kinds[c] for c in nxt], np.int64),
        )
        need_lo, need_hi = self.groups.get(kinds[new[0]], (0, 0))
        goal = goal._replace(need_lo=need_lo, need_hi=need_hi)
        if self.seed:
            if self.hmode == Gl.DFP or len(new) == 2:
                goal = goal._replace(dfp=self._dfp_map(state, kinds[new[0]], new[0]))
            if len(new) == 2:
                lo2, hi2 = self.groups.get(kinds[new[1]], (0, 0))
                goal = goal._replace(
                    hmode=Gl.DFP, pair=True, need2_lo=lo2, need2_hi=hi2, dest2_off=new[1] - anchor,
                    dfp2=self._dfp_map(state, kinds[new[1]], new[1]),
                )
            return goal
        if m == 1:
            first_lo, first_hi = self.groups.get(kinds[anchor], (0, 0))
            goal = goal._replace(first_lo=first_lo, first_hi=first_hi)
        else:
            goal = goal._replace(sub_reach=translation_distance(sub - anchor, m, anchor, a.blocked, a.offs))
        return goal._replace(next_reach=translation_distance(next_rel, len(nxt), int(nxt[0]), a.blocked, a.offs))

    def _left(self, placed: list[int], kinds: dict[int, int]) -> np.ndarray:
        """How many single tiles of each kind the cells of X besides S still need.

        In the first step S is itself a single tile, so it counts too.
        """
        left = np.zeros(max(1, len(self.a.kind_glues)), np.int64)
        done = set(placed) if len(placed) > 1 else set()
        for c, k in kinds.items():
            if c not in done:
                left[k] += 1
        return left

    def _dfp_map(self, state: np.ndarray, need: int, x: int) -> np.ndarray:
        """Distances to the fixed destination ``x`` around the seed's polyomino (DFP, Sec. III-B.3)."""
        a, s = self.a, self.scratch
        labels_of(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, s.occ, s.labels, s.stack)
        blocked = a.blocked.copy()
        Gl.catching_cells(state, s.labels, s.labels[0], a.kind, need, a.stick, a.offs, a.blocked, x, blocked)
        return bfs_distance(blocked, np.array([x], np.int64), a.offs)

    def preference(self) -> Callable[[Cell], list[int]]:
        """Kinds to try per cell of X, the kinds with the nearest tiles first.

        With a seed, a cell only takes kinds of which some free tile can get
        there at all: every tile that ends a step next to the seed's
        polyomino where its glue sticks stays there, and that polyomino only
        grows, so paths through such cells (of the polyomino at the start)
        are closed for good. Leaving out the other kinds is sound, so "no
        tiling" still proves the instance infeasible.
        """
        a = self.a
        state = a.initial_state()
        s = self.scratch
        labels_of(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, s.occ, s.labels, s.stack)
        labels = s.labels.copy()
        by_kind = {}
        for k, (lo, hi) in self.groups.items():
            free = [i for i in range(lo, hi) if not (self.seed and labels[i] == labels[0])]
            if not free:
                continue
            starts = state[free].astype(np.int64)
            if self.seed:
                blocked = a.blocked.copy()
                Gl.catching_cells(state, labels, labels[0], a.kind, k, a.stick, a.offs, a.blocked, -1, blocked)
                dist = Gl.distance_with_walls(bfs_distance(blocked, starts, a.offs), blocked, a.offs)
                for i in range(a.n):
                    if labels[i] == labels[0]:
                        dist[state[i]] = -1
            else:
                dist = bfs_distance(a.blocked, starts, a.offs)
            by_kind[k] = dist

        def prefer(cell: Cell) -> list[int]:
            c = a.cell(*cell)
            avail = [k for k, dist in by_kind.items() if dist[c] >= 0]
            return sorted(avail, key=lambda k: (by_kind[k][c], k))

        return prefer

    def multi_goal(self, placed: list[int], news: list[tuple[int, ...]], goals: list[Gl.Goal]) -> Gl.Goal:
        """A step goal (no seed) reached when S grows at any of the cells ``news``.

        ``goals`` are the single-cell goals of the same cells (goal()), whose
        shapes, kinds and reach maps become the alternatives.
        """
        anchor = min(placed)
        k = len(news)
        width = len(placed) + 1
        alt_rel = np.zeros((k, width), np.int64)
        alt_kinds = np.zeros((k, width), np.int64)
        alt_reach = np.zeros((k, self.a.cells), np.int32)
        alt_need = np.zeros((k, 2), np.int64)
        alt_dest = np.zeros(k, np.int64)
        for j, (new, g) in enumerate(zip(news, goals)):
            alt_rel[j] = g.next_rel
            alt_kinds[j] = g.next_kinds
            alt_reach[j] = g.next_reach
            alt_need[j] = (g.need_lo, g.need_hi)
            alt_dest[j] = new[0] - anchor
        return goals[0]._replace(n_alt=k, alt_dest=alt_dest, alt_rel=alt_rel, alt_kinds=alt_kinds,
                                 alt_reach=alt_reach, alt_need=alt_need)

    # -- S grows by whatever fits X (option step_fit) ----------------------------------------------------
    def fit_kind(self) -> int | None:
        """The one kind of free tile, where there is one (the steps of option fit need it), else None."""
        a = self.a
        kinds = set(a.kind[a.fixed == 0].tolist())
        return int(kinds.pop()) if len(kinds) == 1 else None

    def fit_mode(self) -> int:
        """FIT_BONDS where the one kind of free tile sticks on every side to every side, else FIT."""
        k = self.fit_kind()
        return Gl.FIT_BONDS if bool(self.a.stick[:, k, k].all()) else Gl.FIT

    def fitting(self, state: np.ndarray, more_than: int) -> np.ndarray | None:
        """The cells (sorted) of the largest polyomino of more than ``more_than`` tiles in ``state`` that a
        step of option fit may grow S into (engine/fits.py, ``grows_into_x``), or None."""
        a, sc = self.a, self.scratch
        count = labels_of(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, sc.occ, sc.labels, sc.stack)
        psize = np.zeros(count + 1, np.int64)
        pstart = np.zeros(count + 1, np.int64)
        pcells = np.zeros(a.n, np.int64)
        group_cells(state.astype(np.int64), sc.labels[: a.n], count, psize, pstart, pcells)
        xs = np.sort(a.target_cells).astype(np.int64)
        bonds = self.fit_mode() == Gl.FIT_BONDS
        best = None
        for p in range(count):
            if psize[p] > more_than and (best is None or psize[p] > psize[best]) and \
                    Gl.grows_into_x(pcells, pstart, psize, count, p, xs, a.blocked, a.offs, bonds):
                best = p
        return None if best is None else pcells[pstart[best]:pstart[best] + psize[best]].copy()

    def fit_goal(self, sub: np.ndarray | None) -> Gl.Goal:
        """The step goal of S (cells ``sub`` where it stands now; None: no S yet) growing by any tiles
        while it stays part of X; h guides the nearest single tile to any cell of X beside S."""
        a = self.a
        k = self.fit_kind()
        lo, hi = self.groups[k]
        xs = np.sort(a.target_cells).astype(np.int64)
        in_x = set(xs.tolist())
        m = 1 if sub is None else len(sub)
        sides = a.offs[:4].tolist()
        reach = np.full(a.cells, -1, np.int32)  # anchors from which S slides to one of its places in X
        if sub is None:  # any two single tiles that X has side by side
            dests = {d for d in sides if any(int(x) + d in in_x for x in xs)}
        else:  # the cells of X beside S, at every place in X that S can slide to
            anchor = int(sub[0])
            dests = set()
            for x in xs:
                v = int(x) - anchor
                placed = set((sub + v).tolist())
                if not placed <= in_x:
                    continue
                r = translation_distance(sub - anchor, m, anchor + v, a.blocked, a.offs)
                if r[anchor] < 0:
                    continue
                reach[r >= 0] = 0
                dests |= {c + d - v - anchor for c in placed for d in sides if c + d in in_x and c + d not in placed}
        alt = np.array(sorted(dests), np.int64)
        kinds = np.full(m, k, np.int64)
        return Gl.empty_goal(Gl.STEP, a.dtype)._replace(
            hmode=self.hmode, m=m, d_area=self.d_area, thresh=THRESHOLD, weight=self.area_size, dmaps=self.dmaps,
            dkeys=self.dkeys, scale=self.scale, fit=self.fit_mode(), x_cells=xs, sub_reach=reach,
            sub_rel=np.zeros(1, np.int64) if sub is None else sub - sub[0], sub_kinds=kinds,
            need_lo=lo, need_hi=hi, first_lo=lo, first_hi=hi, n_alt=len(alt), alt_dest=alt,
            alt_rel=np.zeros((len(alt), 1), np.int64), alt_kinds=np.zeros((len(alt), 1), np.int64),
            alt_reach=np.zeros((len(alt), 1), np.int32), alt_need=np.tile(np.array([lo, hi], np.int64), (len(alt), 1)),
        )
