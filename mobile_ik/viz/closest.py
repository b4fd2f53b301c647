"""Where the motion comes nearest an obstacle: the closest approach, as meshcat objects.

Drawn only for a result with a clearance (a problem with obstacles;
:attr:`mobile_ik.Result.verified_clearance` where :func:`mobile_ik.verify` re-checked it, else
:attr:`mobile_ik.Result.clearance`), under the scene's root at ``closest/<body>-<what>``: the
body the clearance names (``footprint``, ``platform`` or an arm link) and what it comes nearest
(``obstacle<k>``, the problem's order, or the other body of a self-collision), e.g.
``closest/forearm-obstacle0``:

* ``closest/<name>/point``: a small sphere at the clearance's point on the floor (the footprint's
  centre, the platform's reference point, at the clearance's time);
* ``closest/<name>/witness``: for an arm link or the platform's body (whole-body collisions,
  :mod:`mobile_ik.collisions`), the segment between coal's witness points of the pair at that
  time, on the body and on the obstacle (or the other body), with a sphere at each end
  (``witness_body``, ``witness_other``).  The footprint's clearance has no witness points.

The motion clip shows the group from the instant of the approach on (a boolean visibility track);
without the animation it is always shown.  This module builds the objects; :mod:`.scene` sets
them and their visibility.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..collisions import joints_along
from ..obstacles import FOOTPRINT, Clearance
from .model import _Model

__all__ = ["CLOSEST_COLOUR", "MARKER_RADIUS", "Approach", "approach", "approach_name"]

FloatArray = NDArray[np.float64]

#: Colour of the closest approach's marker and segment.
CLOSEST_COLOUR = 0xE0B000
#: Radius of the sphere at the clearance's point, metres (the witness points' are half of it).
MARKER_RADIUS = 0.04


@dataclass(frozen=True)
class Approach:
    """The closest approach of a motion.

    Attributes:
        clearance: the clearance it marks.
        name: the group's name under ``closest/`` (:func:`approach_name`).
        point: the marker's position, world frame: the clearance's point on the floor (z = 0).
        witnesses: coal's witness points (2 × 3, world frame: on the body, on the obstacle or the
            other body) at the clearance's time, or None (the footprint's clearance).
    """

    clearance: Clearance
    name: str
    point: FloatArray
    witnesses: FloatArray | None


def approach_name(clearance: Clearance) -> str:
    """``<body>-obstacle<k>``, or ``<body>-<other>`` for a self-collision (``/`` made ``_``)."""
    what = clearance.other if clearance.other is not None else f"obstacle{clearance.obstacle}"
    return f"{clearance.body}-{what}".replace("/", "_")


def approach(model: _Model) -> Approach | None:
    """The closest approach of ``model``'s solve result; None without a clearance."""
    result = model.result
    clearance = result.verified_clearance or result.clearance
    if clearance is None:
        return None
    point = np.array([clearance.point[0], clearance.point[1], 0.0])
    witnesses = None
    problem = model.problem
    if clearance.body != FOOTPRINT and problem.collides:
        q, x = _state_at(model, clearance.time)
        witnesses = problem.collision_scene.witnesses(q, x, clearance)
    return Approach(clearance, approach_name(clearance), point, witnesses)


def _state_at(model: _Model, time: float) -> tuple[FloatArray, FloatArray]:
    """The platform's state and the arm's joints at ``time`` (seconds, within the horizon), the
    joints moving as the clearance's check moves them (:func:`mobile_ik.collisions.joints_along`)."""
    grid = np.array([0.0, min(max(time, 0.0), model.horizon), model.horizon])
    _, qs, _ = model.motion(grid)
    xs = joints_along(model.problem.x0, model.result.x, grid)
    return qs[1], xs[1]
