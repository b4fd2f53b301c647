"""The arm's tip frame compiled: a serial chain of revolute and prismatic joints read once from
Pinocchio's model, placed and differentiated in compiled code (docs/design.md §1.10, §4.5).

Pinocchio places the arm for every evaluation of ``K`` (:meth:`mobile_ik.Arm.frame`); called
from Python it costs more than the integration of a small platform.  The compiled search of the
level (:mod:`._descent`) places the arm in the same compiled call as the integration: this
module gives it the chain (:func:`chain_of`) and the placement (:func:`chain_frame`), the same
numbers as Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian to rounding (tested).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _compiling
from .._joints import PRISMATIC, REVOLUTE, joints_of, turn
from ..manipulator import MobileManipulator

_compiling.listen()  # a compilation says so, once; cached under the compiled sources' stamp

__all__ = ["PRISMATIC", "REVOLUTE", "Chain", "chain_frame", "chain_of"]

FloatArray = NDArray[np.float64]


class Chain(NamedTuple):
    """The arm as a serial chain, in the platform's mount axes (the mount rotation folded into
    the base): per joint its kind, axis, placement in its parent (rotation, translation), parent
    (0: the base) and entry of ``x``; and the tip frame's joint and placement in it."""

    kinds: NDArray[np.int64]
    axes: FloatArray
    rotations: FloatArray
    translations: FloatArray
    parents: NDArray[np.int64]
    columns: NDArray[np.int64]
    base: FloatArray
    tip_joint: int
    tip_rotation: FloatArray
    tip_translation: FloatArray


def chain_of(manipulator: MobileManipulator) -> Chain | None:
    """The manipulator's arm as a :class:`Chain`, or None where a joint is of another kind than
    Pinocchio's revolute (about an axis, unaligned, or unbounded) and prismatic models
    (:func:`mobile_ik._joints.joints_of`)."""
    arm = manipulator.arm
    model = arm.model
    joints = joints_of(model)
    if joints is None:
        return None
    frame = model.frames[arm.frame_id]
    tip = frame.parentJoint if hasattr(frame, "parentJoint") else frame.parent
    base = np.eye(3) if manipulator.mount_rotation is None else np.array(manipulator.mount_rotation)
    return Chain(
        *joints,
        np.ascontiguousarray(base, dtype=float),
        int(tip),
        np.array(frame.placement.rotation, dtype=float),
        np.array(frame.placement.translation, dtype=float),
    )


@numba.njit(cache=True, error_model="numpy")
def _turned(rotation, axis, angle, out):  # type: ignore[no-untyped-def]
    """``out = rotation · Rot(axis, angle)`` (:func:`mobile_ik._joints.turn`)."""
    rot = np.empty((3, 3))
    turn(axis, angle, rot)
    for i in range(3):
        for j in range(3):
            out[i, j] = rotation[i, 0] * rot[0, j] + rotation[i, 1] * rot[1, j] + rotation[i, 2] * rot[2, j]


@numba.njit(cache=True, error_model="numpy")
def chain_frame(  # type: ignore[no-untyped-def]
    x,
    kinds,
    axes,
    rotations,
    translations,
    parents,
    columns,
    base,
    tip_joint,
    tip_rotation,
    tip_translation,
    R,
    p,
    jac,
):
    """The tip's orientation ``R``, position ``p`` and 6 × len(x) Jacobian ``jac`` (point velocity,
    then angular velocity, in the base axes: :meth:`MobileManipulator.arm_frame`) at joints ``x``
    of the chain (:class:`Chain`'s fields), all written into the given arrays; a joint that does
    not move the tip has a zero column."""
    k = kinds.size
    Ro = np.empty((k + 1, 3, 3))
    po = np.zeros((k + 1, 3))
    Ro[0] = base
    placed = np.empty((3, 3))
    for i in range(k):  # joint i + 1 of Pinocchio's model
        parent = parents[i]
        Rp, pp = Ro[parent], po[parent]
        for a in range(3):
            po[i + 1, a] = (
                pp[a]
                + Rp[a, 0] * translations[i, 0]
                + Rp[a, 1] * translations[i, 1]
                + Rp[a, 2] * translations[i, 2]
            )
            for b in range(3):
                placed[a, b] = (
                    Rp[a, 0] * rotations[i, 0, b]
                    + Rp[a, 1] * rotations[i, 1, b]
                    + Rp[a, 2] * rotations[i, 2, b]
                )
        value = x[columns[i]]
        if kinds[i] == REVOLUTE:
            _turned(placed, axes[i], value, Ro[i + 1])
        else:
            Ro[i + 1] = placed
            for a in range(3):
                po[i + 1, a] += value * (
                    placed[a, 0] * axes[i, 0] + placed[a, 1] * axes[i, 1] + placed[a, 2] * axes[i, 2]
                )
    Rt, pt = Ro[tip_joint], po[tip_joint]
    for a in range(3):
        p[a] = (
            pt[a]
            + Rt[a, 0] * tip_translation[0]
            + Rt[a, 1] * tip_translation[1]
            + Rt[a, 2] * tip_translation[2]
        )
        for b in range(3):
            R[a, b] = (
                Rt[a, 0] * tip_rotation[0, b] + Rt[a, 1] * tip_rotation[1, b] + Rt[a, 2] * tip_rotation[2, b]
            )
    jac[:, :] = 0.0
    joint = tip_joint
    while joint > 0:
        i = joint - 1
        Rj = Ro[joint]
        w0 = Rj[0, 0] * axes[i, 0] + Rj[0, 1] * axes[i, 1] + Rj[0, 2] * axes[i, 2]
        w1 = Rj[1, 0] * axes[i, 0] + Rj[1, 1] * axes[i, 1] + Rj[1, 2] * axes[i, 2]
        w2 = Rj[2, 0] * axes[i, 0] + Rj[2, 1] * axes[i, 1] + Rj[2, 2] * axes[i, 2]
        c = columns[i]
        if kinds[i] == REVOLUTE:
            r0, r1, r2 = p[0] - po[joint, 0], p[1] - po[joint, 1], p[2] - po[joint, 2]
            jac[0, c], jac[1, c], jac[2, c] = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0
            jac[3, c], jac[4, c], jac[5, c] = w0, w1, w2
        else:
            jac[0, c], jac[1, c], jac[2, c] = w0, w1, w2
        joint = parents[i]
