"""Compiled grid geometry on the padded board: distances, shapes, translations.

A *shape* is a polyomino's cells relative to its anchor, the smallest cell
index; ``rel`` holds the sorted offsets (``rel[0] == 0``). Translations are
judged with walls only, the relaxation the paper's heuristics use.
"""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.int32(2**30)


@njit(cache=True)
def bfs_distance(blocked, sources, offs):
    """Shortest-path distance over open cells from any source cell (-1 unreached)."""
    n = blocked.shape[0]
    dist = np.full(n, -1, dtype=np.int32)
    queue = np.empty(n, dtype=np.int64)
    head = 0
    tail = 0
    for s in sources:
        if dist[s] < 0 and not blocked[s]:
            dist[s] = 0
            queue[tail] = s
            tail += 1
    while head < tail:
        c = queue[head]
        head += 1
        for d in range(4):
            m = c + offs[d]
            if dist[m] < 0 and not blocked[m]:
                dist[m] = dist[c] + 1
                queue[tail] = m
                tail += 1
    return dist


@njit(cache=True)
def fits(anchor, rel, size, blocked):
    """True if the shape placed at ``anchor`` covers only open cells."""
    for k in range(size):
        if blocked[anchor + rel[k]]:
            return False
    return True


@njit(cache=True)
def inside(anchor, rel, size, mask):
    """True if the shape placed at ``anchor`` lies inside ``mask``."""
    for k in range(size):
        if not mask[anchor + rel[k]]:
            return False
    return True


@njit(cache=True)
def translation_distance(rel, size, start, blocked, offs):
    """Slides (walls only) from every anchor to ``start``'s placement (-1 unreachable).

    A lone polyomino moves one cell in ``d`` exactly when it fits there, so this
    is also the exact number of steps it needs, in both directions.
    """
    n = blocked.shape[0]
    dist = np.full(n, -1, dtype=np.int32)
    if not fits(start, rel, size, blocked):
        return dist
    queue = np.empty(n, dtype=np.int64)
    dist[start] = 0
    queue[0] = start
    head = 0
    tail = 1
    while head < tail:
        a = queue[head]
        head += 1
        for d in range(4):
            b = a + offs[d]
            if 0 <= b < n and dist[b] < 0 and fits(b, rel, size, blocked):
                dist[b] = dist[a] + 1
                queue[tail] = b
                tail += 1
    return dist


@njit(cache=True)
def slide_path(dist, anchor, offs):
    """Direction indices leading downhill on ``dist`` from ``anchor`` to 0."""
    out = np.empty(max(dist[anchor], 0), dtype=np.int8)
    a = anchor
    k = 0
    while dist[a] > 0:
        for d in range(4):
            b = a + offs[d]
            if 0 <= b < dist.shape[0] and dist[b] == dist[a] - 1:
                out[k] = d
                k += 1
                a = b
                break
    return out


@njit(cache=True)
def reaches_mask(rel, size, start, blocked, mask, offs, seen, queue):
    """Whether the shape at ``start`` can slide (walls only) into ``mask``.

    Returns ``(found, visited)``: the anchors visited stay in ``queue[:visited]``
    (all in one translation component). ``seen`` is a scratch array of zeros,
    left as zeros on return.
    """
    return slide_search(rel, size, start, blocked, mask, False, offs, seen, queue)


@njit(cache=True)
def slide_search(rel, size, start, blocked, goal, anchors, offs, seen, queue):
    """:func:`reaches_mask`, or with ``anchors`` whether the shape can slide to an anchor marked in ``goal``."""
    n = blocked.shape[0]
    seen[start] = 1
    queue[0] = start
    head = 0
    tail = 1
    found = False
    while head < tail and not found:
        a = queue[head]
        head += 1
        if (goal[a] != 0) if anchors else inside(a, rel, size, goal):
            found = True
            break
        for d in range(4):
            b = a + offs[d]
            if 0 <= b < n and not seen[b] and fits(b, rel, size, blocked):
                seen[b] = 1
                queue[tail] = b
                tail += 1
    for k in range(tail):
        seen[queue[k]] = 0
    return found, tail


@njit(cache=True)
def placement_masks(rel, size, target_cells, target_mask, bit_of, out):
    """Bit masks (over target cells) of every placement of a shape inside X.

    Writes them to ``out`` and returns their count. Needs ``|X| <= 64``.
    """
    count = 0
    for t in range(target_cells.shape[0]):
        a = target_cells[t]
        if inside(a, rel, size, target_mask):
            m = np.uint64(0)
            for k in range(size):
                m |= np.uint64(1) << np.uint64(bit_of[a + rel[k]])
            out[count] = m
            count += 1
    return count
