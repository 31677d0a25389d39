"""Borrowed arrays: the search loop's arrays without reference counting.

Compiled code counts a reference to an array each time it binds the array
to a new name, and an inlined kernel binds every array argument anew at
each call. The counts are atomic operations; in the step searches, where a
node's evaluation passes dozens of arrays through several inlined layers,
they took about 40 % of the time. A borrowed array is the same array
(data, shape, strides) with no owner attached, so binding it counts
nothing. It is safe only while something else holds the array: the search
loop borrows the arrays of its argument tuples, which the caller holds
until the loop returns, and none of them leaves the loop.
"""

from __future__ import annotations

from numba import config, types
from numba.core import cgutils
from numba.extending import intrinsic


def _without_owner(context, builder, aryty, value):
    """The array struct ``value`` with a null owner (meminfo): counting it is a no-op."""
    ary = context.make_array(aryty)(context, builder, value=value)
    ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
    return ary._getvalue()


@intrinsic
def _borrowed(typingctx, value):
    """``value`` (an array, or a tuple of arrays and other values) with its arrays borrowed."""
    if isinstance(value, types.Array):
        def codegen(context, builder, sig, args):
            return _without_owner(context, builder, value, args[0])

        return value(value), codegen
    if isinstance(value, types.BaseTuple):
        def codegen(context, builder, sig, args):
            out = args[0]
            for i, ty in enumerate(value.types):
                item = builder.extract_value(out, i)
                if isinstance(ty, types.Array):
                    out = builder.insert_value(out, _without_owner(context, builder, ty, item), i)
                else:  # the tuple handed back owns its other members
                    context.nrt.incref(builder, ty, item)
            return out

        return value(value), codegen
    return None


if config.DISABLE_JIT:  # plain Python: nothing is counted, nothing to borrow
    def borrowed(value):
        """``value`` itself."""
        return value
else:
    borrowed = _borrowed
