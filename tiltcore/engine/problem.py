"""What a search reads and works in: the problem's arrays, scratch buffers, caches.

A :data:`Problem` holds the read-only arrays of one instance's searches
(board, kinds, target, distances, Zobrist rows, the tiling table), a
:data:`Work` the scratch buffers of one search at a time, :data:`Caches`
the lossy caches and reach maps that searches of one instance share. The
search loop (search.py) takes them as arguments; searches that run one
after another share them.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..building import OutOfDraws, tilings
from .arrays import Arrays
from .grid import bfs_distance, translation_distance
from .keys import shape_key

Problem = namedtuple(
    "Problem",
    "blocked offs kind fixed stick group_start target_mask target_cells bit_of dist_x zobrist "
    "slide_dist alt_key has_seed alt_stop prune tilings hash_kind cols",
)
Work = namedtuple(
    "Work",
    "occ occ2 labels labels2 blocked_poly stack sizes child psize pstart pcells rel dbuf seen queue "
    "masks big kids raw kid_hash kid_dir kid_bond walls front cur bank blabels",
)
Caches = namedtuple(
    "Caches",
    "lossy_keys lossy_vals shape_table shape_rel shape_reach shape_used",
)
POOL_BYTES = 2 << 20


def new_caches(a: Arrays, bits: int = 16, pool: int | None = None) -> Caches:
    """Caches of one instance's searches: lossy ones of ``2**bits`` slots
    (see heuristics.cache_get) and the pool of exact reach maps per shape.

    A shape that fits in X is a sub-polyomino of X, so the pool needs at
    most 2**n - n - 1 maps (n = |X|); it is capped at about 2 MB (or at
    ``pool`` maps), and shapes beyond it go through the lossy cache.
    """
    size = 1 << bits
    out = [np.zeros(size, np.int64), np.full(size, -1, np.int8)]
    n = len(a.target_cells)
    words = (a.cells + 63) // 64
    if pool is None:
        pool = min((1 << min(n, 24)) - n - 1, max(16, POOL_BYTES // (8 * words)))
    pool = max(1, pool)
    slots = 1 << (2 * pool - 1).bit_length()
    out += [
        np.full((slots, 2), -1, np.int64), np.zeros((pool, max(n, 1)), np.int64),
        np.zeros((pool, words), np.uint64), np.zeros(1, np.int64),
    ]
    return Caches(*out)


def no_tilings(a: Arrays) -> np.ndarray:
    """A tiling table with no rows: the kinds of polyominoes are not checked."""
    return np.zeros((0, max(len(a.target_cells), 1)), np.int16)


#: Assignments the tiling table may try (building.tilings) before the check is left out.
TABLE_DRAWS = 50_000


def tiling_table(a: Arrays, limit: int = 2048, draws: int = TABLE_DRAWS) -> np.ndarray:
    """Kinds of X's cells (in ``target_cells`` order) in every tiling of X whose tiles all bond.

    One row per tiling (building.tilings); a row of -1 when there is none,
    so no polyomino sits in X. With a seed (its polyomino is checked by
    position alone), more than ``limit`` tilings or more than ``draws``
    assignments tried, no rows: the check is left out.
    """
    n_target = len(a.target_cells)
    if a.has_seed or n_target < 2:
        return no_tilings(a)
    cells = [a.xy(c) for c in a.target_cells]
    counts = np.bincount(a.kind, minlength=len(a.kind_glues)).tolist()
    rows = []
    try:
        for t in tilings(cells, a.kind_glues, counts, a.instance.glue_rules, budget=[draws]):
            rows.append([t[c] for c in cells])
            if len(rows) > limit:
                return no_tilings(a)
    except OutOfDraws:
        return no_tilings(a)
    if not rows:
        return np.full((1, n_target), -1, np.int16)
    return np.array(rows, dtype=np.int16)


def make_problem(a: Arrays, alt_stop: bool = False, prune: bool = True) -> Problem:
    """The read-only arrays of a search over instance ``a`` (see :class:`Search`)."""
    n_target = len(a.target_cells)
    alt = bool(alt_stop and a.n == n_target and not a.has_seed)
    cells = a.cells
    bit_of = np.full(cells, -1, dtype=np.int64)
    bit_of[a.target_cells] = np.arange(n_target)
    xs = np.sort(a.target_cells)
    x_rel = (xs - xs[0]).astype(np.int64)
    slide = translation_distance(x_rel, len(x_rel), int(xs[0]), a.blocked, a.offs) if alt else np.zeros(1, np.int32)
    rng = np.random.default_rng(0x7111)
    # one row per kind, and a last row of zeros for tiles a search leaves out (projected())
    zobrist = rng.integers(-(2**63), 2**63 - 1, size=(max(len(a.kind_glues), 1) + 1, cells), dtype=np.int64)
    zobrist[-1] = 0
    return Problem(
        a.blocked, a.offs, a.kind, a.fixed, a.stick, a.group_start, a.target_mask, a.target_cells, bit_of,
        bfs_distance(a.blocked, a.target_cells, a.offs), zobrist, slide,
        shape_key(x_rel, len(x_rel)) if alt else 0,  # X's shape key, 0 without the alternative stop
        a.has_seed, alt, prune, tiling_table(a) if prune else no_tilings(a),
        a.kind.astype(np.int64), np.arange(a.n, dtype=np.int64),
    )


def projected(P: Problem, kinds: np.ndarray) -> Problem:
    """``P`` for a search that tells states apart only by the tiles of ``kinds``.

    The other tiles still move, block and bond as ever, but two states
    that differ only in where they stand count as one: the first found
    stands for both. A step that needs one far tile otherwise searches
    every place the tiles it does not need can take on the way, which
    grows with their number (maze_25_160_5_5's 24th tile: 1,250 nodes
    with S and that tile alone, none found in 1,000,000 with one more
    tile on the board). Plans stay exact (each node's state is the one its
    moves lead to), the search is no longer complete.
    """
    keep = np.isin(P.kind, kinds)
    if keep.all():
        return P
    hash_kind = np.where(keep, P.kind, P.zobrist.shape[0] - 1).astype(np.int64)
    return P._replace(hash_kind=hash_kind, cols=np.nonzero(keep)[0].astype(np.int64))


def make_work(a: Arrays) -> Work:
    """Scratch buffers of one search (reusable by searches that run one after another)."""
    n = max(a.n, 1)
    cells = a.cells
    n_target = len(a.target_cells)
    return Work(
        np.zeros(cells, np.int32), np.zeros(cells, np.int32), np.zeros(n, np.int64), np.zeros(n, np.int64),
        np.zeros(n, np.uint8), np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(a.n, a.dtype),
        np.zeros(n, np.int64), np.zeros(n + 1, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64),
        np.zeros(n, np.int64), np.zeros(cells, np.uint8), np.zeros(cells, np.int64),
        np.zeros((3, max(n_target, 1)), np.uint64), np.zeros((3, 3), np.int64),
        np.zeros(8 * a.n, a.dtype), np.zeros(8 * a.n, a.dtype), np.zeros(8, np.int64), np.zeros(8, np.int64),
        np.zeros(8, np.uint8), np.zeros(4, np.int64), np.zeros((4, n), np.int64), np.zeros(a.n, a.dtype),
        np.zeros((2, 4), np.int64), np.zeros(2 * n, np.int64),
    )
