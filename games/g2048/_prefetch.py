"""Numba helpers for the weight tables.

``prefetch(arr, i)``: an intrinsic emitting LLVM's ``llvm.prefetch`` for ``arr[i]`` (read, high locality).
A pure hint: it never changes a result, only lets the weight-table cache misses of several candidate
afterstates overlap. ``table(W, t)``: a stage's table, so that one kernel source serves one-stage and
multi-stage nets."""
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload


@intrinsic
def prefetch(typingctx, arr, i):
    if not isinstance(arr, types.Array) or not isinstance(i, types.Integer):
        return None
    sig = types.void(arr, i)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]], wraparound=False)
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [ptr.type, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


def table(W, t):
    """Table ``t`` of a multi-stage net's weights ``W`` (shape (tables, size)), or ``W`` itself for a
    one-stage net's flat weights: one kernel source serves both, compiled once for each."""
    raise NotImplementedError("table() runs only inside numba kernels")


@overload(table, inline="always")
def _table(W, t):
    if isinstance(W, types.Array) and W.ndim == 1:
        return lambda W, t: W
    return lambda W, t: W[t]
