"""Compiled deconstruction of a tiled target (paper, Sec. III-B.4).

A tiling of X with at most 63 tiles is a few small arrays: each tile's
cell on a local grid around X (X's rectangle grown by one, plus a ring of
exit cells), the bit mask of the neighbours it bonds with, and for every
pair (i, j) the cells next to j whose glue would catch i. A set of tiles is
an int64 bit mask.

:func:`removal_ok` answers "can tile i leave the tiles ``mask`` now": the
rest stays glue-connected and i has a path off the rectangle that neither
rest tiles nor catching glues nor walls block. :func:`deconstruct` searches
depth first, from the whole of X, for a sequence of such removals down to
a given set ``keep``; masks from which every way down failed are
remembered in an open-addressing set, so the search visits each mask at
most once. Removing tiles only frees paths, so the search rarely backs up
and its cost grows with |X| times the candidates per level, not with the
number of orders.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .keys import slot_of

#: Most tiles a mask holds (int64, sign bit unused).
MAX_TILES = 63
FOUND, NONE, BUDGET = 1, 0, -1


@njit(cache=True)
def connected(mask, bonded):
    """True if the tiles of ``mask`` (non-empty) form one glue-connected polyomino."""
    low = mask & -mask
    reach = low
    frontier = low
    while frontier != 0:
        b = frontier & -frontier
        frontier ^= b
        i = 0
        while (np.int64(1) << i) != b:
            i += 1
        new = bonded[i] & mask & ~reach
        reach |= new
        frontier |= new
    return reach == mask


@njit(cache=True)
def escapes(rest, i, n, cell, catch, wall, exit_, gw, mark, queue, stamp):
    """True if tile ``i`` has a path off the rectangle with the tiles ``rest`` in place.

    ``mark`` and ``stamp[0]`` make a visited set that needs no clearing;
    ``wall`` blocks, ``exit_`` marks the ring of cells just off the
    rectangle (reaching an open one is escaping).
    """
    stamp[0] += 1
    s = stamp[0]
    for j in range(n):
        if (rest >> j) & 1:
            mark[cell[j]] = s
            for d in range(4):
                c = catch[i, j, d]
                if c >= 0:
                    mark[c] = s
    start = cell[i]
    mark[start] = s
    queue[0] = start
    head = 0
    tail = 1
    while head < tail:
        c = queue[head]
        head += 1
        for d in range(4):
            if d == 0:
                m = c - gw
            elif d == 1:
                m = c + 1
            elif d == 2:
                m = c + gw
            else:
                m = c - 1
            if mark[m] == s or wall[m]:
                continue
            if exit_[m]:
                return True
            mark[m] = s
            queue[tail] = m
            tail += 1
    return False


@njit(cache=True)
def removal_ok(mask, i, seed, n, bonded, cell, catch, wall, exit_, gw, mark, queue, stamp):
    """Can tile ``i`` be the next one removed from the tiles ``mask``?

    The last tile left is the seed when there is one (``seed`` >= 0).
    """
    rest = mask & ~(np.int64(1) << i)
    if rest == 0:
        return seed < 0 or seed == i
    if seed == i:
        return False
    if not connected(rest, bonded):
        return False
    return escapes(rest, i, n, cell, catch, wall, exit_, gw, mark, queue, stamp)


@njit(cache=True)
def _dead_has(keys, gen, g, mask):
    size = keys.shape[0]
    s = slot_of(mask, size - 1)
    while gen[s] == g:
        if keys[s] == mask:
            return True
        s = (s + 1) & (size - 1)
    return False


@njit(cache=True)
def _dead_add(keys, gen, g, mask, used):
    size = keys.shape[0]
    if 10 * (used[0] + 1) > 7 * size:
        return  # full enough: stop remembering (the search stays correct, only slower)
    s = slot_of(mask, size - 1)
    while gen[s] == g:
        if keys[s] == mask:
            return
        s = (s + 1) & (size - 1)
    gen[s] = g
    keys[s] = mask
    used[0] += 1


@njit(cache=True)
def pair_ok(mask, i, j, seed, n, bonded, cell, catch, wall, exit_, gw, mark, queue, stamp):
    """Can bonded tiles ``i`` and ``j`` leave ``mask`` together, each escaping the rest?"""
    if i == seed or j == seed or ((bonded[i] >> j) & 1) == 0:
        return False
    rest = mask & ~(np.int64(1) << i) & ~(np.int64(1) << j)
    if rest == 0 or not connected(rest, bonded):
        return False
    return (escapes(rest, i, n, cell, catch, wall, exit_, gw, mark, queue, stamp)
            and escapes(rest, j, n, cell, catch, wall, exit_, gw, mark, queue, stamp))


@njit(cache=True)
def deconstruct(full, keep, seed, n, prio, bonded, cell, catch, wall, exit_, gw, mark, queue, stamp,
                dead_keys, dead_gen, order, budget, pairs):
    """Search removals from ``full`` down to ``keep``; FOUND, NONE or BUDGET.

    Candidates are tried in the order ``prio`` (tile indices); with
    ``pairs``, two bonded tiles may also leave together (after every
    single removal of a mask was tried). On FOUND, ``order`` holds the
    removed tiles in removal order, -1 after the last (a pair is its two
    tiles, the second stored as ``-2 - j``). ``budget`` caps the removal
    checks; past it the answer is BUDGET (unknown). ``dead_gen`` and
    ``stamp[1]`` scope the dead set to this call.
    """
    stamp[1] += 1
    g = stamp[1]
    used = np.zeros(1, np.int64)
    depth_max = 0
    m = full ^ keep
    while m != 0:
        m &= m - 1
        depth_max += 1
    if depth_max == 0:
        return FOUND
    masks = np.zeros(depth_max + 1, np.int64)
    ptr = np.zeros(depth_max + 1, np.int64)
    slot = np.zeros(depth_max + 1, np.int64)  # where each level's removal sits in ``order``
    masks[0] = full
    depth = 0
    checks = 0
    last = n + n * n if pairs else n
    while depth >= 0:
        mask = masks[depth]
        if mask == keep:
            order[slot[depth]] = -1
            return FOUND
        moved = False
        k = ptr[depth]
        while k < last:
            if k < n:
                i = prio[k]
                j = -1
            else:
                i = prio[(k - n) // n]
                j = prio[(k - n) % n]
            k += 1
            bit = np.int64(1) << i
            if (mask & bit) == 0 or (keep & bit) != 0:
                continue
            if j >= 0:
                bj = np.int64(1) << j
                if j == i or (mask & bj) == 0 or (keep & bj) != 0:
                    continue
                bit |= bj
            rest = mask & ~bit
            if _dead_has(dead_keys, dead_gen, g, rest):
                continue
            checks += 1
            if checks > budget:
                return BUDGET
            if j < 0:
                ok = removal_ok(mask, i, seed, n, bonded, cell, catch, wall, exit_, gw, mark, queue, stamp)
            else:
                ok = pair_ok(mask, i, j, seed, n, bonded, cell, catch, wall, exit_, gw, mark, queue, stamp)
            if ok:
                ptr[depth] = k
                at = slot[depth]
                order[at] = i
                at += 1
                if j >= 0:
                    order[at] = -2 - j
                    at += 1
                depth += 1
                masks[depth] = rest
                ptr[depth] = 0
                slot[depth] = at
                moved = True
                break
        if not moved:
            _dead_add(dead_keys, dead_gen, g, mask, used)
            depth -= 1
    return NONE


class Deconstructor:
    """The arrays of one tiling for :func:`deconstruct` and :func:`removal_ok`.

    Parameters
    ----------
    cells
        X's cells, in the tile order the masks use (at most 63).
    bonded
        Per tile, the bit mask of the neighbours it bonds with.
    catches
        ``catches(i, j, d)``: True if tile j's glue on side d would catch tile i.
    walls
        Predicate on board cells, or None for an open board.
    seed
        Index of the seed tile, or None.
    """

    def __init__(self, cells, bonded, catches, walls=None, seed=None, dead_bits: int = 16):
        """``catches`` may also be an ``(n, n, 4)`` boolean array of the same answers."""
        n = len(cells)
        if n > MAX_TILES:
            raise ValueError(f"cells: {n} tiles, at most {MAX_TILES} fit a mask")
        self.n = n
        xs = [c[0] for c in cells]
        ys = [c[1] for c in cells]
        # the rectangle grown by one, then a ring of exit cells around it
        self.x0, self.y0 = min(xs) - 2, min(ys) - 2
        gw = max(xs) - min(xs) + 5
        gh = max(ys) - min(ys) + 5
        self.gw = gw
        size = gw * gh
        self.wall = np.zeros(size, np.uint8)
        self.exit = np.zeros(size, np.uint8)
        for ly in range(gh):
            for lx in range(gw):
                c = ly * gw + lx
                ring = lx == 0 or ly == 0 or lx == gw - 1 or ly == gh - 1
                if walls is not None and walls((lx + self.x0, ly + self.y0)):
                    self.wall[c] = 1
                elif ring:
                    self.exit[c] = 1
        self.cell = np.array([(y - self.y0) * gw + (x - self.x0) for x, y in cells], np.int64)
        self.bonded = np.array(bonded, np.int64) if n else np.zeros(1, np.int64)
        offs = np.array([-gw, 1, gw, -1], np.int64)
        if callable(catches):
            table = np.array([[[bool(catches(i, j, d)) for d in range(4)] for j in range(n)] for i in range(n)], bool)
        else:
            table = np.asarray(catches, bool)
        near = self.cell[:, None] + offs[None, :]  # (j, d): the cell on side d of tile j
        ok = table.reshape(n, n, 4) & ~np.eye(n, dtype=bool)[:, :, None] & (self.wall[near] == 0)[None, :, :]
        self.catch = np.full((max(n, 1), max(n, 1), 4), -1, np.int64)
        if n:
            self.catch[:n, :n] = np.where(ok, np.broadcast_to(near[None, :, :], ok.shape), -1)
        self.seed = -1 if seed is None else int(seed)
        self.mark = np.zeros(size, np.int64)
        self.queue = np.zeros(size, np.int64)
        self.stamp = np.zeros(2, np.int64)
        self.dead_keys = np.zeros(1 << dead_bits, np.int64)
        self.dead_gen = np.zeros(1 << dead_bits, np.int64)
        self.order = np.zeros(n + 1, np.int64)
        self.full = (1 << n) - 1

    def removable(self, mask: int, i: int) -> bool:
        """Can tile ``i`` be the next one removed from ``mask``?"""
        return bool(removal_ok(np.int64(mask), i, self.seed, self.n, self.bonded, self.cell, self.catch, self.wall,
                               self.exit, self.gw, self.mark, self.queue, self.stamp))

    def escapes(self, rest: int, i: int) -> bool:
        """Can tile ``i`` leave the rectangle with the tiles ``rest`` in place?"""
        return bool(escapes(np.int64(rest), i, self.n, self.cell, self.catch, self.wall, self.exit, self.gw,
                            self.mark, self.queue, self.stamp))

    def pair_removable(self, mask: int, i: int, j: int) -> bool:
        """Can bonded tiles ``i`` and ``j`` leave ``mask`` together?"""
        return bool(pair_ok(np.int64(mask), i, j, self.seed, self.n, self.bonded, self.cell, self.catch, self.wall,
                            self.exit, self.gw, self.mark, self.queue, self.stamp))

    def down_to(self, keep: int, prio: np.ndarray, budget: int = 200_000,
                pairs: bool = False) -> tuple[int, list[tuple[int, ...]]]:
        """``(FOUND|NONE|BUDGET, removals)`` from the whole of X down to ``keep``.

        Each removal is a tuple of one tile (or two with ``pairs``), first removed first.
        """
        code = deconstruct(np.int64(self.full), np.int64(keep), self.seed, self.n, prio, self.bonded, self.cell,
                           self.catch, self.wall, self.exit, self.gw, self.mark, self.queue, self.stamp,
                           self.dead_keys, self.dead_gen, self.order, budget, pairs)
        if code != FOUND:
            return int(code), []
        out: list[tuple[int, ...]] = []
        for v in self.order:
            v = int(v)
            if v == -1:
                break
            if v <= -2:
                out[-1] = out[-1] + (-2 - v,)
            else:
                out.append((v,))
        return FOUND, out
