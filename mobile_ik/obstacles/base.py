"""What an obstacle kind declares, and the registry of kinds (docs/design.md §1.11, §3).

One module declares one kind: a frozen dataclass subclassing :class:`ObstacleKind`, registered
by :func:`register_obstacle` (or the entry-point group ``mobile_ik.obstacles``).  It states

* its keys (:attr:`ObstacleKind.keys`, :attr:`ObstacleKind.optional`): the ``[[obstacles]]``
  table's, checked by :func:`mobile_ik.obstacles.obstacles`, written by ``to_dict``;
* its section by the floor (:meth:`ObstacleKind.floor`): a circle or a rectangle, the row the
  compiled penalty reads (the platform's footprint keeps out of it), or None;
* whether it stands in space (:attr:`ObstacleKind.spatial`): then the arm's links and the
  platform's body keep out of it too (:mod:`mobile_ik.collisions`), through its closed-form
  signed distance (:meth:`ObstacleKind.distance`, where one exists) and its coal geometry
  (:meth:`ObstacleKind.geometry`);
* its drawing (:meth:`ObstacleKind.drawing`, :meth:`ObstacleKind.outline`): primitives the
  viewer and the plots know (box, cylinder, sphere, mesh; circle, rectangle, polygon).

Nothing else changes when a kind is added: the kernel knows the two floor primitives, the
viewer and the plots the drawing primitives, the collision module coal's geometries.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..registry import Registry

__all__ = [
    "CIRCLE",
    "FLOOR_HEIGHT",
    "KINDS",
    "MAX_COORDINATE",
    "RECTANGLE",
    "Drawing",
    "ObstacleKind",
    "Outline",
    "register_obstacle",
]

FloatArray = NDArray[np.float64]

#: The largest magnitude of an obstacle coordinate or radius (metres), as for the problem's vectors.
MAX_COORDINATE = 1e6
#: The compiled penalty's floor primitives (the first entry of a packed row): a circle
#: ``(x, y, R, 0)`` and a rectangle ``(x0, y0, x1, y1)``.
CIRCLE = 0.0
RECTANGLE = 1.0
#: Height at which a floor region is drawn, metres (only its x-y counts).
FLOOR_HEIGHT = 0.15


@dataclass(frozen=True)
class Drawing:
    """An obstacle as the viewer draws it.

    Attributes:
        shape: ``"box"`` (size: lengths along x, y, z), ``"cylinder"`` (radius, height; its axis
            the local z), ``"sphere"`` (radius) or ``"mesh"`` (size: the scale; ``file``).
        size: the shape's dimensions, metres.
        transform: 4 × 4 world pose of the shape's centre (a mesh's own origin).
        file: a mesh's file, else None.
    """

    shape: str
    size: tuple[float, ...]
    transform: FloatArray
    file: str | None = None


@dataclass(frozen=True)
class Outline:
    """An obstacle seen from above, as the plots draw it.

    Attributes:
        shape: ``"circle"`` (points: its centre; radius), ``"rectangle"`` (points: lower and
            upper corners) or ``"polygon"`` (points: its vertices).
        points: k × 2, world x-y, metres.
        radius: a circle's radius.
    """

    shape: str
    points: FloatArray
    radius: float = 0.0


class ObstacleKind(ABC):
    """The base of every obstacle kind (see the module's text)."""

    #: the table's ``kind``
    kind: ClassVar[str]
    #: the keys a table must give, in the constructor's order
    keys: ClassVar[tuple[str, ...]]
    #: keys a table may give (constructor keywords with defaults)
    optional: ClassVar[tuple[str, ...]] = ()
    #: whether the arm's links and the platform's body keep out of it (not the footprint alone)
    spatial: ClassVar[bool] = True

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The problem file's ``[[obstacles]]`` table."""

    @abstractmethod
    def floor(self) -> tuple[float, float, float, float, float] | None:
        """Its section by the floor, the footprint's obstacle: ``(CIRCLE, x, y, R, 0)`` or
        ``(RECTANGLE, x0, y0, x1, y1)``; None where it does not reach the floor."""

    @abstractmethod
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """The lower and upper corners of a box holding it (3 each, metres)."""

    @abstractmethod
    def drawing(self) -> Drawing:
        """Its drawing in the viewer."""

    @abstractmethod
    def outline(self) -> Outline:
        """Its drawing from above."""

    def distance(self, points: FloatArray) -> FloatArray | None:
        """The signed distance (k,) from points (k × 3) to the solid, negative inside, where a
        closed form exists (None: coal's alone)."""
        return None

    def geometry(self) -> tuple[Any, FloatArray]:
        """Its coal collision geometry and 4 × 4 world placement (spatial kinds)."""
        raise NotImplementedError(f"a {self.kind} is a floor region: no geometry in space")


def _adopt(name: str, obj: type[ObstacleKind]) -> type[ObstacleKind]:
    if not (isinstance(obj, type) and issubclass(obj, ObstacleKind)):
        raise TypeError(f"entry point '{name}' is not an ObstacleKind subclass")
    return obj


#: The obstacle kinds by the name of their ``kind``.
KINDS: Registry[type[ObstacleKind]] = Registry("obstacle kind", "mobile_ik.obstacles", adopt=_adopt)


def register_obstacle(
    name: str, *, replace: bool = False
) -> Callable[[type[ObstacleKind]], type[ObstacleKind]]:
    """Class decorator registering an obstacle kind under ``name`` (its ``kind``)."""

    def decorate(cls: type[ObstacleKind]) -> type[ObstacleKind]:
        KINDS.add(name, cls, replace=replace)
        return cls

    return decorate


def placed(rotation: FloatArray | None, position: Any) -> FloatArray:
    """A 4 × 4 transform of a rotation (None: the identity) and a position."""
    out = np.eye(4)
    if rotation is not None:
        out[:3, :3] = rotation
    out[:3, 3] = np.asarray(position, dtype=float)
    return out
