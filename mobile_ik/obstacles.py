"""Obstacles on the floor, the platform's footprint, and the clearance of a motion (docs/design.md §1.11).

An obstacle is a :class:`Disc` or an axis-aligned :class:`Box` in the floor plane (world x-y,
metres).  The platform occupies a disc of radius ``radius`` around its reference point, the
``(x, y)`` of its mount pose.  The motion is *clear* where, at every instant of ``[0, T]``, the
footprint's distance to every obstacle is ≥ 0:

    clearance(t) = min_k d_k(p(t)) − radius,

with ``d_k`` the signed distance from the point ``p(t)`` to obstacle ``k`` (negative inside).

Solving keeps the motion clear through the penalty integral ``ξ(T) = ∫₀ᵀ Σ_k max(0, ρ − d_k)² dt``
(``ρ = radius + MARGIN``), integrated with the platform and its sensitivity
(:mod:`mobile_ik._kernel`); this module owns the shapes, their checks and the dense check of a
sampled motion that the results report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError
from .validate import number, vector

__all__ = [
    "KINDS",
    "MARGIN",
    "MAX_OBSTACLES",
    "Box",
    "Clearance",
    "Disc",
    "Obstacle",
    "centres",
    "clearance",
    "default_radius",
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
#: The largest magnitude of an obstacle coordinate or radius (metres), as for the problem's vectors.
MAX_COORDINATE = 1e6


@dataclass(frozen=True)
class Disc:
    """A disc on the floor.

    Attributes:
        center: ``(x, y)``, world frame, metres.
        radius: > 0, metres.
    """

    center: tuple[float, float]
    radius: float
    kind: ClassVar[str] = "disc"

    def __post_init__(self) -> None:
        c = vector(self.center, "center", 2, " (x, y)", bound=MAX_COORDINATE)
        object.__setattr__(self, "center", (float(c[0]), float(c[1])))
        object.__setattr__(
            self, "radius", number(self.radius, "radius", positive=True, at_most=MAX_COORDINATE)
        )

    def to_dict(self) -> dict[str, Any]:
        """The problem file's ``[[obstacles]]`` table."""
        return {"kind": "disc", "center": list(self.center), "radius": self.radius}

    def __str__(self) -> str:
        return f"disc at ({self.center[0]:.4g}, {self.center[1]:.4g}) of radius {self.radius:.4g}"


@dataclass(frozen=True)
class Box:
    """An axis-aligned box on the floor.

    Attributes:
        min: ``(x, y)`` of its lower corner, world frame, metres.
        max: ``(x, y)`` of its upper corner; each entry > the lower corner's.
    """

    min: tuple[float, float]
    max: tuple[float, float]
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        lo = vector(self.min, "min", 2, " (x, y)", bound=MAX_COORDINATE)
        hi = vector(self.max, "max", 2, " (x, y)", bound=MAX_COORDINATE)
        if not np.all(lo < hi):
            raise ProblemError(f"must exceed min = {lo.tolist()} in x and y", key="max", value=hi.tolist())
        object.__setattr__(self, "min", (float(lo[0]), float(lo[1])))
        object.__setattr__(self, "max", (float(hi[0]), float(hi[1])))

    def to_dict(self) -> dict[str, Any]:
        """The problem file's ``[[obstacles]]`` table."""
        return {"kind": "box", "min": list(self.min), "max": list(self.max)}

    def __str__(self) -> str:
        (x0, y0), (x1, y1) = self.min, self.max
        return f"box [{x0:.4g}, {x1:.4g}] × [{y0:.4g}, {y1:.4g}]"


Obstacle = Disc | Box

#: The shapes by the name of their ``kind``.
KINDS: dict[str, type[Disc] | type[Box]] = {"disc": Disc, "box": Box}


def obstacles(values: Sequence[Any] | None, key: str = "obstacles") -> tuple[Obstacle, ...]:
    """The obstacles of :meth:`mobile_ik.Problem.create`: :class:`Disc` and :class:`Box` objects,
    or their tables (``{"kind": "disc", "center": …, "radius": …}``), checked.

    Raises:
        ProblemError: naming ``obstacles[i].field`` and its value.
    """
    if values is None:
        return ()
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Sequence):
        raise ProblemError("must be a list of obstacles (Disc, Box or their tables)", key=key, value=values)
    if len(values) > MAX_OBSTACLES:
        raise ProblemError(f"{len(values)} obstacles; at most {MAX_OBSTACLES} are accepted", key=key)
    return tuple(_obstacle(value, f"{key}[{i}]") for i, value in enumerate(values))


def _obstacle(value: Any, key: str) -> Obstacle:
    if isinstance(value, (Disc, Box)):
        return value
    if not isinstance(value, Mapping):
        raise ProblemError("must be a Disc, a Box or a table with a 'kind'", key=key, value=value)
    kind = value.get("kind")
    shape = KINDS.get(kind) if isinstance(kind, str) else None
    if shape is None:
        raise ProblemError(f"must be one of {', '.join(KINDS)}", key=f"{key}.kind", value=kind)
    fields = ("center", "radius") if shape is Disc else ("min", "max")
    unknown = sorted(set(value) - {"kind", *fields})
    if unknown:
        raise ProblemError(
            f"unknown key for a {kind} (it takes {', '.join(fields)})", key=f"{key}.{unknown[0]}"
        )
    for name in fields:
        if name not in value:
            raise ProblemError(f"a {kind} needs '{name}'", key=f"{key}.{name}")
    try:
        return shape(*(value[name] for name in fields))  # type: ignore[arg-type]
    except ProblemError as exc:
        raise exc.rekeyed(under=key) from None


def footprint_radius(value: Any, key: str = "radius") -> float:
    """A footprint radius: a finite number ≥ 0 (metres)."""
    out = number(value, key, at_most=MAX_COORDINATE)
    if out < 0:
        raise ProblemError("must be ≥ 0", key=key, value=value)
    return out


def signed_distances(shapes: Sequence[Obstacle], points: FloatArray) -> FloatArray:
    """Signed distance from each point (k × 2) to each obstacle: k × len(shapes), negative inside."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.empty((points.shape[0], len(shapes)))
    for j, shape in enumerate(shapes):
        if isinstance(shape, Disc):
            out[:, j] = (
                np.hypot(points[:, 0] - shape.center[0], points[:, 1] - shape.center[1]) - shape.radius
            )
        else:
            lo, hi = np.asarray(shape.min), np.asarray(shape.max)
            middle, half = (lo + hi) / 2.0, (hi - lo) / 2.0
            q = np.abs(points - middle) - half  # per axis: > 0 outside that slab
            outside = np.hypot(np.maximum(q[:, 0], 0.0), np.maximum(q[:, 1], 0.0))
            out[:, j] = outside + np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0)
    return out


@dataclass(frozen=True)
class Clearance:
    """The least distance from the footprint to any obstacle over a sampled motion.

    Attributes:
        distance: ``min_t min_k d_k(p(t)) − radius`` (metres); < 0: the footprint enters it.
        obstacle: the index of the nearest obstacle (the problem's order).
        time: when, seconds.
        point: the footprint's centre then, ``(x, y)``.
        samples: how many instants were checked.
    """

    distance: float
    obstacle: int
    time: float
    point: tuple[float, float]
    samples: int

    @property
    def clear(self) -> bool:
        """Whether the footprint keeps out of every obstacle at every sample."""
        return self.distance >= 0.0

    def to_dict(self) -> dict[str, Any]:
        """The result file's ``clearance`` object."""
        return {
            "distance": self.distance,
            "obstacle": self.obstacle,
            "time": self.time,
            "point": list(self.point),
            "samples": self.samples,
        }

    def describe(self, shapes: Sequence[Obstacle]) -> str:
        """One line: how near, to which obstacle, when and where."""
        where = f"at t = {self.time:.4g} s, ({self.point[0]:.4g}, {self.point[1]:.4g})"
        shape = shapes[self.obstacle] if 0 <= self.obstacle < len(shapes) else None
        name = f"obstacle {self.obstacle}" + (f" ({shape})" if shape is not None else "")
        if self.distance < 0.0:
            return f"the footprint enters {name} by {-self.distance:.3g} m {where}"
        return f"clearance {self.distance:.3g} m from {name} {where}"


def clearance(shapes: Sequence[Obstacle], radius: float, times: FloatArray, centers: FloatArray) -> Clearance:
    """The :class:`Clearance` of footprint centres ``centers`` (k × 2) at ``times`` (k,)."""
    if not shapes:
        raise ValueError("no obstacles to clear")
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
    """The obstacles for the compiled penalty (:mod:`mobile_ik._kernel`): one row each,
    ``(kind, a, b, c, d, reach)`` — a disc ``(0, x, y, R, 0, ρ)``, a box ``(1, x0, y0, x1, y1, ρ)``
    — with ``ρ`` the distance inside which the penalty is positive."""
    out = np.zeros((len(shapes), 6))
    for j, shape in enumerate(shapes):
        if isinstance(shape, Disc):
            out[j] = (0.0, *shape.center, shape.radius, 0.0, reach)
        else:
            out[j] = (1.0, *shape.min, *shape.max, reach)
    return out


def default_radius(platform: object) -> float:
    """The footprint radius of a platform that gives none: its ``footprint_radius()`` where the
    plugin declares one, else the radius of the least disc about its reference point that holds
    the outline of its drawing (:func:`mobile_ik.visuals.footprints`) at the zero state."""
    declared = getattr(platform, "footprint_radius", None)
    if callable(declared):
        return footprint_radius(declared(), "footprint_radius")
    from .visuals import footprints  # SciPy's hull, only where obstacles are solved

    q = np.zeros(platform.n)  # type: ignore[attr-defined]
    x, y, _ = platform.mount_pose(q)  # type: ignore[attr-defined]
    farthest = 0.0
    for _, outline in footprints(platform, q):
        farthest = max(farthest, float(np.max(np.hypot(outline[:, 0] - x, outline[:, 1] - y))))
    return math.ceil(farthest * 1000.0) / 1000.0
