"""Calling a platform's compiled functions by their addresses from compiled code: the C
signatures of the right-hand side and the mount pose, and the intrinsics that call them on
arrays' data (docs/design.md §4.1)."""

from __future__ import annotations

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from . import _compiling

_compiling.listen()  # a compilation says so, once; cached under the compiled sources' stamp

#: ``rhs(t, y, prm, dy, work)``: state, parameters, derivative out, scratch space.
RHS_SIGNATURE = types.void(
    types.float64,
    types.CPointer(types.float64),
    types.CPointer(types.float64),
    types.CPointer(types.float64),
    types.CPointer(types.float64),
)

#: ``mount(q, prm, out)``: platform state, platform parameters, out = (pose, ∂pose/∂q row-major).
MOUNT_SIGNATURE = types.void(
    types.CPointer(types.float64),
    types.CPointer(types.float64),
    types.CPointer(types.float64),
)

# The compiled code takes no floating-point licences (no ``fastmath``: no fused multiply-add,
# no reassociation, the sign of zero kept): with them LLVM rounds a function by where it is
# compiled into (inlined into another, compiled fresh or loaded from numba's cache), so one
# integration gave other bits in another process (docs/design.md §4.1).


# -- calling the right-hand side ----------------------------------------------------------


def _array_pointers(context, builder, types_, values):  # type: ignore[no-untyped-def]
    """The data pointers (``double*``) of C-contiguous float64 arrays, for a C call."""
    double = ir.DoubleType()
    pointers = []
    for ty, value in zip(types_, values):
        array = cgutils.create_struct_proxy(ty)(context, builder, value=value)
        pointers.append(builder.bitcast(array.data, double.as_pointer()))
    return pointers


def _check_arrays(*arrays):  # type: ignore[no-untyped-def]
    for array in arrays:
        if not (isinstance(array, types.Array) and array.dtype == types.float64 and array.layout == "C"):
            raise numba.TypingError("a compiled platform function takes C-contiguous float64 arrays")


@intrinsic
def call_address(typingctx, address, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    """Call the C function at ``address`` with :data:`RHS_SIGNATURE` on the arrays' data."""
    if not isinstance(address, types.Integer):
        return None
    _check_arrays(y, prm, dy, work)
    sig = types.void(address, t, y, prm, dy, work)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        double = ir.DoubleType()
        fnty = ir.FunctionType(ir.VoidType(), [double] + [double.as_pointer()] * 4)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [args[1], *_array_pointers(context, builder, signature.args[2:], args[2:])])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_mount(typingctx, address, q, prm, out):  # type: ignore[no-untyped-def]
    """Call the C function at ``address`` with :data:`MOUNT_SIGNATURE` on the arrays' data."""
    if not isinstance(address, types.Integer):
        return None
    _check_arrays(q, prm, out)
    sig = types.void(address, q, prm, out)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        double = ir.DoubleType()
        fnty = ir.FunctionType(ir.VoidType(), [double.as_pointer()] * 3)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, _array_pointers(context, builder, signature.args[1:], args[1:]))
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_mount_within(typingctx, address, q, packed, prm_at, out_at):  # type: ignore[no-untyped-def]
    """Call the C function at ``address`` with :data:`MOUNT_SIGNATURE` on ``q`` and two parts of
    one array, the parameters from ``packed[prm_at]`` and the output from ``packed[out_at]``."""
    if not (isinstance(address, types.Integer) and isinstance(prm_at, types.Integer)):
        return None
    _check_arrays(q, packed)
    sig = types.void(address, q, packed, prm_at, out_at)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        double = ir.DoubleType()
        fnty = ir.FunctionType(ir.VoidType(), [double.as_pointer()] * 3)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        q_ptr, base = _array_pointers(context, builder, signature.args[1:3], args[1:3])
        prm_ptr = builder.gep(base, [args[3]])
        out_ptr = builder.gep(base, [args[4]])
        builder.call(fn, [q_ptr, prm_ptr, out_ptr])
        return context.get_dummy_value()

    return sig, codegen
