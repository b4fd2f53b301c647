"""What stands on the floor: the problem's obstacles and the platform's footprint, as meshcat objects.

Drawn only for a problem with obstacles (:attr:`mobile_ik.Problem.obstacles`), under the scene's
root:

* ``obstacles/<k>``: obstacle ``k`` (the problem's order) as its kind draws it: a floor region
  (a disc, a two-number box) :data:`OBSTACLE_HEIGHT` tall standing on the floor, an obstacle in
  space (a box, a sphere, a cylinder, a mesh) as it stands;
* ``<group>/footprint``: the disc of radius :attr:`mobile_ik.Problem.footprint` the platform
  occupies about its reference point (the ``(x, y)`` of its mount pose), moved with it by the
  clip (its geometry at ``<group>/footprint/shape``);
* ``motion/footprint_outline``: the outline of the region the footprint sweeps over the motion,
  drawn once (the reference path offset by the radius across the heading, closed by half
  circles at the start and the end).

This module builds the objects; :mod:`.scene` sets them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..obstacles import FLOOR_HEIGHT, Drawing, Obstacle
from ..visuals import rotation_x

__all__ = [
    "FOOTPRINT_HEIGHT",
    "OBSTACLE_HEIGHT",
    "FloorObject",
    "footprint_object",
    "footprint_pose",
    "obstacle_objects",
    "obstacle_points",
    "swept_outline",
]

FloatArray = NDArray[np.float64]

#: Height of a drawn floor region, metres (only its x-y counts; :data:`mobile_ik.obstacles.FLOOR_HEIGHT`).
OBSTACLE_HEIGHT = FLOOR_HEIGHT
#: Height of the drawn footprint disc, metres.
FOOTPRINT_HEIGHT = 0.02
#: Height of the swept outline above the floor, metres (above the grid, as the platform path).
OUTLINE_HEIGHT = 0.005

OBSTACLE_COLOUR = 0xA05050
OBSTACLE_OPACITY = 0.6
FOOTPRINT_COLOUR = 0x2060C0
FOOTPRINT_OPACITY = 0.25
#: Points of each half circle closing the swept outline.
_CAP_POINTS = 16


@dataclass(frozen=True)
class FloorObject:
    """One object on the floor.

    Attributes:
        path: its scene path under the root, e.g. ``"obstacles/0"``.
        geometry: a meshcat ``Geometry``.
        material: its meshcat material.
        transform: 4 × 4, where it stands (world frame; a cylinder turned to stand on its axis).
    """

    path: str
    geometry: Any
    material: Any
    transform: FloatArray


def obstacle_objects(obstacles: Sequence[Obstacle]) -> list[FloorObject]:
    """Obstacle ``k`` at ``obstacles/<k>``, drawn as its kind says (:meth:`ObstacleKind.drawing`):
    a box, a cylinder standing on its axis, a sphere or a mesh read from its file."""
    out = []
    for k, shape in enumerate(obstacles):
        drawing = shape.drawing()
        geometry, turn = _geometry(drawing)
        transform = drawing.transform if turn is None else drawing.transform @ turn
        out.append(
            FloorObject(f"obstacles/{k}", geometry, _material(OBSTACLE_COLOUR, OBSTACLE_OPACITY), transform)
        )
    return out


def _geometry(drawing: Drawing) -> tuple[Any, FloatArray | None]:
    """The meshcat geometry of a drawing, and the turn from its axes to meshcat's (a meshcat
    cylinder's axis is its y)."""
    import meshcat.geometry as mg

    if drawing.shape == "box":
        return mg.Box(list(drawing.size)), None
    if drawing.shape == "cylinder":
        radius, height = drawing.size
        return mg.Cylinder(height, radius), rotation_x(math.pi / 2)
    if drawing.shape == "sphere":
        return mg.Sphere(drawing.size[0]), None
    if drawing.shape == "mesh" and drawing.file is not None:
        reader = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}
        return reader[Path(drawing.file).suffix.lower()].from_file(drawing.file), None
    raise TypeError(f"cannot draw a {drawing.shape}")


def obstacle_points(obstacles: Sequence[Obstacle]) -> FloatArray:
    """The corners of each obstacle's bounding box (for the camera)."""
    corners: list[tuple[float, float, float]] = []
    for shape in obstacles:
        lo, hi = shape.bounds()
        corners.extend(
            (px, py, pz) for px in (lo[0], hi[0]) for py in (lo[1], hi[1]) for pz in (lo[2], hi[2])
        )
    return np.array(corners, dtype=np.float64).reshape(-1, 3)


def footprint_object(group: str, radius: float) -> FloorObject:
    """The footprint disc's geometry at ``<group>/footprint/shape``, relative to the reference point."""
    import meshcat.geometry as mg

    geometry = mg.Cylinder(FOOTPRINT_HEIGHT, float(radius))
    transform = _standing(0.0, 0.0, FOOTPRINT_HEIGHT) @ rotation_x(math.pi / 2)
    return FloorObject(
        f"{group}/footprint/shape", geometry, _material(FOOTPRINT_COLOUR, FOOTPRINT_OPACITY), transform
    )


def footprint_pose(pose: FloatArray) -> FloatArray:
    """The footprint's transform (``<group>/footprint``) at a mount pose ``(x, y, heading)``:
    a translation to the reference point on the floor."""
    out = np.eye(4)
    out[:2, 3] = pose[:2]
    return out


def swept_outline(poses: FloatArray, radius: float) -> FloatArray:
    """The outline of the region a disc of ``radius`` sweeps about the mount poses ``poses``
    (k × 3: x, y, heading): the path offset by ``radius`` to the left forwards, a half circle
    ahead of the last pose, the right offset backwards, a half circle behind the first pose
    (closed; points m × 3, at :data:`OUTLINE_HEIGHT`)."""
    poses = np.asarray(poses, dtype=float)
    heading = poses[:, 2]
    normal = np.column_stack([-np.sin(heading), np.cos(heading)]) * radius
    centre = poses[:, :2]
    half = np.linspace(0.0, math.pi, _CAP_POINTS)
    ahead = heading[-1] + math.pi / 2 - half  # left of the last pose, round the front, to its right
    behind = heading[0] - math.pi / 2 - half  # right of the first pose, round the back, to its left
    ring = np.vstack(
        [
            centre + normal,
            centre[-1] + radius * np.column_stack([np.cos(ahead), np.sin(ahead)]),
            (centre - normal)[::-1],
            centre[0] + radius * np.column_stack([np.cos(behind), np.sin(behind)]),
        ]
    )
    return np.column_stack([ring, np.full(len(ring), OUTLINE_HEIGHT)])


def _standing(x: float, y: float, height: float) -> FloatArray:
    """A translation to ``(x, y)`` with the object's centre at half ``height`` above the floor."""
    out = np.eye(4)
    out[:3, 3] = (float(x), float(y), height / 2.0)
    return out


def _material(colour: int, opacity: float) -> Any:
    import meshcat.geometry as mg

    return mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=True)
