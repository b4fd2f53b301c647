"""Compiled integration of the platform and its variational system (DESIGN.md §1).

The hot path of every evaluation of ``K`` and ``J``: the state ``y = (q, vec S)`` with
``q̇ = G(q) P(t) λ`` and ``Ṡ = A(t) S + G(q(t)) P(t)`` (eq. 4, forward-sensitivity form)
is integrated by an adaptive Dormand–Prince 8(5,3) method compiled with numba.  The
Butcher tableau is SciPy's (``scipy.integrate`` DOP853), so the compiled integrator and
the independent check in :func:`mobile_ik.verify` share coefficients, not code.

A platform contributes one compiled right-hand side with the fixed C signature
:data:`RHS_SIGNATURE`, generated from its symbolic vector fields (see
:mod:`mobile_ik.platforms`).  :func:`integrate` takes it by its address (an integer,
``cfunc.address``) and calls it through that C signature: the integrator is compiled
once for every platform, numba caches it on disk, and a call costs no typing of a
function object.  A first-class ``cfunc`` is accepted too (numba types it on each call,
a few microseconds).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload
from scipy.integrate._ivp import dop853_coefficients as _dop

#: ``rhs(t, y, prm, dy, work)``: state, parameters, derivative out, scratch space.
RHS_SIGNATURE = types.void(
    types.float64,
    types.CPointer(types.float64),
    types.CPointer(types.float64),
    types.CPointer(types.float64),
    types.CPointer(types.float64),
)

_N_STAGES = _dop.N_STAGES
_A = np.ascontiguousarray(_dop.A[:_N_STAGES, :_N_STAGES])
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C[:_N_STAGES])
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0


def _nonzero_rows(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR form ``(start, column, value)`` of the rows of ``matrix`` (zeros dropped)."""
    start, column, value = [0], [], []
    for row in matrix:
        for j, a in enumerate(row):
            if a != 0.0:
                column.append(j)
                value.append(a)
        start.append(len(column))
    return np.array(start), np.array(column), np.array(value)


# The tableau has many zeros (50 of 66 entries of A below the diagonal are used, 8 of 12
# weights): the stage sums run over the non-zero entries only.
_A_START, _A_COL, _A_VAL = _nonzero_rows(_A)
_, _B_COL, _B_VAL = _nonzero_rows(_B[None, :])
_E_COL = np.array([j for j in range(_N_STAGES + 1) if _E5[j] != 0.0 or _E3[j] != 0.0])
_E5_VAL = _E5[_E_COL].copy()
_E3_VAL = _E3[_E_COL].copy()

#: Status codes returned by :func:`integrate`.
OK = 0
TOO_SMALL_STEP = 1
TOO_MANY_STEPS = 2
NOT_FINITE = 3


# -- calling the right-hand side ----------------------------------------------------------


@intrinsic
def _call_address(typingctx, address, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    """Call the C function at ``address`` with :data:`RHS_SIGNATURE` on the arrays' data."""
    if not isinstance(address, types.Integer):
        return None
    sig = types.void(address, t, y, prm, dy, work)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        double = ir.DoubleType()
        fnty = ir.FunctionType(ir.VoidType(), [double] + [double.as_pointer()] * 4)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        pointers = []
        for ty, value in zip(signature.args[2:], args[2:]):
            array = cgutils.create_struct_proxy(ty)(context, builder, value=value)
            pointers.append(builder.bitcast(array.data, double.as_pointer()))
        builder.call(fn, [args[1], *pointers])
        return context.get_dummy_value()

    return sig, codegen


def _call_rhs(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    """``rhs(t, y, prm, dy, work)`` for an address or a first-class cfunc (compiled only)."""
    raise NotImplementedError("only callable from compiled code")


@overload(_call_rhs, inline="always")
def _call_rhs_overload(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    if isinstance(rhs, types.Integer):

        def by_address(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
            _call_address(rhs, t, y, prm, dy, work)

        return by_address

    def first_class(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
        rhs(t, y.ctypes, prm.ctypes, dy.ctypes, work.ctypes)

    return first_class


# -- helpers a generated right-hand side may use ------------------------------------------


@numba.njit(cache=True)
def fourier_basis(t, omega, harmonics, out):
    """Fill ``out`` with the stacked blocks ``[1, sin ωt, cos ωt, …, sin s_i ωt, cos s_i ωt]``.

    One ``sin``/``cos`` pair of ``ωt``; the higher harmonics follow by the angle-addition
    recurrence ``sin (j+1)ωt = sin jωt cos ωt + cos jωt sin ωt`` (and its cosine).
    """
    s1 = math.sin(omega * t)
    c1 = math.cos(omega * t)
    k = 0
    for i in range(harmonics.size):
        out[k] = 1.0
        k += 1
        sj = s1
        cj = c1
        for _ in range(int(harmonics[i])):
            out[k] = sj
            out[k + 1] = cj
            sj, cj = sj * c1 + cj * s1, cj * c1 - sj * s1
            k += 2


@numba.njit(cache=True)
def variational_rhs(n, m, s, harmonics, g, a, basis, u, y, dy):
    """Write ``q̇ = G u`` and ``Ṡ = A S + G P`` into ``dy``; ``g``, ``a`` are row-major."""
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc += g[j * m + i] * u[i]
        dy[j] = acc
    for j in range(n):
        for c in range(s):
            acc = 0.0
            for k in range(n):
                acc += a[j * n + k] * y[n + k * s + c]
            dy[n + j * s + c] = acc
        c = 0
        for i in range(m):
            gji = g[j * m + i]
            for _ in range(1 + 2 * int(harmonics[i])):
                dy[n + j * s + c] += gji * basis[c]
                c += 1


@numba.njit(cache=True)
def controls(harmonics, basis, lam, u):
    """``u = P(t) λ`` from the basis values; block i of ``λ`` is control i."""
    k = 0
    for i in range(harmonics.size):
        acc = 0.0
        for _ in range(1 + 2 * int(harmonics[i])):
            acc += basis[k] * lam[k]
            k += 1
        u[i] = acc


# -- the integrator -----------------------------------------------------------------------


@numba.njit(cache=True)
def integrate(rhs, y0, t_end, prm, work, rtol, atol, max_steps):
    """Integrate ``ẏ = rhs(t, y)`` from 0 to ``t_end`` with adaptive DOP853.

    Step-size control, initial step and error estimate are SciPy's ``DOP853``; the
    result agrees with ``solve_ivp(..., method="DOP853")`` at the same tolerances to
    rounding of the step sequence.

    Args:
        rhs: address (``cfunc.address``) of a compiled right-hand side with
            :data:`RHS_SIGNATURE`, or the ``cfunc`` itself.
        y0: initial state.
        t_end: horizon T > 0.
        prm: parameter vector handed to ``rhs``.
        work: scratch space handed to ``rhs``.
        rtol: relative tolerance of the local error.
        atol: absolute tolerance of the local error.
        max_steps: bound on the number of attempted steps.

    Returns:
        ``(y(t_end), status, steps)`` with status one of ``OK``, ``TOO_SMALL_STEP``,
        ``TOO_MANY_STEPS``, ``NOT_FINITE`` (a non-finite state or error estimate).
    """
    size = y0.size
    y = y0.copy()
    y_new = np.empty(size)
    stage = np.empty(size)
    K = np.empty((_N_STAGES + 1, size))
    f = np.empty(size)
    _call_rhs(rhs, 0.0, y, prm, f, work)
    # initial step (Hairer, Nørsett, Wanner, Sec. II.4), as scipy does
    d0 = 0.0
    d1 = 0.0
    for i in range(size):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (f[i] / sc) ** 2
    d0 = math.sqrt(d0 / size)
    d1 = math.sqrt(d1 / size)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    for i in range(size):
        stage[i] = y[i] + h0 * f[i]
    _call_rhs(rhs, h0, stage, prm, K[1], work)
    d2 = 0.0
    for i in range(size):
        sc = atol + abs(y[i]) * rtol
        d2 += ((K[1, i] - f[i]) / sc) ** 2
    d2 = math.sqrt(d2 / size) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100 * h0, h1, t_end)

    t = 0.0
    steps = 0
    exponent = -1.0 / 8.0
    while t < t_end:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        rejected = False
        while True:
            steps += 1
            if steps > max_steps:
                return y, TOO_MANY_STEPS, steps
            if h_abs < min_step:
                return y, TOO_SMALL_STEP, steps
            t_new = min(t + h_abs, t_end)
            h = t_new - t
            for i in range(size):
                K[0, i] = f[i]
            for s in range(1, _N_STAGES):
                for i in range(size):
                    stage[i] = 0.0
                for p in range(_A_START[s], _A_START[s + 1]):
                    j = _A_COL[p]
                    w = _A_VAL[p]
                    for i in range(size):
                        stage[i] += w * K[j, i]
                for i in range(size):
                    stage[i] = y[i] + h * stage[i]
                _call_rhs(rhs, t + _C[s] * h, stage, prm, K[s], work)
            for i in range(size):
                stage[i] = 0.0
            for p in range(_B_COL.size):
                j = _B_COL[p]
                w = _B_VAL[p]
                for i in range(size):
                    stage[i] += w * K[j, i]
            for i in range(size):
                y_new[i] = y[i] + h * stage[i]
            _call_rhs(rhs, t + h, y_new, prm, K[_N_STAGES], work)
            # error estimate of scipy's DOP853 (the 5th- and 3rd-order embedded pairs)
            e5 = 0.0
            e3 = 0.0
            for i in range(size):
                acc5 = 0.0
                acc3 = 0.0
                for p in range(_E_COL.size):
                    k = K[_E_COL[p], i]
                    acc5 += _E5_VAL[p] * k
                    acc3 += _E3_VAL[p] * k
                scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
                e5 += (acc5 / scale) ** 2
                e3 += (acc3 / scale) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h * e5 / math.sqrt((e5 + 0.01 * e3) * size)
            if not math.isfinite(err):
                return y, NOT_FINITE, steps
            if err < 1.0:
                factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err**exponent)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * err**exponent)
            rejected = True
        t = t_new
        for i in range(size):
            y[i] = y_new[i]
            f[i] = K[_N_STAGES, i]
    for i in range(size):
        if not math.isfinite(y[i]):
            return y, NOT_FINITE, steps
    return y, OK, steps
