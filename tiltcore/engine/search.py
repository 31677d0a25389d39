"""The compiled search over configurations: breadth-first, A* and greedy.

What a search looks for is its goal (goals.py): the target assembled
(h_GD), one step of incremental construction, or a given configuration.
States are rows of tile cells in canonical form (interchangeable tiles
sorted), stored in one 2-D array with a parent index, the move that made
them, g and h per node. The frontier is the node array itself for
breadth-first search and an int64 heap otherwise; duplicates are found in
an open-addressing table (store.py). The kernel runs a bounded chunk of
expansions and returns, so the Python side can check the deadline, the stop
flag and the memory budget, grow the arrays, and report progress between
chunks.

Most of a search's time goes to waiting for memory: the table and the
states are far larger than the caches. An expansion therefore makes all its
children before it looks any of them up, and breadth-first search makes the
next node's children before it looks up the last node's, so the loads they
need overlap. Breadth-first search evaluates h_GD (it only prunes with it)
just for children where a bond may have formed.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .arrays import Arrays
from .borrow import borrowed
from .goals import (
    CONFIG, GD, STEP, Goal, config_value, empty_goal, evaluate_config, evaluate_step, goal_bytes, is_gd_goal,
    step_params, step_value,
)
from .grid import slide_path
from .heuristics import PRUNED, evaluate_gd, gd_value, singles_value
from .kernels import (
    MASK_POLYS, any_of_size, assembled, bond_labels, canonicalize, canonicalize_at, clear_occupancy, fill_occupancy,
    low_mask, move_out, new_bond, poly_fronts, seed_count, stay_mask, step_positions, zobrist_at, zobrist_hash,
)
# the problem's arrays are made in problem.py; their names stay importable from here
from .problem import (  # noqa: F401
    TABLE_DRAWS, Caches, Problem, Work, make_problem, make_work, new_caches, no_tilings, projected, tiling_table,
)
from .store import (
    LOW, heap_pop, heap_push, home, prefetch, slot_value, table_bits, table_fill, table_find, table_find_at,
)

if TYPE_CHECKING:  # the planners hand in their Limits; the engine only calls it
    from ..planners.base import Limits

BFS, ASTAR, GREEDY = 0, 1, 2
MODES = {"bfs": BFS, "astar": ASTAR, "greedy": GREEDY}
CONTINUE, FOUND, EXHAUSTED, GROW = 0, 1, 2, 3
OPEN, CLOSED, TERMINAL = 0, 1, 2
# scalar slots
NODES, HEAD, HEAPSIZE, EXPANDED, GOAL, BEST_H, PRUNED_COUNT, BEST_NODE, MOVED, WEIGHT, LIMIT = range(11)
#: A* weighs h by sc[WEIGHT] / WEIGHT_ONE in f (weighted A*; WEIGHT_ONE is plain A*).
WEIGHT_ONE = 64
#: Nodes put into the next table per pause between chunks while the table grows.
MOVE_SLOTS = 1 << 18

Data = namedtuple("Data", "states parent move g h flag table heap next_table")


NODE_BITS = np.int64(28)
NODE_MASK = np.int64((1 << 28) - 1)
#: Bit offset of f = g + h in an A* heap key (the lower bounds read it back).
F_SHIFT = 44
MAX_NODES = 1 << 28
#: Room a chunk keeps free in the node arrays before an expansion: the four
#: children of the expansion waiting for their lookups and the four of the next.
SLACK = 8


@njit(cache=True)
def _key(mode, g, h, aux, node, weight):
    """Heap key: A* orders by f = g + h (h weighed by ``weight / WEIGHT_ONE``), then h; greedy by h, then aux.

    Among equals the newest node comes first. Fields are clamped to their bits.
    """
    tie = NODE_MASK - np.int64(node)
    h = min(np.int64(h), np.int64((1 << 15) - 1))
    if mode == ASTAR:
        f = min(np.int64(g) + (h * weight) // WEIGHT_ONE, np.int64((1 << 19) - 1))
        hh = min(h, np.int64((1 << 16) - 1))
        return (f << np.int64(F_SHIFT)) | (hh << NODE_BITS) | tie
    a = min(np.int64(aux), np.int64((1 << 20) - 1))
    return (h << np.int64(48)) | (a << NODE_BITS) | tie


@njit(cache=True, inline='always')
def _evaluate(child, labels, count, P, G, W, C):
    """``(h, aux, terminal)`` of a new configuration under the search's goal."""
    if is_gd_goal(G) or G.mode == GD:
        if not P.prune:
            return 0, 0, False
        return evaluate_gd(child, labels, count, P, W, C)
    if G.mode == STEP:
        return evaluate_step(child, labels, count, P, G, W)
    if G.mode == CONFIG and P.prune:
        h, aux, term = evaluate_gd(child, labels, count, P, W, C)
        if h == PRUNED or term:
            return h, aux, term
    return evaluate_config(child, labels, count, P, G, W)


@njit(cache=True)
def search_chunk(mode, P, G, W, D, sc, C, budget):
    """Expand up to ``budget`` nodes; returns CONTINUE, FOUND, EXHAUSTED or GROW.

    It also returns CONTINUE as soon as an expansion has stored
    ``sc[LIMIT]`` nodes or more, so a node budget ends a search at the
    same node however its work is cut into chunks.
    """
    # The caller holds every array until the chunk returns, so the loop
    # borrows them (borrow.py): handing them on to kernels counts nothing.
    P, G, W, D, C, sc = borrowed(P), borrowed(G), borrowed(W), borrowed(D), borrowed(C), borrowed(sc)
    # Arrays are taken out of the tuples once, for short names in the loop.
    blocked, offs, kind, fixed, stick = P.blocked, P.offs, P.kind, P.fixed, P.stick
    group_start, target_mask, zobrist, has_seed = P.group_start, P.target_mask, P.zobrist, P.has_seed
    hash_kind, cols = P.hash_kind, P.cols
    occ, occ2, labels, labels2 = W.occ, W.occ2, W.labels, W.labels2
    blocked_poly, stack, sizes, child, pos = W.blocked_poly, W.stack, W.sizes, W.child, W.cur
    kids, raw, kid_hash, kid_dir, kid_bond, walls, front = W.kids, W.raw, W.kid_hash, W.kid_dir, W.kid_bond, W.walls, W.front
    bank, blabels = W.bank, W.blabels
    states, parent, move, gs, hs, flag, table, heap = D.states, D.parent, D.move, D.g, D.h, D.flag, D.table, D.heap
    bits = table_bits(table)
    low = (np.int64(1) << bits) - 1
    nt = states.shape[1]
    exact = cols.shape[0] == nt  # states told apart by every tile
    flat = states.reshape(-1)  # for prefetching rows; no row views inside the loop
    # the arrays gd_value takes besides those above
    target_cells, dist_x, slide_dist, bit_of = P.target_cells, P.dist_x, P.slide_dist, P.bit_of
    dbuf, psize, pstart, pcells, rel, queue, seen, masks, big = (
        W.dbuf, W.psize, W.pstart, W.pcells, W.rel, W.queue, W.seen, W.masks, W.big
    )
    lossy_keys, lossy_vals, shape_table, shape_rel, shape_reach, shape_used = (
        C.lossy_keys, C.lossy_vals, C.shape_table, C.shape_rel, C.shape_reach, C.shape_used
    )
    tilings = P.tilings
    alt_key = P.alt_key
    # the goal's arrays (incremental steps, configurations), likewise once
    next_rel, next_kinds, sub_reach, next_reach = G.next_rel, G.next_kinds, G.sub_reach, G.next_reach
    d_area, dfp, dfp2, dmaps, dkeys = G.d_area, G.dfp, G.dfp2, G.dmaps, G.dkeys
    cfg_state, cfg_dist, cfg_kmin, cfg_occ, cfg_label = G.cfg_state, G.cfg_dist, G.cfg_kmin, G.cfg_occ, G.cfg_label
    alt_dest, alt_rel, alt_kinds, alt_reach, alt_need = G.alt_dest, G.alt_rel, G.alt_kinds, G.alt_reach, G.alt_need
    left, sub_rel, sub_kinds = G.left, G.sub_rel, G.sub_kinds
    sp = step_params(G)  # the goal's scalars: G itself is not handed on inside the loop
    goal_mode = G.mode
    n_target = target_cells.shape[0]
    # goals other than "X assembled" end only at terminal configurations
    assemble_goal = is_gd_goal(G) or goal_mode == GD or goal_mode == CONFIG
    gd_goal = is_gd_goal(G)
    plain_gd = (gd_goal or goal_mode == GD) and P.prune
    # h_GD first (configurations prune with it too), then the goal's own value
    use_gd = plain_gd or (goal_mode == CONFIG and P.prune)
    step_goal = not gd_goal and goal_mode == STEP
    cfg_goal = not gd_goal and goal_mode != GD and goal_mode != STEP
    fcap = G.fcap
    # Breadth-first search uses h only to prune, and whether h_GD prunes depends
    # on the polyominoes alone (their shapes, kinds and translation components,
    # none of which a step changes unless a bond forms): a child whose
    # polyominoes are its parent's is not evaluated (its parent was not pruned).
    reuse = mode == BFS and plain_gd and alt_key == 0
    n = sc[NODES]
    done = 0
    # Breadth-first search runs one expansion ahead: the children of the node
    # expanded last wait in bank ``pend`` (-1: none) while the next node's are
    # made, so the table slots they need arrive in the meantime. Lookups and
    # insertions keep their order, so the nodes are stored as without it.
    pend = -1
    b = 0
    while True:
        start = done < budget
        if start and (n + SLACK > states.shape[0] or n + SLACK >= MAX_NODES or sc[HEAPSIZE] + 4 > heap.shape[0]
                      or 10 * (n + SLACK) > 7 * table.shape[0]):
            start = False
            if pend < 0:
                sc[NODES] = n
                return GROW
        node = -1
        if start:
            if mode == BFS:
                if sc[HEAD] < n:
                    node = sc[HEAD]
                    sc[HEAD] += 1
                elif pend < 0:
                    sc[NODES] = n
                    return EXHAUSTED
            else:
                while sc[HEAPSIZE] > 0:
                    key, size = heap_pop(heap, sc[HEAPSIZE])
                    sc[HEAPSIZE] = size
                    cand = NODE_MASK - (key & NODE_MASK)
                    if flag[cand] != CLOSED:
                        node = cand
                        break
                if node < 0:
                    sc[NODES] = n
                    return EXHAUSTED
                if flag[node] == TERMINAL:
                    sc[GOAL] = node
                    sc[NODES] = n
                    return FOUND
                flag[node] = CLOSED
        elif pend < 0:
            sc[NODES] = n
            return CONTINUE
        if pend >= 0:  # the states of the waiting children's first candidates in the table
            _prefetch_candidates(pend, bank, table, bits, low, flat, nt, kid_hash)
        if node >= 0:
            # -- make the children of ``node`` in bank b --------------------------------------
            for t in range(nt):
                pos[t] = states[node, t]
            fill_occupancy(pos, occ)
            count = bond_labels(pos, kind, fixed, has_seed, stick, offs, occ, labels, stack)
            if mode == ASTAR and assemble_goal and assembled(labels, count, pos, target_mask, n_target, sizes):
                clear_occupancy(pos, occ)
                sc[GOAL] = node
                sc[NODES] = n
                return FOUND
            seeds = seed_count(labels, fixed, has_seed) if reuse else 0
            masked = count <= MASK_POLYS
            if masked:
                poly_fronts(pos, labels, count, fixed, blocked, offs, occ, walls, front)
            everyone = low_mask(count)
            # ``raw`` and ``kids`` hold child k of bank b at offset (4 b + k) * nt, in the
            # parent's tile order and canonical; the table slots they need load side by side
            nk = 0
            for d in range(4):
                idx = 4 * b + nk
                o = idx * nt
                if masked:
                    stay = stay_mask(d, count, walls, front)
                    if stay == everyone:
                        continue
                    move_out(pos, labels, stay, offs[d], raw, o)
                    kid_bond[idx] = (not reuse) or new_bond(pos, raw, o, d, labels, kind, stick, offs, occ, stay, seeds)
                else:
                    if not step_positions(pos, d, labels, count, fixed, blocked, offs, occ, blocked_poly, stack, child):
                        continue
                    for t in range(nt):
                        raw[o + t] = child[t]
                    kid_bond[idx] = True
                for t in range(nt):
                    kids[o + t] = raw[o + t]
                canonicalize_at(kids, o, group_start)
                hsh = zobrist_at(kids, o, hash_kind, zobrist)
                kid_hash[idx] = hsh
                kid_dir[idx] = d
                prefetch(table, home(hsh, bits))
                nk += 1
            clear_occupancy(pos, occ)
            bank[b, 0] = nk
            bank[b, 1] = node
            bank[b, 2] = count
            # children that keep the parent's polyominoes can be assembled only if one has |X| tiles
            bank[b, 3] = any_of_size(labels, count, n_target, sizes) if reuse else 1
            if bank[b, 3]:
                for t in range(nt):
                    blabels[b * nt + t] = labels[t]
            done += 1
        if mode == BFS:
            c = pend
            pend = b if node >= 0 else -1
            if node >= 0:
                b = 1 - b
        else:
            c = b
            _prefetch_candidates(c, bank, table, bits, low, flat, nt, kid_hash)
        if c < 0:
            continue
        # -- look up and store the children in bank c -------------------------------------------
        node = bank[c, 1]
        g = gs[node] + 1 if mode == ASTAR else 0
        for k in range(bank[c, 0]):
            idx = 4 * c + k
            o = idx * nt
            hsh = kid_hash[idx]
            d = kid_dir[idx]
            slot, existing = table_find_at(table, bits, states, kids, o, hsh, cols)
            if existing >= 0:
                # a shorter way to a state told apart by some tiles only may
                # lead elsewhere: the node keeps the way to its own state
                if mode == ASTAR and exact and flag[existing] != CLOSED and g < gs[existing]:
                    gs[existing] = g
                    parent[existing] = node
                    move[existing] = d
                    sc[HEAPSIZE] = heap_push(heap, sc[HEAPSIZE], _key(mode, g, hs[existing], 0, existing, sc[WEIGHT]))
                continue
            for t in range(nt):
                states[n, t] = kids[o + t]
            if not kid_bond[idx]:
                # the parent's polyominoes, labelled in the parent's tile order as ``raw`` is
                parent[n] = node
                move[n] = d
                table[slot] = slot_value(hsh, n, bits)
                n += 1
                if bank[c, 3] and assembled(
                    blabels[c * nt:(c + 1) * nt], bank[c, 2], raw[o:o + nt], target_mask, n_target, sizes,
                ):
                    sc[GOAL] = n - 1
                    sc[NODES] = n
                    return FOUND
                continue
            for t in range(nt):
                child[t] = kids[o + t]
            # occ2 holds the child's occupancy until it is evaluated
            fill_occupancy(child, occ2)
            ccount = bond_labels(child, kind, fixed, has_seed, stick, offs, occ2, labels2, stack)
            goal = mode != ASTAR and assemble_goal and assembled(labels2, ccount, child, target_mask, n_target, sizes)
            hv = 0
            aux = 0
            term = False
            if not goal and use_gd:
                done_h, hv, aux = singles_value(child, labels2, ccount, n_target, dist_x, fixed, target_mask, has_seed, dbuf)
                if not done_h:
                    hv, aux, term = gd_value(
                        child, labels2, ccount, occ2, kind, tilings,
                        target_cells, target_mask, dist_x, alt_key, slide_dist, blocked, offs, bit_of,
                        dbuf, psize, pstart, pcells, rel, queue, seen, masks, big,
                        lossy_keys, lossy_vals, shape_table, shape_rel, shape_reach, shape_used,
                    )
            if not goal and step_goal:
                hv, aux, term = step_value(
                    child, labels2, ccount, sp, kind, has_seed, blocked, offs, psize, pstart, pcells, queue,
                    next_rel, next_kinds, sub_reach, next_reach, d_area, dfp, dfp2, dmaps, dkeys,
                    alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds,
                )
            elif not goal and cfg_goal and hv != PRUNED and not term:
                hv, aux, term = config_value(
                    child, labels2, ccount, goal_mode, kind, group_start, psize, pstart, pcells,
                    cfg_state, cfg_dist, cfg_kmin, cfg_occ, cfg_label,
                )
            clear_occupancy(child, occ2)
            if not goal and (hv == PRUNED or (not gd_goal and mode == ASTAR and g + hv >= fcap)):
                sc[PRUNED_COUNT] += 1
                continue
            parent[n] = node
            move[n] = d
            if mode == ASTAR:
                gs[n] = g
                hs[n] = hv
            if mode != BFS:
                flag[n] = TERMINAL if term else OPEN
            table[slot] = slot_value(hsh, n, bits)
            if hv < sc[BEST_H]:
                sc[BEST_H] = hv
                sc[BEST_NODE] = n
            if goal or (term and mode != ASTAR):
                sc[GOAL] = n
                sc[NODES] = n + 1
                return FOUND
            if mode != BFS:
                sc[HEAPSIZE] = heap_push(heap, sc[HEAPSIZE], _key(mode, g, hv, aux, n, sc[WEIGHT]))
            n += 1
        sc[EXPANDED] += 1
        if n >= sc[LIMIT]:
            if pend >= 0:  # the next node's children wait unstored: it goes back to the queue
                sc[HEAD] -= 1
            sc[NODES] = n
            return CONTINUE


@njit(cache=True, inline='always')
def _prefetch_candidates(c, bank, table, bits, low, flat, nt, kid_hash):
    """Start loading the stored state of the first candidate slot of each child in bank ``c``."""
    for k in range(bank[c, 0]):
        hsh = kid_hash[4 * c + k]
        v = np.int64(table[home(hsh, bits)])
        if v != 0 and (v & ~low) == (hsh & LOW & ~low):
            prefetch(flat, ((v & low) - 1) * nt)


@njit(cache=True)
def evaluate_root(pos, P, G, W, C):
    """``(assembled, h, aux, terminal)`` of a configuration, for the search root."""
    fill_occupancy(pos, W.occ)
    count = bond_labels(pos, P.kind, P.fixed, P.has_seed, P.stick, P.offs, W.occ, W.labels, W.stack)
    clear_occupancy(pos, W.occ)
    if (G.mode == GD or G.mode == CONFIG) and assembled(W.labels, count, pos, P.target_mask, P.target_cells.shape[0], W.sizes):
        return True, 0, 0, False
    h, aux, term = _evaluate(pos, W.labels, count, P, G, W, C)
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
        astar, heap = self.mode == ASTAR, self.mode != BFS
        self.D = Data(
            np.zeros((cap, a.n), a.dtype), np.zeros(cap, np.int32), np.zeros(cap, np.int8),
            np.zeros(cap if astar else 1, np.int32), np.zeros(cap if astar else 1, np.int32),
            np.zeros(cap if heap else 1, np.uint8), np.zeros(cap * 2, np.uint32), np.zeros(cap if heap else 8, np.int64),
            np.zeros(1, np.uint32),
        )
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
            self.sc[HEAPSIZE] = heap_push(D.heap, 0, _key(self.mode, 0, h, aux, 0, self.sc[WEIGHT]))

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
