"""Obstacles: the registry of kinds, the shipped kinds, the footprint's clearance (docs/design.md §1.11).

A kind is one module (:mod:`mobile_ik.obstacles.base` says what it declares): :class:`Disc` and the
two-number :class:`Box` are floor regions the platform's footprint keeps out of; a :class:`Box`
with three numbers a corner, a :class:`Sphere`, a :class:`Cylinder` and a :class:`Mesh` stand in
space, and the arm's links and the platform's body keep out of them too (:mod:`mobile_ik.collisions`).
"""

from .base import (
    CIRCLE,
    FLOOR_HEIGHT,
    KINDS,
    MAX_COORDINATE,
    RECTANGLE,
    Drawing,
    ObstacleKind,
    Outline,
    register_obstacle,
)
from .box import Box
from .cylinder import Cylinder
from .disc import Disc
from .footprint import (
    FOOTPRINT,
    MARGIN,
    MAX_OBSTACLES,
    Clearance,
    Obstacle,
    centres,
    clearance,
    default_radius,
    floor_shapes,
    footprint_radius,
    obstacles,
    packed,
    signed_distances,
)
from .mesh import MAX_MESH_BYTES, Mesh
from .sphere import Sphere

__all__ = [
    "CIRCLE",
    "FLOOR_HEIGHT",
    "FOOTPRINT",
    "KINDS",
    "MARGIN",
    "MAX_COORDINATE",
    "MAX_MESH_BYTES",
    "MAX_OBSTACLES",
    "RECTANGLE",
    "Box",
    "Clearance",
    "Cylinder",
    "Disc",
    "Drawing",
    "Mesh",
    "Obstacle",
    "ObstacleKind",
    "Outline",
    "Sphere",
    "centres",
    "clearance",
    "default_radius",
    "floor_shapes",
    "footprint_radius",
    "obstacles",
    "packed",
    "register_obstacle",
    "signed_distances",
]
