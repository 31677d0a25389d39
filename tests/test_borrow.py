"""Borrowed arrays read and write the arrays they borrow, and leave their reference counts alone."""

import sys
from collections import namedtuple

import numpy as np
from numba import njit

from tiltcore.engine.borrow import borrowed

Pair = namedtuple("Pair", "a b n inner")


@njit
def _weighted_sum(t, x):
    t = borrowed(t)
    x = borrowed(x)
    flat = x.reshape(-1)  # a view of a borrowed array is borrowed too
    s = 0
    for i in range(flat.shape[0]):
        s += (t.a[i] + t.b[i] * t.n) * flat[i]
    x[0, 0] = s
    return s + t.inner[0][0]


def test_borrowed_arrays_are_the_same_arrays():
    a = np.arange(6, dtype=np.int64)
    b = np.ones(6, dtype=np.int64)
    x = np.arange(6, dtype=np.int64).reshape(2, 3)
    t = Pair(a, b, 3, (np.full(1, 7, np.int64),))
    expected = int(((a + 3 * b) * x.reshape(-1)).sum())
    assert _weighted_sum(t, x) == expected + 7
    assert x[0, 0] == expected  # the write went to the caller's array


def test_borrowing_counts_no_references():
    a = np.arange(6, dtype=np.int64)
    inner = np.zeros(1, np.int64)
    x = np.ones((2, 3), np.int64)
    t = Pair(a, a.copy(), 1, (inner,))
    _weighted_sum(t, x)
    before = [sys.getrefcount(v) for v in (a, inner, x)]
    for _ in range(1000):
        _weighted_sum(t, x)
    assert [sys.getrefcount(v) for v in (a, inner, x)] == before
