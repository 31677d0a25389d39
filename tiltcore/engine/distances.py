"""Shortest-path distance maps over a board's open cells, for the goals' heuristics."""

from __future__ import annotations

import numpy as np
from numba import njit

@njit(cache=True)
def fill_distances(row, start, blocked, offs, queue):
    """Shortest-path distances over open cells from ``start`` into ``row`` (-1 unreached).

    ``start`` counts as open even when it is a wall. Distances saturate at
    32767 (``row`` is int16), which keeps them lower bounds.
    """
    fill_within(row, start, blocked, offs, queue, 0)


@njit(cache=True)
def fill_within(row, start, blocked, offs, queue, reach):
    """:func:`fill_distances` up to ``reach`` (0: no limit): cells at least
    ``reach`` away, or unreached, hold ``reach``. Returns how many cells
    ``queue`` holds: those nearer than ``reach``, ``start`` first.

    A search that prunes every state of cost-to-go ``reach`` or more (an A*
    capped at a plan length) needs no more and runs the same.
    """
    n = blocked.shape[0]
    far = -1 if reach <= 0 else reach
    for c in range(row.shape[0]):
        row[c] = far
    row[start] = 0
    queue[0] = start
    head = 0
    tail = 1
    while head < tail:
        c = queue[head]
        head += 1
        dc = min(np.int64(row[c]) + 1, 32767)
        if reach > 0 and dc >= reach:
            continue
        for d in range(4):
            m = c + offs[d]
            if 0 <= m < n and row[m] == far and not blocked[m]:
                row[m] = dc
                queue[tail] = m
                tail += 1
    return tail


@njit(cache=True)
def distance_row(dmaps, dkeys, blocked, offs, x, queue):
    """Row of ``dmaps`` holding shortest-path distances from cell ``x``.

    ``x`` counts as open even when it is a wall (the paper's MMP treats the
    destination so). Rows form a direct-mapped cache keyed by ``x``: a miss
    runs one breadth-first search over the board.
    """
    slots = dkeys.shape[0]
    s = x & (slots - 1)
    if dkeys[s] != x:
        fill_distances(dmaps[s], x, blocked, offs, queue)
        dkeys[s] = x
    return s


@njit(cache=True)
def distance_with_walls(dist, blocked, offs):
    """Give each wall cell next to an open cell 1 + its nearest open neighbour's distance.

    Destinations of incremental steps may lie on walls (paper, Sec. III-B.1).
    """
    n = blocked.shape[0]
    out = dist.copy()
    for c in range(n):
        if not blocked[c]:
            continue
        best = -1
        for d in range(4):
            m = c + offs[d]
            if 0 <= m < n and not blocked[m] and dist[m] >= 0 and (best < 0 or dist[m] < best):
                best = dist[m]
        out[c] = best + 1 if best >= 0 else -1
    return out
