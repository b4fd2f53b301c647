"""Reachability maps: where, from one start, the inverse reaches a target and how repeatably.

:func:`reachability` solves one problem for every point of a planar grid of targets at one
height (:class:`ReachGrid`, the text ``"x0:x1:nx, y0:y1:ny, z"``), all from the problem's
start ``z0``, with :func:`mobile_ik.solve_many` (serially, on local worker processes or on a
Dask cluster), and returns a :class:`ReachabilityMap`: per grid point whether the solve
converged, its iterations, its final drift ``‖H(z) − H(z0)‖∞`` (repeatable: ≤ 1e-9) and its
status.  :func:`mobile_ik.plots.reach_figure` draws it as heat maps with the platform at its
start; ``mobile-ik reach`` does both from a problem file.

A grid has at most :data:`MAX_GRID_POINTS` points, so that no input makes a command run
without bound.  The map's JSON (``mobile_ik.reach/1``) is the file layer's
(:mod:`mobile_ik.files.reach_json`): :meth:`ReachabilityMap.to_dict` is a thin wrapper of it, which finds the
format through :mod:`mobile_ik.persistence`, with no import of the layer above.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError
from .persistence import format_module
from .problem import Problem
from .settings import SolverSettings, check_total_iterations
from .validate import is_finite_number, is_whole_number

if TYPE_CHECKING:
    from .batch import BatchProgress

__all__ = ["MAX_GRID_POINTS", "ReachGrid", "ReachabilityMap", "reachability"]

FloatArray = NDArray[np.float64]

#: Largest number of grid points (``nx · ny``).
MAX_GRID_POINTS = 100_000
#: The form of a grid's text.
GRID_FORM = "x0:x1:nx, y0:y1:ny, z"


@dataclass(frozen=True)
class ReachGrid:
    """Targets on a planar grid at height ``z``: ``nx`` points over ``[x0, x1]`` by ``ny`` over ``[y0, y1]``.

    The points are ``xs = linspace(x0, x1, nx)`` and ``ys = linspace(y0, y1, ny)`` (world
    frame, metres; a single point along an axis is at its lower end), with ``x0 < x1`` and
    ``y0 < y1``.

    Raises:
        ProblemError: key ``grid``, value the grid (its text), and what is wrong: a bound
            that is not a finite number, a count that is not a whole number ≥ 1, a lower bound
            not below the upper one, more than :data:`MAX_GRID_POINTS` points.
    """

    x0: float
    x1: float
    nx: int
    y0: float
    y1: float
    ny: int
    z: float

    def __post_init__(self) -> None:
        shown = self.text
        for name in ("x0", "x1", "y0", "y1", "z"):
            value = getattr(self, name)
            if not is_finite_number(value):
                raise ProblemError(f"{name} must be a finite number", key="grid", value=shown)
            object.__setattr__(self, name, float(value))
        for name in ("nx", "ny"):
            count = getattr(self, name)
            if not is_whole_number(count) or count < 1:
                raise ProblemError(f"{name} must be a whole number ≥ 1", key="grid", value=shown)
            object.__setattr__(self, name, int(count))
        for axis in ("x", "y"):
            if not getattr(self, f"{axis}0") < getattr(self, f"{axis}1"):
                raise ProblemError(f"{axis}0 must be less than {axis}1", key="grid", value=shown)
        if self.nx * self.ny > MAX_GRID_POINTS:
            raise ProblemError(
                f"{self.nx} × {self.ny} = {self.nx * self.ny} points; at most {MAX_GRID_POINTS} are accepted",
                key="grid",
                value=shown,
            )

    @classmethod
    def parse(cls, text: str) -> ReachGrid:
        """The grid of the text ``"x0:x1:nx, y0:y1:ny, z"`` (spaces optional), e.g. ``"-1:1:21, -1:1:21, 1"``.

        Raises:
            ProblemError: key ``grid``, value ``text``: not of that form, or a bad grid.
        """
        if not isinstance(text, str):
            raise ProblemError(f"must be text of the form '{GRID_FORM}'", key="grid", value=text)
        parts = [part.strip() for part in text.split(",")]
        if len(parts) != 3:
            raise ProblemError(
                f"must be of the form '{GRID_FORM}' (three parts separated by commas)", key="grid", value=text
            )
        ranges = [part.split(":") for part in parts[:2]]
        for axis, pieces in zip("xy", ranges):
            if len(pieces) != 3:
                raise ProblemError(
                    f"the {axis} range must be {axis}0:{axis}1:n{axis} (two numbers and a count)",
                    key="grid",
                    value=text,
                )
        (x0, x1, nx), (y0, y1, ny) = ranges
        names = ("x0", "x1", "nx", "y0", "y1", "ny", "z")
        values: list[Any] = []
        for name, piece in zip(names, (x0, x1, nx, y0, y1, ny, parts[2])):
            piece = piece.strip()
            try:
                values.append(int(piece) if name in ("nx", "ny") else float(piece))
            except ValueError:
                kind = "a whole number ≥ 1" if name in ("nx", "ny") else "a number"
                raise ProblemError(f"{name} is '{piece}', not {kind}", key="grid", value=text) from None
        try:
            return cls(*values)
        except ProblemError as exc:  # named by the text as given
            raise ProblemError(exc.reason, key="grid", value=text) from None

    @property
    def text(self) -> str:
        """The grid as ``"x0:x1:nx, y0:y1:ny, z"`` (what :meth:`parse` reads back)."""
        return f"{self.x0!r}:{self.x1!r}:{self.nx!r}, {self.y0!r}:{self.y1!r}:{self.ny!r}, {self.z!r}"

    @property
    def xs(self) -> FloatArray:
        """The grid's x coordinates, ``nx`` (m)."""
        return np.linspace(self.x0, self.x1, self.nx)

    @property
    def ys(self) -> FloatArray:
        """The grid's y coordinates, ``ny`` (m)."""
        return np.linspace(self.y0, self.y1, self.ny)

    def targets(self) -> FloatArray:
        """Every grid point as a target, ``(ny · nx) × 3``, row by row: point ``(i, j)`` (``y``
        index i, ``x`` index j) is row ``i · nx + j``."""
        gx, gy = np.meshgrid(self.xs, self.ys)
        return np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, self.z)])


@dataclass(frozen=True, eq=False)
class ReachabilityMap:
    """How the solves of a :class:`ReachGrid` ended, each an ``ny × nx`` array (``y`` index first).

    Attributes:
        grid: the grid of targets.
        success: the solve converged (bool).
        repeatable: it converged on the initial invariant manifold, ``final_drift ≤ 1e-9`` (bool).
        iterations: iterations done (int).
        error: ``|K(z) − y_d|`` at the returned iterate, m.
        final_drift: ``‖H(z) − H(z0)‖∞`` at the returned iterate.
        status: each solve's status, as text (``"converged"``, ``"stalled"``, …).
        seconds: wall time of all the solves.
        problem: the problem solved (its start ``q0``, ``x0``, ``λ0``; its target is not used).
        settings: the solver settings of every solve.
    """

    grid: ReachGrid
    success: NDArray[np.bool_]
    repeatable: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    error: FloatArray
    final_drift: FloatArray
    status: NDArray[np.str_]
    seconds: float
    problem: Problem = field(repr=False)
    settings: SolverSettings = field(repr=False)

    def __post_init__(self) -> None:
        shape = (self.grid.ny, self.grid.nx)
        for name in ("success", "repeatable", "iterations", "error", "final_drift", "status"):
            value = getattr(self, name)
            if value.shape != shape:
                raise ValueError(f"{name} has shape {value.shape}; the grid needs {shape}")
            value.setflags(write=False)

    @property
    def xs(self) -> FloatArray:
        """The grid's x coordinates, ``nx`` (m)."""
        return self.grid.xs

    @property
    def ys(self) -> FloatArray:
        """The grid's y coordinates, ``ny`` (m)."""
        return self.grid.ys

    @property
    def z(self) -> float:
        """The height of every target (m)."""
        return self.grid.z

    @property
    def algorithm(self) -> str:
        """The algorithm of every solve."""
        return self.settings.algorithm

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (format ``mobile_ik.reach/1``): the grid, the start, the counts and
        the ``ny × nx`` arrays as nested lists (rows: ``y``); non-finite numbers as None.  A thin
        wrapper of :func:`mobile_ik.files.reach_json.reach_to_dict`, the format's owner."""
        data: dict[str, Any] = format_module("reach").reach_to_dict(self)
        return data


def reachability(
    problem: Problem,
    grid: ReachGrid | str,
    settings: SolverSettings | None = None,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    progress: BatchProgress | None = None,
    continuation: bool | None = None,
) -> ReachabilityMap:
    """Solve ``problem`` from its start for every target of ``grid``.

    The grid's points are the targets of :func:`mobile_ik.solve_many` from the problem's start
    (its own target is not used), by default by continuation on the start's level where it
    applies (:mod:`mobile_ik.batch`: each point from a solved neighbour's solution, the full
    solve where that fails); with ``continuation=False`` each point's result is that of
    ``mi.solve(problem.replace(target=point), settings)``, bit for bit.

    Args:
        problem: the problem (platform, arm, start, map).
        grid: a :class:`ReachGrid` or its text ``"x0:x1:nx, y0:y1:ny, z"``.
        settings: solver settings for every solve (default :class:`~mobile_ik.SolverSettings`).
        workers: local worker processes; None: all cores; 1: serial, in this process.
        scheduler: a Dask scheduler address or ``dask.distributed.Client`` (see
            :func:`mobile_ik.solve_many`).
        progress: called as ``progress(done, total)`` as the solves finish.
        continuation: as :func:`mobile_ik.solve_many`'s.

    Returns:
        The :class:`ReachabilityMap`.

    Raises:
        ProblemError: a bad grid (key ``grid``), or what :func:`mobile_ik.solve_many` raises.
    """
    from .batch import solve_many

    if not isinstance(grid, ReachGrid):
        grid = ReachGrid.parse(grid)
    settings = settings or SolverSettings()
    check_total_iterations(grid.nx * grid.ny, "grid points", settings, problem.source)
    began = time.perf_counter()
    results = solve_many(
        problem,
        grid.targets(),
        settings=settings,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        continuation=continuation,
    )
    seconds = time.perf_counter() - began
    shape = (grid.ny, grid.nx)
    return ReachabilityMap(
        grid=grid,
        success=np.array([r.converged for r in results], dtype=bool).reshape(shape),
        repeatable=np.array([r.converged and r.repeatable for r in results], dtype=bool).reshape(shape),
        iterations=np.array([r.iterations for r in results], dtype=np.int64).reshape(shape),
        error=np.array([r.error for r in results], dtype=float).reshape(shape),
        final_drift=np.array([r.final_drift for r in results], dtype=float).reshape(shape),
        status=np.array([r.status.value for r in results], dtype=str).reshape(shape),
        seconds=seconds,
        problem=problem,
        settings=settings,
    )
