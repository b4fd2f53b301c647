"""Path following: solve at every sample of a task-space path, warm-started, on one invariant level.

:func:`follow` solves the inverse kinematics at each target of a sampled path, each solve
starting from the previous solution, with the invariant level fixed at the first point's,
``c = H(z0)`` (passed to :func:`mobile_ik.solve` as ``level``).  A repeatable algorithm
(``newton``, and ``auto`` where newton succeeds) keeps ``H(z) = c`` at every sample, so a
closed task-space loop maps to a closed loop of configurations: after each lap ``z`` is back
where it started.  The others (``pseudoinverse``, the paper's ``discrete``) drift from ``c``
and the configuration does not come back: the gap grows lap after lap.

Paths are described by :class:`PathSpec` (a problem file's ``[path]`` table, see
:mod:`mobile_ik.files`), or given as a ``k × 3`` array of targets.  A path has at most
:data:`MAX_PATH_SAMPLES` samples (``samples · laps``), so that no input makes a command run
without bound.  The path result file (``mobile_ik.path/1``) is the file layer's:
:meth:`PathResult.to_dict`, :meth:`~PathResult.to_json`, :meth:`~PathResult.save` and
:meth:`~PathResult.load` are thin wrappers of :mod:`mobile_ik.files.path`, found through
:mod:`mobile_ik.persistence` when called (no import of the layer above).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._values import fields_equal
from .errors import ProblemError, printable
from .motion import Motion, path_motions
from .persistence import format_module
from .problem import Problem
from .results import Result
from .settings import SolverSettings, Status, check_total_iterations
from .validate import MAX_VECTOR_LENGTH, flag, number, vector, whole_number

__all__ = ["MAX_PATH_SAMPLES", "PATH_KINDS", "PathProgress", "PathResult", "PathSpec", "follow"]

FloatArray = NDArray[np.float64]

#: Largest number of path samples (``samples · laps`` of a circle, points of a polyline).
MAX_PATH_SAMPLES = 10_000
#: The kinds of :class:`PathSpec`.
PATH_KINDS = ("circle", "points")
#: ``progress(done, total)``: called by :func:`follow` after every sample.
PathProgress = Callable[[int, int], None]


@dataclass(frozen=True)
class PathSpec:
    """A sampled task-space path (a problem file's ``[path]`` table).

    Two kinds:

    * ``"circle"``: centre ``center``, radius ``radius`` (m), in the plane normal to
      ``normal``; ``samples`` points per lap, evenly spaced in angle, going ``laps`` times
      around; the last sample returns to the first point, so there are
      ``samples · laps + 1`` targets.  The first point is ``center + radius · u``, where
      ``u`` is the world x axis projected onto the circle's plane and normalised (the world
      y axis instead when the normal is within about 25° of x, ``|n̂ · e_x| > 0.9``); the
      circle runs counter-clockwise seen from the tip of ``normal``
      (``center + radius (cos θ u + sin θ (n̂ × u))``, θ increasing).
    * ``"points"``: the polyline through ``points`` (at least 2); ``closed`` appends the first
      point again at the end, so the path returns to its start.  It is one lap of
      ``len(points)`` samples.

    Errors name the field (``"radius"``, ``"points[2]"``); the file layer prefixes
    ``path.``.

    Attributes:
        kind: ``"circle"`` or ``"points"``.
        center: the circle's centre (world frame, m); None for points.
        radius: the circle's radius > 0 (m); None for points.
        normal: the circle's plane normal (any length > 0); default ``(0, 0, 1)``.
        samples: samples per lap, at least 3 for a circle (default 100); the number of
            points for points.
        laps: times around the circle, at least 1 (default 1); 1 for points.
        points: the polyline's points (``n × 3``); None for a circle.
        closed: whether the path returns to its first point (always for a circle).
    """

    kind: str
    center: FloatArray | None = None
    radius: float | None = None
    normal: FloatArray | None = None
    samples: int | None = None
    laps: int = 1
    points: FloatArray | None = None
    closed: bool = False

    def __post_init__(self) -> None:
        if self.kind not in PATH_KINDS:
            raise ProblemError(f"unknown kind; kinds: {', '.join(PATH_KINDS)}", key="kind", value=self.kind)
        if self.kind == "circle":
            self._check_circle()
        else:
            self._check_points()

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _check_circle(self) -> None:
        for name in ("points",):
            if getattr(self, name) is not None:
                raise ProblemError("a circle takes no points", key=name)
        if self.center is None:
            raise ProblemError("a circle needs a center", key="center")
        if self.radius is None:
            raise ProblemError("a circle needs a radius", key="radius")
        center = vector(self.center, "center", 3)
        radius = number(self.radius, "radius", positive=True)
        normal = vector((0.0, 0.0, 1.0) if self.normal is None else self.normal, "normal", 3)
        if not np.linalg.norm(normal) > 0.0:
            raise ProblemError("must not be the zero vector", key="normal", value=normal.tolist())
        samples = whole_number(100 if self.samples is None else self.samples, "samples", minimum=3)
        laps = whole_number(self.laps, "laps", minimum=1)
        if samples * laps > MAX_PATH_SAMPLES:
            raise ProblemError(
                f"samples · laps = {samples * laps}; at most {MAX_PATH_SAMPLES} path samples are accepted",
                key="samples",
                value=samples,
            )
        for array in (center, normal):
            array.setflags(write=False)
        self._set("center", center)
        self._set("radius", radius)
        self._set("normal", normal)
        self._set("samples", samples)
        self._set("laps", laps)
        self._set("closed", True)

    def _check_points(self) -> None:
        for name in ("center", "radius", "normal"):
            if getattr(self, name) is not None:
                raise ProblemError("a path of points takes no " + name, key=name)
        if self.laps != 1:
            raise ProblemError("a path of points has one lap", key="laps", value=self.laps)
        raw = self.points
        if raw is None:
            raise ProblemError("a path of points needs points", key="points")
        if isinstance(raw, np.ndarray):
            raw = raw.tolist()
        if isinstance(raw, (str, bytes)) or not isinstance(raw, Sequence):
            raise ProblemError("must be a list of [x, y, z] points", key="points", value=raw)
        limit = min(MAX_PATH_SAMPLES, MAX_VECTOR_LENGTH)
        if len(raw) > limit:
            raise ProblemError(f"has {len(raw)} points; at most {limit} are accepted", key="points")
        if len(raw) < 2:
            raise ProblemError("needs at least 2 points", key="points", value=list(raw))
        points = np.array([vector(p, f"points[{i}]", 3) for i, p in enumerate(raw)], dtype=float)
        flag(self.closed, "closed")
        if self.samples is not None and self.samples != len(points):
            raise ProblemError(
                f"must be the number of points, {len(points)}", key="samples", value=self.samples
            )
        points.setflags(write=False)
        self._set("points", points)
        self._set("samples", len(points))

    @property
    def axes(self) -> tuple[FloatArray, FloatArray]:
        """``(u, v)``: the circle's in-plane unit axes (first point along u, then toward v)."""
        if self.kind != "circle":
            raise ValueError("a path of points has no axes")
        assert self.normal is not None
        n = self.normal / np.linalg.norm(self.normal)
        seed = np.array([1.0, 0.0, 0.0]) if abs(n[0]) <= 0.9 else np.array([0.0, 1.0, 0.0])
        u = seed - (seed @ n) * n
        u /= np.linalg.norm(u)
        return u, np.cross(n, u)

    def targets(self) -> FloatArray:
        """The sampled targets, ``k × 3`` (world frame, m); a closed path ends at its first point."""
        if self.kind == "points":
            assert self.points is not None
            pts = np.array(self.points, dtype=float)
            return np.vstack([pts, pts[:1]]) if self.closed else pts
        assert self.center is not None and self.radius is not None and self.samples is not None
        u, v = self.axes
        j = np.arange(self.samples * self.laps + 1) % self.samples  # lap ends land exactly on the start
        theta = 2.0 * math.pi * j / self.samples
        return self.center + self.radius * (np.outer(np.cos(theta), u) + np.outer(np.sin(theta), v))


@dataclass(frozen=True, eq=False)
class PathResult:
    """The outcome of :func:`follow`: the solution at every sample of a path.

    A value: its arrays are read-only, and two path results are equal when every field is
    (arrays entry by entry, NaN equal to NaN; each sample's :class:`~mobile_ik.Result` too).
    Not hashable.

    Attributes:
        targets: the targets, ``k × 3`` (world frame, m).
        configurations: the solution ``z = (λ, x)`` at each sample, ``k × (s + p)``.
        errors: ``|K(z) − y_d|`` at each sample (the solver's integrator), ``k``.
        drift: ``‖H(z) − c‖∞`` at each sample, with ``c = H(z0)`` of the problem, ``k``.
        statuses: how each sample's solve ended.
        results: each sample's :class:`~mobile_ik.Result` (its problem has that sample's
            target and start); empty for a path result read from a file (they are not saved).
        samples: samples per lap.
        laps: laps (1 unless the path is a circle going around several times).
        closed: whether the path returns to its first point (its last target is the first).
        seconds: wall time of all the solves.
        problem: the problem followed (its ``z0`` starts the first sample).
        settings: the solver settings of every sample.
    """

    targets: FloatArray
    configurations: FloatArray
    errors: FloatArray
    drift: FloatArray
    statuses: tuple[Status, ...]
    results: tuple[Result, ...] = field(repr=False)
    samples: int
    laps: int
    closed: bool
    seconds: float
    problem: Problem = field(repr=False)
    settings: SolverSettings = field(repr=False)

    def __post_init__(self) -> None:
        k = len(self.statuses)
        expected = self.samples * self.laps + 1 if self.closed else self.samples
        if not (self.closed or self.laps == 1) or k != expected:
            raise ValueError(
                f"{k} samples do not fit samples = {self.samples}, laps = {self.laps}, closed = {self.closed}"
            )
        shapes = {"targets": (k, 3), "configurations": (k, self.problem.layout.dim), "errors": (k,)}
        shapes["drift"] = (k,)
        for name, shape in shapes.items():
            array = getattr(self, name)
            if array.shape != shape:
                raise ValueError(f"{name} has shape {array.shape}, expected {shape}")
            array.setflags(write=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PathResult):
            return NotImplemented
        return fields_equal(self, other)

    @property
    def algorithm(self) -> str:
        """The algorithm every sample was solved with."""
        return self.settings.algorithm

    @property
    def status(self) -> Status:
        """``converged`` when every sample converged, else the first failing sample's status."""
        return next((s for s in self.statuses if s is not Status.CONVERGED), Status.CONVERGED)

    @property
    def converged(self) -> bool:
        """Whether every sample converged."""
        return self.status is Status.CONVERGED

    @property
    def max_error(self) -> float:
        """The largest task error over the samples (NaN if any is NaN)."""
        return float(np.max(self.errors))

    @property
    def lap_gaps(self) -> FloatArray:
        """``‖z(after lap l) − z(start)‖∞`` for l = 1 … laps (cumulative from the start); empty
        for an open path.  A repeatable inverse keeps them at solver tolerance; for a
        non-repeatable one they grow lap after lap."""
        if not self.closed:
            return np.zeros(0)
        z = self.configurations
        ends = z[self.samples * np.arange(1, self.laps + 1)]
        return np.asarray(np.max(np.abs(ends - z[0]), axis=1), dtype=float)

    @property
    def gap(self) -> float | None:
        """``‖z(end) − z(start)‖∞`` of a closed path (the end: the sample back at the start
        point after the last lap); None for an open path."""
        return float(self.lap_gaps[-1]) if self.closed else None

    @property
    def level(self) -> FloatArray:
        """The invariant level ``c = H(z0)`` every sample was solved at."""
        if self.problem.map is None:
            raise ProblemError("this path's map was not saved with it (it declared no spec)", key="map")
        return np.asarray(self.problem.map.value(self.problem.z0), dtype=float)

    def motions(self, samples: int = 101, *, check: bool = True) -> list[Motion]:
        """One motion per path sample, in path order (:func:`mobile_ik.motion.path_motions`):
        sample k's platform from ``q0`` under its controls, its arm from the joints it was
        solved from (sample k − 1's, ``x0`` for the first) to its own; each checked against
        its target unless ``check`` is False."""
        return path_motions(self, samples, check=check)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (format ``mobile_ik.path/1``, see :mod:`mobile_ik.files`)."""
        data: dict[str, Any] = format_module("path").path_result_to_dict(self)
        return data

    def to_json(self) -> str:
        """The path result as JSON text; non-finite numbers are written as ``null``."""
        text: str = format_module("path").path_result_json(self)
        return text

    def save(self, path: str | Path) -> None:
        """Write the JSON file whole or not at all (temporary file, then rename)."""
        format_module("path").save_path_result(self, path)

    @classmethod
    def load(cls, path: str | Path) -> PathResult:
        """Read a path result file written by :meth:`save` (every field checked)."""
        result: PathResult = format_module("path").load_path_result(path)
        return result


def _path_targets(path: PathSpec | ArrayLike) -> tuple[FloatArray, int, int, bool]:
    """``(targets, samples, laps, closed)`` of a spec or of a ``k × 3`` array."""
    if isinstance(path, PathSpec):
        assert path.samples is not None
        return path.targets(), path.samples, path.laps, path.closed
    raw = np.asarray(path)
    if raw.ndim != 2 or raw.shape[1] != 3 or not np.issubdtype(raw.dtype, np.number):
        raise ProblemError("must be a k × 3 array of targets", key="targets", value=list(raw.shape))
    if not 1 <= raw.shape[0] <= MAX_PATH_SAMPLES + 1:
        raise ProblemError(f"needs 1 to {MAX_PATH_SAMPLES + 1} targets", key="targets", value=raw.shape[0])
    targets = np.array(raw, dtype=float)
    if not np.isfinite(targets).all():
        raise ProblemError("must be finite numbers", key="targets")
    closed = len(targets) > 1 and bool(np.array_equal(targets[-1], targets[0]))
    return targets, len(targets) - 1 if closed else len(targets), 1, closed


def _solve_sample(
    problem: Problem,
    k: int,
    target: FloatArray,
    previous: Result | None,
    settings: SolverSettings,
    level: FloatArray,
) -> Result:
    """Sample ``k`` solved from the previous sample's solution; where that solution cannot start
    it (it cannot be integrated, or is outside the map's domain), from the previous sample's own
    start (which did), with one warning naming the sample and the value at fault."""
    from .algorithms import solve

    if previous is None:
        return solve(problem.replace(target=target), settings, level=level)
    try:
        current = problem.replace(target=target, x0=previous.x, lambda0=previous.lam)
        return solve(current, settings, level=level)
    except ProblemError as exc:
        warnings.warn(
            f"path sample {k}: the previous sample's solution cannot start it ({exc.key} = "
            f"{printable(repr(exc.value), 160)}: {printable(exc.reason, 200)}); solved from sample "
            f"{k - 1}'s start instead",
            stacklevel=3,
        )
    earlier = previous.problem
    return solve(
        problem.replace(target=target, x0=earlier.x0, lambda0=earlier.lambda0), settings, level=level
    )


def follow(
    problem: Problem,
    targets: PathSpec | ArrayLike,
    settings: SolverSettings | None = None,
    *,
    progress: PathProgress | None = None,
    **overrides: Any,
) -> PathResult:
    """Solve at every sample of a path, each solve warm-started from the previous solution.

    The first sample starts from the problem's own ``z0``; sample k > 0 from the solution at
    sample k − 1 (``problem.replace(x0=…, lambda0=…, target=…)``).  Every sample is solved at
    the invariant level of the first point, ``c = H(z0)`` (``solve(..., level=c)``): the
    repeatable algorithms keep it, the others report their drift from it.  A sample that
    does not converge does not stop the path: the next one starts from its last good iterate.

    Args:
        problem: the problem; its target is replaced by each sample's.
        targets: a :class:`PathSpec`, or a ``k × 3`` array of targets (one lap; closed when
            its last row equals its first).
        settings: solver settings (default :class:`~mobile_ik.SolverSettings`, ``auto``).
        progress: called as ``progress(done, total)`` after every sample.
        **overrides: fields of :class:`~mobile_ik.SolverSettings` to change.

    Returns:
        The :class:`PathResult`.

    A sample that the previous solution cannot start (it cannot be integrated, or is outside
    the map's domain) is solved from the previous sample's own start instead, with one warning
    naming the sample and the value; the path goes on.

    Raises:
        ProblemError: bad targets or settings (their total iterations beyond
            :data:`~mobile_ik.settings.MAX_TOTAL_ITERATIONS` too), a problem without a map, or
            a first sample whose start cannot be integrated.
    """
    from .algorithms import settings_for

    settings = settings_for(problem, settings, **overrides)
    assert problem.map is not None  # settings_for refused a problem without one
    points, samples, laps, closed = _path_targets(targets)
    check_total_iterations(len(points), "path samples", settings, problem.source)
    level = np.asarray(problem.map.value(problem.z0), dtype=float)
    results: list[Result] = []
    start = time.perf_counter()
    for k, target in enumerate(points):
        results.append(_solve_sample(problem, k, target, results[-1] if results else None, settings, level))
        if progress is not None:
            progress(k + 1, len(points))
    seconds = time.perf_counter() - start
    return PathResult(
        targets=points,
        configurations=np.array([r.z for r in results]),
        errors=np.array([r.error for r in results], dtype=float),
        drift=np.array([r.final_drift for r in results], dtype=float),
        statuses=tuple(r.status for r in results),
        results=tuple(results),
        samples=samples,
        laps=laps,
        closed=closed,
        seconds=seconds,
        problem=problem,
        settings=settings,
    )
