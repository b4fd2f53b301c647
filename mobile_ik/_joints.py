"""The arm's joints as the compiled code walks them: read once from Pinocchio's model into
arrays (:func:`joints_of`), and a joint's rotation (:func:`turn`) — shared by the compiled tip
frame (:mod:`mobile_ik.algorithms._chain`) and the compiled contact work
(:mod:`mobile_ik._contacts`, :mod:`mobile_ik.collisions`) (docs/design.md §1.10, §1.11).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from . import _compiling

_compiling.listen()  # a compilation says so, once; cached under the compiled sources' stamp

__all__ = ["PRISMATIC", "REVOLUTE", "joints_of", "turn"]

FloatArray = NDArray[np.float64]

#: The kinds of joint of a chain.
REVOLUTE, PRISMATIC = 0, 1
#: Pinocchio's joint models a chain takes: the kind, and the axis where the name gives it.
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def joints_of(
    model: Any,
) -> (
    tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, NDArray[np.int64], NDArray[np.int64]] | None
):
    """``(kinds, axes, rotations, translations, parents, columns)`` of the model's joints: per
    joint its kind, axis, placement in its parent (rotation, translation), parent (0: the base)
    and entry of ``x``, in Pinocchio's order; None where a joint is of another kind than
    Pinocchio's revolute (about an axis, unaligned, or unbounded) and prismatic models."""
    kinds, axes = [], []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        name = joint.shortname().removeprefix("JointModel")
        if name in ("RevoluteUnaligned", "PrismaticUnaligned"):
            axis = tuple(float(a) for a in joint.extract().axis)
        elif len(name) == 2 and name[0] in "RP" and name[1] in _AXES:
            axis = _AXES[name[1]]
        elif name[:3] == "RUB" and name[3:] in _AXES:
            axis = _AXES[name[3:]]
        else:
            return None
        if joint.nv != 1:
            return None
        kinds.append(PRISMATIC if name[0] == "P" else REVOLUTE)
        axes.append(axis)
    k = len(kinds)
    placements = [model.jointPlacements[j] for j in range(1, model.njoints)]
    return (
        np.array(kinds, dtype=np.int64),
        np.array(axes, dtype=float).reshape(k, 3),
        np.array([np.asarray(m.rotation) for m in placements], dtype=float).reshape(k, 3, 3),
        np.array([np.asarray(m.translation) for m in placements], dtype=float).reshape(k, 3),
        np.array([model.parents[j] for j in range(1, model.njoints)], dtype=np.int64),
        np.array([model.joints[j].idx_v for j in range(1, model.njoints)], dtype=np.int64),
    )


@numba.njit(cache=True, error_model="numpy")
def turn(axis, angle, out):  # type: ignore[no-untyped-def]
    """``out = Rot(axis, angle)`` (Rodrigues: ``c I + s [a]× + (1 − c) a aᵀ``)."""
    c, s = math.cos(angle), math.sin(angle)
    a0, a1, a2 = axis[0], axis[1], axis[2]
    t = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + t * a0 * a0, t * a0 * a1 - s * a2, t * a0 * a2 + s * a1
    out[1, 0], out[1, 1], out[1, 2] = t * a0 * a1 + s * a2, c + t * a1 * a1, t * a1 * a2 - s * a0
    out[2, 0], out[2, 1], out[2, 2] = t * a0 * a2 - s * a1, t * a1 * a2 + s * a0, c + t * a2 * a2
