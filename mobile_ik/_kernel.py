"""Compiled integration of the platform and its variational system (DESIGN.md §1).

The hot path of every evaluation of ``K`` and ``J``: the state ``y = (q, vec S)`` with
``q̇ = G(q) P(t) λ`` and ``Ṡ = A(t) S + G(q(t)) P(t)`` (eq. 4, forward-sensitivity form)
is integrated by an adaptive Dormand–Prince 8(5,3) method compiled with numba.  The
Butcher tableau is SciPy's (``scipy.integrate`` DOP853), so the compiled integrator and
the independent check in :func:`mobile_ik.verify` share coefficients, not code.

A platform contributes one compiled right-hand side with the fixed C signature
:data:`RHS_SIGNATURE`, generated from its symbolic vector fields (see
:mod:`mobile_ik.platforms`).  Passing it as a first-class function keeps this module
generic and lets numba cache both sides on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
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

#: Status codes returned by :func:`integrate`.
OK = 0
TOO_SMALL_STEP = 1
TOO_MANY_STEPS = 2
NOT_FINITE = 3


@numba.njit(cache=True)
def fourier_basis(t, omega, harmonics, out):
    """Fill ``out`` with the stacked blocks ``[1, sin ωt, cos ωt, …, sin s_i ωt, cos s_i ωt]``."""
    k = 0
    for i in range(harmonics.size):
        out[k] = 1.0
        k += 1
        for j in range(1, int(harmonics[i]) + 1):
            out[k] = math.sin(j * omega * t)
            out[k + 1] = math.cos(j * omega * t)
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


@numba.njit(cache=True)
def _rms_error(K, h, y, y_new, rtol, atol, acc5, acc3):
    size = y.size
    acc5[:] = 0.0
    acc3[:] = 0.0
    for j in range(_N_STAGES + 1):
        w5 = _E5[j]
        w3 = _E3[j]
        for i in range(size):
            acc5[i] += w5 * K[j, i]
            acc3[i] += w3 * K[j, i]
    e5 = 0.0
    e3 = 0.0
    for i in range(size):
        scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        e5 += (acc5[i] / scale) ** 2
        e3 += (acc3[i] / scale) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * size)


@numba.njit(cache=True)
def integrate(rhs, y0, t_end, prm, work, rtol, atol, max_steps):
    """Integrate ``ẏ = rhs(t, y)`` from 0 to ``t_end`` with adaptive DOP853.

    Args:
        rhs: compiled right-hand side with :data:`RHS_SIGNATURE`.
        y0: initial state.
        t_end: horizon T > 0.
        prm: parameter vector handed to ``rhs``.
        work: scratch space handed to ``rhs``.
        rtol: relative tolerance of the local error.
        atol: absolute tolerance of the local error.
        max_steps: bound on the number of attempted steps.

    Returns:
        ``(y(t_end), status, steps)`` with status one of ``OK``, ``TOO_SMALL_STEP``,
        ``TOO_MANY_STEPS``, ``NOT_FINITE``.
    """
    size = y0.size
    y = y0.copy()
    y_new = np.empty(size)
    stage = np.empty(size)
    K = np.empty((_N_STAGES + 1, size))
    f = np.empty(size)
    acc5 = np.empty(size)
    acc3 = np.empty(size)
    pp = prm.ctypes
    wp = work.ctypes
    rhs(0.0, y.ctypes, pp, f.ctypes, wp)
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
    rhs(h0, stage.ctypes, pp, K[1].ctypes, wp)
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
            K[0, :] = f
            for s in range(1, _N_STAGES):
                stage[:] = y
                for j in range(s):
                    w = h * _A[s, j]
                    if w != 0.0:
                        for i in range(size):
                            stage[i] += w * K[j, i]
                rhs(t + _C[s] * h, stage.ctypes, pp, K[s].ctypes, wp)
            y_new[:] = y
            for j in range(_N_STAGES):
                w = h * _B[j]
                if w != 0.0:
                    for i in range(size):
                        y_new[i] += w * K[j, i]
            rhs(t + h, y_new.ctypes, pp, K[_N_STAGES].ctypes, wp)
            err = _rms_error(K, h, y, y_new, rtol, atol, acc5, acc3)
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
        y[:] = y_new
        f[:] = K[_N_STAGES]
    return y, OK, steps
