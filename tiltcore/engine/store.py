"""Array-backed building blocks of a search: transposition table and heap.

The table is open addressing (linear probing) over uint32 slots. In a table
of ``2**bits`` slots (always more than the nodes it holds), a slot holds
``node + 1`` (0 = free) in its low ``bits`` bits and the rest of the hash's
low 32 bits above them as a tag; the home slot comes from the hash's top
bits. A probe whose tag matches compares the node's stored state on the
columns it is given (a search may leave some tiles out of what tells its
states apart), so a lookup is exact whatever the hash. A grown table is
filled from the states in node order (``table_fill``), a range of nodes at
a time if need be. The heap is a binary min-heap of int64 keys that pack
priority and node index.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import config, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from .kernels import zobrist_hash


@intrinsic
def _prefetch(typingctx, arr, idx):
    """Ask the processor to bring ``arr[idx]`` into the cache (a hint; no effect on results)."""

    def codegen(context, builder, sig, args):
        aryty = sig.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]], wraparound=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]), "llvm.prefetch.p0i8",
        )
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.void(arr, types.intp), codegen


if config.DISABLE_JIT:  # plain Python runs the kernels: a hint has nothing to do
    def prefetch(arr, i):
        """Start loading ``arr[i]`` so a later read finds it in the cache."""
else:
    @njit(cache=True, inline='always')
    def prefetch(arr, i):
        """Start loading ``arr[i]`` so a later read finds it in the cache."""
        _prefetch(arr, i)


@njit(cache=True, inline='always')
def same_state(states, node, a, o, cols):
    """True if stored state ``node`` equals the state in ``a[o:o + n]`` on the columns ``cols``."""
    for k in cols:
        if states[node, k] != a[o + k]:
            return False
    return True


LOW = np.int64(0xFFFFFFFF)


@njit(cache=True)
def table_bits(table):
    """log2 of the table's size (a power of two): the bits a slot gives the node."""
    bits = 0
    while (1 << bits) < table.shape[0]:
        bits += 1
    return bits


@njit(cache=True, inline='always')
def slot_value(h, node, bits):
    """What a slot holds for ``node`` with hash ``h`` in a table of ``2**bits`` slots."""
    return (h & LOW & ~((np.int64(1) << bits) - 1)) | np.int64(node + 1)


@njit(cache=True, inline='always')
def home(h, bits):
    """Home slot of hash ``h``: its top ``bits`` bits."""
    return (h >> np.int64(64 - bits)) & ((np.int64(1) << bits) - 1)


@njit(cache=True)
def table_find(table, bits, states, state, h):
    """Slot of ``state`` and its node, or the free slot to use and -1."""
    return table_find_at(table, bits, states, state, 0, h, np.arange(state.shape[0]))


@njit(cache=True, inline='always')
def table_find_at(table, bits, states, a, o, h, cols):
    """:func:`table_find` of the state in ``a[o:o + n]``, telling states apart by the columns ``cols``."""
    mask = table.shape[0] - 1
    low = (np.int64(1) << bits) - 1
    tag = h & LOW & ~low
    i = home(h, bits)
    while True:
        v = np.int64(table[i])
        if v == 0:
            return i, -1
        if (v & ~low) == tag and same_state(states, (v & low) - 1, a, o, cols):
            return i, (v & low) - 1
        i = (i + 1) & mask


@njit(cache=True)
def table_put(table, bits, h, node):
    """Insert ``node`` (its state known to be absent) with hash ``h`` at its home or after."""
    mask = table.shape[0] - 1
    i = home(h, bits)
    while table[i] != 0:
        i = (i + 1) & mask
    table[i] = slot_value(h, node, bits)


@njit(cache=True)
def table_fill(table, states, kind, zobrist, lo, hi):
    """Insert nodes ``lo..hi-1`` into ``table`` (none of them already in it).

    The states are read in order and hashed again, so a slot needs to keep
    only the node and a few hash bits, not the whole hash.
    """
    bits = table_bits(table)
    for node in range(lo, hi):
        h = zobrist_hash(states[node], kind, zobrist)
        table_put(table, bits, h, node)


@njit(cache=True, inline='always')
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


@njit(cache=True, inline='always')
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
