"""64-bit keys of shapes, polyominoes and tile sets, and the slots they hash to.

Every key is computed in unsigned arithmetic and handed out as an int64 of
the same bits (the tables store int64). The compiled code marks signed
integer arithmetic as never overflowing, so a signed multiply that wraps
is undefined there: once inlined into a caller, the optimiser may compute
anything (a shape's key came out different in gd_value than on its own).
Unsigned arithmetic wraps by definition, the same compiled and in Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: The 64-bit FNV prime: folds one value into a key.
PRIME = np.uint64(0x100000001B3)
#: An odd constant with well spread bits: spreads a key over the slots of a table.
MIX = np.uint64(0x5851F42D4C957F2D)
#: Start of a shape key (the golden ratio's bits) and salts that keep key families apart.
SHAPE_SEED = np.uint64(0x9E3779B97F4A7C15)
KINDS_SALT = np.uint64(0x2545F4914F6CDD1D)
FOLD_SHIFT = np.uint64(29)
SLOT_SHIFT = np.uint64(17)


@njit(cache=True)
def fold(h, v):
    """``h`` (uint64) with the integer ``v`` folded in (uint64)."""
    h = (h ^ np.uint64(v)) * PRIME
    return h ^ (h >> FOLD_SHIFT)


@njit(cache=True)
def shape_key(rel, size):
    """Key of a shape: its ``size`` sorted offsets from the anchor."""
    h = np.uint64(size) * SHAPE_SEED
    for k in range(size):
        h = fold(h, rel[k])
    return np.int64(h)


@njit(cache=True)
def kinds_key(key, lo, size, pcells, occ, kind):
    """Key of a polyomino with its tiles' kinds: its shape key and the kinds in cell order."""
    h = np.uint64(key) ^ KINDS_SALT
    for k in range(size):
        h = fold(h, kind[occ[pcells[lo + k]] - 1] + 1)
    return np.int64(h)


@njit(cache=True)
def keys_key(keys, count):
    """Key of ``count`` keys in the order given (the caller sorts them when order must not count)."""
    h = np.uint64(count)
    for b in range(count):
        h = fold(h, keys[b])
    return np.int64(h)


@njit(cache=True)
def salted(key, v):
    """``key`` made distinct for each integer ``v`` (a shape at one of its anchors)."""
    return np.int64(np.uint64(key) ^ (np.uint64(v + 1) * MIX))


@njit(cache=True)
def slot_of(key, mask):
    """Home slot of ``key`` in a table of ``mask + 1`` slots (a power of two, at most 2**47)."""
    return np.int64(((np.uint64(key) * MIX) >> SLOT_SHIFT) & np.uint64(mask))
