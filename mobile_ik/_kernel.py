"""Compiled integration of the platform and its variational system (docs/design.md §1.1, §4.1).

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

from . import _dop853
from ._calls import MOUNT_SIGNATURE as MOUNT_SIGNATURE  # the generated modules import them from here
from ._calls import RHS_SIGNATURE as RHS_SIGNATURE
from ._rhs import call_rhs, controlled_states
from ._scipy import dop853_coefficients as _dop  # SciPy's tableau, without scipy.integrate

_N_STAGES = _dop.N_STAGES
_A = np.ascontiguousarray(_dop.A[:_N_STAGES, :_N_STAGES])
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C[:_N_STAGES])
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0


def _check_tableau() -> None:
    """The stages of :func:`integrate` (:mod:`._dop853`) were generated from this tableau."""
    n = _N_STAGES
    entries = [(s, j, float(_A[s, j])) for s in range(1, n) for j in range(s) if _A[s, j] != 0.0]
    weights = [[(j, float(w[j])) for j in range(n) if w[j] != 0.0] for w in (_B, _E5, _E3)]
    generated = [list(_dop853.B_ENTRIES), list(_dop853.E5_ENTRIES), list(_dop853.E3_ENTRIES)]
    nodes = [(s, float(_C[s])) for s in range(1, n)]
    if (
        entries != list(_dop853.A_ENTRIES)
        or nodes != list(_dop853.C_ENTRIES)
        or weights != generated
        or np.any(_E5[n:] != 0.0)
        or np.any(_E3[n:] != 0.0)
    ):
        raise ImportError(
            "scipy's DOP853 tableau is not the one mobile_ik._dop853 was generated from; "
            "regenerate it (mobile_ik._codegen.write_dop853)"
        )


_check_tableau()

#: Status codes returned by :func:`integrate`.
OK = 0
TOO_SMALL_STEP = 1
TOO_MANY_STEPS = 2
NOT_FINITE = 3


# -- the integrator -----------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def integrate(rhs, y0, t_end, prm, work, rtol, atol, max_steps):
    """Integrate ``ẏ = rhs(t, y)`` from 0 to ``t_end`` with adaptive DOP853 (see
    :func:`integrate_tracked`, which also records the extremes of leading components)."""
    return integrate_tracked(
        rhs, y0, t_end, prm, work, rtol, atol, max_steps, np.empty((4, 0)), np.empty(0), np.empty((0, 0))
    )


@numba.njit(cache=True, error_model="numpy")
def integrate_tracked(rhs, y0, t_end, prm, work, rtol, atol, max_steps, extremes, stops, at_stops):
    """Integrate ``ẏ = rhs(t, y)`` from 0 to ``t_end`` with adaptive DOP853.

    Step-size control, initial step and error estimate are SciPy's ``DOP853``: it takes
    the steps of ``solve_ivp(..., method="DOP853")`` at the same tolerances, up to
    rounding.  It evaluates ``rhs`` 12 times per accepted step and 11 times per rejected
    one (SciPy 12 for both): the error estimate does not use the derivative at the new
    point, so that evaluation waits for the step to be accepted and is then the next
    step's first stage (FSAL).  The stages are generated from the tableau, written out over
    its non-zero entries (:mod:`._dop853`); the state and derivative buffers are swapped, not
    copied.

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
        extremes: 4 × k array, filled with the least value of each of the first k state
            components over the start and the accepted steps' ends, when it was taken, the
            greatest value and when (rows: min, t_min, max, t_max); k = 0 records nothing.
        stops: increasing times in [0, t_end] the steps end at (none: the steps are the
            step-size control's alone); a dense sampling of the motion.
        at_stops: len(stops) × j array, filled with the first j state components at each stop.

    Returns:
        ``(y(t_end), status, steps)`` with status one of ``OK``, ``TOO_SMALL_STEP``,
        ``TOO_MANY_STEPS``, ``NOT_FINITE`` (a non-finite state or error estimate).
    """
    size = y0.size
    # the states whose local error the step-size control bounds, and how many count in its norm
    controlled = controlled_states(rhs, size)
    checked = size if controlled == size else controlled + 1
    y = y0.copy()
    tracked = extremes.shape[1]
    for i in range(tracked):
        extremes[0, i] = extremes[2, i] = y[i]
        extremes[1, i] = extremes[3, i] = 0.0
    next_stop = 0
    sampled = at_stops.shape[1]
    while next_stop < stops.size and stops[next_stop] <= 0.0:
        for i in range(sampled):
            at_stops[next_stop, i] = y[i]
        next_stop += 1
    y_new = np.empty(size)
    stage = np.empty(size)
    f = np.empty(size)  # the derivative at (t, y): the first stage
    f_new = np.empty(size)  # the derivative at an accepted step's end: the next first stage
    K = np.empty((_N_STAGES, size))  # stages 1 to 11 in rows 1 to 11 (the first stage is f)
    call_rhs(rhs, 0.0, y, prm, f, work)
    # initial step (Hairer, Nørsett, Wanner, Sec. II.4), as scipy does
    d0 = 0.0
    d1 = 0.0
    for i in range(controlled):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (f[i] / sc) ** 2
    d0 = math.sqrt(d0 / controlled)
    d1 = math.sqrt(d1 / controlled)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end)
    for i in range(size):
        stage[i] = y[i] + h0 * f[i]
    call_rhs(rhs, h0, stage, prm, K[1], work)
    d2 = 0.0
    for i in range(controlled):
        sc = atol + abs(y[i]) * rtol
        d2 += ((K[1, i] - f[i]) / sc) ** 2
    d2 = math.sqrt(d2 / controlled) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100 * h0, h1, t_end)
    if not (math.isfinite(d1) and math.isfinite(h_abs)):
        return y, NOT_FINITE, 0

    t = 0.0
    steps = 0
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
            if next_stop < stops.size and t_new > stops[next_stop]:
                t_new = stops[next_stop]
            h = t_new - t
            # the stages and the new point with scipy's error estimate, generated from the
            # tableau (mobile_ik._dop853: its non-zero entries written out)
            _dop853.stages(rhs, t, h, y, f, K, size, stage, prm, work)
            e5, e3 = _dop853.finish(h, y, f, K, y_new, checked, size, atol, rtol)
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h * e5 / math.sqrt((e5 + 0.01 * e3) * controlled)
            if not math.isfinite(err):
                return y, NOT_FINITE, steps
            if err == 0.0:
                factor = _MAX_FACTOR
            else:  # scipy's 0.9 err^(-1/8), by three square roots rather than pow
                factor = _SAFETY / math.sqrt(math.sqrt(math.sqrt(err)))
            if err < 1.0:
                h_abs *= min(1.0, factor) if rejected else min(_MAX_FACTOR, factor)
                break
            h_abs *= max(_MIN_FACTOR, factor)
            rejected = True
        # accepted: f at the new point is the next step's first stage (FSAL)
        call_rhs(rhs, t_new, y_new, prm, f_new, work)
        t = t_new
        y, y_new = y_new, y
        f, f_new = f_new, f
        while next_stop < stops.size and stops[next_stop] <= t:
            for i in range(sampled):
                at_stops[next_stop, i] = y[i]
            next_stop += 1
        for i in range(tracked):
            if y[i] < extremes[0, i]:
                extremes[0, i] = y[i]
                extremes[1, i] = t
            if y[i] > extremes[2, i]:
                extremes[2, i] = y[i]
                extremes[3, i] = t
    for i in range(size):
        if not math.isfinite(y[i]):
            return y, NOT_FINITE, steps
    return y, OK, steps


@numba.njit(cache=True, error_model="numpy")
def integrate_many(rhs, y0, t_end, prm, lam_at, lams, work, rtol, atol, max_steps):  # type: ignore[no-untyped-def]
    """:func:`integrate` from ``y0`` once per row of ``lams``, each written into ``prm`` from
    ``lam_at`` on: a screening of many points in one compiled call (a call from Python costs
    about as much as a short integration of ``q`` alone).

    Returns:
        ``(states, status, steps)``: each row's ``y(t_end)`` (k × size), status and steps.
    """
    k = lams.shape[0]
    states = np.empty((k, y0.size))
    status = np.empty(k, dtype=np.int64)
    steps = np.empty(k, dtype=np.int64)
    for row in range(k):
        prm[lam_at:] = lams[row]
        y, status[row], steps[row] = integrate(rhs, y0, t_end, prm, work, rtol, atol, max_steps)
        states[row] = y
    return states, status, steps
