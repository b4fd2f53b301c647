"""An axis-aligned box: a floor region (two numbers a corner: floor to ceiling, the footprint's
alone) or a box in space (three numbers: the arm and the platform's body keep out of it too)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import ProblemError
from ..validate import vector
from .base import (
    FLOOR_HEIGHT,
    MAX_COORDINATE,
    RECTANGLE,
    Drawing,
    ObstacleKind,
    Outline,
    placed,
    register_obstacle,
)

__all__ = ["Box"]

_CORNER = "must have two numbers (x, y: a floor region) or three (x, y, z: a box in space)"


@register_obstacle("box")
@dataclass(frozen=True)
class Box(ObstacleKind):
    """An axis-aligned box.

    Attributes:
        min: its lower corner, ``(x, y)`` (a floor region) or ``(x, y, z)`` (a box in space),
            world frame, metres.
        max: its upper corner, as many numbers, each > the lower corner's; a box in space
            reaches above the floor (``max z > 0``).
    """

    min: tuple[float, ...]
    max: tuple[float, ...]
    kind: ClassVar[str] = "box"
    keys: ClassVar[tuple[str, ...]] = ("min", "max")

    def __post_init__(self) -> None:
        lo = vector(self.min, "min", bound=MAX_COORDINATE)
        if lo.size not in (2, 3):
            raise ProblemError(_CORNER, key="min", value=lo.tolist())
        hi = vector(self.max, "max", lo.size, " (as many as min)", bound=MAX_COORDINATE)
        size = lo.size
        axes = "x and y" if size == 2 else "x, y and z"
        if not np.all(lo < hi):
            raise ProblemError(f"must exceed min = {lo.tolist()} in {axes}", key="max", value=hi.tolist())
        if size == 3 and hi[2] <= 0.0:
            raise ProblemError("must reach above the floor (z > 0)", key="max", value=hi.tolist())
        object.__setattr__(self, "min", tuple(float(v) for v in lo))
        object.__setattr__(self, "max", tuple(float(v) for v in hi))

    @property
    def spatial(self) -> bool:  # type: ignore[override]
        """Whether it is a box in space (three numbers a corner)."""
        return len(self.min) == 3

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "box", "min": list(self.min), "max": list(self.max)}

    def floor(self) -> tuple[float, float, float, float, float] | None:
        if self.spatial and self.min[2] > 0.0:  # above the floor: the footprint passes under it
            return None
        return (RECTANGLE, self.min[0], self.min[1], self.max[0], self.max[1])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self.spatial:
            return np.array(self.min), np.array(self.max)
        return np.array([*self.min, 0.0]), np.array([*self.max, FLOOR_HEIGHT])

    def drawing(self) -> Drawing:
        lo, hi = self.bounds()
        middle = (lo + hi) / 2.0
        if not self.spatial:
            middle[2] = FLOOR_HEIGHT / 2.0
        return Drawing("box", tuple(float(v) for v in hi - lo), placed(None, middle))

    def outline(self) -> Outline:
        return Outline("rectangle", np.array([self.min[:2], self.max[:2]]))

    def distance(self, points: np.ndarray) -> np.ndarray | None:
        if not self.spatial:
            return None
        lo, hi = self.bounds()
        q = np.abs(np.asarray(points, dtype=float).reshape(-1, 3) - (lo + hi) / 2.0) - (hi - lo) / 2.0
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(np.max(q, axis=1), 0.0)

    def geometry(self) -> tuple[Any, np.ndarray]:
        import coal

        lo, hi = self.bounds()
        return coal.Box(*(float(v) for v in hi - lo)), placed(None, (lo + hi) / 2.0)

    def __str__(self) -> str:
        if self.spatial:
            (x0, y0, z0), (x1, y1, z1) = self.min, self.max
            return f"box [{x0:.4g}, {x1:.4g}] × [{y0:.4g}, {y1:.4g}] × [{z0:.4g}, {z1:.4g}]"
        (x0, y0), (x1, y1) = self.min, self.max
        return f"box [{x0:.4g}, {x1:.4g}] × [{y0:.4g}, {y1:.4g}]"
