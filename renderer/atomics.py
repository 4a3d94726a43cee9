"""An atomic counter for kernels: threads claim work items one at a time.

``claim(counter)`` is LLVM's ``atomicrmw add`` on ``counter[0]`` (int64), so each
item index goes to exactly one thread whatever the timing. Outputs stay
deterministic because every item writes only its own part of the result.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from . import config as _config  # noqa: F401  (sets the cache dir if numba loaded first)


@intrinsic
def _fetch_add(typingctx, counter, value):
    if not (
        isinstance(counter, types.Array) and counter.dtype == types.int64 and counter.ndim == 1
    ):
        return None
    sig = types.int64(counter, types.int64)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [zero])
        # Monotonic ordering is enough: the counter only hands out indices.
        return builder.atomic_rmw("add", ptr, args[1], "monotonic")

    return sig, codegen
