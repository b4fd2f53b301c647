"""A vertical cylinder standing on the floor."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..validate import number, vector
from .base import CIRCLE, MAX_COORDINATE, Drawing, ObstacleKind, Outline, placed, register_obstacle

__all__ = ["Cylinder"]


@register_obstacle("cylinder")
@dataclass(frozen=True)
class Cylinder(ObstacleKind):
    """A vertical cylinder from the floor up to ``height``.

    Attributes:
        center: ``(x, y)`` of its axis, world frame, metres.
        radius: > 0, metres.
        height: > 0, metres.
    """

    center: tuple[float, float]
    radius: float
    height: float
    kind: ClassVar[str] = "cylinder"
    keys: ClassVar[tuple[str, ...]] = ("center", "radius", "height")

    def __post_init__(self) -> None:
        c = vector(self.center, "center", 2, " (x, y)", bound=MAX_COORDINATE)
        object.__setattr__(self, "center", (float(c[0]), float(c[1])))
        for name in ("radius", "height"):
            value = number(getattr(self, name), name, positive=True, at_most=MAX_COORDINATE)
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "cylinder", "center": list(self.center), "radius": self.radius, "height": self.height}

    def floor(self) -> tuple[float, float, float, float, float]:
        return (CIRCLE, *self.center, self.radius, 0.0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        (x, y), r = self.center, self.radius
        return np.array([x - r, y - r, 0.0]), np.array([x + r, y + r, self.height])

    def drawing(self) -> Drawing:
        return Drawing(
            "cylinder", (self.radius, self.height), placed(None, (*self.center, self.height / 2.0))
        )

    def outline(self) -> Outline:
        return Outline("circle", np.array([self.center]), self.radius)

    def distance(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        radial = np.hypot(points[:, 0] - self.center[0], points[:, 1] - self.center[1]) - self.radius
        axial = np.abs(points[:, 2] - self.height / 2.0) - self.height / 2.0
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        return outside + np.minimum(np.maximum(radial, axial), 0.0)

    def geometry(self) -> tuple[Any, np.ndarray]:
        import coal

        return coal.Cylinder(self.radius, self.height), placed(None, (*self.center, self.height / 2.0))

    def __str__(self) -> str:
        x, y = self.center
        return f"cylinder at ({x:.4g}, {y:.4g}) of radius {self.radius:.4g}, height {self.height:.4g}"
