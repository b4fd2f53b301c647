"""Compiled steps: the small linear algebra of one iteration of an algorithm in one call.

On the 3–13-entry vectors and matrices of a step, each NumPy or SciPy call costs 0.5–2 µs,
mostly dispatch; a step makes a dozen of them.  These numba functions do a whole step's
in one call.  They compute exactly what the NumPy code they replace computed, bit for bit,
so that the iterates do not change:

* products are BLAS calls, as NumPy's are (numba's ``@`` on float64 arrays calls the same
  OpenBLAS kernels);
* factorisations are the LAPACK routines SciPy's wrappers call, by their addresses
  (:mod:`mobile_ik._lapack`);
* everything else is elementwise IEEE arithmetic (no fastmath).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .._lapack import cholesky_solve, lu_solve


@numba.njit(cache=True, error_model="numpy")
def largest_magnitude(a):  # type: ignore[no-untyped-def]
    """``max |a_i|`` as NumPy gives it: NaN if an entry is NaN, 0 for no entries (the compiled
    twin of :func:`._run.largest_magnitude`)."""
    largest = 0.0
    for value in a:
        if math.isnan(value):
            return math.nan
        largest = max(largest, abs(value))
    return largest


@numba.njit(cache=True, error_model="numpy")
def pushed_out(z, d, lower, upper):  # type: ignore[no-untyped-def]
    """The entries of ``z`` on a bound that the step ``d`` pushes outward (the active set of the
    steps that hold them; none for infinite bounds)."""
    return ((z <= lower) & (d < 0.0)) | ((z >= upper) & (d > 0.0))


@numba.njit(cache=True, error_model="numpy")
def damped_least_squares(dposv, normal, J, e, z, lower, upper, mu, radius):  # type: ignore[no-untyped-def]
    """The damped least-squares step of :mod:`.pseudoinverse` at one iterate.

    ``d = −Jᵀ (J Jᵀ + μ I)⁻¹ e`` (``normal = J Jᵀ``); where ``d`` pushes entries of ``z`` on a
    bound of ``[lower, upper]`` outward, those entries are held (their columns of ``J`` set to
    0) and the step is solved again.  Then ``d`` is shortened to ``radius`` (largest entry).

    Returns:
        ``(d, solved, length, clipped, predicted)``: the step, whether the damped system was
        positive definite (else ``d`` is meaningless), ``max |d_i|`` before shortening, whether
        it was shortened, and the decrease of ``‖e‖²`` the linear model predicts for it.
    """
    damped = normal.copy()
    for i in range(damped.shape[0]):
        damped[i, i] += mu
    w, solved = cholesky_solve(dposv, damped, e)
    d = -(J.T @ w)
    held = pushed_out(z, d, lower, upper)
    if solved and held.any():
        free = J * ~held
        damped = free @ free.T
        for i in range(damped.shape[0]):
            damped[i, i] += mu
        w, solved = cholesky_solve(dposv, damped, e)
        d = -(free.T @ w)
    length = largest_magnitude(d)
    clipped = length > radius
    if clipped:
        d *= radius / length
    linear = e + J @ d
    return d, solved, length, clipped, (e @ e) - (linear @ linear)


@numba.njit(cache=True, error_model="numpy")
def least_drift_step(dgesv, normal, DH, J, h, e, z, lower, upper, mu):  # type: ignore[no-untyped-def]
    """The damped KKT step of ``auto``'s least-drift search at one iterate.

    Solves ``[DHᵀDH + μI  Jᵀ; J  0] (d, ν) = (−DHᵀh, −e)`` (``normal = DHᵀDH``); where ``d``
    pushes entries of ``z`` on a bound of ``[lower, upper]`` outward, the rows of those entries
    become ``d_k = 0`` and it is solved again.

    Returns:
        ``(d, solved, largest_nu, model)``: the step, whether the system was non-singular (else
        the rest is meaningless), ``max |ν_i|``, and ``‖h + DH d‖² + μ‖d‖²`` (twice the damped
        linear model of ``½‖h‖²`` at ``d``).
    """
    n, r = normal.shape[0], J.shape[0]
    kkt = np.zeros((n + r, n + r))
    kkt[:n, :n] = normal
    for i in range(n):
        kkt[i, i] += mu
    kkt[:n, n:] = J.T
    kkt[n:, :n] = J
    rhs = np.empty(n + r)
    rhs[:n] = -(DH.T @ h)
    rhs[n:] = -e
    solution, solved = lu_solve(dgesv, kkt, rhs)
    held = pushed_out(z, solution[:n], lower, upper)
    if solved and held.any():  # the rows of d_k = 0: the columns then multiply zero
        for k in np.flatnonzero(held):
            kkt[k, :] = 0.0
            kkt[k, k] = 1.0
            rhs[k] = 0.0
        solution, solved = lu_solve(dgesv, kkt, rhs)
    d = solution[:n]
    linear = h + DH @ d
    return d, solved, largest_magnitude(solution[n:]), (linear @ linear) + mu * (d @ d)
