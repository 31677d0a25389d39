"""Compiled evaluation of configurations: h_GD and the sound pruning rules.

Paper, Sec. III-A. A tile is *available* when its polyomino fits inside the
target X and can slide there (walls only). h_GD is the shortest-path
distance to X of the n-th nearest available tile, n = |X|: every step moves a
tile at most one cell closer, and the available set only shrinks, so h_GD
is consistent. A configuration is pruned (returns PRUNED) when it can never
lead to X: fewer than n available tiles; with no extra tiles, the largest
polyominoes cannot be packed into X together; with a seed, the seed's
polyomino leaves X.

Availability of a multi-tile polyomino is one bit of its shape's reach map:
for every shape that fits in X (a sub-polyomino of X, so there are few), a
bit map over all anchors from which it slides into X, made once per search
the first time the shape is seen. Without a seed the polyomino's tiles must
also sit, kinds included, in one of the tilings of X whose tiles all bond:
bonds never break, so a polyomino that sits in none can never be part of
X. Both refinements only ever remove tiles from the available set, and a
polyomino only grows, so h_GD stays consistent.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .grid import fits, inside, placement_masks, reaches_mask
from .keys import keys_key, kinds_key, salted, shape_key, slot_of
from .kernels import sort_range

PRUNED = -1
SIZE, LO, KEY = 0, 1, 2  # rows of the largest-polyominoes buffer ``big``


@njit(cache=True)
def cache_get(keys, vals, key):
    """Cached value for ``key`` or -1: a direct-mapped, lossy cache.

    Everything kept here can be recomputed, so a newer entry simply replaces
    an older one in its slot; memory stays fixed whatever the search does.
    """
    i = slot_of(key, keys.shape[0] - 1)
    if vals[i] >= 0 and keys[i] == key:
        return vals[i]
    return np.int8(-1)


@njit(cache=True)
def cache_put(keys, vals, key, value):
    i = slot_of(key, keys.shape[0] - 1)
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


@njit(cache=True)
def fits_in_target(rel, size, key, target_cells, target_mask, lossy_keys, lossy_vals):
    """True if the shape fits inside X at some placement (cached per shape)."""
    v = cache_get(lossy_keys, lossy_vals, key)
    if v >= 0:
        return v == 1
    ok = False
    for t in range(target_cells.shape[0]):
        if inside(target_cells[t], rel, size, target_mask):
            ok = True
            break
    cache_put(lossy_keys, lossy_vals, key, np.int8(1 if ok else 0))
    return ok


@njit(cache=True)
def reaches_cached(rel, size, key, anchor, blocked, target_mask, offs, seen, queue, lossy_keys, lossy_vals):
    """True if the shape at ``anchor`` slides into X, through the lossy cache.

    Only used when the pool of exact reach maps is full (very large targets).
    """
    ck = salted(key, anchor)
    v = cache_get(lossy_keys, lossy_vals, ck)
    if v >= 0:
        return v == 1
    found, visited = reaches_mask(rel, size, anchor, blocked, target_mask, offs, seen, queue)
    mark = np.int8(1 if found else 0)
    # Every anchor the search visited lies in the same translation component.
    for k in range(visited):
        cache_put(lossy_keys, lossy_vals, salted(key, queue[k]), mark)
    return found


@njit(cache=True)
def fill_reach(rel, size, target_cells, target_mask, blocked, offs, queue, row):
    """Bit map over anchors from which the shape slides (walls only) into X.

    Translations are reversible, so these are the translation components of
    the placements inside X: one breadth-first search from all of them.
    """
    n = blocked.shape[0]
    row[:] = 0
    tail = 0
    for t in range(target_cells.shape[0]):
        a = target_cells[t]
        if inside(a, rel, size, target_mask):
            row[a >> 6] |= np.uint64(1) << np.uint64(a & 63)
            queue[tail] = a
            tail += 1
    head = 0
    while head < tail:
        a = queue[head]
        head += 1
        for d in range(4):
            b = a + offs[d]
            if 0 <= b < n and not (row[b >> 6] >> np.uint64(b & 63)) & np.uint64(1) and fits(b, rel, size, blocked):
                row[b >> 6] |= np.uint64(1) << np.uint64(b & 63)
                queue[tail] = b
                tail += 1


@njit(cache=True)
def find_shape(rel, size, key, table, rels):
    """``(slot, index)``: where ``key`` sits in the shape table (index -1 if absent).

    ``table`` rows are ``(key, index)``, index -1 when free. A key is
    confirmed by the stored shape, so the table is exact: row ``rels[s]``
    holds the size where the first offset (always 0) would be.
    """
    mask = table.shape[0] - 1
    i = slot_of(key, mask)
    while table[i, 1] >= 0:
        if table[i, 0] == key:
            s = table[i, 1]
            same = rels[s, 0] == size
            k = 1
            while same and k < size:
                same = rels[s, k] == rel[k]
                k += 1
            if same:
                return i, s
        i = (i + 1) & mask
    return i, np.int64(-1)


@njit(cache=True)
def add_shape(rel, size, key, slot, table, rels, used, reach, target_cells, target_mask, blocked, offs, queue):
    """Give a shape that fits in X the next reach map; -1 when the pool is full."""
    s = used[0]
    if s >= reach.shape[0]:
        return np.int64(-1)
    used[0] = s + 1
    rels[s, 0] = size
    for k in range(1, size):
        rels[s, k] = rel[k]
    fill_reach(rel, size, target_cells, target_mask, blocked, offs, queue, reach[s])
    table[slot, 0] = key
    table[slot, 1] = s
    return s


@njit(cache=True)
def embeds(rel, size, lo, pcells, occ, kind, tilings, target_cells, target_mask, bit_of):
    """True if the polyomino, kinds included, sits in some tiling of X at some placement.

    ``tilings`` rows give the kind of every target cell (in ``target_cells``
    order) for each assignment of tiles to X whose tiles all bond. Bonds
    never break, so a polyomino that sits in none can never be part of X.
    """
    for t in range(target_cells.shape[0]):
        a = target_cells[t]
        if not inside(a, rel, size, target_mask):
            continue
        for r in range(tilings.shape[0]):
            ok = True
            for k in range(size):
                if tilings[r, bit_of[a + rel[k]]] != kind[occ[pcells[lo + k]] - 1]:
                    ok = False
                    break
            if ok:
                return True
    return False


@njit(cache=True)
def packs(ck, big, nbig, pcells, rel, masks, target_cells, target_mask, bit_of, lossy_keys, lossy_vals):
    """True if the ``nbig`` (<= 3) polyominoes in ``big`` fit disjointly inside X; cached under ``ck``."""
    m = masks
    cnt = np.zeros(3, dtype=np.int64)
    for b in range(nbig):
        lo = big[LO, b]
        size = relative(pcells, lo, lo + big[SIZE, b], rel)
        cnt[b] = placement_masks(rel, size, target_cells, target_mask, bit_of, m[b])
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
    cache_put(lossy_keys, lossy_vals, ck, np.int8(1 if ok else 0))
    return ok


@njit(cache=True, inline='always')
def singles_value(pos, labels, count, n_target, dist_x, fixed, target_mask, has_seed, dbuf):
    """``(done, h, aux)``: h_GD where no polyomino needs a shape test.

    That is every tile single without a seed, and always with a seed, where
    only the seed's polyomino bonds (it must stay inside X; its tiles count
    as distance 0) and every other tile is single. ``done`` is False otherwise.
    """
    n = pos.shape[0]
    avail = 0
    if not has_seed:
        if count != n:
            return False, 0, 0
        for i in range(n):
            d = dist_x[pos[i]]
            if d >= 0:
                dbuf[avail] = d
                avail += 1
    else:
        # the seed polyominoes take the first labels (kernels.bond_labels)
        seeds = 0
        for i in range(n):
            if fixed[i] and labels[i] >= seeds:
                seeds = labels[i] + 1
        for i in range(n):
            if labels[i] < seeds:
                if not target_mask[pos[i]]:
                    return True, PRUNED, 0
                dbuf[avail] = 0
                avail += 1
            else:
                d = dist_x[pos[i]]
                if d >= 0:
                    dbuf[avail] = d
                    avail += 1
    if avail < n_target:
        return True, PRUNED, 0
    h, total, _ = nth_smallest(dbuf, avail, n_target)
    return True, h, total


@njit(cache=True, inline='always')
def gd_value(
    pos, labels, count, occ, kind, tilings,
    target_cells, target_mask, dist_x, alt_key, slide_dist, blocked, offs, bit_of,
    dbuf, psize, pstart, pcells, rel, queue, seen, masks, big,
    lossy_keys, lossy_vals, shape_table, shape_rel, shape_reach, shape_used,
):
    """``(h, aux, terminal)`` without a seed and with some polyomino of two or more tiles.

    h_GD or PRUNED; ``aux`` is the sum of the n smallest available
    distances: it orders the wide plateaus of h_GD. A multi-tile polyomino
    is available if its shape can slide into X and, when ``tilings`` has
    rows, its tiles sit in one of them. ``occ`` holds the occupancy of
    ``pos``. With the alternative stop condition (no extra tiles, no seed;
    ``alt_key`` is X's shape key, else 0), a lone polyomino of X's shape
    that can slide to X is *terminal*: its h is the exact number of slides
    left. Other configurations go to :func:`singles_value`.

    Every array comes in as an argument, not read from a tuple, and the
    function is inlined: the search loop takes the arrays out once per
    chunk, as a tuple field or an argument handed on to a call costs a
    reference count round trip on every evaluation. (More than 30
    arguments would turn the call into a star call, which cannot be
    inlined.)
    """
    n_target = target_cells.shape[0]
    group_cells(pos, labels, count, psize, pstart, pcells)
    avail = 0
    nbig = 0
    for p in range(count):
        lo = pstart[p]
        hi = pstart[p + 1]
        size = hi - lo
        if size == 1:
            d = dist_x[pcells[lo]]
            if d >= 0:
                dbuf[avail] = d
                avail += 1
            continue
        if size > n_target:
            continue
        relative(pcells, lo, hi, rel)
        key = shape_key(rel, size)
        anchor = pcells[lo]
        if alt_key != 0 and count == 1 and key == alt_key:
            left = slide_dist[anchor]
            if left < 0:
                return PRUNED, 0, False
            return left, left, True
        slot, s = find_shape(rel, size, key, shape_table, shape_rel)
        if s < 0:
            if not fits_in_target(rel, size, key, target_cells, target_mask, lossy_keys, lossy_vals):
                continue
            s = add_shape(
                rel, size, key, slot, shape_table, shape_rel, shape_used, shape_reach,
                target_cells, target_mask, blocked, offs, queue,
            )
        if s >= 0:
            if not (shape_reach[s, anchor >> 6] >> np.uint64(anchor & 63)) & np.uint64(1):
                continue
        elif not reaches_cached(rel, size, key, anchor, blocked, target_mask, offs, seen, queue, lossy_keys, lossy_vals):
            continue
        if tilings.shape[0] > 0:
            ek = kinds_key(key, lo, size, pcells, occ, kind)
            v = cache_get(lossy_keys, lossy_vals, ek)
            if v < 0:
                v = np.int8(1 if embeds(rel, size, lo, pcells, occ, kind, tilings, target_cells, target_mask, bit_of) else 0)
                cache_put(lossy_keys, lossy_vals, ek, v)
            if v == 0:
                continue
        for k in range(lo, hi):
            dbuf[avail] = dist_x[pcells[k]]
            avail += 1
        if pos.shape[0] == n_target:
            # keep the three largest multi-tile polyominoes for the packing test
            slot = -1
            if nbig < 3:
                slot = nbig
                nbig += 1
            else:
                smallest = 0
                for b in range(1, 3):
                    if big[SIZE, b] < big[SIZE, smallest]:
                        smallest = b
                if big[SIZE, smallest] < size:
                    slot = smallest
            if slot >= 0:
                big[SIZE, slot] = size
                big[LO, slot] = lo
                big[KEY, slot] = key
    if avail < n_target:
        return PRUNED, 0, False
    if nbig >= 2 and n_target <= 64:
        # order the keys so the cache key does not depend on discovery order
        for i in range(1, nbig):
            j = i
            while j > 0 and big[KEY, j - 1] > big[KEY, j]:
                for r in range(3):
                    big[r, j - 1], big[r, j] = big[r, j], big[r, j - 1]
                j -= 1
        ck = keys_key(big[KEY], nbig)
        v = cache_get(lossy_keys, lossy_vals, ck)
        if v == 0 or (v < 0 and not packs(
            ck, big, nbig, pcells, rel, masks, target_cells, target_mask, bit_of, lossy_keys, lossy_vals,
        )):
            return PRUNED, 0, False
    return nth_smallest(dbuf, avail, n_target)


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
