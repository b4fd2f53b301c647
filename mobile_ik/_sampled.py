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

__all__ = ["PathSamples", "end_states"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PathSamples:
    """What a motion's samples are on its path, whatever its duration: the states, the controls,
    state rates, base twist and joint rates per unit ``ṡ``, the joints' second derivative per
    unit ``ṡ²``, and the tool.

    Attributes:
        problem: the problem.
        timing: the time law at the path's own duration (its path times ``s``).
        horizon: the path time at the end (``T``; ``K − 1`` for a sweep over ``K`` samples).
        q: ``q(s)``, (N, n).
        controls: the controls per unit ``ṡ``, (N, m).
        rates: the state rates per unit ``ṡ``, (N, n).
        twist: the base twist per unit ``ṡ``, (N, 3).
        x: the joints at ``s``, (N, p).
        dx: ``dx/ds``, (N, p).
        ddx: ``d²x/ds²``, (N, p).
        position, quaternion: the tool pose, (N, 3) and (N, 4).
        error: the task error at ``T`` (the largest over the samples of a sweep).
        interpolation: how the joints (and a sweep's states) move between the ends; empty: the
            joints linear in path time (:data:`mobile_ik.motion.INTERPOLATION`).
    """

    problem: Problem
    timing: Timing
    horizon: float
    q: FloatArray
    controls: FloatArray
    rates: FloatArray
    twist: FloatArray
    x: FloatArray
    dx: FloatArray
    ddx: FloatArray
    position: FloatArray
    quaternion: FloatArray
    error: float
    interpolation: str = ""

    @classmethod
    def at(
        cls,
        problem: Problem,
        z: FloatArray,
        law: Timing,
        start: Sequence[float] | FloatArray | None,
    ) -> PathSamples:
        """The samples of ``z``'s path at the path times of ``law``, the joints from ``start``
        (default ``x0``): the independent integration at the path times, ``P(s) λ``,
        ``G(q) P(s) λ``, the joints ``x0 + (s/T)(x − x0)``."""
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
        dx = np.broadcast_to((x_end - x_start) / basis.horizon, x.shape)
        return cls(
            problem,
            law,
            basis.horizon,
            q,
            controls,
            rates,
            _twist(platform, q, rates),
            x,
            dx,
            np.zeros_like(x),
            positions,
            _quaternions(rotations),
            error,
        )

    @classmethod
    def sweep(
        cls, problem: Problem, targets: FloatArray, configurations: FloatArray, ends: FloatArray, law: Timing
    ) -> PathSamples:
        """The sweep through the end configurations ``(q(T), x)`` of a path's ``K`` samples, in
        path order, at the path times of ``law`` (on ``0 … K − 1``, the sample index).

        ``ends``, ``q(T)`` of each sample, are the independent integration's
        (:func:`end_states`); states and joints between samples are an interpolating spline in
        the index (quintic from six samples, cubic from four, else piecewise linear), their
        rates its derivatives.  The controls are the least-squares ``u`` of ``G(q) u = q̇``: the
        end states of a path are not in general a motion of a nonholonomic platform's vector
        fields, and the residual's peak is stated in :attr:`interpolation`.
        """
        from scipy.interpolate import make_interp_spline

        platform, basis = problem.platform, problem.basis
        knots = np.column_stack([ends, configurations[:, basis.size :]])
        rotations, positions = _tool_poses(problem, ends, configurations[:, basis.size :])
        errors = [
            np.linalg.norm(problem.replace(target=y).task.residual(R, p))
            for y, R, p in zip(targets, rotations, positions)
        ]
        index = np.arange(knots.shape[0], dtype=float)
        degree = 5 if index.size >= 6 else 3 if index.size >= 4 else 1  # C⁴ where it can: a smooth jerk
        spline = make_interp_spline(index, knots, k=degree)
        n = platform.n
        values, first, second = spline(law.s), spline(law.s, 1), spline(law.s, 2)
        q, x = values[:, :n], values[:, n:]
        controls = np.array(
            [np.linalg.lstsq(platform.G(q[k]), first[k, :n], rcond=None)[0] for k in range(q.shape[0])]
        )
        controls = controls.reshape(q.shape[0], platform.m)
        slip = max(
            (float(np.linalg.norm(platform.G(q[k]) @ controls[k] - first[k, :n])) for k in range(q.shape[0])),
            default=0.0,
        )
        rotations, positions = _tool_poses(problem, q, x)
        how = (
            f"the path samples' end configurations (q(T), x) in path order, a degree-{degree} spline in the "
            f"sample index s = 0 ... {index.size - 1}; controls: least-squares u of G(q) u = q', "
            f"residual up to {slip * float(np.max(law.rate)):.3g} (states per second)"
        )
        return cls(
            problem,
            law,
            float(index[-1]),
            q,
            controls,
            first[:, :n],
            _twist(platform, q, first[:, :n]),
            x,
            first[:, n:],
            second[:, n:],
            positions,
            _quaternions(rotations),
            float(max(errors)),
            how,
        )


def end_states(problem: Problem, configurations: FloatArray) -> FloatArray:
    """``q(T)`` of each configuration, (K, n), from the independent integration."""
    horizon = np.array([problem.basis.horizon])
    out = [simulate_states(problem, z, horizon, tolerance=VERIFY_TOLERANCE)[1][0] for z in configurations]
    return np.array(out, dtype=float).reshape(-1, problem.platform.n)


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
