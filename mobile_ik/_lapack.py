"""SciPy's LAPACK called from compiled code: the routines SciPy's wrappers call, by address.

A wrapper call from Python costs about 0.5–2 µs, mostly argument checking; on the 3–13-entry
systems of a step that is most of the work.  numba functions call the same Fortran routines
through their addresses in :mod:`scipy.linalg.cython_lapack` (integers, so that the compiled
callers are cached on disk; a ctypes function would not be), and so compute what the wrappers
compute, bit for bit.  That module is loaded without ``scipy.linalg``'s ``__init__``
(:func:`mobile_ik._scipy.linalg_extension`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import get_cython_function_address, intrinsic

from . import _compiling
from ._scipy import linalg_extension

_compiling.listen()  # a compilation says so, once; cached under the compiled sources' stamp

#: The LAPACK routines used here, by name: their addresses (integers, so that the compiled
#: functions that take them are cached on disk; a ctypes function would not be).
LAPACK = {
    name: get_cython_function_address(linalg_extension("cython_lapack").__name__, name)
    for name in ("dposv", "dgesv", "dgetrf", "dgecon", "dgetrs")
}
#: The routines of :func:`checked_lu_solve`, in its order of arguments.
CHECKED_LU = (LAPACK["dgetrf"], LAPACK["dgecon"], LAPACK["dgetrs"])


@intrinsic
def call_fortran(typingctx, address, arrays):  # type: ignore[no-untyped-def]
    """Call the Fortran routine at ``address`` with the arrays' data pointers as its arguments
    (every argument of a LAPACK routine is passed by reference: a scalar as a 1-entry array)."""
    if not isinstance(address, types.Integer) or not isinstance(arrays, types.BaseTuple):
        return None
    if not all(isinstance(a, types.Array) for a in arrays):
        raise numba.TypingError("a Fortran routine takes arrays (a scalar as a 1-entry array)")
    sig = types.void(address, arrays)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        pointer = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [pointer] * len(signature.args[1]))
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        pointers = []
        for i, ty in enumerate(signature.args[1]):
            array = cgutils.create_struct_proxy(ty)(context, builder, value=builder.extract_value(args[1], i))
            pointers.append(builder.bitcast(array.data, pointer))
        builder.call(fn, pointers)
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, error_model="numpy")
def _fortran_copy(matrix):  # type: ignore[no-untyped-def]
    """A column-major copy of ``matrix`` for a routine to overwrite (``np.asfortranarray``
    would hand back a column-major or 1 × 1 ``matrix`` itself, and its caller's data with it)."""
    factor = np.empty((matrix.shape[1], matrix.shape[0])).T
    factor[:, :] = matrix
    return factor


@numba.njit(cache=True, error_model="numpy")
def cholesky_solve(dposv, matrix, rhs):  # type: ignore[no-untyped-def]
    """``matrix⁻¹ rhs`` by LAPACK's ``dposv`` (upper triangle, as SciPy's wrapper), and whether it
    succeeded (``matrix`` positive definite); ``matrix`` is left as it was."""
    n = np.array([matrix.shape[0]], dtype=np.int32)
    one = np.ones(1, dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    solution = rhs.copy()
    factor = _fortran_copy(matrix)
    call_fortran(dposv, (np.array([ord("U")], dtype=np.uint8), n, one, factor, n, solution, n, info))
    return solution, info[0] == 0


@numba.njit(cache=True, error_model="numpy")
def lu_solve(dgesv, matrix, rhs):  # type: ignore[no-untyped-def]
    """``matrix⁻¹ rhs`` by LAPACK's ``dgesv`` (LU with partial pivoting), and whether it succeeded
    (``matrix`` not exactly singular); ``matrix`` is left as it was."""
    n = np.array([matrix.shape[0]], dtype=np.int32)
    one = np.ones(1, dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    pivots = np.empty(matrix.shape[0], dtype=np.int32)
    solution = rhs.copy()
    factor = _fortran_copy(matrix)
    call_fortran(dgesv, (n, one, factor, n, pivots, solution, n, info))
    return solution, info[0] == 0


@numba.njit(cache=True, error_model="numpy")
def checked_lu_solve(dgetrf, dgecon, dgetrs, matrix, rhs):  # type: ignore[no-untyped-def]
    """``matrix⁻¹ rhs`` by LAPACK's LU (``dgetrf``, ``dgetrs``) and the reciprocal of its 1-norm
    condition estimate (``dgecon``): :func:`mobile_ik.linalg.solve_checked`'s three routines.

    ``matrix`` is left as it was.

    Returns:
        ``(solution, rcond)``; ``rcond`` is 0 where the factorisation found an exact zero pivot
        (the solution is then meaningless), NaN where ``matrix`` is not finite.
    """
    size = matrix.shape[0]
    n = np.array([size], dtype=np.int32)
    one = np.ones(1, dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    pivots = np.empty(size, dtype=np.int32)
    factor = _fortran_copy(matrix)
    # the 1-norm (largest column sum of |a_ij|) as LAPACK's dlange sums it, down each column
    norm = 0.0
    for j in range(size):
        total = 0.0
        for i in range(size):
            total += abs(matrix[i, j])
        if math.isnan(total):
            norm = math.nan
            break
        norm = max(norm, total)
    call_fortran(dgetrf, (n, n, factor, n, pivots, info))
    if info[0] > 0:
        return rhs.copy(), 0.0
    rcond = np.zeros(1)
    work = np.empty(4 * size)
    iwork = np.empty(size, dtype=np.int32)
    call_fortran(
        dgecon,
        (np.array([ord("1")], dtype=np.uint8), n, factor, n, np.array([norm]), rcond, work, iwork, info),
    )
    solution = rhs.copy()
    call_fortran(dgetrs, (np.array([ord("N")], dtype=np.uint8), n, one, factor, n, pivots, solution, n, info))
    return solution, rcond[0]
