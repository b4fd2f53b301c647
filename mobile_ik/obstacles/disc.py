"""A disc on the floor: a region the platform's footprint keeps out of."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..validate import number, vector
from .base import (
    CIRCLE,
    FLOOR_HEIGHT,
    MAX_COORDINATE,
    Drawing,
    ObstacleKind,
    Outline,
    placed,
    register_obstacle,
)

__all__ = ["Disc"]


@register_obstacle("disc")
@dataclass(frozen=True)
class Disc(ObstacleKind):
    """A disc on the floor (the footprint keeps out of it; the arm is free above it).

    Attributes:
        center: ``(x, y)``, world frame, metres.
        radius: > 0, metres.
    """

    center: tuple[float, float]
    radius: float
    kind: ClassVar[str] = "disc"
    keys: ClassVar[tuple[str, ...]] = ("center", "radius")
    spatial: ClassVar[bool] = False

    def __post_init__(self) -> None:
        c = vector(self.center, "center", 2, " (x, y)", bound=MAX_COORDINATE)
        object.__setattr__(self, "center", (float(c[0]), float(c[1])))
        object.__setattr__(
            self, "radius", number(self.radius, "radius", positive=True, at_most=MAX_COORDINATE)
        )

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "disc", "center": list(self.center), "radius": self.radius}

    def floor(self) -> tuple[float, float, float, float, float]:
        return (CIRCLE, *self.center, self.radius, 0.0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        (x, y), r = self.center, self.radius
        return np.array([x - r, y - r, 0.0]), np.array([x + r, y + r, FLOOR_HEIGHT])

    def drawing(self) -> Drawing:
        return Drawing(
            "cylinder", (self.radius, FLOOR_HEIGHT), placed(None, (*self.center, FLOOR_HEIGHT / 2.0))
        )

    def outline(self) -> Outline:
        return Outline("circle", np.array([self.center]), self.radius)

    def __str__(self) -> str:
        return f"disc at ({self.center[0]:.4g}, {self.center[1]:.4g}) of radius {self.radius:.4g}"
