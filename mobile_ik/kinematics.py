"""``K(λ, x)`` and ``J = [C S(T), D]`` from one integration (eqs. 2–4, DESIGN.md §1)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import _kernel
from .arm import Arm
from .controls import FourierBasis
from .errors import MobileIKError, ProblemError
from .platforms import Platform

__all__ = ["DEFAULT_ATOL", "DEFAULT_RTOL", "Evaluation", "IntegrationError", "Kinematics"]

FloatArray = NDArray[np.float64]

#: Default local-error tolerances of the compiled integrator.  At these values the error
#: reported by a solve and the error re-checked by :func:`mobile_ik.verify` agree to
#: better than 1e-11 on the paper's problems (README, "Accuracy").
DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-12
_MAX_STEPS = 100_000


class IntegrationError(MobileIKError):
    """The platform could not be integrated over the horizon (blow-up or step underflow)."""


@dataclass(frozen=True)
class Evaluation:
    """Everything one evaluation at ``z = (λ, x)`` computed; nothing recomputes it.

    Attributes:
        z: the endogenous configuration ``(λ, x)``.
        y: ``K(z)``, the tool position at time T (world frame), shape (r,).
        J: the analytic Jacobian ``[C S(T), D]``, shape (r, s + p) (eq. 3).
        q_final: platform state ``q(T)``.
        S: sensitivity ``∂q(T)/∂λ``, shape (n, s).
        C: ``∂k/∂q`` at ``q(T)``, shape (r, n).
        D: ``∂k/∂x``, shape (r, p).
        steps: integrator steps taken.
    """

    z: FloatArray
    y: FloatArray
    J: FloatArray
    q_final: FloatArray
    S: FloatArray
    C: FloatArray
    D: FloatArray
    steps: int

    def __post_init__(self) -> None:
        for array in (self.z, self.y, self.J, self.q_final, self.S, self.C, self.D):
            array.setflags(write=False)


class Kinematics:
    """Kinematics of a mobile manipulator over the horizon of a control basis.

    Args:
        platform: the platform plugin instance.
        arm: the onboard arm.
        basis: the control basis (its ``m`` must equal the platform's).
        q0: initial platform state.
        mount: offset ``(dx, dy, dz)`` of the arm base in the platform mount frame.
        rtol: relative local-error tolerance of the integrator.
        atol: absolute local-error tolerance of the integrator.
    """

    def __init__(
        self,
        platform: Platform,
        arm: Arm,
        basis: FourierBasis,
        q0: Sequence[float] | FloatArray,
        *,
        mount: Sequence[float] = (0.0, 0.0, 0.0),
        rtol: float = DEFAULT_RTOL,
        atol: float = DEFAULT_ATOL,
    ) -> None:
        if basis.m != platform.m:
            raise ProblemError(
                f"the platform has {platform.m} controls but {basis.m} harmonics are given",
                key="controls.harmonics",
                value=list(basis.harmonics),
            )
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (platform.n,):
            raise ProblemError(
                f"platform '{platform.name}' has {platform.n} states {platform.state}",
                key="platform.q0",
                value=q0.tolist(),
            )
        mount_arr = np.asarray(mount, dtype=float)
        if mount_arr.shape != (3,):
            raise ProblemError("the mount offset is (dx, dy, dz)", key="arm.mount", value=list(mount))
        self.platform = platform
        self.arm = arm
        self.basis = basis
        self.q0 = q0
        self.mount = mount_arr
        self.rtol = float(rtol)
        self.atol = float(atol)
        n, s = platform.n, basis.size
        self._y0 = np.zeros(n + n * s)
        self._y0[:n] = q0
        head = [basis.omega, float(s), *map(float, basis.harmonics)]
        self._prm = np.concatenate([head, platform.parameter_vector, np.zeros(s)])
        self._lam_at = len(head) + platform.parameter_vector.size
        self._work = np.zeros(s + platform.m + n * platform.m + n * n)
        # the compiled right-hand side, called by its address (no per-call typing)
        self._rhs = int(platform.rhs.address)
        self._horizon = float(basis.horizon)
        self._n, self._s = n, s

    @property
    def s(self) -> int:
        """Number of control coefficients."""
        return self.basis.size

    @property
    def p(self) -> int:
        """Number of arm joints."""
        return self.arm.p

    @property
    def r(self) -> int:
        """Task dimension (tool position: 3)."""
        return 3

    def split(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``z ↦ (λ, x)``."""
        return z[: self.s], z[self.s :]

    def tool(self, q: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``k(q, x)`` with ``C = ∂k/∂q`` and ``D = ∂k/∂x``.

        The arm base sits at the planar mount pose ``(px, py, θ)`` shifted by the mount
        offset: ``k = (px, py, 0) + R(θ) (offset + p_arm(x))``.
        """
        px, py, heading = self.platform.mount_pose(q)
        local, jac = self.arm.forward(x)
        c, s = math.cos(heading), math.sin(heading)
        R = np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))
        rv = R @ (self.mount + local)
        y = rv + (px, py, 0.0)
        d_pose = np.array(((1.0, 0.0, -rv[1]), (0.0, 1.0, rv[0]), (0.0, 0.0, 0.0)))
        return y, d_pose @ self.platform.mount_pose_jacobian(q), R @ jac

    def integrate(self, lam: FloatArray) -> tuple[FloatArray, FloatArray, int]:
        """``q(T)`` and ``S(T) = ∂q(T)/∂λ`` under ``u = P(t) λ``.

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        self._prm[self._lam_at :] = lam
        out, status, steps = _kernel.integrate(
            self._rhs, self._y0, self._horizon, self._prm, self._work, self.rtol, self.atol, _MAX_STEPS
        )
        if status != _kernel.OK:
            reason = {
                _kernel.TOO_SMALL_STEP: "the step size underflowed",
                _kernel.TOO_MANY_STEPS: f"more than {_MAX_STEPS} steps were needed",
            }.get(status, "the state became non-finite")
            raise IntegrationError(f"platform integration failed: {reason}")
        n = self._n
        # ``out`` is a fresh array: its two views are handed out without copying
        return out[:n], out[n:].reshape(n, self._s), steps

    def evaluate(self, z: Sequence[float] | FloatArray) -> Evaluation:
        """Evaluate ``K``, ``J`` and their parts at ``z = (λ, x)``."""
        z = np.array(z, dtype=float)
        lam, x = self.split(z)
        q_final, S, steps = self.integrate(lam)
        y, C, D = self.tool(q_final, x)
        J = np.empty((3, self._s + D.shape[1]))
        np.matmul(C, S, out=J[:, : self._s])
        J[:, self._s :] = D
        return Evaluation(z=z, y=y, J=J, q_final=q_final, S=S, C=C, D=D, steps=steps)

    def __call__(self, z: Sequence[float] | FloatArray) -> FloatArray:
        """``K(z)``, the tool position at time T."""
        return self.evaluate(z).y
