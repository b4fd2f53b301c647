"""Tasks: what the tool must reach at time T — a position (r = 3) or a full pose (r = 6).

A position task's error is ``e = p − p_d`` (world frame).  A pose task's error is the SE(3)
logarithm of the tool pose relative to the target, ``e = log6(T_d⁻¹ T)`` (Pinocchio's
``log6``: linear part first, then angular), and its Jacobian is ``Jlog6(T_d⁻¹ T)`` times the
tool's body-frame Jacobian (docs/design.md §1.8).  Both vanish exactly at the target.

The target orientation is given as one of a quaternion ``(x, y, z, w)`` (scalar last, as
Pinocchio and SciPy), roll-pitch-yaw angles (URDF's convention) or a rotation matrix;
:func:`target_rotation` checks and converts it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .errors import ProblemError
from .validate import vector

__all__ = ["ORIENTATION_KEYS", "QUATERNION_TOLERANCE", "ROTATION_TOLERANCE", "Task", "target_rotation"]

FloatArray = NDArray[np.float64]

#: How far a quaternion's norm may be from 1 (it is then normalised).
QUATERNION_TOLERANCE = 1e-6
#: How far ``RᵀR`` may be from the identity, entrywise, for a given rotation matrix.
ROTATION_TOLERANCE = 1e-6
#: The ways of giving a target orientation (at most one of them).
ORIENTATION_KEYS = ("quaternion", "rpy", "rotation")


def target_rotation(quaternion: Any = None, rpy: Any = None, rotation: Any = None) -> FloatArray | None:
    """The target rotation matrix from at most one of its three forms, or None (position task).

    Raises:
        ProblemError: two forms given, a quaternion whose norm is not 1 (within
            :data:`QUATERNION_TOLERANCE`), or a matrix that is not a rotation (orthonormal
            within :data:`ROTATION_TOLERANCE`, determinant +1); the key names the form.
    """
    given = [k for k, v in zip(ORIENTATION_KEYS, (quaternion, rpy, rotation)) if v is not None]
    if len(given) > 1:
        raise ProblemError(
            f"give one orientation, not {' and '.join(given)}", key=given[1], value=locals()[given[1]]
        )
    if quaternion is not None:
        q = vector(quaternion, "quaternion", 4, " (x, y, z, w)")
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise ProblemError(
                f"must be a unit quaternion (x, y, z, w); its norm is {norm:.9g}",
                key="quaternion",
                value=q.tolist(),
            )
        return np.asarray(pin.Quaternion(q / norm).toRotationMatrix(), dtype=float)
    if rpy is not None:
        angles = vector(rpy, "rpy", 3, " (roll, pitch, yaw)")
        return np.asarray(pin.rpy.rpyToMatrix(angles), dtype=float)
    if rotation is not None:
        return _rotation_matrix(rotation)
    return None


def _rotation_matrix(value: Any) -> FloatArray:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 3:
        raise ProblemError("must be a 3 × 3 matrix (three rows)", key="rotation", value=value)
    rows = [vector(row, f"rotation[{i}]", 3) for i, row in enumerate(value)]
    R = np.array(rows)
    deviation = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if deviation > ROTATION_TOLERANCE or np.linalg.det(R) < 0.0:
        reason = (
            f"RᵀR differs from the identity by {deviation:.3g}"
            if deviation > ROTATION_TOLERANCE
            else "its determinant is −1 (a reflection)"
        )
        raise ProblemError(f"must be a rotation matrix: {reason}", key="rotation", value=R.tolist())
    return R


@dataclass(frozen=True, eq=False)
class Task:
    """The target at time T: a position, and optionally an orientation.

    Attributes:
        position: the target tool position ``p_d`` (world frame), metres.
        rotation: the target tool orientation ``R_d`` (3 × 3), or None for a position task.
    """

    position: FloatArray
    rotation: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.rotation is not None:
            object.__setattr__(self, "_inverse", pin.SE3(self.rotation, self.position).inverse())

    @property
    def r(self) -> int:
        """Task dimension: 3 (position) or 6 (pose)."""
        return 3 if self.rotation is None else 6

    def error(
        self, rotation: FloatArray, position: FloatArray, C: FloatArray, D: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The task error and its derivatives from the tool pose and the Jacobians of its motion.

        Args:
            rotation: tool orientation ``R`` (world frame).
            position: tool position ``p`` (world frame).
            C: ``(ṗ; ω) = C q̇`` in world axes (6 rows; a position task reads the first three).
            D: ``(ṗ; ω) = D ẋ`` likewise.

        Returns:
            ``(e, ∂e/∂q, ∂e/∂x)``: ``p − p_d`` with the first three rows of ``C`` and ``D``, or
            ``log6(T_d⁻¹ T)`` with ``Jlog6(T_d⁻¹ T) · blockdiag(Rᵀ, Rᵀ)`` times ``C`` and ``D``.
        """
        e, change = self.linearised(rotation, position)
        if change is None:
            return e, C[:3], D[:3]
        return e, change @ C, change @ D

    def linearised(self, rotation: FloatArray, position: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """The task error and the matrix that maps the tool's world-axes motion ``(ṗ; ω)``
        to its rate: None for a position task (the first three rows of the motion are the
        rate), ``Jlog6(T_d⁻¹ T) · blockdiag(Rᵀ, Rᵀ)`` for a pose task (see :meth:`error`)."""
        if self.rotation is None:
            return position - self.position, None
        relative = self._relative(rotation, position)
        to_local = np.zeros((6, 6))
        to_local[:3, :3] = to_local[3:, 3:] = rotation.T
        # ndarray.dot: the same BLAS product as @, in about half the time
        return np.asarray(pin.log6(relative).vector), np.asarray(pin.Jlog6(relative)).dot(to_local)

    def residual(self, rotation: FloatArray, position: FloatArray) -> FloatArray:
        """The task error alone (see :meth:`error`)."""
        if self.rotation is None:
            return position - self.position
        return np.asarray(pin.log6(self._relative(rotation, position)).vector)

    def _relative(self, rotation: FloatArray, position: FloatArray) -> Any:
        """``T_d⁻¹ T`` (Pinocchio ``SE3``)."""
        return self._inverse * pin.SE3(rotation, position)  # type: ignore[attr-defined]

    def position_error(self, position: FloatArray) -> float:
        """``|p − p_d|``, metres."""
        return float(np.linalg.norm(position - self.position))

    def orientation_error(self, rotation: FloatArray) -> float | None:
        """The angle of ``R_dᵀ R`` (radians), or None for a position task."""
        if self.rotation is None:
            return None
        # log3 stays accurate near 0, where the arccosine of the trace does not
        return float(np.linalg.norm(pin.log3(self.rotation.T @ rotation)))
