"""The pose task's error and its Jacobian compiled: ``log6`` of a rigid motion and its Jacobian
``Jlog6`` (docs/design.md §1.8), for the level search's compiled descent (:mod:`._descent`).

The same quantities as Pinocchio's ``log6`` and ``Jlog6`` (:meth:`mobile_ik.tasks.Task.linearised`),
from the closed forms of the SE(3) logarithm and of the inverse of its right Jacobian
(T. D. Barfoot, *State Estimation for Robotics*, 2017, §7.1.5: ``J⁻¹ = [[A, −A Q A], [0, A]]``,
``A = Jlog3``, ``Q`` of ``−ξ``), with Taylor series below ``θ = 0.01``.  They agree with
Pinocchio's to 1e-10 (to 1e-13 away from ``θ = π``, where the axis is ill-conditioned) and are
nearer a central difference than Pinocchio's near ``θ = 0`` (tested).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import _compiling

_compiling.listen()  # a compilation says so, once; cached under the compiled sources' stamp

__all__ = ["log6_jacobian"]

#: Below this angle the coefficients are their Taylor series (to ``θ⁴``).
_SERIES = 1e-2


@numba.njit(cache=True, error_model="numpy")
def _hat(w):  # type: ignore[no-untyped-def]
    """``[w]×``."""
    out = np.zeros((3, 3))
    out[0, 1], out[0, 2], out[1, 2] = -w[2], w[1], -w[0]
    out[1, 0], out[2, 0], out[2, 1] = w[2], -w[1], w[0]
    return out


@numba.njit(cache=True, error_model="numpy")
def _log3(R):  # type: ignore[no-untyped-def]
    """The rotation vector ``ω`` of ``R`` and its angle ``θ = |ω|`` in ``[0, π]`` (by ``atan2`` of
    the skew and symmetric parts; near ``π`` the axis from the symmetric part)."""
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = 0.5 * math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if s > 1e-7:
        return theta / (2.0 * s) * v, theta
    if c > 0.0:
        return 0.5 * (1.0 + theta * theta / 6.0) * v, theta
    k = 0
    for i in range(1, 3):
        if R[i, i] > R[k, k]:
            k = i
    axis = np.empty(3)
    axis[k] = math.sqrt(max(0.0, (R[k, k] - c) / (1.0 - c)))
    for j in range(3):
        if j != k:
            axis[j] = (R[k, j] + R[j, k]) / (2.0 * axis[k] * (1.0 - c))
    if axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2] < 0.0:
        axis = -axis
    return theta * axis, theta


@numba.njit(cache=True, error_model="numpy")
def _coefficients(theta):  # type: ignore[no-untyped-def]
    """``(θ − sin θ)/θ³``, ``(θ² + 2 cos θ − 2)/(2θ⁴)``, ``(2θ − 3 sin θ + θ cos θ)/(2θ⁵)`` (the
    coefficients of ``Q``) and ``1/θ² − (1 + cos θ)/(2θ sin θ)`` (of ``Jlog3`` and ``V⁻¹``)."""
    if theta < _SERIES:
        t2 = theta * theta
        return (
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
            1.0 / 24.0 - t2 / 720.0 + t2 * t2 / 40320.0,
            1.0 / 120.0 - t2 / 2520.0 + t2 * t2 / 120960.0,
            1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0,
        )
    s, c = math.sin(theta), math.cos(theta)
    t2 = theta * theta
    beta = 1.0 / t2 - (1.0 + c) / (2.0 * theta * s) if s > 1e-12 else 1.0 / t2
    return (
        (theta - s) / (t2 * theta),
        (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2),
        (2.0 * theta - 3.0 * s + theta * c) / (2.0 * t2 * t2 * theta),
        beta,
    )


@numba.njit(cache=True, error_model="numpy")
def log6_jacobian(R, p, e, J):  # type: ignore[no-untyped-def]
    """``e = log6(M)`` (linear, then angular) and ``J = Jlog6(M)`` (6 × 6) of the rigid motion
    ``M = (R, p)``, written into ``e`` and ``J``."""
    w, theta = _log3(R)
    c1, c2, c3, beta = _coefficients(theta)
    W = _hat(w)
    W2 = W @ W
    eye = np.eye(3)
    v = (eye - 0.5 * W + beta * W2) @ p  # V(ω)⁻¹ p
    A = eye + 0.5 * W + beta * W2  # Jlog3
    P, F = _hat(-v), -W  # Q of −ξ
    FP, PF = F @ P, P @ F
    FPF = FP @ F
    Q = 0.5 * P + c1 * (FP + PF + FPF) + c2 * (F @ FP + PF @ F - 3.0 * FPF) + c3 * (FPF @ F + F @ FPF)
    J[:, :] = 0.0
    J[:3, :3] = A
    J[3:, 3:] = A
    J[:3, 3:] = -(A @ Q @ A)
    e[:3] = v
    e[3:] = w
