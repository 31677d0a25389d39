"""Compiled evaluation of configurations: h_GD and the sound pruning rules.

Paper, Sec. III-A. A tile is *available* when its polyomino fits inside the
target X and can slide there (walls only). h_GD is the shortest-path
distance to X of the n-th nearest available tile, n = |X|: every step moves a
tile at most one cell closer, and the available set only shrinks, so h_GD
is consistent. A configuration is pruned (returns PRUNED) when it can never
lead to X: fewer than n available tiles; with no extra tiles, the largest
polyominoes cannot be packed into X together; with a seed, the seed's
polyomino leaves X.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .grid import inside, placement_masks, reaches_mask, shape_key
from .kernels import sort_range

PRUNED = -1
MIX = np.int64(0x5851F42D4C957F2D)


@njit(cache=True)
def cache_get(keys, vals, key):
    """Cached value for ``key`` or -1: a direct-mapped, lossy cache.

    Everything kept here can be recomputed, so a newer entry simply replaces
    an older one in its slot; memory stays fixed whatever the search does.
    """
    i = ((key * MIX) >> np.int64(17)) & (keys.shape[0] - 1)
    if vals[i] >= 0 and keys[i] == key:
        return vals[i]
    return np.int8(-1)


@njit(cache=True)
def cache_put(keys, vals, key, value):
    i = ((key * MIX) >> np.int64(17)) & (keys.shape[0] - 1)
    keys[i] = key
    vals[i] = value


@njit(cache=True)
def group_cells(pos, labels, count, psize, pstart, pcells):
    """Cells of each polyomino, sorted, as segments of ``pcells``."""
    for p in range(count):
        psize[p] = 0
    for i in range(pos.shape[0]):
        psize[labels[i]] += 1
    acc = 0
    for p in range(count):
        pstart[p] = acc
        acc += psize[p]
    pstart[count] = acc
    for p in range(count):
        psize[p] = 0
    for i in range(pos.shape[0]):
        p = labels[i]
        j = pstart[p] + psize[p]
        pcells[j] = pos[i]
        psize[p] += 1
    for p in range(count):
        sort_range(pcells, pstart[p], pstart[p + 1])


@njit(cache=True)
def relative(pcells, lo, hi, rel):
    """Offsets of a polyomino's sorted cells from its anchor (the first)."""
    a = pcells[lo]
    for k in range(hi - lo):
        rel[k] = pcells[lo + k] - a
    return hi - lo


@njit(cache=True, inline='always')
def fits_in_target(rel, size, key, P, C):
    """True if the shape fits inside X at some placement (cached per shape)."""
    v = cache_get(C.fit_keys, C.fit_vals, key)
    if v >= 0:
        return v == 1
    ok = False
    for t in range(P.target_cells.shape[0]):
        if inside(P.target_cells[t], rel, size, P.target_mask):
            ok = True
            break
    cache_put(C.fit_keys, C.fit_vals, key, np.int8(1 if ok else 0))
    return ok


@njit(cache=True, inline='always')
def can_reach_target(rel, size, key, anchor, P, W, C):
    """True if the shape at ``anchor`` slides into X (cached per component)."""
    ck = key ^ (np.int64(anchor) * MIX)
    v = cache_get(C.reach_keys, C.reach_vals, ck)
    if v >= 0:
        return v == 1
    found, visited = reaches_mask(rel, size, anchor, P.blocked, P.target_mask, P.offs, W.seen, W.queue)
    mark = np.int8(1 if found else 0)
    # Every anchor the search visited lies in the same translation component.
    for k in range(visited):
        cache_put(C.reach_keys, C.reach_vals, key ^ (np.int64(W.queue[k]) * MIX), mark)
    return found


@njit(cache=True, inline='always')
def available(rel, size, key, anchor, P, W, C):
    """True if the polyomino fits inside X and can slide there from ``anchor``."""
    ck = key ^ (np.int64(anchor) * MIX)
    v = cache_get(C.reach_keys, C.reach_vals, ck)
    if v >= 0:
        return v == 1
    if not fits_in_target(rel, size, key, P, C):
        cache_put(C.reach_keys, C.reach_vals, ck, np.int8(0))
        return False
    return can_reach_target(rel, size, key, anchor, P, W, C)


@njit(cache=True, inline='always')
def packs(P, W, C, keys, lo_list, nbig):
    """True if the ``nbig`` (<= 3) given polyominoes fit disjointly inside X."""
    ck = np.int64(nbig)
    for b in range(nbig):
        ck = (ck ^ keys[b]) * np.int64(0x100000001B3)
    v = cache_get(C.pack_keys, C.pack_vals, ck)
    if v >= 0:
        return v == 1
    m = W.masks
    cnt = np.zeros(3, dtype=np.int64)
    for b in range(nbig):
        lo = lo_list[b]
        size = relative(W.pcells, lo, lo + W.big_size[b], W.rel)
        cnt[b] = placement_masks(W.rel, size, P.target_cells, P.target_mask, P.bit_of, m[b])
    ok = False
    if nbig == 2:
        for i in range(cnt[0]):
            for j in range(cnt[1]):
                if m[0, i] & m[1, j] == 0:
                    ok = True
                    break
            if ok:
                break
    else:
        for i in range(cnt[0]):
            for j in range(cnt[1]):
                if m[0, i] & m[1, j] != 0:
                    continue
                u = m[0, i] | m[1, j]
                for k in range(cnt[2]):
                    if u & m[2, k] == 0:
                        ok = True
                        break
                if ok:
                    break
            if ok:
                break
    cache_put(C.pack_keys, C.pack_vals, ck, np.int8(1 if ok else 0))
    return ok


@njit(cache=True, inline='always')
def evaluate_gd(pos, labels, count, P, W, C):
    """``(h, aux, terminal)``: h_GD or PRUNED, a tie-breaker, the alternative stop.

    ``aux`` is the sum of the n smallest available distances: it orders the
    wide plateaus of h_GD. With the alternative stop condition (no extra
    tiles, no seed), a lone polyomino of X's shape that can slide to X is
    *terminal*: its h is the exact number of slides left.
    """
    n_target = P.target_cells.shape[0]
    n = pos.shape[0]
    if count == n and not P.has_seed:
        # all tiles single: each is available where it can reach X
        avail = 0
        for i in range(n):
            d = P.dist_x[pos[i]]
            if d >= 0:
                W.dbuf[avail] = d
                avail += 1
        if avail < n_target:
            return PRUNED, 0, False
        return nth_smallest(W.dbuf, avail, n_target)
    group_cells(pos, labels, count, W.psize, W.pstart, W.pcells)
    for p in range(count):
        W.seedpoly[p] = 0
    if P.has_seed:
        for i in range(n):
            if P.fixed[i]:
                W.seedpoly[labels[i]] = 1
    avail = 0
    nbig = 0
    for p in range(count):
        lo = W.pstart[p]
        hi = W.pstart[p + 1]
        size = hi - lo
        if W.seedpoly[p]:
            for k in range(lo, hi):
                if not P.target_mask[W.pcells[k]]:
                    return PRUNED, 0, False
                W.dbuf[avail] = 0
                avail += 1
            continue
        if size == 1:
            d = P.dist_x[W.pcells[lo]]
            if d >= 0:
                W.dbuf[avail] = d
                avail += 1
            continue
        if size > n_target:
            continue
        relative(W.pcells, lo, hi, W.rel)
        key = shape_key(W.rel, size)
        if P.alt_stop and count == 1 and key == P.x_key:
            left = P.slide_dist[W.pcells[lo]]
            if left < 0:
                return PRUNED, 0, False
            return left, left, True
        if not available(W.rel, size, key, W.pcells[lo], P, W, C):
            continue
        for k in range(lo, hi):
            W.dbuf[avail] = P.dist_x[W.pcells[k]]
            avail += 1
        if P.no_extra:
            # keep the three largest multi-tile polyominoes for the packing test
            slot = -1
            if nbig < 3:
                slot = nbig
                nbig += 1
            else:
                smallest = 0
                for b in range(1, 3):
                    if W.big_size[b] < W.big_size[smallest]:
                        smallest = b
                if W.big_size[smallest] < size:
                    slot = smallest
            if slot >= 0:
                W.big_size[slot] = size
                W.big_lo[slot] = lo
                W.big_key[slot] = key
    if avail < n_target:
        return PRUNED, 0, False
    if nbig >= 2 and n_target <= 64:
        # order the keys so the cache key does not depend on discovery order
        for i in range(1, nbig):
            j = i
            while j > 0 and W.big_key[j - 1] > W.big_key[j]:
                W.big_key[j - 1], W.big_key[j] = W.big_key[j], W.big_key[j - 1]
                W.big_lo[j - 1], W.big_lo[j] = W.big_lo[j], W.big_lo[j - 1]
                W.big_size[j - 1], W.big_size[j] = W.big_size[j], W.big_size[j - 1]
                j -= 1
        if not packs(P, W, C, W.big_key, W.big_lo, nbig):
            return PRUNED, 0, False
    return nth_smallest(W.dbuf, avail, n_target)


@njit(cache=True)
def nth_smallest(buf, count, n):
    """``(n-th smallest, sum of the n smallest, False)`` of ``buf[:count]``.

    Sorts that prefix in place.
    """
    sort_range(buf, 0, count)
    total = 0
    for i in range(n):
        total += buf[i]
    return buf[n - 1], total, False
