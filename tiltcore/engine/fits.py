"""Whether a polyomino is part of the target X, for steps that grow S by whatever fits (option step_fit).

A polyomino is part of X where its cells are cells of X once moved; for S
to grow it must also be able to slide there, walls alone in the way, and
leave no cell of X that a tile could no longer get into.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .grid import slide_search
from .keys import shape_key

#: ``fit`` of a step goal: S grows by whatever fits X, and whether every two tiles that touch bond.
FIT, FIT_BONDS = 1, 2

#: Where :func:`fits_x` lets a polyomino be part of X: anywhere it can slide
#: from into its place (walls alone in the way), or anywhere at all.
SLIDES_IN, ANY_PLACE = 1, 2


@njit(cache=True)
def cells_key(pcells, lo, size):
    """Key of a polyomino where it stands: its sorted cells."""
    return shape_key(pcells[lo:lo + size], size)


@njit(cache=True)
def ruled_out(dead, pcells, lo, size):
    """True if the polyomino's key (:func:`cells_key`) is among the sorted keys ``dead``."""
    if dead.shape[0] == 0:
        return False
    key = cells_key(pcells, lo, size)
    i = np.searchsorted(dead, key)
    return i < dead.shape[0] and dead[i] == key


@njit(cache=True)
def fits_x(pcells, lo, size, x_cells, blocked, offs, where, every_contact=False):
    """True if the polyomino at ``pcells[lo:lo+size]`` is part of X (sorted cells ``x_cells``).

    ``where`` is SLIDES_IN or ANY_PLACE; SLIDES_IN also asks that
    the cells of X it leaves free can still be filled (see open_to_all).
    """
    nx = x_cells.shape[0]
    if size > nx:
        return False
    p0 = pcells[lo]
    ends = np.empty(nx if where == SLIDES_IN else 0, np.int64)  # its anchors at its places in X
    k_end = 0
    for j in range(nx):
        v = x_cells[j] - p0
        inside = True
        for k in range(size):
            c = pcells[lo + k] + v
            i = np.searchsorted(x_cells, c)
            if i >= nx or x_cells[i] != c:
                inside = False
                break
        if inside:
            if where != SLIDES_IN:
                return True
            if open_to_all(pcells, lo, size, v, x_cells, offs[2], every_contact):
                ends[k_end] = p0 + v
                k_end += 1
    return slides_to(pcells, lo, size, ends[:k_end], blocked, offs)


@njit(cache=True)
def grows_into_x(pcells, pstart, psize, count, p, x_cells, blocked, offs, every_contact):
    """True if polyomino ``p`` (of ``count``, cells in ``pcells[pstart[p]:]``) is part of X at a place it
    can slide to, and the other polyominoes that fit into what X then misses (single tiles among
    them) hold as many tiles as it misses: a piece that fits X only elsewhere can no longer join."""
    lo = pstart[p]
    size = psize[p]
    nx = x_cells.shape[0]
    if size > nx:
        return False
    p0 = pcells[lo]
    singles = 0
    for q in range(count):
        if q != p and psize[q] == 1:
            singles += 1
    ends = np.empty(nx, np.int64)
    k_end = 0
    missing = np.empty(nx, np.int64)
    for j in range(nx):
        v = x_cells[j] - p0
        k_miss = 0
        inside = True
        k = 0
        for c in x_cells:  # both sorted: walk them side by side
            while k < size and pcells[lo + k] + v < c:
                inside = False  # a cell of p outside X
                k += 1
            if k < size and pcells[lo + k] + v == c:
                k += 1
            else:
                missing[k_miss] = c
                k_miss += 1
        if not inside or k < size or not open_to_all(pcells, lo, size, v, x_cells, offs[2], every_contact):
            continue
        have = singles
        for q in range(count):
            if q != p and 1 < psize[q] <= k_miss and \
                    fits_x(pcells, pstart[q], psize[q], missing[:k_miss], blocked, offs, ANY_PLACE):
                have += psize[q]
        if have >= k_miss:
            ends[k_end] = p0 + v
            k_end += 1
    return slides_to(pcells, lo, size, ends[:k_end], blocked, offs)


@njit(cache=True)
def open_to_all(pcells, lo, size, v, x_cells, pw, every_contact):
    """True if every cell of X that the polyomino, moved by ``v`` into X, leaves free can still be filled.

    Such a cell must be reachable from outside X without crossing the
    polyomino. Where every contact bonds (``every_contact``), a tile also
    bonds as soon as it touches, so the cell needs a side from which a tile
    can step in without having touched before: a free cell beside no tile
    of it. Tiles added later only take such sides away.
    """
    x_lo = x_cells[0] % pw
    x_hi = x_lo
    for c in x_cells:
        x_lo = min(x_lo, c % pw)
        x_hi = max(x_hi, c % pw)
    y_lo = x_cells[0] // pw
    w = x_hi - x_lo + 5  # X's box with a free border of two cells around it
    h = x_cells[-1] // pw - y_lo + 5
    grid = np.zeros(w * h, np.uint8)  # 1: taken by the polyomino, 2: reached from outside
    for k in range(size):
        c = pcells[lo + k] + v
        grid[(c // pw - y_lo + 2) * w + c % pw - x_lo + 2] = 1
    stack = np.empty(w * h, np.int64)
    sides = np.array([-w, w, -1, 1], np.int64)
    grid[0] = 2
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        i = stack[top]
        for d in range(4):
            j = i + sides[d]
            if 0 <= j < w * h and (d < 2 or j // w == i // w) and grid[j] == 0:
                grid[j] = 2
                stack[top] = j
                top += 1
    for c in x_cells:
        i = (c // pw - y_lo + 2) * w + c % pw - x_lo + 2
        if grid[i] == 1:
            continue
        if grid[i] == 0:
            return False
        if every_contact:
            way_in = False
            for d in range(4):
                j = i + sides[d]
                if grid[j] == 1:
                    continue
                touches = False
                for e in range(4):
                    if grid[j + sides[e]] == 1:
                        touches = True
                if not touches:
                    way_in = True
            if not way_in:
                return False
    return True


@njit(cache=True)
def slides_to(pcells, lo, size, ends, blocked, offs):
    """True if the polyomino at ``pcells[lo:lo+size]`` can slide (walls alone in the way) to one of the
    anchors ``ends``."""
    if ends.shape[0] == 0:
        return False
    n = blocked.shape[0]
    rel = pcells[lo:lo + size] - pcells[lo]
    goal = np.zeros(n, np.uint8)
    goal[ends] = 1
    seen = np.zeros(n, np.uint8)
    queue = np.empty(n, np.int64)
    return slide_search(rel, size, pcells[lo], blocked, goal, True, offs, seen, queue)[0]
