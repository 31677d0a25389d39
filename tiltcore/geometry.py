"""Board geometry in plain numpy: distance maps, where shapes fit and slide.

These helpers serve the instance generator and users' scripts; they look at
walls only (never at other tiles). The planners keep compiled versions of
their own in :mod:`tiltcore.engine`.
"""

from __future__ import annotations

from collections import deque
from typing import Iterable

import numpy as np

from .model import VECTORS, Board, Cell

Offset = tuple[int, int]

_STEPS: tuple[Offset, ...] = tuple(VECTORS.values())


def _open_mask(board: Board) -> np.ndarray:
    return ~board.blocked


def distance_map(board: Board, cells: Iterable[Cell]) -> np.ndarray:
    """Shortest-path distance (in steps over open cells) from the nearest of ``cells``.

    Returns ``int32[height, width]`` with -1 where no source is reachable,
    blocked cells included. Every source must be an open cell of the board.
    """
    w, h = board.width, board.height
    dist = np.full((h, w), -1, dtype=np.int32)
    open_ = _open_mask(board)
    todo: deque[Cell] = deque()
    for x, y in cells:
        if not board.is_open(x, y):
            raise ValueError(f"cells: ({x}, {y}) is not an open cell of the {w}x{h} board")
        if dist[y, x] < 0:
            dist[y, x] = 0
            todo.append((x, y))
    while todo:
        x, y = todo.popleft()
        d = dist[y, x] + 1
        for dx, dy in _STEPS:
            nx, ny = x + dx, y + dy
            if 0 <= nx < w and 0 <= ny < h and open_[ny, nx] and dist[ny, nx] < 0:
                dist[ny, nx] = d
                todo.append((nx, ny))
    return dist


def _fit_mask(board: Board, shape: Iterable[Cell]) -> tuple[np.ndarray, int, int]:
    """Boolean grid of the translations at which ``shape`` lies on open cells.

    ``mask[j, i]`` stands for the translation ``(i - ox, j - oy)``; returns the
    mask and the origin ``(ox, oy)`` (the smallest shape coordinates).
    """
    cells = list(shape)
    if not cells:
        raise ValueError("shape: a shape needs at least one cell")
    xs = [c[0] for c in cells]
    ys = [c[1] for c in cells]
    ox, oy = min(xs), min(ys)
    span_w = max(xs) - ox + 1
    span_h = max(ys) - oy + 1
    free_w = board.width - span_w + 1
    free_h = board.height - span_h + 1
    if free_w <= 0 or free_h <= 0:
        return np.zeros((0, 0), dtype=bool), ox, oy
    open_ = _open_mask(board)
    fit = np.ones((free_h, free_w), dtype=bool)
    for x, y in set(cells):
        cx, cy = x - ox, y - oy
        fit &= open_[cy : cy + free_h, cx : cx + free_w]
    return fit, ox, oy


def placements(board: Board, shape: Iterable[Cell]) -> list[Offset]:
    """Every translation ``(dx, dy)`` that puts all cells of ``shape`` on open cells.

    Sorted by row, then column of the translated shape.
    """
    fit, ox, oy = _fit_mask(board, shape)
    js, is_ = np.nonzero(fit)
    return [(int(i) - ox, int(j) - oy) for j, i in zip(js, is_)]


def reachable_placements(board: Board, shape: Iterable[Cell], start_offset: Offset = (0, 0)) -> list[Offset]:
    """Translations the shape can slide to by steps from ``start_offset`` (walls only).

    A rigid shape moves one cell at a time in N, E, S or W and must lie on
    open cells after every step; the start itself is included. Sorted like
    :func:`placements`.
    """
    fit, ox, oy = _fit_mask(board, shape)
    sx, sy = start_offset[0] + ox, start_offset[1] + oy
    fh, fw = fit.shape
    if not (0 <= sx < fw and 0 <= sy < fh and fit[sy, sx]):
        raise ValueError(f"start_offset: the shape does not fit at {tuple(start_offset)}")
    seen = np.zeros_like(fit)
    seen[sy, sx] = True
    todo = deque([(sx, sy)])
    while todo:
        x, y = todo.popleft()
        for dx, dy in _STEPS:
            nx, ny = x + dx, y + dy
            if 0 <= nx < fw and 0 <= ny < fh and fit[ny, nx] and not seen[ny, nx]:
                seen[ny, nx] = True
                todo.append((nx, ny))
    js, is_ = np.nonzero(seen)
    return [(int(i) - ox, int(j) - oy) for j, i in zip(js, is_)]


def movable_placements(board: Board, shape: Iterable[Cell]) -> list[Offset]:
    """Translations where ``shape`` fits and can still make at least one step (walls only).

    These are the places the generator may put a target (paper, Sec. IV-A):
    a target that cannot move at all would be a trivial or hopeless instance.
    """
    fit, ox, oy = _fit_mask(board, shape)
    movable = np.zeros_like(fit)
    movable[1:, :] |= fit[:-1, :]
    movable[:-1, :] |= fit[1:, :]
    movable[:, 1:] |= fit[:, :-1]
    movable[:, :-1] |= fit[:, 1:]
    movable &= fit
    js, is_ = np.nonzero(movable)
    return [(int(i) - ox, int(j) - oy) for j, i in zip(js, is_)]


def can_move(board: Board, cells: Iterable[Cell]) -> bool:
    """True if the shape standing on ``cells`` can make at least one step (walls only)."""
    cells = list(cells)
    return any(all(board.is_open(x + dx, y + dy) for x, y in cells) for dx, dy in _STEPS)


def can_slide_into(board: Board, shape_cells: Iterable[Cell], target_cells: Iterable[Cell]) -> bool:
    """True if the rigid shape on ``shape_cells`` can slide onto exactly ``target_cells``.

    False when the two cell sets are not translates of each other, or when
    walls keep the shape from getting there. The shape must start on open cells.
    """
    shape = sorted(set(shape_cells))
    target = sorted(set(target_cells))
    if not shape or len(shape) != len(target):
        return False
    dx, dy = target[0][0] - shape[0][0], target[0][1] - shape[0][1]
    if any((x + dx, y + dy) != t for (x, y), t in zip(shape, target)):
        return False
    return (dx, dy) in set(reachable_placements(board, shape, (0, 0)))


def largest_open_region(blocked: np.ndarray) -> np.ndarray:
    """Mask of the largest 4-connected region of open (False) cells of ``blocked[y, x]``.

    Ties go to the region met first in row-major order, so the result is
    deterministic; all False when there is no open cell.
    """
    blocked = np.asarray(blocked, dtype=bool)
    h, w = blocked.shape
    open_flat = (~blocked).ravel().tolist()
    lab = [-1] * (h * w)
    best, best_size = -1, 0
    current = 0
    for start in range(h * w):
        if not open_flat[start] or lab[start] >= 0:
            continue
        lab[start] = current
        stack = [start]
        size = 0
        while stack:
            c = stack.pop()
            size += 1
            x = c % w
            if x > 0 and open_flat[c - 1] and lab[c - 1] < 0:
                lab[c - 1] = current
                stack.append(c - 1)
            if x < w - 1 and open_flat[c + 1] and lab[c + 1] < 0:
                lab[c + 1] = current
                stack.append(c + 1)
            if c >= w and open_flat[c - w] and lab[c - w] < 0:
                lab[c - w] = current
                stack.append(c - w)
            if c + w < h * w and open_flat[c + w] and lab[c + w] < 0:
                lab[c + w] = current
                stack.append(c + w)
        if size > best_size:
            best, best_size = current, size
        current += 1
    if best < 0:
        return np.zeros((h, w), dtype=bool)
    return (np.array(lab, dtype=np.int64) == best).reshape(h, w)


def openness(board: Board) -> float:
    """Share of the open cells with at least three open neighbours.

    Separates caves (wide open areas, about 0.8 on the instance sets) from
    mazes (corridors one cell wide, 0.3-0.65).
    """
    open_ = np.pad(_open_mask(board), 1, constant_values=False)
    inner = open_[1:-1, 1:-1]
    around = (open_[:-2, 1:-1].astype(int) + open_[2:, 1:-1] + open_[1:-1, :-2] + open_[1:-1, 2:])
    total = int(inner.sum())
    return float(((around >= 3) & inner).sum() / total) if total else 0.0
