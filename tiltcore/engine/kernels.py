"""Compiled kernels of the tilt rules: bonding, one step, canonical form, hashing.

Every position is a cell index on the board padded with a wall border:
``cell = (y + 1) * pw + (x + 1)`` with ``pw = width + 2``. Tiles are described
by a *kind* (equal glues and fixedness, hence interchangeable); the glue
rules are folded into ``stick[d, a, b]``: a tile of kind ``a`` bonds with a
tile of kind ``b`` standing next to it in direction ``d``.

These are the only implementation of the rules: the simulator, the viewer
and every planner call them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Cell offsets per direction index (N, E, S, W) are ``(-pw, 1, pw, -1)``.
N, E, S, W = 0, 1, 2, 3


@njit(cache=True)
def direction_offsets(pw):
    out = np.empty(4, dtype=np.int64)
    out[0] = -pw
    out[1] = 1
    out[2] = pw
    out[3] = -1
    return out


@njit(cache=True, inline='always')
def fill_occupancy(pos, occ):
    """Write ``tile index + 1`` into ``occ`` at every tile's cell."""
    for i in range(pos.shape[0]):
        occ[pos[i]] = i + 1


@njit(cache=True, inline='always')
def clear_occupancy(pos, occ):
    for i in range(pos.shape[0]):
        occ[pos[i]] = 0


@njit(cache=True)
def bond_labels(pos, kind, fixed, has_seed, stick, offs, occ, labels, stack):
    """Label each tile with its polyomino (0..count-1); return the count.

    ``occ`` must hold the occupancy of ``pos``. Without a seed, polyominoes are
    the components of sticking neighbours; with a seed only the component
    reached from a fixed tile bonds, every other tile stays single.
    """
    n = pos.shape[0]
    for i in range(n):
        labels[i] = -1
    count = 0
    for i in range(n):
        if labels[i] >= 0:
            continue
        if has_seed and not fixed[i]:
            continue
        labels[i] = count
        top = 0
        stack[top] = i
        top += 1
        while top > 0:
            top -= 1
            t = stack[top]
            kt = kind[t]
            for d in range(4):
                j = occ[pos[t] + offs[d]] - 1
                if j >= 0 and labels[j] < 0 and stick[d, kt, kind[j]]:
                    labels[j] = count
                    stack[top] = j
                    top += 1
        count += 1
    if has_seed:
        for i in range(n):
            if labels[i] < 0:
                labels[i] = count
                count += 1
    return count


@njit(cache=True)
def step_positions(pos, d, labels, count, fixed, blocked, offs, occ, blocked_poly, stack, start, members, out):
    """Move every polyomino one cell in direction ``d`` unless it is blocked.

    A polyomino is blocked by a blocked cell in front of one of its tiles, by
    a blocked polyomino in front of it (chains propagate), or by being fixed.
    ``occ`` must hold the occupancy of ``pos``. Writes the new positions to
    ``out`` and returns True if anything moved. ``start`` (``count + 1``
    entries) and ``members`` (one per tile) take each polyomino's tiles side
    by side, so that a chain visits every tile once rather than every tile
    once per blocked polyomino (tens of tiles pressed against a wall).
    """
    n = pos.shape[0]
    off = offs[d]
    for p in range(count + 1):
        start[p] = 0
    for i in range(n):
        start[labels[i] + 1] += 1
    for p in range(count):
        start[p + 1] += start[p]
        stack[p] = start[p]  # where the next tile of p goes
    for i in range(n):
        p = labels[i]
        members[stack[p]] = i
        stack[p] += 1
    for p in range(count):
        blocked_poly[p] = 0
    top = 0
    for i in range(n):
        p = labels[i]
        if blocked_poly[p]:
            continue
        if fixed[i] or blocked[pos[i] + off]:
            blocked_poly[p] = 1
            stack[top] = p
            top += 1
    while top > 0:
        top -= 1
        p = stack[top]
        for k in range(start[p], start[p + 1]):
            j = occ[pos[members[k]] - off] - 1
            if j >= 0:
                q = labels[j]
                if not blocked_poly[q]:
                    blocked_poly[q] = 1
                    stack[top] = q
                    top += 1
    moved = False
    for i in range(n):
        if blocked_poly[labels[i]]:
            out[i] = pos[i]
        else:
            out[i] = pos[i] + off
            moved = True
    return moved


@njit(cache=True, inline='always')
def sort_range(a, lo, hi):
    """Insertion sort of ``a[lo:hi]`` in place: the ranges here hold a few dozen values."""
    for i in range(lo + 1, hi):
        v = a[i]
        j = i - 1
        while j >= lo and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@njit(cache=True)
def canonicalize(pos, group_start):
    """Sort positions inside each group of interchangeable tiles, in place."""
    for g in range(group_start.shape[0] - 1):
        sort_range(pos, group_start[g], group_start[g + 1])


@njit(cache=True)
def zobrist_hash(pos, kind, zobrist):
    """Order-free hash: tiles of one kind on the same cells hash alike."""
    h = np.int64(0)
    for i in range(pos.shape[0]):
        h ^= zobrist[kind[i], pos[i]]
    return h


@njit(cache=True)
def assembled(labels, count, pos, target_mask, target_size, sizes):
    """True if one polyomino covers exactly the target cells."""
    for p in range(count):
        sizes[p] = 0
    for i in range(pos.shape[0]):
        sizes[labels[i]] += 1
    for p in range(count):
        if sizes[p] != target_size:
            continue
        ok = True
        for i in range(pos.shape[0]):
            if labels[i] == p and not target_mask[pos[i]]:
                ok = False
                break
        if ok:
            return True
    return False


@njit(cache=True)
def full_step(pos, d, kind, fixed, has_seed, stick, blocked, offs, occ, labels, blocked_poly, stack, start, members,
              out):
    """One step from scratch: bond, move; returns whether anything moved."""
    fill_occupancy(pos, occ)
    count = bond_labels(pos, kind, fixed, has_seed, stick, offs, occ, labels, stack)
    moved = step_positions(pos, d, labels, count, fixed, blocked, offs, occ, blocked_poly, stack, start, members, out)
    clear_occupancy(pos, occ)
    return moved


@njit(cache=True)
def labels_of(pos, kind, fixed, has_seed, stick, offs, occ, labels, stack):
    """Polyomino labels of a configuration; returns their count."""
    fill_occupancy(pos, occ)
    count = bond_labels(pos, kind, fixed, has_seed, stick, offs, occ, labels, stack)
    clear_occupancy(pos, occ)
    return count


@njit(cache=True)
def replay_states(pos, moves, kind, fixed, has_seed, stick, blocked, offs, group_start, target_mask, target_size,
                  occ, labels, blocked_poly, stack, start, members, sizes, out):
    """Play direction indices ``moves`` from ``pos``; canonical states into ``out[0..len]``.

    Returns the index of the first assembled state, or -1.
    """
    n = pos.shape[0]
    cur = pos.copy()
    nxt = pos.copy()
    canonicalize(cur, group_start)
    out[0, :] = cur
    first = -1
    for k in range(moves.shape[0] + 1):
        if k > 0:
            if full_step(cur, moves[k - 1], kind, fixed, has_seed, stick, blocked, offs, occ, labels, blocked_poly,
                         stack, start, members, nxt):
                for i in range(n):
                    cur[i] = nxt[i]
                canonicalize(cur, group_start)
            out[k, :] = cur
        if first < 0:
            count = labels_of(cur, kind, fixed, has_seed, stick, offs, occ, labels, stack)
            if assembled(labels, count, cur, target_mask, target_size, sizes):
                first = k
    return first


#: Polyominoes a step can tell apart in one int64 mask; more go through step_positions.
MASK_POLYS = 63


@njit(cache=True, inline='always')
def low_mask(count):
    """Mask of bits ``0..count-1`` for 1 <= count <= 63, with no signed overflow on the way."""
    half = np.int64(1) << (count - 1)
    return half - 1 + half


@njit(cache=True)
def poly_fronts(pos, labels, count, fixed, blocked, offs, occ, walls, front):
    """What stops each polyomino, per direction; the four steps of a configuration share it.

    ``walls[d]``: mask of the polyominoes with a tile that is fixed or faces a
    blocked cell in direction ``d``; ``front[d, p]``: mask of the other
    polyominoes with a tile right in front of one of ``p``'s. Needs
    ``count <= MASK_POLYS`` and ``occ`` holding the occupancy of ``pos``.
    """
    for d in range(4):
        walls[d] = 0
        for p in range(count):
            front[d, p] = 0
    for i in range(pos.shape[0]):
        li = labels[i]
        bit = np.int64(1) << li
        for d in range(4):
            q = pos[i] + offs[d]
            if fixed[i] or blocked[q]:
                walls[d] |= bit
            j = occ[q] - 1
            if j >= 0 and labels[j] != li:
                front[d, li] |= np.int64(1) << labels[j]


@njit(cache=True, inline='always')
def stay_mask(d, count, walls, front):
    """Mask of the polyominoes a step in ``d`` leaves in place (see step_positions):
    those blocked by a wall, and then those with one that stays in front."""
    m = walls[d]
    while True:
        grown = m
        for p in range(count):
            grown |= np.int64((front[d, p] & m) != 0) << p
        if grown == m:
            return m
        m = grown


@njit(cache=True, inline='always')
def move_out(pos, labels, stay, off, out, o):
    """Positions after a step into ``out[o:o + n]``: tiles of the polyominoes
    outside mask ``stay`` move by ``off``.

    The search keeps its children in one flat buffer and passes offsets: a
    row view per child would cost a reference count round trip each.
    """
    for i in range(pos.shape[0]):
        out[o + i] = pos[i] + off * (1 - ((stay >> labels[i]) & 1))


@njit(cache=True, inline='always')
def canonicalize_at(a, o, group_start):
    """:func:`canonicalize` of the state in ``a[o:o + n]``."""
    for g in range(group_start.shape[0] - 1):
        sort_range(a, o + group_start[g], o + group_start[g + 1])


@njit(cache=True, inline='always')
def zobrist_at(a, o, kind, zobrist):
    """:func:`zobrist_hash` of the state in ``a[o:o + n]``."""
    h = np.int64(0)
    for i in range(kind.shape[0]):
        h ^= zobrist[kind[i], a[o + i]]
    return h


@njit(cache=True)
def any_of_size(labels, count, size, sizes):
    """True if some polyomino has ``size`` tiles."""
    for p in range(count):
        sizes[p] = 0
    for i in range(labels.shape[0]):
        sizes[labels[i]] += 1
    for p in range(count):
        if sizes[p] == size:
            return True
    return False


@njit(cache=True)
def seed_count(labels, fixed, has_seed):
    """How many polyominoes hold a seed tile (0 without a seed): labels below it."""
    seeds = 0
    if has_seed:
        for i in range(labels.shape[0]):
            if fixed[i] and labels[i] >= seeds:
                seeds = labels[i] + 1
    return seeds


@njit(cache=True)
def new_bond(pos, out, o, d, labels, kind, stick, offs, occ, stay, seeds):
    """True if a step changed the polyominoes: some moved tile stands next to a
    tile of another polyomino that its glue sticks to.

    ``out[o:o + n]`` is the step of ``pos`` in direction ``d``, mask ``stay`` the
    polyominoes that stayed (stay_mask), ``occ`` the occupancy of ``pos``. Two tiles that stayed keep their neighbours, and so do two of
    one polyomino, so every new contact involves a moved tile. With a seed,
    ``seeds`` is the number of seed polyominoes (they take the first labels,
    see bond_labels; else 0): only a contact with one of them bonds.
    """
    off = offs[d]
    for i in range(pos.shape[0]):
        li = labels[i]
        if (stay >> li) & 1:
            continue
        ki = kind[i]
        for e in range(4):
            q = out[o + i] + offs[e]
            j = occ[q - off] - 1  # a moved tile now at q
            if j < 0 or (stay >> labels[j]) & 1:
                j = occ[q] - 1  # else a tile that stayed at q
                if j < 0 or not (stay >> labels[j]) & 1:
                    continue
            if labels[j] != li and (seeds == 0 or labels[j] < seeds) and stick[e, ki, kind[j]]:
                return True
    return False
