"""SciPy's DOP853 run on many independent initial-value problems at once, in NumPy.

:func:`integrate_stacked` advances N problems of one vector field in lock-step: one pass of
the loop attempts one step of every problem still running, each stage evaluating the vector
field once over all of them (NumPy broadcasting over the stacked states ``y`` of shape (n, N)).
Each problem keeps its own time, step size and step-size control — SciPy's ``DOP853`` and
``RungeKutta._step_impl`` (``scipy/integrate/_ivp/rk.py``) and ``select_initial_step``
(``common.py``) written over the stack, the tableau taken from SciPy — so that problem k takes
the steps SciPy's solver takes on it alone, and its samples are its own dense output's: the
stack changes the order of a few floating-point sums, not the accuracy, and no problem's error
norm sees another's.  A problem that fails (a step below SciPy's least step, a non-finite
state, more steps than allowed) is dropped and its samples are NaN; the others go on.

It uses none of the solver's compiled kernel (:mod:`mobile_ik._kernel`, :mod:`mobile_ik._dop853`)
and is checked against ``scipy.integrate.solve_ivp`` problem by problem in
``tests/test_stacked.py``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ._scipy import dop853_coefficients as _tableau

__all__ = ["integrate_stacked"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
#: ``fun(t, y, index)``: the vector field at times ``t`` (M,) and states ``y`` (n, M) of the
#: problems ``index`` (M,), shape (n, M).
StackedField = Callable[[FloatArray, FloatArray, IntArray], FloatArray]

_STAGES = _tableau.N_STAGES
_A = _tableau.A[:_STAGES, :_STAGES]
_B, _C = _tableau.B, _tableau.C[:_STAGES]
_E3, _E5, _D = _tableau.E3, _tableau.E5, _tableau.D
_A_EXTRA, _C_EXTRA = _tableau.A[_STAGES + 1 :], _tableau.C[_STAGES + 1 :]
#: SciPy's step-size control (``rk.py``): safety factor, least and greatest change of a step.
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / (7 + 1)  # DOP853's error estimator is of order 7
#: The least tolerance SciPy accepts (``validate_tol``: a smaller rtol is raised to it).
_LEAST_RTOL = 100 * np.finfo(float).eps


def integrate_stacked(
    fun: StackedField,
    y0: FloatArray,
    t_bound: float,
    times: FloatArray,
    *,
    tolerance: float,
    max_steps: int,
    columns: IntArray | None = None,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Integrate ``y' = fun(t, y)`` from ``y0`` (n, N) at ``t = 0`` to ``t_bound``, each column
    on its own, with DOP853 at ``rtol = atol = tolerance``, sampled at ``times``.

    Args:
        fun: the vector field over a stack (:data:`StackedField`).
        y0: the initial states, one column per problem.
        t_bound: the end of the interval (> 0).
        times: the sample times, increasing in ``[0, t_bound]``, shared by all problems.
        tolerance: rtol = atol (below SciPy's least rtol, raised to it as SciPy does).
        max_steps: a problem that has not passed its last sample after ``max_steps − 1``
            accepted steps fails (as :func:`mobile_ik.kinematics.simulate_states`'s bound).
        columns: the entries of the state sampled at every time (default all of them; the
            samples of the others are not computed); every entry is sampled at the last time.

    Returns:
        ``(states, last, ok)``: the samples of ``columns``, shape (N, len(times), len(columns)),
        the whole state at the last time, shape (N, n) (NaN for a failed problem), and which
        problems were integrated.
    """
    n = y0.shape[0]
    picked = np.arange(n) if columns is None else np.asarray(columns, dtype=np.intp)
    run = _Run(fun, y0, t_bound, times, max(tolerance, _LEAST_RTOL), max_steps, picked)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a blow-up: a failure
        while run.running.size:
            run.attempt()
    run.states[~run.ok] = np.nan
    run.last[~run.ok] = np.nan
    return run.states, run.last, run.ok.copy()


class _Run:
    """The state of :func:`integrate_stacked`: per problem its time, state, derivative, step
    size, whether its current step was rejected, its steps and its next sample."""

    def __init__(
        self,
        fun: StackedField,
        y0: FloatArray,
        t_bound: float,
        times: FloatArray,
        tol: float,
        max_steps: int,
        columns: IntArray,
    ) -> None:
        count = y0.shape[1]
        self.fun, self.t_bound, self.times, self.tol, self.max_steps = fun, t_bound, times, tol, max_steps
        self.columns = columns
        self.states = np.zeros((count, times.size, columns.size))
        self.last = np.array(y0.T, dtype=float)
        self.ok: NDArray[np.bool_] = np.asarray(np.isfinite(y0).all(axis=0))
        self.y = np.array(y0, dtype=float)
        self.t = np.zeros(count)
        index = np.arange(count)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            self.f = fun(self.t, self.y, index)
            self.h_abs = self._initial_step(index)
        self.rejected = np.zeros(count, dtype=bool)
        self.steps = np.zeros(count, dtype=np.intp)
        first = int(np.searchsorted(times, 0.0, side="right"))  # samples at t <= 0: the start
        self.states[:, :first] = self.y.T[:, None, columns]
        self.next = np.full(count, first, dtype=np.intp)
        self.running = index[self.ok & (first < times.size)]

    def _initial_step(self, index: IntArray) -> FloatArray:
        """SciPy's ``select_initial_step`` for every problem (RMS norms per column)."""
        y0, f0, tol, length = self.y, self.f, self.tol, self.t_bound
        scale = tol + np.abs(y0) * tol
        d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / d1)
        h0 = _least(h0, length)
        f1 = self.fun(h0, y0 + h0 * f0, index)
        d2 = _rms((f1 - f0) / scale) / h0
        small = (d1 <= 1e-15) & (d2 <= 1e-15)
        h1 = np.where(small, np.maximum(1e-6, h0 * 1e-3), (0.01 / np.where(d2 > d1, d2, d1)) ** (1 / 8))
        return _least(_least(100 * h0, h1), length)

    def attempt(self) -> None:
        """One step of every running problem: accepted ones advance and are sampled, rejected
        ones shrink their step; a step below the least one, a non-finite state or too many
        steps ends a problem as failed, passing its last sample as done."""
        k = self.running
        t, y, f = self.t[k], self.y[:, k], self.f[:, k]
        least = 10 * np.abs(np.nextafter(t, np.inf) - t)
        retry = self.rejected[k]
        h_abs = np.where(retry, self.h_abs[k], np.maximum(self.h_abs[k], least))
        small = (retry & (h_abs < least)) | np.isnan(h_abs)  # SciPy's alone would try a NaN step forever
        t_new = np.minimum(t + h_abs, self.t_bound)
        h = t_new - t
        K = np.empty((_tableau.N_STAGES_EXTENDED, *y.shape))
        y_new = self._stages(K, t, y, f, h, k)
        scale = self.tol + np.maximum(np.abs(y), np.abs(y_new)) * self.tol
        norm = _error_norm(K[: _STAGES + 1], h, scale)
        accepted = (norm < 1) & ~small
        power = _SAFETY * norm**_EXPONENT
        grow = np.where(norm == 0, _MAX_FACTOR, np.where(power < _MAX_FACTOR, power, _MAX_FACTOR))
        grow = np.where(retry & (grow > 1), 1.0, grow)
        shrink = np.where(power > _MIN_FACTOR, power, _MIN_FACTOR)  # a NaN norm shrinks by 1/5
        self.h_abs[k] = np.abs(h) * np.where(accepted, grow, shrink)
        self.rejected[k] = ~accepted
        self._advance(k, accepted, K, t, t_new, h, y, y_new)
        failed = small | (accepted & ~np.isfinite(y_new).all(axis=0))
        self.ok[k[failed]] = False
        finished = self.next[k] >= self.times.size
        over = accepted & ~finished & (self.steps[k] >= self.max_steps - 1)
        self.ok[k[over]] = False
        self.running = k[~(failed | finished | over)]

    def _stages(
        self, K: FloatArray, t: FloatArray, y: FloatArray, f: FloatArray, h: FloatArray, k: IntArray
    ) -> FloatArray:
        """SciPy's ``rk_step`` over the stack: K[0 … 12] and the new states."""
        K[0] = f
        for s in range(1, _STAGES):
            dy = _combine(_A[s, :s], K[:s]) * h
            K[s] = self.fun(t + _C[s] * h, y + dy, k)
        y_new = y + h * _combine(_B, K[:_STAGES])
        K[_STAGES] = self.fun(t + h, y_new, k)
        return y_new

    def _advance(
        self,
        k: IntArray,
        accepted: NDArray[np.bool_],
        K: FloatArray,
        t: FloatArray,
        t_new: FloatArray,
        h: FloatArray,
        y: FloatArray,
        y_new: FloatArray,
    ) -> None:
        """The accepted steps: new time, state and derivative, and the samples they pass."""
        moved = k[accepted]
        self.t[moved], self.y[:, moved], self.f[:, moved] = (
            t_new[accepted],
            y_new[:, accepted],
            K[_STAGES][:, accepted],
        )
        self.steps[moved] += 1
        end = np.searchsorted(self.times, t_new[accepted], side="right")
        # the steps that pass a sample (of no column: only the last time's, for the whole state)
        has = end > self.next[moved] if self.columns.size else end == self.times.size
        if has.any():
            where = np.flatnonzero(accepted)[has]
            self._sample(
                k[where],
                K[:, :, where],
                t[where],
                t_new[where],
                h[where],
                y[:, where],
                y_new[:, where],
                end[has],
            )
        self.next[moved] = np.maximum(self.next[moved], end)

    def _sample(
        self,
        k: IntArray,
        K: FloatArray,
        t_old: FloatArray,
        t_new: FloatArray,
        h: FloatArray,
        y_old: FloatArray,
        y_new: FloatArray,
        end: IntArray,
    ) -> None:
        """SciPy's ``Dop853DenseOutput`` of each step at the samples it passed (of
        :attr:`columns`), and of the whole state at the last one."""
        for s, (a, c) in enumerate(zip(_A_EXTRA, _C_EXTRA), start=_STAGES + 1):
            dy = _combine(a[:s], K[:s]) * h
            K[s] = self.fun(t_old + c * h, y_old + dy, k)
        delta = y_new - y_old
        F = np.empty((_tableau.INTERPOLATOR_POWER, *delta.shape))
        F[0] = delta
        F[1] = h * K[0] - delta
        F[2] = 2 * delta - h * (K[_STAGES] + K[0])
        F[3:] = h * _combine(_D.T, K)  # the four rows of D at once, each summed as one
        start = self.next[k]
        counts = end - start
        column = np.repeat(np.arange(k.size), counts)
        sample = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + start[column]
        span = t_new - t_old
        if self.columns.size:
            x = (self.times[sample] - t_old[column]) / span[column]
            picked = F[:, self.columns]
            self.states[k[column], sample] = _dense(picked[:, :, column], y_old[self.columns][:, column], x).T
        final = np.flatnonzero(end == self.times.size)
        if final.size:  # the whole state at the last time
            x = (self.times[-1] - t_old[final]) / span[final]
            self.last[k[final]] = _dense(F[:, :, final], y_old[:, final], x).T


def _dense(F: FloatArray, y_old: FloatArray, x: FloatArray) -> FloatArray:
    """``Dop853DenseOutput._call_impl`` at ``x = (t − t_old) / h``, one column a sample: the
    interpolant's terms ``F`` (7, c, M) from the states ``y_old`` (c, M), its operations in
    SciPy's order."""
    out = F[-1] * x
    for i, term in enumerate(F[-2::-1], start=1):
        out += term
        out *= x if i % 2 == 0 else 1 - x
    out += y_old
    return out


def _combine(weights: FloatArray, K: FloatArray) -> FloatArray:
    """``Σ_j weights[j] K[j]`` over the stages, shape of one stage (SciPy's ``K.T @ a``; weights
    of shape (stages, r): r such sums, shape (r, …) — the interpolant's ``D @ K``), the
    products added one row after another, entry by entry, so that a column's value does not
    depend on the others in the stack: a BLAS product (its blocking, its fused multiply-adds)
    or NumPy's reduction (pairwise, or in an order of its choosing) would round a column
    differently according to the stack's size, measured."""
    stages = K[: weights.shape[0]]
    if weights.ndim == 2:
        stages = stages[:, None]
    products = weights.reshape(*weights.shape, *[1] * (K.ndim - 1)) * stages
    out = products[0].copy()
    for row in products[1:]:
        out += row
    return out


def _least(a: FloatArray, b: FloatArray | float) -> FloatArray:
    """Python's ``min(a, b)`` entry by entry: ``a`` unless ``b < a`` (a NaN ``a`` stays, as in
    SciPy's ``select_initial_step``; NumPy's ``minimum`` would take the NaN of either)."""
    return np.where(b < a, b, a)


def _squares(x: FloatArray) -> FloatArray:
    """``Σ_i x[i]²`` of each column, the rows added in order (NumPy's sum of a contiguous
    axis would add eight at a time for one column alone and otherwise for many)."""
    out = x[0] * x[0]
    for row in x[1:]:
        out += row * row
    return out


def _rms(x: FloatArray) -> FloatArray:
    """SciPy's ``norm`` (RMS) of each column."""
    return np.sqrt(_squares(x) / x.shape[0])


def _error_norm(K: FloatArray, h: FloatArray, scale: FloatArray) -> FloatArray:
    """``DOP853._estimate_error_norm`` of each column."""
    err5 = _combine(_E5, K) / scale
    err3 = _combine(_E3, K) / scale
    e5, e3 = _squares(err5), _squares(err3)
    denom = e5 + 0.01 * e3
    norm = np.abs(h) * e5 / np.sqrt(denom * scale.shape[0])
    return np.where((e5 == 0) & (e3 == 0), 0.0, norm)
