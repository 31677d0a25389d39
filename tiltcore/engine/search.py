"""The compiled search over configurations: breadth-first, A* and greedy.

What a search looks for is its goal (goals.py): the target assembled
(h_GD), one step of incremental construction, or a given configuration.
States are rows of tile cells in canonical form (interchangeable tiles
sorted), stored in one 2-D array with a parent index, the move that made
them, g and h per node. The frontier is the node array itself for
breadth-first search and an int64 heap otherwise; duplicates are found in
an open-addressing table (store.py). The kernel runs a bounded chunk of
expansions and returns (loop.py), so the Python side here can check the
deadline, the stop flag and the memory budget, grow the arrays, and report
progress between chunks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .arrays import Arrays
from .goal import CONFIG, GD, Goal, empty_goal, goal_bytes
from .grid import slide_path
from .heuristics import PRUNED
from .kernels import canonicalize, zobrist_hash
# the loop and its slots live in loop.py; their names stay importable from here
from .loop import (  # noqa: F401
    ASTAR, BEST_H, BEST_NODE, BFS, CLOSED, CONTINUE, EXHAUSTED, EXPANDED, F_SHIFT, FOUND, GOAL, GREEDY, GROW, HEAD,
    HEAPSIZE, LIMIT, MAX_NODES, MODES, MOVED, NODE_BITS, NODE_MASK, NODES, OPEN, PRUNED_COUNT, SLACK, TERMINAL,
    WEIGHT, WEIGHT_ONE, heap_key, Data, evaluate_root, new_data, search_chunk,
)
# the problem's arrays are made in problem.py; their names stay importable from here
from .problem import (  # noqa: F401
    TABLE_DRAWS, Caches, Problem, Work, make_problem, make_work, new_caches, no_tilings, projected, tiling_table,
)
from .store import heap_push, slot_value, table_bits, table_fill, table_find

if TYPE_CHECKING:  # the planners hand in their Limits; the engine only calls it
    from ..planners.base import Limits

#: Nodes put into the next table per pause between chunks while the table grows.
MOVE_SLOTS = 1 << 18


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


def _row_bytes(arr: np.ndarray) -> int:
    return arr.itemsize * int(np.prod(arr.shape[1:], dtype=np.int64))


def _more(rows: int) -> int:
    """The next capacity of a node array: a quarter more, so that each
    growth (whose new rows numpy zeroes) stays a short pause."""
    return rows + max(rows // 4, 16)


def _enlarge(arr: np.ndarray, rows: int) -> None:
    """Give ``arr`` ``rows`` rows in place, the new ones zero.

    The allocator moves large blocks by remapping pages, so the rows already
    stored are not copied: a growth at millions of nodes stays short and
    the old and new arrays never exist side by side. The search holds no
    view of these arrays between chunks.
    """
    arr.resize((rows,) + arr.shape[1:], refcheck=False)


class Search:
    """One search over an instance's configurations (see module docstring).

    ``mode`` is ``bfs``, ``astar`` or ``greedy``; the heuristic is h_GD with the
    sound pruning rules (``prune=False`` turns both off; bfs ignores h).
    ``alt_stop`` enables the alternative stop condition, used only when the
    instance has neither extra tiles nor a seed. ``goal`` replaces "X
    assembled" (goals.py); ``problem``, ``work`` and ``caches`` let searches
    that run one after another share their read-only arrays, scratch buffers
    and lossy caches; ``cap`` is the initial node capacity. ``weight`` above 1
    (A* only) weighs h in f: weighted A* finds plans near the shortest far
    sooner, but its plans and its end prove no bound.
    """

    def __init__(
        self, a: Arrays, mode: str, alt_stop: bool = True, prune: bool = True, start: np.ndarray | None = None,
        goal: Goal | None = None, problem: Problem | None = None, work: Work | None = None,
        caches: Caches | None = None, cap: int = 1 << 12, weight: float = 1.0,
    ):
        self.a = a
        self.mode = MODES[mode]
        if weight < 1 or (weight != 1 and self.mode != ASTAR):
            raise ValueError(f"weight: {weight} is below 1 or not for A*")
        self.weight = int(round(weight * WEIGHT_ONE))
        self.P = problem if problem is not None else make_problem(a, alt_stop and mode != "bfs", prune)
        self.G = goal if goal is not None else empty_goal(GD, a.dtype)
        self.W = work if work is not None else make_work(a)
        self.C = caches if caches is not None else new_caches(a, 16 if a.cells < 4096 else 18)
        cap = max(16, 1 << (int(cap) - 1).bit_length())
        self.D = new_data(cap, a.n, a.dtype, self.mode)
        self.sc = np.zeros(11, dtype=np.int64)
        self.reset(start)

    def reset(self, start: np.ndarray | None = None, goal: Goal | None = None) -> None:
        """Forget every node and start again from ``start`` (the arrays are kept)."""
        if goal is not None:
            self.G = goal
        self.D = self.D._replace(next_table=np.zeros(1, np.uint32))
        self.D.table[:] = 0
        self.sc[:] = 0
        self.sc[WEIGHT] = self.weight
        self.sc[GOAL] = -1
        self.sc[BEST_H] = 2**40
        self.sc[BEST_NODE] = 0
        self.sc[LIMIT] = MAX_NODES
        root = (self.a.initial_state() if start is None else np.asarray(start, dtype=self.a.dtype)).copy()
        canonicalize(root, self.a.group_start)
        self.root = root

    # -- memory -------------------------------------------------------------------
    def megabytes(self) -> float:
        arrays = sum(x.nbytes for x in self.D) + sum(x.nbytes for x in self.W) + sum(x.nbytes for x in self.C)
        return (arrays + goal_bytes(self.G)) / 2**20

    def bytes_per_node(self) -> float:
        """Bytes held per stored node at the current load (tables included)."""
        nodes = max(int(self.sc[NODES]), 1)
        return sum(x.nbytes for x in self.D) / nodes

    def _grow(self, limits: "Limits") -> str | None:
        n = int(self.sc[NODES])
        if n + SLACK >= MAX_NODES:
            return "budget"
        D = self.D
        grow = {}
        if n + SLACK > D.states.shape[0]:
            for name in ("states", "parent", "move", "g", "h", "flag"):
                if getattr(D, name).shape[0] > 1:  # a length of 1: not used by this mode
                    grow[name] = _more(D.states.shape[0])
        if int(self.sc[HEAPSIZE]) + 4 > D.heap.shape[0]:
            grow["heap"] = _more(D.heap.shape[0])
        moving = D.next_table.shape[0] > 1
        table = D.table.shape[0] * 2 if 10 * (n + SLACK) > 7 * D.table.shape[0] else 0
        fresh = D.table.itemsize * table if table and not moving else 0
        extra = (sum(_row_bytes(getattr(D, k)) * (cap - getattr(D, k).shape[0]) for k, cap in grow.items()) + fresh) / 2**20
        if self.megabytes() + extra >= limits.max_mb:
            return "budget"  # growing would pass the memory budget
        status = limits.check(n, self.megabytes())
        if status is not None:
            return status
        for name, cap in grow.items():
            _enlarge(getattr(D, name), cap)
        if table and moving:
            self._move_table(n)  # the move did not keep up: finish it now
        elif table:
            self.D = D._replace(table=self._filled(table, n))
        return None

    def _filled(self, slots: int, nodes: int) -> np.ndarray:
        """A table of ``slots`` slots holding nodes ``0..nodes-1``."""
        table = np.zeros(slots, self.D.table.dtype)
        table_fill(table, self.D.states, self.P.hash_kind, self.P.zobrist, 0, nodes)
        return table

    def _move_table(self, count: int, limits: "Limits | None" = None) -> None:
        """Fill a table twice the size, ``count`` nodes at a time, in node order.

        Between chunks the loop keeps using the old table, which holds every
        node; nodes stored meanwhile come later in node order, so the move
        ends when it has caught up with the node count, at a pause. It starts
        at half load and moves far more nodes per pause than a chunk stores,
        so it is done before the old table must grow.
        """
        D = self.D
        if D.next_table.shape[0] == 1:
            size = D.table.shape[0] * 2
            if limits is not None and self.megabytes() + D.table.itemsize * size / 2**20 >= limits.max_mb:
                return  # no room now; a growth will say budget in time
            D = D._replace(next_table=np.zeros(size, D.table.dtype))
            self.sc[MOVED] = 0
        n = int(self.sc[NODES])
        lo = int(self.sc[MOVED])
        hi = min(lo + count, n)
        table_fill(D.next_table, D.states, self.P.hash_kind, self.P.zobrist, lo, hi)
        self.sc[MOVED] = hi
        if hi == n:
            D = D._replace(table=D.next_table, next_table=np.zeros(1, D.table.dtype))
            self.sc[MOVED] = 0
        self.D = D

    # -- running --------------------------------------------------------------------
    def _store_root(self, h: int, aux: int, terminal: bool) -> None:
        D = self.D
        D.states[0] = self.root
        D.parent[0] = -1
        D.h[0] = h
        D.flag[0] = TERMINAL if terminal else OPEN
        hsh = zobrist_hash(self.root, self.P.hash_kind, self.P.zobrist)
        bits = table_bits(D.table)
        slot, _ = table_find(D.table, bits, D.states[:0], self.root, hsh)
        D.table[slot] = slot_value(hsh, 0, bits)
        self.sc[NODES] = 1
        self.sc[BEST_H] = h
        self.sc[BEST_NODE] = 0
        if self.mode != BFS:
            self.sc[HEAPSIZE] = heap_push(D.heap, 0, heap_key(self.mode, 0, h, aux, 0, self.sc[WEIGHT]))

    def start(self) -> Outcome | None:
        """Evaluate and store the root; an Outcome if that already decides the search."""
        P, W = self.P, self.W
        done, h, aux, term = evaluate_root(self.root, P, self.G, W, self.C)
        if done:
            self.sc[GOAL] = 0
            self.sc[NODES] = 1
            self.D.states[0] = self.root
            self.D.flag[0] = OPEN
            return Outcome("solved", "", 1, 0, self.megabytes(), 0)
        if h == PRUNED:
            return Outcome("infeasible", "", 1, 0, self.megabytes(), None, 1)
        self._store_root(int(h), int(aux), bool(term))
        if term and self.mode != ASTAR:
            self.sc[GOAL] = 0
            return Outcome("solved", self.path(0), 1, 0, self.megabytes(), int(h))
        return None

    def run(self, limits: "Limits", phase: str = "") -> Outcome:
        """Search until a plan is found, the space is exhausted or a limit hits.

        The nodes it stores are charged to ``limits``; its node budget
        (``limits.nodes_left()``) ends the search at the same node on any
        machine.
        """
        first = self.start()
        if first is not None:
            limits.charge(first.nodes)
            limits.note_mb(first.peak_mb)
            return first
        left = limits.nodes_left()
        self.sc[LIMIT] = MAX_NODES if left is None else max(left, 1)
        budget = limits.pace()
        while True:
            code = search_chunk(self.mode, self.P, self.G, self.W, self.D, self.sc, self.C, budget)
            if code == FOUND:
                return self._outcome("solved", limits)
            if code == EXHAUSTED:
                return self._outcome("infeasible", limits)
            if code == GROW:
                status = self._grow(limits)
                if status is not None:
                    return self._outcome(status, limits)
                continue
            budget = limits.pace(budget)
            status = limits.check(int(self.sc[NODES]), self.megabytes())
            if status is not None:
                return self._outcome(status, limits)
            if self.D.next_table.shape[0] > 1 or 2 * (int(self.sc[NODES]) + 4) > self.D.table.shape[0]:
                self._move_table(MOVE_SLOTS, limits)
            limits.report(limits.spent + int(self.sc[NODES]), self.frontier(), self.best_h(), phase)

    def run_bounded(self, expansions: int) -> str:
        """Expand at most ``expansions`` nodes (RRT expansions): solved, infeasible or budget.

        Needs the root stored by :meth:`start`. The arrays are made large
        enough beforehand, so no limit is consulted.
        """
        self.reserve(int(self.sc[NODES]) + 4 * expansions + 8)
        code = search_chunk(self.mode, self.P, self.G, self.W, self.D, self.sc, self.C, expansions)
        if code == FOUND:
            return "solved"
        if code == EXHAUSTED:
            return "infeasible"
        return "budget"

    def reserve(self, nodes: int) -> None:
        """Grow the node arrays, heap and table so ``nodes`` nodes fit without a GROW."""
        if self.D.next_table.shape[0] > 1:
            self._move_table(int(self.sc[NODES]))
        D = self.D
        cap = D.states.shape[0]
        while cap < nodes + SLACK:
            cap *= 2
        table = D.table.shape[0]
        while 7 * table < 10 * (nodes + SLACK):
            table *= 2
        if cap > D.states.shape[0]:
            for name in ("states", "parent", "move", "g", "h", "flag", "heap"):
                arr = getattr(D, name)
                if arr.shape[0] > 1 and not (name == "heap" and self.mode == BFS):
                    _enlarge(arr, cap)
        if table > D.table.shape[0]:
            self.D = D._replace(table=self._filled(table, int(self.sc[NODES])))

    def frontier(self) -> int:
        if self.mode == BFS:
            return int(self.sc[NODES] - self.sc[HEAD])
        return int(self.sc[HEAPSIZE])

    def best_h(self) -> int | None:
        """The smallest h of a stored node (bfs: of the root and the children it evaluated)."""
        v = int(self.sc[BEST_H])
        return None if v >= 2**40 else v

    def goal_node(self) -> int:
        """The node a solved search ended at."""
        return int(self.sc[GOAL])

    def best_node(self) -> int:
        """The stored node with the smallest heuristic value seen."""
        return int(self.sc[BEST_NODE])

    def _outcome(self, status: str, limits: "Limits") -> Outcome:
        mb = self.megabytes()
        limits.note_mb(mb)
        limits.charge(int(self.sc[NODES]))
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
        if self.mode != BFS and D.flag[node] == TERMINAL and self.G.mode in (GD, CONFIG) and self.P.alt_stop:
            state = D.states[node]
            anchor = int(state.min())
            moves += "".join("NESW"[d] for d in slide_path(self.P.slide_dist, anchor, self.P.offs))
        return moves

    def state(self, node: int) -> np.ndarray:
        """The configuration of a stored node (internal tile order), without the final slide."""
        return self.D.states[node].copy()

    def final_state(self) -> np.ndarray:
        return self.D.states[int(self.sc[GOAL])].copy()
