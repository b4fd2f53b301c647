"""Results of a solve: the typed value (:class:`Result`, :class:`Search`) and its independent
re-checks (:func:`verify`, :func:`trajectory`).

The result file (JSON, ``mobile_ik.result/2``) is the file layer's (:mod:`mobile_ik.files`):
:meth:`Result.to_dict`, :meth:`~Result.to_json`, :meth:`~Result.save`,
:meth:`~Result.from_dict` and :meth:`~Result.load` are thin wrappers of it, which find it through
:mod:`mobile_ik.persistence` when called: this module imports no layer above its own, and
importing it imports no format. :class:`~mobile_ik.settings.Status` is re-exported from
:mod:`mobile_ik.settings`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._values import fields_equal
from .collisions import joints_along
from .errors import ResultFileError
from .kinematics import VERIFY_TOLERANCE, IntegrationError, simulate, simulate_stacked, simulate_states
from .limits import Violation, sampled_extremes, violations
from .motion import Motion, motion
from .obstacles import MARGIN, Clearance
from .persistence import format_module
from .settings import REPEATABLE_DRIFT, SolverSettings, Status
from .validate import is_finite_number

if TYPE_CHECKING:
    from .problem import Problem

__all__ = [
    "VERIFY_TOLERANCE",
    "Result",
    "Search",
    "Status",
    "trajectory",
    "verification_agrees",
    "verify",
    "verify_many",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Search:
    """What a search of the start's invariant level did (``auto`` and ``level-search``;
    :mod:`mobile_ik.algorithms.level_search`).

    Attributes:
        starts: starts tried.
        solutions: distinct solutions on the level found.
        budget: the starts it could try (``[solver] search_starts``).
        distance: the returned solution's distance from ``z0`` (the search's metric), or None
            where none was found.
        reason: one line: what was found and why the search ended, or
            ``"no solution on the start's level found in N starts"``.
    """

    starts: int
    solutions: int
    budget: int
    distance: float | None
    reason: str


#: The array fields of a :class:`Result`, read-only once it is built.
_RESULT_ARRAYS = ("error_history", "lam", "x", "q_final", "drift_history", "iterates", "iterate_index")


@dataclass(frozen=True, eq=False)
class Result:
    """The outcome of :func:`mobile_ik.solve`; the fields of the last good iterate.

    A value: its arrays are read-only, and two results are equal when every field is (arrays
    entry by entry, NaN equal to NaN; ``seconds`` too, so two solves of one problem are equal
    only where they took the same time, a result and the file it was saved to and read back
    where the file keeps every field).  Not hashable.

    Attributes:
        status: how the solve ended.
        iterations: iterations done (accepted steps of the continuous algorithm).
        error: ``|e|`` at the returned iterate, by the solver's integrator: ``|K(z) − y_d|``
            for a position task, ``|log6(T_d⁻¹ T)|`` for a pose task (the tolerance applies to it).
        error_history: the error at every iterate, the initial one first.
        lam: control coefficients λ.
        x: joint positions.
        q_final: platform state ``q(T)``.
        manifold_drift: max over iterates of ``‖H(z) − H(z0)‖∞``.
        drift_history: ``‖H(z) − H(z0)‖∞`` at every iterate.
        iterates: the iterates ``z = (λ, x)``, shape (kept, s + p): every one, the initial
            first, unless the solve ran longer than
            :data:`mobile_ik.algorithms.KEPT_ITERATES` iterations (see ``iterate_index``).
        message: one line on how it ended.
        events: notable events on the way (a discrete step jumping over a pole of the map).
        seconds: wall time of the solve.
        problem: the problem that was solved.
        settings: the solver settings it was solved with.
        verified_error: the error re-checked by :func:`verify`, when it ran.
        iterate_index: the iteration number of each row of ``iterates`` when a long solve
            kept only some of them (None: every iterate is kept, row k is iteration k).
        position_error: ``|p − p_d|`` of the tool at the returned iterate, metres.
        orientation_error: the angle between the tool's and the target's orientation,
            radians (None for a position task).
        verified_position_error: ``position_error`` re-checked by :func:`verify`.
        verified_orientation_error: ``orientation_error`` re-checked by :func:`verify`.
        limits: joints outside their limits at the solution and platform states outside
            their bounds along ``q(t)`` (:class:`mobile_ik.limits.Violation`; empty when none,
            and with ``limits_mode = "ignore"``).  :func:`verify` re-checks the states densely.
        limits_mode: how the solve treated the joint limits (:data:`mobile_ik.limits.MODES`).
        search: what the search of the start's invariant level did, where one ran (``auto``
            when Newton from ``z0`` stalled, and ``level-search``); None otherwise.
        clearance: where the problem has obstacles, the footprint's least distance to them over
            the motion, where and when (:class:`mobile_ik.obstacles.Clearance`, sampled densely
            by the solver's integrator); None without obstacles.
        verified_clearance: ``clearance`` re-checked by :func:`verify` (the independent
            integration, densely sampled).
    """

    status: Status
    iterations: int
    error: float
    error_history: FloatArray
    lam: FloatArray
    x: FloatArray
    q_final: FloatArray
    manifold_drift: float
    drift_history: FloatArray
    iterates: FloatArray
    message: str
    events: tuple[str, ...]
    seconds: float
    problem: Problem = field(repr=False)
    settings: SolverSettings = field(repr=False)
    verified_error: float | None = None
    iterate_index: NDArray[np.int64] | None = field(default=None, repr=False)
    position_error: float = float("nan")
    orientation_error: float | None = None
    verified_position_error: float | None = None
    verified_orientation_error: float | None = None
    limits: tuple[Violation, ...] = ()
    limits_mode: str = "check"
    search: Search | None = None
    clearance: Clearance | None = None
    verified_clearance: Clearance | None = None

    def __post_init__(self) -> None:
        for name in _RESULT_ARRAYS:
            array = getattr(self, name)
            if array is not None:
                array.setflags(write=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Result):
            return NotImplemented
        return fields_equal(self, other)

    @property
    def converged(self) -> bool:
        """Whether the tolerance was reached."""
        return self.status is Status.CONVERGED

    @property
    def z(self) -> FloatArray:
        """The returned endogenous configuration ``(λ, x)``."""
        return np.concatenate([self.lam, self.x])

    @property
    def final_drift(self) -> float:
        """``‖H(z) − H(z0)‖∞`` at the returned iterate."""
        return float(self.drift_history[-1])

    @property
    def repeatable(self) -> bool:
        """Whether the returned iterate lies on the initial invariant manifold (drift ≤ 1e-9)."""
        return bool(self.final_drift <= REPEATABLE_DRIFT)

    @property
    def iterate_numbers(self) -> NDArray[np.int64]:
        """The iteration number of each row of :attr:`iterates`."""
        if self.iterate_index is None:
            return np.arange(self.iterates.shape[0], dtype=np.int64)
        return self.iterate_index

    def motion(
        self,
        samples: int = 101,
        *,
        check: bool = True,
        duration: float | None = None,
        time_law: str = "linear",
        fit_limits: bool = False,
    ) -> Motion:
        """The motion to execute: ``t``, ``q(t)``, ``u(t)``, ``x(t)``, their rates, the wheel
        commands and the tool pose at ``samples`` evenly spaced times on ``[0, D]``
        (:func:`mobile_ik.motion.motion`).  ``duration`` D in seconds (default: the horizon T),
        ``time_law`` ``"linear"`` or ``"rest"`` (at rest at both ends), ``fit_limits``: the least D
        that keeps every limit.  With ``check``, a result whose re-integrated task error
        exceeds 1e-9 is refused (:class:`~mobile_ik.motion.NotVerifiedError`)."""
        return motion(self, samples, check=check, duration=duration, time_law=time_law, fit_limits=fit_limits)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (format ``mobile_ik.result/2``, see :mod:`mobile_ik.files.result_json`)."""
        data: dict[str, Any] = format_module("result").result_to_dict(self)
        return data

    def to_json(self) -> str:
        """The result as JSON text; non-finite numbers are written as ``null``."""
        text: str = format_module("result").result_json(self)
        return text

    def save(self, path: str | Path) -> None:
        """Write the JSON file whole or not at all (temporary file, then rename)."""
        format_module("result").save_result(self, path)

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "") -> Result:
        """Rebuild a result from :meth:`to_dict` output (every field checked)."""
        result: Result = format_module("result").result_from_dict(data, source=source)
        return result

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result file written by :meth:`save`."""
        result: Result = format_module("result").load_result(path)
        return result


def trajectory(
    result: Result, times: FloatArray | int = 101, *, tolerance: float = VERIFY_TOLERANCE
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Platform and tool trajectories of a result: :func:`mobile_ik.simulate` at its ``z``.

    Returns:
        ``(t, q(t), y(t))`` with shapes (k,), (k, n), (k, 3).
    """
    return simulate(result.problem, result.z, times, tolerance=tolerance)


#: Times at which :func:`verify` re-checks the platform's state bounds along ``q(t)``.
VERIFY_STATE_SAMPLES = 1001
#: Times at which :func:`verify` re-checks the footprint's clearance of the obstacles (others
#: than the solver's :data:`mobile_ik.algorithms.CLEARANCE_SAMPLES`, and by another integrator).
VERIFY_CLEARANCE_SAMPLES = 2001


def verified_errors(
    result: Result, *, tolerance: float = VERIFY_TOLERANCE
) -> tuple[float, float, float | None, tuple[Violation, ...]]:
    """The task error, position error, orientation error and the limit violations,
    re-integrated independently (SciPy DOP853) and the tool placed by Pinocchio."""
    return _recheck(result, accuracy=tolerance)[:4]


def _recheck(
    result: Result, *, accuracy: float
) -> tuple[float, float, float | None, tuple[Violation, ...], Clearance | None]:
    """:func:`verified_errors` and, where the problem has obstacles, the clearance of the motion
    at :data:`VERIFY_CLEARANCE_SAMPLES` instants, from one independent integration sampled at
    both grids' times (the integrator's steps do not depend on the samples) at ``rtol = atol =
    accuracy`` (the public functions' ``tolerance``; a solve's ``tolerance`` is its task error's)."""
    grid = _grid(result.problem)
    _, states = simulate_states(result.problem, result.z, grid, tolerance=accuracy)
    return _checks(result, grid, states)


def _checked(problem: Problem) -> bool:
    """Whether :func:`verify` re-checks the clearance of ``problem``'s motion."""
    return bool(problem.obstacles) or problem.collides


def _grid(problem: Problem) -> FloatArray:
    """The times :func:`verify` samples the independent integration at: the limits' grid and,
    where the clearance is checked, the dense one."""
    horizon = problem.basis.horizon
    times = np.linspace(0.0, horizon, VERIFY_STATE_SAMPLES)
    if not _checked(problem):
        return times
    return np.union1d(times, np.linspace(0.0, horizon, VERIFY_CLEARANCE_SAMPLES))


def _checks(
    result: Result, grid: FloatArray, states: FloatArray
) -> tuple[float, float, float | None, tuple[Violation, ...], Clearance | None]:
    """What :func:`_recheck` finds from the states ``states`` of the independent integration
    sampled at :func:`_grid`'s times: the tool placed at ``q(T)``, the limits, the clearance."""
    times = np.linspace(0.0, result.problem.basis.horizon, VERIFY_STATE_SAMPLES)
    qs = states[np.searchsorted(grid, times)]
    return _judged(result, qs[-1], sampled_extremes(times, qs), functools.partial(_sampled, grid, states))


def _judged(
    result: Result, last: FloatArray, extremes: FloatArray, along: Callable[[FloatArray], FloatArray]
) -> tuple[float, float, float | None, tuple[Violation, ...], Clearance | None]:
    """:func:`_checks` from the state at ``T``, the extremes of the sampled states
    (:func:`~mobile_ik.limits.sampled_extremes`; only the bounded states' are read) and
    ``along(times)``, the states at the clearance's times (called where it is checked)."""
    problem = result.problem
    rotations, positions = problem.manipulator.tool_poses(last[None, :], result.x)
    task = problem.task
    error = float(np.linalg.norm(task.residual(rotations[0], positions[0])))
    found: tuple[Violation, ...] = ()
    if result.limits_mode != "ignore":
        found = violations(problem.arm, problem.platform, result.x, extremes, problem.state_bounds())
    gap = None
    if _checked(problem):
        dense = np.linspace(0.0, problem.basis.horizon, VERIFY_CLEARANCE_SAMPLES)
        gap = problem.clearance_of(dense, along(dense), joints_along(problem.x0, result.x, dense))
    return error, task.position_error(positions[0]), task.orientation_error(rotations[0]), found, gap


def outside_bounds(
    status: Status,
    message: str,
    mode: str,
    found: tuple[Violation, ...] | list[Violation],
    *,
    avoided: bool = False,
) -> tuple[Status, str]:
    """The status and message of a solve that ended ``status`` with the violations ``found``:
    under ``limits = "enforce"`` a solve whose platform leaves a state bound along the motion
    is ``state_bound``, not converged, where it claimed convergence or — ``avoided``: it tried
    to keep within the bounds (docs/design.md §1.11) — ended short of it."""
    states = [v for v in found if v.kind == "state"]
    tried = avoided and status in _SHORT
    if mode != "enforce" or not states or (status is not Status.CONVERGED and not tried):
        return status, message
    if status is not Status.CONVERGED:
        return Status.STATE_BOUND, f"no motion within the state bounds was found: {states[0]} ({message})"
    return Status.STATE_BOUND, (
        f"the target was reached, but {states[0]} along the motion: under limits = 'enforce' this "
        "algorithm keeps the joint limits and only checks the platform's state bounds"
    )


#: The statuses of a solve that ended short of the target without a failure of its own: where
#: it tried to keep clear of obstacles or within state bounds, they may have stopped it.
_SHORT = (Status.STALLED, Status.MAX_ITERATIONS, Status.SINGULAR)


def obstructed(
    status: Status, message: str, found: Clearance | None, problem: Problem, *, avoided: bool
) -> tuple[Status, str]:
    """The status and message of a solve that ended ``status`` with the motion's clearance
    ``found``: ``blocked`` where the footprint enters an obstacle and the solve claimed
    convergence, or — ``avoided``: it tried to keep clear — ended short of it, with the footprint
    inside an obstacle or held at its margin (within twice :data:`~mobile_ik.obstacles.MARGIN`)."""
    if found is None:
        return status, message
    stopped = avoided and status in _SHORT
    if stopped and 0.0 <= found.distance < 2.0 * MARGIN:  # clear, but held at the margin of an obstacle
        return Status.BLOCKED, (
            "no motion clear of the obstacles reaches the target: it ends at the margin, "
            f"{found.describe(problem.obstacles)} ({message})"
        )
    if found.clear or (status is not Status.CONVERGED and not stopped):
        return status, message
    how = "the target was reached, but" if status is Status.CONVERGED else "no motion clear of it was found:"
    return Status.BLOCKED, f"{how} {found.describe(problem.obstacles)} ({message})"


def verify(result: Result, *, tolerance: float = VERIFY_TOLERANCE) -> Result:
    """Re-check a result by an independent integration; return it with ``verified_error`` set.

    The platform is re-integrated with SciPy's DOP853 at ``rtol = atol = tolerance``
    from the plain-Python vector fields, and the tool placed by Pinocchio's forward
    kinematics: no part of the solver's compiled kernel is used.  The position and
    orientation errors are re-checked too, and the limits: the returned result's ``limits``
    are those of the re-integrated trajectory, sampled at :data:`VERIFY_STATE_SAMPLES` times.
    A configuration that cannot be integrated (non-finite, or a blow-up) verifies as NaN,
    without floating-point warnings.  Under ``limits = "enforce"`` a converged result whose
    re-checked motion leaves a state bound is returned with the status ``state_bound``
    (:func:`outside_bounds`).  Many results: :func:`verify_many`, the same re-check at once.
    """
    if not np.isfinite(result.z).all():
        return _unverified(result)
    try:  # a blow-up is a NaN error, not floating-point warnings (a result file's λ of 1e308)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            found = _recheck(result, accuracy=tolerance)
    except IntegrationError:
        return _verified(result, None)
    return _verified(result, found)


def _unverified(result: Result) -> Result:
    """A result whose ``z`` is not finite: NaN verified errors, nothing else re-checked."""
    nan = float("nan")
    orientation = None if result.problem.orientation is None else nan
    return replace(
        result, verified_error=nan, verified_position_error=nan, verified_orientation_error=orientation
    )


def _verified(
    result: Result, found: tuple[float, float, float | None, tuple[Violation, ...], Clearance | None] | None
) -> Result:
    """``result`` with what :func:`_checks` ``found`` (None: the integration failed, NaN errors
    and the solve's own limits), its status re-judged by the re-checked limits and clearance."""
    if found is None:
        nan = float("nan")
        orientation = None if result.problem.orientation is None else nan
        found = (nan, nan, orientation, result.limits, None)
    error, position, orientation, limits, checked = found
    status, message = outside_bounds(result.status, result.message, result.limits_mode, limits)
    status, message = obstructed(status, message, checked, result.problem, avoided=False)
    return replace(
        result,
        status=status,
        message=message,
        verified_error=error,
        verified_position_error=position,
        verified_orientation_error=orientation,
        limits=limits,
        verified_clearance=checked,
    )


#: Records :func:`verify_many` integrates at once at most (the samples of 1,024 records of 4
#: states at 2,001 instants are 66 MB where the clearance is checked; the cost per record falls
#: little beyond a few hundred).
VERIFY_CHUNK = 1024


def verify_many(results: Sequence[Result], *, tolerance: float = VERIFY_TOLERANCE) -> list[Result]:
    """:func:`verify` of many results at once: element ``i`` is ``verify(results[i])`` (the same
    statuses, limits and clearance; the errors equal to about 1e-14), at a fraction of the cost.

    Results of any problems: those whose problems share a platform (class and parameters), a
    control basis (harmonics, horizon) and whether the clearance is checked are integrated
    together, :data:`VERIFY_CHUNK` at a time, in one integration of their stacked states
    (:func:`mobile_ik.kinematics.simulate_stacked`: SciPy's DOP853, each record with its own
    steps and step-size control, the plain vector fields evaluated over the stack by NumPy; no
    part of the solver's compiled kernel).  The tool is placed, the limits and the clearance
    re-checked per record as :func:`verify` does.  A record's arithmetic is its own, entry by
    entry: its verified fields are the same bits whatever else is verified with it, so a batch
    split into calls in any way verifies identically.  A record that cannot be integrated
    verifies as NaN and leaves the others alone; one whose ``z`` is not finite, and one whose
    platform's :meth:`~mobile_ik.Platform.G` takes one state only
    (:attr:`~mobile_ik.Platform.G_broadcasts` false), is verified by :func:`verify` itself.
    """
    out: list[Result | None] = [None] * len(results)
    for members in _groups(results):
        first = results[members[0]]
        if not (first.problem.platform.G_broadcasts and np.isfinite(first.z).all()):
            for i in members:
                out[i] = verify(results[i], tolerance=tolerance)
            continue
        for start in range(0, len(members), VERIFY_CHUNK):
            chunk = members[start : start + VERIFY_CHUNK]
            for i, result in zip(chunk, _verify_stacked([results[i] for i in chunk], tolerance)):
                out[i] = result
    return [result for result in out if result is not None]


def _groups(results: Sequence[Result]) -> list[list[int]]:
    """The indices of ``results`` by what one stacked integration needs them to share; a
    result whose ``z`` is not finite alone (:func:`verify` gives it NaN at once)."""
    groups: dict[Any, list[int]] = {}
    for i, result in enumerate(results):
        problem = result.problem
        platform, basis = problem.platform, problem.basis
        if not np.isfinite(result.z).all():
            key: Any = ("alone", i)
        else:
            key = (
                type(platform),
                tuple(platform.values.items()),
                basis.harmonics,
                basis.horizon,
                _checked(problem),
            )
        groups.setdefault(key, []).append(i)
    return list(groups.values())


def _verify_stacked(results: list[Result], tolerance: float) -> list[Result]:
    """:func:`verify` of ``results`` (one group of :func:`_groups`) by one stacked integration,
    sampling at every time only the states the checks read (all where the clearance is checked,
    else the bounded ones; the whole state at ``T`` for the tool), their extremes at once."""
    problem = results[0].problem
    grid, n = _grid(problem), problem.platform.n
    times = np.linspace(0.0, problem.basis.horizon, VERIFY_STATE_SAMPLES)
    columns = list(range(n)) if _checked(problem) else _bounded(results)
    lams = np.array([result.lam for result in results])
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        states, last, ok = simulate_stacked(
            [result.problem for result in results], lams, grid, tolerance=tolerance, columns=columns
        )
        extremes = np.full((len(results), 4, n), np.nan)  # an unbounded state's are never read
        extremes[:, :, columns] = sampled_extremes(times, states[:, np.searchsorted(grid, times)])
        out = []
        for k, result in enumerate(results):
            found = None
            if ok[k]:
                along = functools.partial(_sampled, grid, states[k])
                found = _judged(result, last[k], extremes[k], along)
            out.append(_verified(result, found))
        return out


def _sampled(grid: FloatArray, states: FloatArray, times: FloatArray) -> FloatArray:
    """The rows of ``states`` (sampled at ``grid``) at ``times``, which are among ``grid``."""
    return states[np.searchsorted(grid, times)]


def _bounded(results: Sequence[Result]) -> list[int]:
    """The states with bounds (:meth:`~mobile_ik.Problem.state_bounds`) in any of ``results``
    whose limits are checked: the only ones :func:`_checks` reads along the motion."""
    names: set[str] = set()
    for result in results:
        if result.limits_mode != "ignore":
            names.update(result.problem.state_bounds())
    state = results[0].problem.platform.state
    return sorted(state.index(name) for name in names)


def verification_agrees(result: Result, claimed: Status | None = None) -> bool:
    """Whether an independent re-integration confirms a result (``mobile-ik verify``).

    With ``tol`` the solver tolerance the result was solved to, ``reported`` its error and
    ``verified`` the error re-integrated by :func:`verify` (SciPy DOP853):

    * a result that claims convergence agrees when ``verified ≤ 10 · tol``;
    * any other result agrees when ``|verified − reported| ≤ max(1e-9, 1e-6 · reported)``
      (it reports its error truthfully, whatever its status).

    ``claimed``: the status before :func:`verify`; where that was ``converged`` and the dense
    re-check found the footprint inside an obstacle or a state beyond an enforced bound (the
    verified status is ``blocked`` or ``state_bound``), the claim is refuted.  A missing or
    non-finite ``verified`` never agrees.

    Raises:
        ResultFileError: the result's solver settings carry no usable ``tolerance``.
    """
    verified = result.verified_error
    if verified is None or not math.isfinite(verified):
        return False
    if claimed is Status.CONVERGED and not result.converged:
        return False
    if not result.converged:
        reported = float(result.error)
        return math.isfinite(reported) and abs(verified - reported) <= max(1e-9, 1e-6 * abs(reported))
    tolerance = getattr(result.settings, "tolerance", None)
    if not is_finite_number(tolerance) or not tolerance > 0:
        raise ResultFileError(f"the result's solver settings have no valid tolerance ({tolerance!r})")
    return verified <= 10 * float(tolerance)
