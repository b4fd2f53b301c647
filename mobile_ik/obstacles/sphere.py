"""A sphere in space."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import ProblemError
from ..validate import number, vector
from .base import CIRCLE, MAX_COORDINATE, Drawing, ObstacleKind, Outline, placed, register_obstacle

__all__ = ["Sphere"]


@register_obstacle("sphere")
@dataclass(frozen=True)
class Sphere(ObstacleKind):
    """A ball.

    Attributes:
        center: ``(x, y, z)``, world frame, metres.
        radius: > 0, metres; the ball reaches above the floor (``z + radius > 0``).
    """

    center: tuple[float, float, float]
    radius: float
    kind: ClassVar[str] = "sphere"
    keys: ClassVar[tuple[str, ...]] = ("center", "radius")

    def __post_init__(self) -> None:
        c = vector(self.center, "center", 3, " (x, y, z)", bound=MAX_COORDINATE)
        r = number(self.radius, "radius", positive=True, at_most=MAX_COORDINATE)
        if c[2] + r <= 0.0:
            raise ProblemError("must reach above the floor (z + radius > 0)", key="center", value=c.tolist())
        object.__setattr__(self, "center", (float(c[0]), float(c[1]), float(c[2])))
        object.__setattr__(self, "radius", r)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "sphere", "center": list(self.center), "radius": self.radius}

    def floor(self) -> tuple[float, float, float, float, float] | None:
        x, y, z = self.center
        if abs(z) >= self.radius:
            return None
        return (CIRCLE, x, y, math.sqrt(self.radius**2 - z * z), 0.0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.array(self.center)
        return c - self.radius, c + self.radius

    def drawing(self) -> Drawing:
        return Drawing("sphere", (self.radius,), placed(None, self.center))

    def outline(self) -> Outline:
        return Outline("circle", np.array([self.center[:2]]), self.radius)

    def distance(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        return np.linalg.norm(points - np.array(self.center), axis=1) - self.radius

    def geometry(self) -> tuple[Any, np.ndarray]:
        import coal

        return coal.Sphere(self.radius), placed(None, self.center)

    def __str__(self) -> str:
        x, y, z = self.center
        return f"sphere at ({x:.4g}, {y:.4g}, {z:.4g}) of radius {self.radius:.4g}"
