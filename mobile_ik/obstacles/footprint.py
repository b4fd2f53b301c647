"""The platform's footprint among the obstacles, and the clearance of a motion (docs/design.md §1.11).

An obstacle is an instance of a registered kind (:mod:`mobile_ik.obstacles.base`); its section by
the floor (a circle or a rectangle, world x-y, metres) is what the footprint keeps out of.  The
platform occupies a disc of radius ``radius`` around its reference point, the
``(x, y)`` of its mount pose.  The motion is *clear* where, at every instant of ``[0, T]``, the
footprint's distance to every obstacle is ≥ 0:

    clearance(t) = min_k d_k(p(t)) − radius,

with ``d_k`` the signed distance from the point ``p(t)`` to obstacle ``k``'s floor section
(negative inside; an obstacle that does not reach the floor is none of the footprint's).

Solving keeps the motion clear through the penalty integral ``ξ(T) = ∫₀ᵀ Σ_k max(0, ρ − d_k)² dt``
(``ρ = radius + MARGIN``), integrated with the platform and its sensitivity
(:mod:`mobile_ik._kernel`); this module owns the shapes, their checks and the dense check of a
sampled motion that the results report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ProblemError
from ..validate import number
from .base import CIRCLE, KINDS, MAX_COORDINATE, ObstacleKind

__all__ = [
    "FOOTPRINT",
    "MARGIN",
    "MAX_OBSTACLES",
    "Clearance",
    "Obstacle",
    "centres",
    "clearance",
    "default_radius",
    "floor_shapes",
    "footprint_radius",
    "obstacles",
    "packed",
    "signed_distances",
]

FloatArray = NDArray[np.float64]

#: Obstacles a problem may have.
MAX_OBSTACLES = 1000
#: The solver keeps the footprint this much farther (metres) from every obstacle than it must:
#: the penalty vanishes only outside the inflated shapes, so the motion it returns is clear by
#: about this margin, not by a rounding error (and clear at every instant, not only at the
#: integrator's steps).
MARGIN = 0.01

#: An obstacle: an instance of a registered kind (:mod:`mobile_ik.obstacles.base`).
Obstacle = ObstacleKind


def obstacles(values: Sequence[Any] | None, key: str = "obstacles") -> tuple[Obstacle, ...]:
    """The obstacles of :meth:`mobile_ik.Problem.create`: objects of the registered kinds
    (:class:`~mobile_ik.Disc`, :class:`~mobile_ik.Box`, :class:`~mobile_ik.Sphere`, …), or their
    tables (``{"kind": "disc", "center": …, "radius": …}``), checked.

    Raises:
        ProblemError: naming ``obstacles[i].field`` and its value.
    """
    if values is None:
        return ()
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Sequence):
        raise ProblemError(
            "must be a list of obstacles (Disc, Box, … or their tables)", key=key, value=values
        )
    if len(values) > MAX_OBSTACLES:
        raise ProblemError(f"{len(values)} obstacles; at most {MAX_OBSTACLES} are accepted", key=key)
    return tuple(_obstacle(value, f"{key}[{i}]") for i, value in enumerate(values))


def _obstacle(value: Any, key: str) -> Obstacle:
    if isinstance(value, ObstacleKind):
        return value
    if not isinstance(value, Mapping):
        raise ProblemError(
            "must be an obstacle (Disc, Box, …) or a table with a 'kind'", key=key, value=value
        )
    kind = value.get("kind")
    shape = KINDS.get(kind) if isinstance(kind, str) and kind in KINDS else None
    if shape is None:
        raise ProblemError(f"must be one of {', '.join(KINDS)}", key=f"{key}.kind", value=kind)
    fields = (*shape.keys, *shape.optional)
    unknown = sorted(set(value) - {"kind", *fields})
    if unknown:
        raise ProblemError(
            f"unknown key for a {kind} (it takes {', '.join(fields)})", key=f"{key}.{unknown[0]}"
        )
    for name in shape.keys:
        if name not in value:
            raise ProblemError(f"a {kind} needs '{name}'", key=f"{key}.{name}")
    try:
        return shape(**{name: value[name] for name in fields if name in value})
    except ProblemError as exc:
        raise exc.rekeyed(under=key) from None


def footprint_radius(value: Any, key: str = "radius") -> float:
    """A footprint radius: a finite number ≥ 0 (metres)."""
    out = number(value, key, at_most=MAX_COORDINATE)
    if out < 0:
        raise ProblemError("must be ≥ 0", key=key, value=value)
    return out


def floor_shapes(shapes: Sequence[Obstacle]) -> list[tuple[int, tuple[float, float, float, float, float]]]:
    """The obstacles that reach the floor, ``(index, floor section)`` each (:meth:`ObstacleKind.floor`)."""
    return [(j, row) for j, shape in enumerate(shapes) if (row := shape.floor()) is not None]


def signed_distances(shapes: Sequence[Obstacle], points: FloatArray) -> FloatArray:
    """Signed distance from each point (k × 2) to each obstacle's floor section: k × len(shapes),
    negative inside (+inf for an obstacle that does not reach the floor)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.full((points.shape[0], len(shapes)), np.inf)
    for j, (code, a, b, c, d) in floor_shapes(shapes):
        if code == CIRCLE:
            out[:, j] = np.hypot(points[:, 0] - a, points[:, 1] - b) - c
        else:
            lo, hi = np.array([a, b]), np.array([c, d])
            middle, half = (lo + hi) / 2.0, (hi - lo) / 2.0
            q = np.abs(points - middle) - half  # per axis: > 0 outside that slab
            outside = np.hypot(np.maximum(q[:, 0], 0.0), np.maximum(q[:, 1], 0.0))
            out[:, j] = outside + np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0)
    return out


#: The body of a :class:`Clearance` that is the platform's footprint disc.
FOOTPRINT = "footprint"


@dataclass(frozen=True)
class Clearance:
    """The least distance from a body of the robot to any obstacle over a sampled motion.

    Attributes:
        distance: metres; < 0: the body enters the obstacle (by ``-distance``).  The
            footprint's is ``min_t min_k d_k(p(t)) − radius``; an arm link's or the platform
            body's the least over the samples of its distance less the sweep allowance
            (:mod:`mobile_ik.collisions`).
        obstacle: the index of the nearest obstacle (the problem's order), or −1 where the
            nearest is another body of the robot (``other``).
        time: when, seconds.
        point: the footprint's centre then, ``(x, y)``.
        samples: how many instants were checked.
        body: ``"footprint"``, ``"platform"`` (the platform's body) or an arm link's name.
        other: the other body of a self-collision (a link name or ``"platform"``), else None.
    """

    distance: float
    obstacle: int
    time: float
    point: tuple[float, float]
    samples: int
    body: str = FOOTPRINT
    other: str | None = None

    @property
    def clear(self) -> bool:
        """Whether the body keeps out of every obstacle at every sample."""
        return self.distance >= 0.0

    def to_dict(self) -> dict[str, Any]:
        """The result file's ``clearance`` object."""
        out: dict[str, Any] = {
            "distance": self.distance,
            "obstacle": self.obstacle,
            "time": self.time,
            "point": list(self.point),
            "samples": self.samples,
        }
        if self.body != FOOTPRINT:  # the footprint's is the table results always had
            out["body"] = self.body
        if self.other is not None:
            out["other"] = self.other
        return out

    def describe(self, shapes: Sequence[Obstacle]) -> str:
        """One line: which body, how near, to which obstacle, when and where."""
        where = f"at t = {self.time:.4g} s, ({self.point[0]:.4g}, {self.point[1]:.4g})"
        if self.other is not None:
            name = f"the {_body(self.other)}"
        else:
            shape = shapes[self.obstacle] if 0 <= self.obstacle < len(shapes) else None
            name = f"obstacle {self.obstacle}" + (f" ({shape})" if shape is not None else "")
        if self.distance < 0.0:
            return f"the {_body(self.body)} enters {name} by {-self.distance:.3g} m {where}"
        whose = "" if self.body == FOOTPRINT else f" of the {_body(self.body)}"
        return f"clearance {self.distance:.3g} m{whose} from {name} {where}"


def _body(name: str) -> str:
    """A body as a message names it."""
    if name in (FOOTPRINT, "platform"):
        return name if name == FOOTPRINT else "platform's body"
    return f"link '{name}'"


def clearance(
    shapes: Sequence[Obstacle], radius: float, times: FloatArray, centers: FloatArray
) -> Clearance | None:
    """The footprint's :class:`Clearance` at centres ``centers`` (k × 2) at ``times`` (k,); None
    where no obstacle reaches the floor."""
    if not shapes:
        raise ValueError("no obstacles to clear")
    if not floor_shapes(shapes):
        return None
    distances = signed_distances(shapes, centers)
    flat = int(np.argmin(distances))
    k, j = divmod(flat, len(shapes))
    return Clearance(
        distance=float(distances[k, j]) - radius,
        obstacle=j,
        time=float(times[k]),
        point=(float(centers[k, 0]), float(centers[k, 1])),
        samples=int(times.size),
    )


def centres(platform: Any, qs: FloatArray) -> FloatArray:
    """The footprint's centres, the ``(x, y)`` of the mount pose, at platform states ``qs`` (k × n)."""
    return np.array([platform.mount_pose(q)[:2] for q in qs], dtype=float).reshape(-1, 2)


def packed(shapes: Sequence[Obstacle], reach: float) -> FloatArray:
    """The obstacles' floor sections for the compiled penalty (:mod:`mobile_ik._kernel`): one row
    each of those that reach the floor, ``(kind, a, b, c, d, reach)`` — a circle ``(0, x, y, R, 0, ρ)``,
    a rectangle ``(1, x0, y0, x1, y1, ρ)`` — with ``ρ`` the distance inside which the penalty is
    positive."""
    rows = [(*row, reach) for _, row in floor_shapes(shapes)]
    return np.array(rows, dtype=float).reshape(-1, 6)


def default_radius(platform: object) -> float:
    """The footprint radius of a platform that gives none: its ``footprint_radius()`` where the
    plugin declares one, else the radius of the least disc about its reference point that holds
    the outline of its drawing (:func:`mobile_ik.visuals.footprints`) at the zero state."""
    declared = getattr(platform, "footprint_radius", None)
    if callable(declared):
        return footprint_radius(declared(), "footprint_radius")
    from ..visuals import footprints  # SciPy's hull, only where obstacles are solved

    q = np.zeros(platform.n)  # type: ignore[attr-defined]
    x, y, _ = platform.mount_pose(q)  # type: ignore[attr-defined]
    farthest = 0.0
    for _, outline in footprints(platform, q):
        farthest = max(farthest, float(np.max(np.hypot(outline[:, 0] - x, outline[:, 1] - y))))
    return math.ceil(farthest * 1000.0) / 1000.0
