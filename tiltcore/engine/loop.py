"""The compiled search loop: one bounded chunk of expansions over a search's arrays.

:func:`search_chunk` expands nodes until it finds the goal, exhausts the
space, needs larger arrays or has done its chunk, and returns so that the
Python side (search.py) can check its limits between chunks. The slots of
``sc`` (NODES, HEAD, ...) are the scalars both sides read and write.

Most of a search's time goes to waiting for memory: the table and the
states are far larger than the caches. An expansion therefore makes all its
children before it looks any of them up, and breadth-first search makes the
next node's children before it looks up the last node's, so the loads they
need overlap. Breadth-first search evaluates h_GD (it only prunes with it)
just for children where a bond may have formed. The small kernels a child
goes through (moving, sorting, hashing, the table) are inlined into the loop
(``inline='always'``): a call between compiled functions passes every array
as several words, and a child made a dozen such calls.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .borrow import borrowed
from .configs import config_value
from .goal import CONFIG, GD, STEP, is_gd_goal, step_params
from .heuristics import PRUNED, gd_value, singles_value
from .kernels import (
    MASK_POLYS, any_of_size, assembled, bond_labels, canonicalize_at, clear_occupancy, fill_occupancy, low_mask,
    move_out, new_bond, poly_fronts, seed_count, stay_mask, step_positions, zobrist_at,
)
from .steps import step_value
from .store import LOW, heap_pop, heap_push, home, prefetch, slot_value, table_bits, table_find_at

BFS, ASTAR, GREEDY = 0, 1, 2
MODES = {"bfs": BFS, "astar": ASTAR, "greedy": GREEDY}
CONTINUE, FOUND, EXHAUSTED, GROW = 0, 1, 2, 3
OPEN, CLOSED, TERMINAL = 0, 1, 2
# scalar slots
NODES, HEAD, HEAPSIZE, EXPANDED, GOAL, BEST_H, PRUNED_COUNT, BEST_NODE, MOVED, WEIGHT, LIMIT = range(11)
#: A* weighs h by sc[WEIGHT] / WEIGHT_ONE in f (weighted A*; WEIGHT_ONE is plain A*).
WEIGHT_ONE = 64

Data = namedtuple("Data", "states parent move g h flag table heap next_table")
#: The ``budget`` of a chunk that only evaluates the configuration in ``W.kids[:n]`` (:func:`evaluate_root`).
ROOT = -1
#: The slots of ``sc`` such a chunk fills: assembled, h, aux, terminal.
ROOT_DONE, ROOT_H, ROOT_AUX, ROOT_TERM = GOAL, BEST_H, BEST_NODE, MOVED


NODE_BITS = np.int64(28)
NODE_MASK = np.int64((1 << 28) - 1)
#: Bit offset of f = g + h in an A* heap key (the lower bounds read it back).
F_SHIFT = 44
MAX_NODES = 1 << 28
#: Room a chunk keeps free in the node arrays before an expansion: the four
#: children of the expansion waiting for their lookups and the four of the next.
SLACK = 8


@njit(cache=True)
def heap_key(mode, g, h, aux, node, weight):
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
    fit_arrays = (G.x_cells, G.fit_dead)  # one argument: step_value takes as many as it can inline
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
    # With budget ROOT the configuration in kids[:nt] is evaluated as the only child of bank 0
    # and nothing is stored: the root goes through the same calls as every child, so the
    # heuristics are compiled once per goal type, not twice.
    rooting = budget == ROOT
    if rooting:
        bank[0, 0] = 1
        bank[0, 1] = 0
        kid_hash[0] = 0
        kid_dir[0] = 0
        kid_bond[0] = True
        pend = 0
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
            # parent's tile order and canonical (``raw`` only where a child may keep its
            # parent's labels); the table slots they need load side by side
            made = raw if reuse else kids
            nk = 0
            for d in range(4):
                idx = 4 * b + nk
                o = idx * nt
                if masked:
                    stay = stay_mask(d, count, walls, front)
                    if stay == everyone:
                        continue
                    move_out(pos, labels, stay, offs[d], made, o)
                    kid_bond[idx] = (not reuse) or new_bond(pos, raw, o, d, labels, kind, stick, offs, occ, stay, seeds)
                else:
                    # pstart and pcells are free until the children are valued
                    if not step_positions(pos, d, labels, count, fixed, blocked, offs, occ, blocked_poly, stack,
                                          pstart, pcells, child):
                        continue
                    for t in range(nt):
                        made[o + t] = child[t]
                    kid_bond[idx] = True
                if reuse:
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
                    sc[HEAPSIZE] = heap_push(heap, sc[HEAPSIZE], heap_key(mode, g, hs[existing], 0, existing, sc[WEIGHT]))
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
                    alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds, fit_arrays,
                )
            elif not goal and cfg_goal and hv != PRUNED and not term:
                hv, aux, term = config_value(
                    child, labels2, ccount, goal_mode, kind, group_start, psize, pstart, pcells,
                    cfg_state, cfg_dist, cfg_kmin, cfg_occ, cfg_label,
                )
            clear_occupancy(child, occ2)
            if rooting:
                sc[ROOT_DONE] = 1 if goal else 0
                sc[ROOT_H] = hv
                sc[ROOT_AUX] = aux
                sc[ROOT_TERM] = 1 if term else 0
                return FOUND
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
                sc[HEAPSIZE] = heap_push(heap, sc[HEAPSIZE], heap_key(mode, g, hv, aux, n, sc[WEIGHT]))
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


def new_data(cap: int, n: int, dtype: type, mode: int) -> Data:
    """Node arrays for ``cap`` nodes of ``n`` tiles; g and h only for A*, flags and a heap only off breadth-first."""
    astar, heap = mode == ASTAR, mode != BFS
    return Data(
        np.zeros((cap, n), dtype), np.zeros(cap, np.int32), np.zeros(cap, np.int8),
        np.zeros(cap if astar else 1, np.int32), np.zeros(cap if astar else 1, np.int32),
        np.zeros(cap if heap else 1, np.uint8), np.zeros(cap * 2, np.uint32), np.zeros(cap if heap else 8, np.int64),
        np.zeros(1, np.uint32),
    )


def evaluate_root(pos: np.ndarray, P, G, W, C) -> tuple[bool, int, int, bool]:
    """``(assembled, h, aux, terminal)`` of one configuration: a search's root, or a planner's probe.

    It runs as a chunk with budget ROOT on node arrays of one row, through
    the loop's own calls to the heuristics.
    """
    n = pos.shape[0]
    sc = np.zeros(LIMIT + 1, np.int64)
    W.kids[:n] = pos
    search_chunk(GREEDY, P, G, W, new_data(1, n, W.kids.dtype, GREEDY), sc, C, ROOT)
    return bool(sc[ROOT_DONE]), int(sc[ROOT_H]), int(sc[ROOT_AUX]), bool(sc[ROOT_TERM])
