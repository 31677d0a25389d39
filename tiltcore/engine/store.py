"""Array-backed building blocks of a search: transposition table and heap.

The table is open addressing (linear probing) over int64 slots holding the
hash's high 32 bits and ``node + 1`` (0 = free). A probe whose tag matches
compares the node's stored state, so a lookup is exact whatever the hash.
A state's home slot comes from the same high bits, so a table twice the
size is filled from the slots alone, in nearly sequential order, without
touching the states, and a slice at a time if need be (``table_move``). The
heap is a binary min-heap of int64 keys that pack priority and node index.
"""

from __future__ import annotations

from numba import njit
import numpy as np


@njit(cache=True)
def same_state(states, node, state):
    row = states[node]
    for k in range(state.shape[0]):
        if row[k] != state[k]:
            return False
    return True


LOW = np.int64(0xFFFFFFFF)


@njit(cache=True)
def slot_value(h, node):
    """What a slot holds for ``node`` with hash ``h``."""
    return (h & ~LOW) | np.int64(node + 1)


@njit(cache=True)
def home(tag32, size):
    """Home slot of a 32-bit tag in a table of ``size`` (a power of two) slots."""
    return (tag32 * size) >> np.int64(32)


@njit(cache=True)
def table_find(table, states, state, h):
    """Slot of ``state`` and its node, or the free slot to use and -1."""
    mask = table.shape[0] - 1
    tag = h & ~LOW
    i = home((h >> np.int64(32)) & LOW, table.shape[0])
    while True:
        v = table[i]
        if v == 0:
            return i, -1
        if (v & ~LOW) == tag and same_state(states, (v & LOW) - 1, state):
            return i, (v & LOW) - 1
        i = (i + 1) & mask


@njit(cache=True)
def table_put(table, v):
    """Insert slot value ``v`` (its state known to be absent) at its home or after."""
    mask = table.shape[0] - 1
    i = home((v >> np.int64(32)) & LOW, table.shape[0])
    while table[i] != 0:
        i = (i + 1) & mask
    table[i] = v


@njit(cache=True)
def table_move(table, old, lo, hi):
    """Insert the entries of slots ``lo..hi-1`` of table ``old`` into the larger ``table``."""
    for j in range(lo, hi):
        if old[j] != 0:
            table_put(table, old[j])


@njit(cache=True)
def table_rebuild(table, old):
    """Insert every entry of table ``old`` into the empty, larger ``table``."""
    table_move(table, old, 0, old.shape[0])


@njit(cache=True)
def heap_push(heap, size, key):
    """Push ``key``; returns the new size (the caller ensures capacity)."""
    i = size
    heap[i] = key
    while i > 0:
        parent = (i - 1) >> 1
        if heap[parent] <= key:
            break
        heap[i] = heap[parent]
        i = parent
    heap[i] = key
    return size + 1


@njit(cache=True)
def heap_pop(heap, size):
    """Pop the smallest key; returns ``(key, new_size)``."""
    top = heap[0]
    size -= 1
    if size == 0:
        return top, 0
    last = heap[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] < heap[child]:
            child += 1
        if heap[child] >= last:
            break
        heap[i] = heap[child]
        i = child
    heap[i] = last
    return top, size
