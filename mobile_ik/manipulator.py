"""The mobile manipulator: the platform, the mount and the arm, and where the tool is
(``k(q, x)`` and its derivatives, eq. 2), for :mod:`mobile_ik.kinematics`, the checks and the
drawings."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from . import _placement
from .arm import Arm
from .platforms import Platform

__all__ = ["MobileManipulator"]

FloatArray = NDArray[np.float64]


class MobileManipulator:
    """The platform, the mount and the arm: the one owner of where the tool is.

    The arm base sits at the platform's planar mount pose ``(px, py, θ)`` shifted by the
    mount offset and turned by the mount rotation ``R_m``; the tool is
    ``k(q, x) = (px, py, 0) + R(θ) (offset + R_m p_arm(x))``.  Kinematics, verification, plots
    and playback all place the arm through this class.

    Args:
        platform: the platform plugin instance.
        arm: the onboard arm.
        mount: offset ``(dx, dy, dz)`` of the arm base in the platform's mount frame, metres.
        mount_rpy: the arm base's orientation in the mount frame, roll-pitch-yaw (radians,
            URDF's convention: ``R_m = Rz(yaw) Ry(pitch) Rx(roll)``, Pinocchio's ``rpyToMatrix``).
    """

    def __init__(
        self,
        platform: Platform,
        arm: Arm,
        mount: Sequence[float] | FloatArray = (0, 0, 0),
        mount_rpy: Sequence[float] | FloatArray = (0, 0, 0),
    ) -> None:
        import pinocchio as pin

        self.platform = platform
        self.arm = arm
        self.mount = np.array(mount, dtype=float)
        self.mount.setflags(write=False)
        rpy = np.array(mount_rpy, dtype=float)
        #: the mount rotation ``R_m``, or None when it is the identity (no product is formed)
        self.mount_rotation = None if not rpy.any() else np.asarray(pin.rpy.rpyToMatrix(rpy), dtype=float)

    def base_transform(self, q: FloatArray) -> FloatArray:
        """4 × 4 world transform of the arm base at platform state ``q``."""
        px, py, heading = (float(v) for v in self.platform.mount_pose(q))
        c, s = math.cos(heading), math.sin(heading)
        out = np.array(((c, -s, 0.0, px), (s, c, 0.0, py), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
        out[:3, 3] += out[:3, :3] @ self.mount
        if self.mount_rotation is not None:
            out[:3, :3] = out[:3, :3] @ self.mount_rotation
        return out

    def base_transforms(self, qs: FloatArray) -> FloatArray:
        """:meth:`base_transform` at platform states ``qs`` (k × n), in one array: k × 4 × 4 (to
        rounding, batched for the collision checks' thousands of instants)."""
        poses = np.array([self.platform.mount_pose(q) for q in qs], dtype=float).reshape(-1, 3)
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        out = np.zeros((len(poses), 4, 4))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, -s, s, c
        out[:, 2, 2] = out[:, 3, 3] = 1.0
        out[:, :2, 3] = poses[:, :2]
        out[:, :3, 3] += out[:, :3, :3] @ self.mount
        if self.mount_rotation is not None:
            out[:, :3, :3] = out[:, :3, :3] @ self.mount_rotation
        return out

    def tool(self, q: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``k(q, x)`` with ``C = ∂k/∂q`` (3 × n) and ``D = ∂k/∂x`` (3 × p), world frame."""
        _, y, C, D = self.tool_frame(q, x)
        return y, C[:3], D[:3]

    def tool_frame(
        self, q: FloatArray, x: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The tool's orientation ``R`` and position ``k`` at ``(q, x)``, and the Jacobians of
        its motion: ``(k̇; ω) = C q̇ + D ẋ`` in world axes, ``C`` 6 × n and ``D`` 6 × p.

        The platform turns the arm base about the vertical only: ``ω = θ̇ e_z`` and
        ``k̇ = (ṗx, ṗy, 0) + θ̇ e_z × (k − p)`` (docs/design.md §1.8).
        """
        rotation, local, jac = self.arm_frame(x)
        R, y = np.empty((3, 3)), np.empty(3)
        C, D = np.empty((6, q.size)), np.empty(jac.shape)
        platform = self.platform
        _placement.place(
            platform.mount_pose(q),
            platform.mount_pose_jacobian(q),
            self.mount,
            rotation,
            local,
            jac,
            R,
            y,
            C,
            D,
        )
        return R, y, C, D

    def arm_frame(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The tip's orientation, position and 6 × p Jacobian (point velocity, then angular
        velocity) at joints ``x``, in the platform's mount axes: the arm's own turned by ``R_m``."""
        rotation, local, jac = self.arm.frame(x)
        if self.mount_rotation is not None:
            rotation = self.mount_rotation @ rotation
            local = self.mount_rotation @ local
            jac = (self.mount_rotation @ jac.reshape(2, 3, -1)).reshape(6, -1)
        return rotation, local, jac

    def arm_placement(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The tip's orientation and position at joints ``x`` in the platform's mount axes
        (:meth:`arm_frame` without the Jacobian)."""
        rotation, local = self.arm.placement(x)
        if self.mount_rotation is not None:
            rotation = self.mount_rotation @ rotation
            local = self.mount_rotation @ local
        return rotation, local

    def tool_poses(self, qs: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tool orientations (k × 3 × 3) and positions (k × 3) for platform states ``qs`` and
        fixed joints ``x``."""
        rotation, local = self.arm.placement(x)
        transforms = np.array([self.base_transform(q) for q in qs]).reshape(-1, 4, 4)
        turns = transforms[:, :3, :3]
        return turns @ rotation, turns @ local + transforms[:, :3, 3]

    def tool_positions(self, qs: FloatArray, x: FloatArray) -> FloatArray:
        """Tool positions for platform states ``qs`` (k × n) and fixed joints ``x``, shape (k, 3)."""
        return self.tool_poses(qs, x)[1]
