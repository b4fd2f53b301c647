"""A solution's path sampled at a time law's path times: what a motion is whatever its duration.

The independent integration (:func:`mobile_ik.simulate_states`) at the path times ``s``, the
controls ``P(s) λ``, the state rates ``G(q) P(s) λ`` and the base twist per unit ``ṡ`` (every
velocity of a motion is one of these times ``ṡ``), the joints ``x0 + (s/T)(x − x0)`` and the
tool pose (:mod:`mobile_ik.motion` scales them to a duration).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .kinematics import VERIFY_TOLERANCE, simulate_states
from .timing import Timing

if TYPE_CHECKING:
    from .controls import FourierBasis
    from .platforms import Platform
    from .problem import Problem

__all__ = ["PathSamples"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PathSamples:
    """What a motion's samples are on its path, whatever its duration: the path times, the
    states there, the controls, state rates and base twist per unit ``ṡ``, the joints, their
    change ``x − x0`` and the tool.

    Attributes:
        problem: the problem.
        timing: the time law at the path's own duration ``T`` (its path times ``s``).
        q: ``q(s)``, (N, n), the independent integration at the path times.
        controls: ``P(s) λ``, (N, m).
        rates: ``G(q) P(s) λ``, (N, n).
        twist: the base twist per unit ``ṡ``, (N, 3).
        x: the joints at ``s``, (N, p).
        dx: ``x − x0``, (p,).
        position, quaternion: the tool pose, (N, 3) and (N, 4).
        error: the task error at ``T``.
    """

    problem: Problem
    timing: Timing
    q: FloatArray
    controls: FloatArray
    rates: FloatArray
    twist: FloatArray
    x: FloatArray
    dx: FloatArray
    position: FloatArray
    quaternion: FloatArray
    error: float

    @classmethod
    def at(
        cls,
        problem: Problem,
        z: FloatArray,
        law: Timing,
        start: Sequence[float] | FloatArray | None,
    ) -> PathSamples:
        """The samples of ``z``'s path at the path times of ``law``, the joints from ``start``
        (default ``x0``)."""
        basis, platform = problem.basis, problem.platform
        lam, x_end = z[: basis.size], z[basis.size :]
        x_start = problem.x0 if start is None else np.asarray(start, dtype=float)
        _, q = simulate_states(problem, z, law.s, tolerance=VERIFY_TOLERANCE)
        fraction = (law.s / basis.horizon)[:, None]
        x = x_start + fraction * (x_end - x_start)
        x[0], x[-1] = x_start, x_end  # the ends exactly
        controls = _controls(basis, lam, law.s)
        rates = np.array([platform.G(q[k]) @ controls[k] for k in range(q.shape[0])]).reshape(q.shape)
        rotations, positions = _tool_poses(problem, q, x)
        error = float(np.linalg.norm(problem.task.residual(rotations[-1], positions[-1])))
        return cls(
            problem,
            law,
            q,
            controls,
            rates,
            _twist(platform, q, rates),
            x,
            x_end - x_start,
            positions,
            _quaternions(rotations),
            error,
        )


def _twist(platform: Platform, q: FloatArray, rates: FloatArray) -> FloatArray:
    """The platform pose's velocity in its own axes (forward, lateral, yaw rate) at each sample,
    from the pose Jacobian and the state rates."""
    out = np.empty((q.shape[0], 3))
    for k in range(q.shape[0]):
        heading = float(platform.mount_pose(q[k])[2])
        dx, dy, turn = platform.mount_pose_jacobian(q[k]) @ rates[k]
        c, s = np.cos(heading), np.sin(heading)
        out[k] = (c * dx + s * dy, -s * dx + c * dy, turn)
    return out


def _controls(basis: FourierBasis, lam: FloatArray, t: FloatArray) -> FloatArray:
    """``u(t_k) = P(t_k) λ`` at every sample, (N, m)."""
    return basis.controls(lam, t).reshape(t.size, basis.m)


def _tool_poses(problem: Problem, q: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The tool's rotation (N, 3, 3) and position (N, 3) at each sample's ``q`` and ``x``."""
    manipulator = problem.manipulator
    rotations, positions = np.empty((q.shape[0], 3, 3)), np.empty((q.shape[0], 3))
    for k in range(q.shape[0]):
        R, p = manipulator.tool_poses(q[k : k + 1], x[k])
        rotations[k], positions[k] = R[0], p[0]
    return rotations, positions


def _quaternions(rotations: FloatArray) -> FloatArray:
    """Unit quaternions ``(x, y, z, w)`` of rotations (Pinocchio's), the first with ``w ≥ 0`` and
    each next one on the side of the previous (``q`` and ``−q`` are the same rotation)."""
    import pinocchio as pin

    out = np.array([pin.Quaternion(R).coeffs() for R in rotations], dtype=float).reshape(-1, 4)
    out /= np.linalg.norm(out, axis=1)[:, None]
    if out[0, 3] < 0:
        out[0] = -out[0]
    for k in range(1, out.shape[0]):
        if float(out[k] @ out[k - 1]) < 0:
            out[k] = -out[k]
    return out
