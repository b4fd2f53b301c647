"""The motion of a solution, ready to execute: ``t``, ``q(t)``, ``u(t)``, ``x(t)`` and the tool
pose at N evenly spaced times on ``[0, T]``.

* ``q(t)``: the platform's states, from the independent integration :func:`mobile_ik.simulate`
  (SciPy's DOP853 on the plain-Python vector fields at ``rtol = atol = 1e-13``, not the
  solver's compiled kernel);
* ``u(t) = P(t) λ``: the platform's controls, from the Fourier basis
  (:class:`mobile_ik.FourierBasis`);
* ``x(t)``: the arm's joints.  A solution fixes them at ``t = T`` only; the motion moves them
  **linearly in time** from the start ``x0`` at ``t = 0`` to the solution ``x`` at ``t = T``,
  ``x(t) = x0 + (t / T) (x − x0)`` (:data:`INTERPOLATION`), the end points exactly;
* the tool pose: position (metres, world frame) and orientation as a unit quaternion
  ``(x, y, z, w)``, placed by Pinocchio at each sample's ``q`` and ``x``
  (:meth:`mobile_ik.MobileManipulator.tool_poses`); the quaternions' signs are chosen
  continuous along the motion, the first with ``w ≥ 0``.

A motion is checked by default: its own integration must bring the tool to the target, a task
error at ``T`` of at most :data:`CHECK_TOLERANCE`.  That error is the one :func:`mobile_ik.verify`
computes (the same integration, so the same number); ``check=False`` exports a result that does
not verify.  The files (CSV, JSON ``mobile_ik.motion/1``) are written by :mod:`mobile_ik.export`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ._values import fields_equal
from .errors import MobileIKError
from .kinematics import VERIFY_TOLERANCE, simulate
from .validate import whole_number

if TYPE_CHECKING:
    from .controls import FourierBasis
    from .paths import PathResult
    from .problem import Problem
    from .results import Result

__all__ = [
    "CHECK_TOLERANCE",
    "INTERPOLATION",
    "MAX_SAMPLES",
    "Motion",
    "NotVerifiedError",
    "motion",
    "motion_at",
    "path_motions",
]

FloatArray = NDArray[np.float64]

#: Samples a motion may have at most (100,000 samples of the paper's problem are about 30 MB
#: of CSV and 12 s: the integrator's dense output and Pinocchio, sample by sample).
MAX_SAMPLES = 100_000
#: The task error at ``T`` a checked motion may have at most (its own integration).
CHECK_TOLERANCE = 1e-9
#: How the arm's joints move between ``x0`` at ``t = 0`` and ``x`` at ``t = T``.
INTERPOLATION = "linear in time: x(t) = x0 + (t / T) (x - x0)"
#: The tool pose columns after the states, controls and joints.
TOOL_COLUMNS = ("tool_x", "tool_y", "tool_z", "tool_qx", "tool_qy", "tool_qz", "tool_qw")


class NotVerifiedError(MobileIKError, ValueError):
    """A motion's integration does not bring the tool to the target (``check=True``).

    Attributes:
        error: the task error at ``T`` of the motion's integration (NaN if it failed).
        tolerance: the error allowed (:data:`CHECK_TOLERANCE`).
    """

    def __init__(self, error: float, tolerance: float = CHECK_TOLERANCE) -> None:
        self.error = error
        self.tolerance = tolerance
        super().__init__(
            f"the result does not verify: re-integrated task error {error:.6g} > {tolerance:g} "
            "(export it anyway with check=False, or --no-check)"
        )


@dataclass(frozen=True, eq=False)
class Motion:
    """Named arrays of a solution's motion at N samples (see the module docstring).

    Attributes:
        t: sample times, seconds, (N,), evenly spaced from 0 to ``T``.
        q: platform states ``q(t)``, (N, n), in the order of ``state_names``.
        u: controls ``u(t) = P(t) λ``, (N, m), in the order of ``control_names``.
        x: arm joints ``x(t)``, (N, p), in the order of ``joint_names`` (radians or metres).
        position: tool position, metres, world frame, (N, 3).
        quaternion: tool orientation, unit quaternion ``(x, y, z, w)``, world frame, (N, 4).
        state_names: the platform's state names (:attr:`mobile_ik.Platform.state`).
        control_names: the platform's control names (:attr:`mobile_ik.Platform.controls`).
        joint_names: the arm's joint names (:attr:`mobile_ik.Arm.joint_names`).
        error: the task error at ``T`` of this motion's integration (what ``check`` bounds).
        source: where the problem came from.
        interpolation: how ``x(t)`` moves between its ends (:data:`INTERPOLATION`).
    """

    t: FloatArray
    q: FloatArray
    u: FloatArray
    x: FloatArray
    position: FloatArray
    quaternion: FloatArray
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    error: float
    source: str = "<python>"
    interpolation: str = INTERPOLATION

    def __post_init__(self) -> None:
        k = self.t.shape[0]
        widths = {
            "q": len(self.state_names),
            "u": len(self.control_names),
            "x": len(self.joint_names),
            "position": 3,
            "quaternion": 4,
        }
        for name, width in widths.items():
            array = getattr(self, name)
            if array.shape != (k, width):
                raise ValueError(f"{name} has shape {array.shape}, expected {(k, width)}")
        for name in ("t", *widths):
            getattr(self, name).setflags(write=False)

    def __eq__(self, other: object) -> bool:
        """Equal when every field is (arrays entry by entry, NaN equal to NaN)."""
        if not isinstance(other, Motion):
            return NotImplemented
        return fields_equal(self, other)

    @property
    def samples(self) -> int:
        """N, the number of samples."""
        return int(self.t.shape[0])

    @property
    def horizon(self) -> float:
        """``T``, seconds."""
        return float(self.t[-1])

    @property
    def columns(self) -> tuple[str, ...]:
        """The column names: ``t``, the states, the controls, the joints, then :data:`TOOL_COLUMNS`."""
        return ("t", *self.state_names, *self.control_names, *self.joint_names, *TOOL_COLUMNS)

    def table(self) -> FloatArray:
        """The motion as one (N, columns) array, in the order of :attr:`columns`."""
        return np.column_stack([self.t, self.q, self.u, self.x, self.position, self.quaternion])

    def rotations(self) -> FloatArray:
        """The tool orientations as rotation matrices, (N, 3, 3)."""
        import pinocchio as pin

        return np.array([pin.Quaternion(np.asarray(c, dtype=float)).matrix() for c in self.quaternion])


def motion(result: Result, samples: int = 101, *, check: bool = True) -> Motion:
    """The motion of a result: from ``q0`` and the problem's ``x0`` to ``q(T)`` and ``x``.

    Args:
        result: a solve's result (or one read from a file).
        samples: N, from 2 to :data:`MAX_SAMPLES`.
        check: refuse a result whose motion does not reach the target (error at ``T`` above
            :data:`CHECK_TOLERANCE`).

    Raises:
        ProblemError: ``samples`` out of range (key ``samples``).
        NotVerifiedError: ``check`` and the result does not verify.
        IntegrationError: the platform cannot be integrated at the result's controls.
    """
    return motion_at(result.problem, result.z, samples, check=check)


def motion_at(
    problem: Problem,
    z: Sequence[float] | FloatArray,
    samples: int = 101,
    *,
    start: Sequence[float] | FloatArray | None = None,
    check: bool = True,
) -> Motion:
    """The motion at the configuration ``z = (λ, x)`` of ``problem`` (see :func:`motion`).

    Args:
        problem: the problem (platform, arm, mount, basis, ``q0``, target).
        z: the configuration ``(λ, x)``.
        samples: N, from 2 to :data:`MAX_SAMPLES`.
        start: the joints at ``t = 0`` (default: the problem's ``x0``).
        check: refuse a configuration whose motion does not reach the problem's target.
    """
    samples = whole_number(samples, "samples", minimum=2, at_most=MAX_SAMPLES)
    z = np.asarray(z, dtype=float)
    basis, platform, arm = problem.basis, problem.platform, problem.arm
    lam, x_end = z[: basis.size], z[basis.size :]
    x_start = problem.x0 if start is None else np.asarray(start, dtype=float)
    t, q, _ = simulate(problem, z, samples, tolerance=VERIFY_TOLERANCE)
    fraction = (t / basis.horizon)[:, None]
    x = x_start + fraction * (x_end - x_start)
    x[0], x[-1] = x_start, x_end  # the ends exactly
    u = _controls(basis, lam, t)
    rotations, positions = _tool_poses(problem, q, x)
    error = float(np.linalg.norm(problem.task.residual(rotations[-1], positions[-1])))
    if check and not error <= CHECK_TOLERANCE:
        raise NotVerifiedError(error)
    return Motion(
        t=t,
        q=q,
        u=u,
        x=x,
        position=positions,
        quaternion=_quaternions(rotations),
        state_names=tuple(platform.state),
        control_names=tuple(platform.controls),
        joint_names=tuple(arm.joint_names),
        error=error,
        source=problem.source,
    )


def path_motions(path: PathResult, samples: int = 101, *, check: bool = True) -> list[Motion]:
    """One motion per sample of a path result, in path order.

    Sample k's motion runs the platform from the problem's ``q0`` under sample k's controls
    and moves the arm from the joints it started from (sample k − 1's solution, the problem's
    ``x0`` for sample 0: the start :func:`mobile_ik.follow` solved it from) to its own; the
    check is against sample k's target.  Works alike for a path result read from a file.
    """
    samples = whole_number(samples, "samples", minimum=2, at_most=MAX_SAMPLES)
    problem = path.problem
    s = problem.basis.size
    out = []
    for k, (target, z) in enumerate(zip(path.targets, path.configurations)):
        start = problem.x0 if k == 0 else path.configurations[k - 1][s:]
        out.append(motion_at(problem.replace(target=target), z, samples, start=start, check=check))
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
