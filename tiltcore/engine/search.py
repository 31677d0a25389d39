"""The compiled search over configurations: breadth-first, A* and greedy.

States are rows of tile cells in canonical form (interchangeable tiles
sorted), stored in one 2-D array with a parent index, the move that made
them, g and h per node. The frontier is the node array itself for
breadth-first search and an int64 heap otherwise; duplicates are found in
an open-addressing table. The kernel runs a bounded chunk of expansions and
returns, so the Python side can check the deadline, the stop flag and the
memory budget, grow the arrays, and report progress between chunks.
"""

from __future__ import annotations

import time
from collections import namedtuple
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .arrays import Arrays
from .grid import bfs_distance, shape_key, slide_path, translation_distance
from .heuristics import PRUNED, evaluate_gd
from .kernels import assembled, bond_labels, canonicalize, clear_occupancy, fill_occupancy, step_positions, zobrist_hash
from .store import heap_pop, heap_push, slot_value, table_find, table_rebuild

if TYPE_CHECKING:  # the planners hand in their Limits; the engine only calls it
    from ..planners.base import Limits

BFS, ASTAR, GREEDY = 0, 1, 2
MODES = {"bfs": BFS, "astar": ASTAR, "greedy": GREEDY}
CONTINUE, FOUND, EXHAUSTED, GROW = 0, 1, 2, 3
OPEN, CLOSED, TERMINAL = 0, 1, 2
# scalar slots
NODES, HEAD, HEAPSIZE, EXPANDED, GOAL, BEST_H, PRUNED_COUNT = range(7)

Problem = namedtuple(
    "Problem",
    "blocked offs kind fixed stick group_start target_mask target_cells bit_of dist_x zobrist "
    "slide_dist x_key has_seed no_extra alt_stop prune",
)
Work = namedtuple(
    "Work",
    "occ occ2 labels labels2 blocked_poly stack sizes child psize pstart pcells rel dbuf seen queue "
    "masks big_size big_lo big_key seedpoly",
)
Data = namedtuple("Data", "states parent move g h flag table heap")
Caches = namedtuple("Caches", "fit_keys fit_vals reach_keys reach_vals pack_keys pack_vals")


def new_caches(bits: int = 16) -> Caches:
    """Empty lossy caches of ``2**bits`` slots each (see heuristics.cache_get)."""
    size = 1 << bits
    out = []
    for _ in range(3):
        out += [np.zeros(size, np.int64), np.full(size, -1, np.int8)]
    return Caches(*out)


NODE_BITS = np.int64(28)
NODE_MASK = np.int64((1 << 28) - 1)
MAX_NODES = 1 << 28


@njit(cache=True)
def _key(mode, g, h, aux, node):
    """Heap key: A* orders by f = g + h, then h; greedy by h, then aux.

    Among equals the newest node comes first. Fields are clamped to their bits.
    """
    tie = NODE_MASK - np.int64(node)
    h = min(np.int64(h), np.int64((1 << 15) - 1))
    if mode == ASTAR:
        f = min(np.int64(g) + h, np.int64((1 << 19) - 1))
        hh = min(h, np.int64((1 << 16) - 1))
        return (f << np.int64(44)) | (hh << NODE_BITS) | tie
    a = min(np.int64(aux), np.int64((1 << 20) - 1))
    return (h << np.int64(48)) | (a << NODE_BITS) | tie


@njit(cache=True, inline='always')
def _evaluate(child, labels, count, P, W, C):
    if not P.prune:
        return 0, 0, False
    return evaluate_gd(child, labels, count, P, W, C)


@njit(cache=True)
def search_chunk(mode, P, W, D, sc, C, budget):
    """Expand up to ``budget`` nodes; returns CONTINUE, FOUND, EXHAUSTED or GROW."""
    n_target = P.target_cells.shape[0]
    n = sc[NODES]
    done = 0
    while done < budget:
        if n + 4 > D.states.shape[0] or n + 4 >= MAX_NODES or sc[HEAPSIZE] + 4 > D.heap.shape[0] or 10 * (n + 4) > 7 * D.table.shape[0]:
            sc[NODES] = n
            return GROW
        if mode == BFS:
            if sc[HEAD] >= n:
                sc[NODES] = n
                return EXHAUSTED
            node = sc[HEAD]
            sc[HEAD] += 1
        else:
            node = -1
            while sc[HEAPSIZE] > 0:
                key, size = heap_pop(D.heap, sc[HEAPSIZE])
                sc[HEAPSIZE] = size
                cand = NODE_MASK - (key & NODE_MASK)
                if D.flag[cand] != CLOSED:
                    node = cand
                    break
            if node < 0:
                sc[NODES] = n
                return EXHAUSTED
            if D.flag[node] == TERMINAL:
                sc[GOAL] = node
                sc[NODES] = n
                return FOUND
            D.flag[node] = CLOSED
        pos = D.states[node]
        fill_occupancy(pos, W.occ)
        count = bond_labels(pos, P.kind, P.fixed, P.has_seed, P.stick, P.offs, W.occ, W.labels, W.stack)
        if mode == ASTAR and assembled(W.labels, count, pos, P.target_mask, n_target, W.sizes):
            clear_occupancy(pos, W.occ)
            sc[GOAL] = node
            sc[NODES] = n
            return FOUND
        g = D.g[node] + 1 if mode == ASTAR else 0
        for d in range(4):
            child = W.child
            if not step_positions(pos, d, W.labels, count, P.fixed, P.blocked, P.offs, W.occ, W.blocked_poly, W.stack, child):
                continue
            canonicalize(child, P.group_start)
            hsh = zobrist_hash(child, P.kind, P.zobrist)
            slot, existing = table_find(D.table, D.states, child, hsh)
            if existing >= 0:
                if mode == ASTAR and D.flag[existing] != CLOSED and g < D.g[existing]:
                    D.g[existing] = g
                    D.parent[existing] = node
                    D.move[existing] = d
                    sc[HEAPSIZE] = heap_push(D.heap, sc[HEAPSIZE], _key(mode, g, D.h[existing], 0, existing))
                continue
            fill_occupancy(child, W.occ2)
            ccount = bond_labels(child, P.kind, P.fixed, P.has_seed, P.stick, P.offs, W.occ2, W.labels2, W.stack)
            clear_occupancy(child, W.occ2)
            goal = mode != ASTAR and assembled(W.labels2, ccount, child, P.target_mask, n_target, W.sizes)
            hv = 0
            aux = 0
            term = False
            if not goal:
                hv, aux, term = _evaluate(child, W.labels2, ccount, P, W, C)
                if hv == PRUNED:
                    sc[PRUNED_COUNT] += 1
                    continue
            D.states[n, :] = child
            D.parent[n] = node
            D.move[n] = d
            if mode == ASTAR:
                D.g[n] = g
                D.h[n] = hv
            if mode != BFS:
                D.flag[n] = TERMINAL if term else OPEN
            D.table[slot] = slot_value(hsh, n)
            if hv < sc[BEST_H]:
                sc[BEST_H] = hv
            if goal or (term and mode != ASTAR):
                sc[GOAL] = n
                sc[NODES] = n + 1
                clear_occupancy(pos, W.occ)
                return FOUND
            if mode != BFS:
                sc[HEAPSIZE] = heap_push(D.heap, sc[HEAPSIZE], _key(mode, g, hv, aux, n))
            n += 1
        clear_occupancy(pos, W.occ)
        sc[EXPANDED] += 1
        done += 1
    sc[NODES] = n
    return CONTINUE


@njit(cache=True)
def evaluate_root(pos, P, W, C):
    """``(assembled, h, aux, terminal)`` of a configuration, for the search root."""
    fill_occupancy(pos, W.occ)
    count = bond_labels(pos, P.kind, P.fixed, P.has_seed, P.stick, P.offs, W.occ, W.labels, W.stack)
    clear_occupancy(pos, W.occ)
    if assembled(W.labels, count, pos, P.target_mask, P.target_cells.shape[0], W.sizes):
        return True, 0, 0, False
    h, aux, term = _evaluate(pos, W.labels, count, P, W, C)
    return False, h, aux, term


@dataclass
class Outcome:
    """What a search ended with; ``moves`` is set when status is solved."""

    status: str
    moves: str = ""
    nodes: int = 0
    expanded: int = 0
    peak_mb: float = 0.0
    best_h: int | None = None
    pruned: int = 0


class Search:
    """One search over an instance's configurations (see module docstring).

    ``mode`` is ``bfs``, ``astar`` or ``greedy``; the heuristic is h_GD with the
    sound pruning rules (``prune=False`` turns both off; bfs ignores h).
    ``alt_stop`` enables the alternative stop condition, used only when the
    instance has neither extra tiles nor a seed.
    """

    def __init__(self, a: Arrays, mode: str, alt_stop: bool = True, prune: bool = True, start: np.ndarray | None = None):
        self.a = a
        self.mode = MODES[mode]
        inst = a.instance
        n_target = len(a.target_cells)
        no_extra = a.n == n_target
        alt = bool(alt_stop and no_extra and not a.has_seed and mode != "bfs")
        cells = a.cells
        bit_of = np.full(cells, -1, dtype=np.int64)
        bit_of[a.target_cells] = np.arange(n_target) if n_target <= 64 else -1
        xs = np.sort(a.target_cells)
        x_rel = (xs - xs[0]).astype(np.int64)
        slide = translation_distance(x_rel, len(x_rel), int(xs[0]), a.blocked, a.offs) if alt else np.zeros(1, np.int32)
        rng = np.random.default_rng(0x7111)
        zobrist = rng.integers(-(2**63), 2**63 - 1, size=(max(len(a.kind_glues), 1), cells), dtype=np.int64)
        self.P = Problem(
            a.blocked, a.offs, a.kind, a.fixed, a.stick, a.group_start, a.target_mask, a.target_cells, bit_of,
            bfs_distance(a.blocked, a.target_cells, a.offs), zobrist, slide, shape_key(x_rel, len(x_rel)),
            a.has_seed, no_extra, alt, prune,
        )
        self.x_anchor_rel = x_rel
        n = max(a.n, 1)
        self.W = Work(
            np.zeros(cells, np.int32), np.zeros(cells, np.int32), np.zeros(n, np.int64), np.zeros(n, np.int64),
            np.zeros(n, np.uint8), np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(a.n, a.dtype),
            np.zeros(n, np.int64), np.zeros(n + 1, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64),
            np.zeros(n, np.int64), np.zeros(cells, np.uint8), np.zeros(cells, np.int64),
            np.zeros((3, max(n_target, 1)), np.uint64), np.zeros(3, np.int64), np.zeros(3, np.int64), np.zeros(3, np.int64),
            np.zeros(n, np.uint8),
        )
        self.C = new_caches(16 if cells < 4096 else 18)
        self.sc = np.zeros(8, dtype=np.int64)
        self.sc[GOAL] = -1
        self.sc[BEST_H] = 2**40
        cap = 1 << 12
        astar, heap = self.mode == ASTAR, self.mode != BFS
        self.D = Data(
            np.zeros((cap, a.n), a.dtype), np.zeros(cap, np.int32), np.zeros(cap, np.int8),
            np.zeros(cap if astar else 1, np.int32), np.zeros(cap if astar else 1, np.int32),
            np.zeros(cap if heap else 1, np.uint8), np.zeros(cap * 2, np.int64), np.zeros(cap if heap else 8, np.int64),
        )
        root = (a.initial_state() if start is None else np.asarray(start, dtype=a.dtype)).copy()
        canonicalize(root, a.group_start)
        self.root = root

    # -- memory -------------------------------------------------------------------
    def megabytes(self) -> float:
        arrays = sum(x.nbytes for x in self.D) + sum(x.nbytes for x in self.W) + sum(x.nbytes for x in self.C)
        return arrays / 2**20

    def bytes_per_node(self) -> float:
        """Bytes held per stored node at the current load (tables included)."""
        nodes = max(int(self.sc[NODES]), 1)
        return sum(x.nbytes for x in self.D) / nodes

    def _grow(self, limits: "Limits") -> str | None:
        n = int(self.sc[NODES])
        if n + 4 >= MAX_NODES:
            return "budget"
        D = self.D
        new = {}
        if n + 4 > D.states.shape[0]:
            cap = D.states.shape[0] * 2
            for name in ("states", "parent", "move", "g", "h", "flag"):
                old = getattr(D, name)
                if old.shape[0] == 1:  # not used by this mode
                    continue
                arr = np.zeros((cap,) + old.shape[1:], old.dtype)
                arr[: old.shape[0]] = old
                new[name] = arr
        if int(self.sc[HEAPSIZE]) + 4 > D.heap.shape[0]:
            arr = np.zeros(D.heap.shape[0] * 2, np.int64)
            arr[: D.heap.shape[0]] = D.heap
            new["heap"] = arr
        if 10 * (n + 4) > 7 * D.table.shape[0]:
            new["table"] = np.zeros(D.table.shape[0] * 2, np.int64)
        extra = sum(x.nbytes for x in new.values()) / 2**20
        if self.megabytes() + extra >= limits.max_mb:
            return "budget"  # growing would pass the memory budget
        status = limits.check(n, self.megabytes())
        if status is not None:
            return status
        D = D._replace(**new)
        if "table" in new:
            table_rebuild(D.table, D.states, n, self.P.kind, self.P.zobrist)
        self.D = D
        return None

    # -- running --------------------------------------------------------------------
    def _store_root(self, h: int, aux: int, terminal: bool) -> None:
        D = self.D
        D.states[0] = self.root
        D.parent[0] = -1
        D.h[0] = h
        D.flag[0] = TERMINAL if terminal else OPEN
        hsh = zobrist_hash(self.root, self.P.kind, self.P.zobrist)
        slot, _ = table_find(D.table, D.states[:0], self.root, hsh)
        D.table[slot] = slot_value(hsh, 0)
        self.sc[NODES] = 1
        self.sc[BEST_H] = h
        if self.mode != BFS:
            self.sc[HEAPSIZE] = heap_push(D.heap, 0, _key(self.mode, 0, h, aux, 0))

    def run(self, limits: "Limits", phase: str = "") -> Outcome:
        """Search until a plan is found, the space is exhausted or a limit hits."""
        P, W = self.P, self.W
        done, h, aux, term = evaluate_root(self.root, P, W, self.C)
        if done:
            return Outcome("solved", "", 1, 0, self.megabytes(), 0)
        if h == PRUNED:
            return Outcome("infeasible", "", 1, 0, self.megabytes(), None, 1)
        self._store_root(int(h), int(aux), bool(term))
        if term and self.mode != ASTAR:
            self.sc[GOAL] = 0
            return self._outcome("solved", limits)
        budget = 256
        while True:
            t0 = time.perf_counter()
            code = search_chunk(self.mode, P, W, self.D, self.sc, self.C, budget)
            dt = time.perf_counter() - t0
            if code == FOUND:
                return self._outcome("solved", limits)
            if code == EXHAUSTED:
                return self._outcome("infeasible", limits)
            if code == GROW:
                status = self._grow(limits)
                if status is not None:
                    return self._outcome(status, limits)
                continue
            # aim for chunks of about 20 ms
            if dt < 0.01:
                budget = min(budget * 2, 1 << 22)
            elif dt > 0.04:
                budget = max(budget // 2, 16)
            status = limits.check(int(self.sc[NODES]), self.megabytes())
            if status is not None:
                return self._outcome(status, limits)
            limits.report(int(self.sc[NODES]), self.frontier(), self.best_h(), phase)

    def frontier(self) -> int:
        if self.mode == BFS:
            return int(self.sc[NODES] - self.sc[HEAD])
        return int(self.sc[HEAPSIZE])

    def best_h(self) -> int | None:
        v = int(self.sc[BEST_H])
        return None if v >= 2**40 else v

    def _outcome(self, status: str, limits: "Limits") -> Outcome:
        mb = self.megabytes()
        limits.check(int(self.sc[NODES]), mb)
        moves = self.path(int(self.sc[GOAL])) if status == "solved" else ""
        return Outcome(status, moves, int(self.sc[NODES]), int(self.sc[EXPANDED]), mb, self.best_h(), int(self.sc[PRUNED_COUNT]))

    def path(self, node: int) -> str:
        """Moves from the root to ``node``, plus the final slide of a terminal node."""
        D = self.D
        out = []
        cur = node
        while cur > 0:
            out.append("NESW"[D.move[cur]])
            cur = int(D.parent[cur])
        moves = "".join(reversed(out))
        if self.mode != BFS and D.flag[node] == TERMINAL:
            state = D.states[node]
            anchor = int(state.min())
            moves += "".join("NESW"[d] for d in slide_path(self.P.slide_dist, anchor, self.P.offs))
        return moves

    def final_state(self) -> np.ndarray:
        return self.D.states[int(self.sc[GOAL])].copy()
