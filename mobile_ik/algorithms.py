"""The iterative algorithms: ``discrete`` (eq. 19), ``continuous`` (eq. 15/16), ``reduced`` (eq. 17)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from .engine import SingularError, direction, extended_jacobian, solve_checked
from .errors import ProblemError
from .kinematics import Evaluation, IntegrationError, Kinematics
from .problem import Problem, SolverSettings
from .results import Result, Status

__all__ = ["Progress", "solve"]

FloatArray = NDArray[np.float64]

#: Iterates whose error exceeds this many times the initial error count as diverged.
DIVERGENCE_FACTOR = 1e6

#: A continuous flow that stalls where the extended Jacobian's condition number exceeds
#: this has run into a singularity (det E changes sign across it).
STALL_CONDITION = 1e6

#: ``progress(iteration, error)`` called after every iterate.
Progress = Callable[[int, float], None]


class _StopError(Exception):
    def __init__(self, status: Status, message: str) -> None:
        self.status = status
        self.message = message


@dataclass
class _Run:
    """Bookkeeping shared by the algorithms: iterates, errors, drift, and the last good one."""

    problem: Problem
    kin: Kinematics
    h0: FloatArray
    progress: Progress | None
    flow: bool = False
    evaluation: Evaluation | None = None
    events: list[str] = field(default_factory=list)
    iterates: list[FloatArray] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    drift: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._domain_error = getattr(self.problem.map, "domain_error", None)
        self._crossing = getattr(self.problem.map, "crossing", None)

    def evaluate(self, z: FloatArray) -> Evaluation:
        reason = self._domain_error(z) if self._domain_error is not None else None
        if reason:
            raise _StopError(Status.ZERO_JOINT, reason)
        if not np.isfinite(z).all():
            raise _StopError(Status.DIVERGED, "the iterate became non-finite")
        crossing = self._crossing
        if crossing is not None and self.iterates:
            reason = crossing(self.iterates[-1], z)
            if reason and self.flow:
                raise _StopError(Status.ZERO_JOINT, reason)
            if reason:
                self.events.append(f"iteration {len(self.iterates)}: {reason}")
        try:
            return self.kin.evaluate(z)
        except IntegrationError as exc:
            raise _StopError(Status.DIVERGED, str(exc)) from None

    def accept(self, evaluation: Evaluation) -> float:
        e = evaluation.y - self.problem.target
        err = math.sqrt(float(e @ e))
        if self.errors and not err < DIVERGENCE_FACTOR * max(self.errors[0], 1.0):
            raise _StopError(Status.DIVERGED, f"the task error grew to {err:.3g}")
        self.evaluation = evaluation
        self.iterates.append(evaluation.z)
        self.errors.append(err)
        drift = np.abs(np.asarray(self.problem.map.value(evaluation.z)) - self.h0)
        self.drift.append(float(drift.max()) if drift.size else 0.0)
        if self.progress is not None:
            self.progress(len(self.errors) - 1, err)
        return err

    def error_vector(self) -> FloatArray:
        assert self.evaluation is not None
        return self.evaluation.y - self.problem.target


Step = Callable[[Evaluation, FloatArray], FloatArray]


def _iterate(run: _Run, settings: SolverSettings, step: Step) -> tuple[Status, str]:
    """``z ← step(evaluation(z), e(z))`` from ``z0`` until the tolerance or the iteration bound."""
    err = run.accept(run.evaluate(run.problem.z0))
    for _ in range(settings.max_iterations):
        if err < settings.tolerance:
            break
        assert run.evaluation is not None
        err = run.accept(run.evaluate(step(run.evaluation, run.error_vector())))
    if err < settings.tolerance:
        return Status.CONVERGED, f"converged in {len(run.errors) - 1} iterations"
    return Status.MAX_ITERATIONS, f"error {err:.3g} after {settings.max_iterations} iterations"


def _discrete(run: _Run, settings: SolverSettings) -> tuple[Status, str]:
    """``z ← z − γ J^{E#} e``, or the map's closed-form ``discrete_step`` (eq. 19)."""
    hmap, gamma = run.problem.map, settings.gamma
    closed_form = getattr(hmap, "discrete_step", None)

    def step(ev: Evaluation, e: FloatArray) -> FloatArray:
        if closed_form is not None:
            return closed_form(ev, e, gamma)  # type: ignore[no-any-return]
        return ev.z - gamma * direction(hmap, ev, e)

    return _iterate(run, settings, step)


def _reduced(run: _Run, settings: SolverSettings) -> tuple[Status, str]:
    """Eq. (17) iterated: ``x ← x − γ E⁻¹ e`` and ``λ = λ(c, x)`` on the initial manifold."""
    hmap = run.problem.map
    on_manifold = getattr(hmap, "on_manifold", None)
    reduced_matrix = getattr(hmap, "reduced_matrix", None)
    if on_manifold is None or reduced_matrix is None:
        raise ProblemError(
            "algorithm 'reduced' needs a map with on_manifold(c, x) and reduced_matrix(evaluation)",
            key="solver.algorithm",
            value="reduced",
        )
    s, c = run.problem.basis.size, run.h0

    def step(ev: Evaluation, e: FloatArray) -> FloatArray:
        E = reduced_matrix(ev)
        x_new = ev.z[s:] - settings.gamma * solve_checked(E, e, "the matrix E of eq. (17)")
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.concatenate([on_manifold(c, x_new), x_new])

    return _iterate(run, settings, step)


def _continuous(run: _Run, settings: SolverSettings) -> tuple[Status, str]:
    hmap = run.problem.map
    target = run.problem.target
    err0 = run.accept(run.evaluate(run.problem.z0))
    if err0 < settings.tolerance:
        return Status.CONVERGED, "converged at the initial configuration"
    gamma = settings.gamma
    stop: list[_StopError] = []
    #: every evaluation of the flow, by z: RK45's accepted points (FSAL) and event checks
    #: reuse them instead of integrating the platform again
    seen: dict[bytes, Evaluation] = {}

    def evaluation(z: FloatArray) -> Evaluation:
        key = z.tobytes()
        if key not in seen:
            seen[key] = run.evaluate(z)
        return seen[key]

    def rhs(_theta: float, z: FloatArray) -> FloatArray:
        if stop:
            return np.zeros_like(z)
        try:
            ev = evaluation(z)
            return -gamma * direction(hmap, ev, ev.y - target)
        except (_StopError, SingularError) as exc:
            stop.append(exc if isinstance(exc, _StopError) else _StopError(Status.SINGULAR, str(exc)))
            return np.zeros_like(z)

    def reached(_theta: float, z: FloatArray) -> float:
        try:
            ev = evaluation(z)
        except _StopError:
            return 1.0
        return float(np.linalg.norm(ev.y - target)) - 0.5 * settings.tolerance

    reached.terminal = True  # type: ignore[attr-defined]
    theta_end = 2.0 * np.log(max(err0, settings.tolerance) / settings.tolerance) / gamma + 10.0 / gamma
    sol = solve_ivp(
        rhs,
        (0.0, theta_end),
        run.problem.z0,
        method="RK45",
        rtol=1e-9,
        atol=1e-12,
        events=reached,
        dense_output=False,
    )
    # record the accepted steps (skip the initial point, recorded above)
    for k in range(1, sol.t.size):
        if stop:
            break
        try:
            run.accept(evaluation(sol.y[:, k]))
        except _StopError as exc:
            stop.append(exc)
            break
        if len(run.errors) - 1 >= settings.max_iterations:
            break
    if stop:
        raise stop[0]
    if sol.t_events and sol.t_events[0].size:
        z = sol.y_events[0][0]
        if np.any(z != run.iterates[-1]):
            run.accept(evaluation(z))
    err = run.errors[-1]
    if err < settings.tolerance:
        return (
            Status.CONVERGED,
            f"converged at θ = {sol.t[-1]:.4g} after {len(run.errors) - 1} steps ({sol.nfev} evaluations)",
        )
    if len(run.errors) - 1 >= settings.max_iterations:
        return Status.MAX_ITERATIONS, f"error {err:.3g} after {settings.max_iterations} steps"
    assert run.evaluation is not None
    condition = float(np.linalg.cond(extended_jacobian(hmap, run.evaluation)))
    if condition > STALL_CONDITION:
        return Status.SINGULAR, (
            f"the flow ran into a singularity of the extended Jacobian "
            f"(condition number {condition:.3g} at error {err:.3g})"
        )
    return Status.DIVERGED, f"the flow stopped at error {err:.3g}: {sol.message}"


_ALGORITHMS = {"discrete": _discrete, "continuous": _continuous, "reduced": _reduced}


def solve(
    problem: Problem,
    settings: SolverSettings | None = None,
    *,
    progress: Progress | None = None,
    **overrides: Any,
) -> Result:
    """Solve an inverse kinematics problem.

    Args:
        problem: the problem.
        settings: solver settings (defaults: :class:`SolverSettings`).
        progress: called as ``progress(iteration, error)`` after every iterate.
        **overrides: fields of :class:`SolverSettings` to change, e.g. ``gamma=0.05``.

    Returns:
        The result; its status says how the solve ended, and its fields hold the last
        good iterate.  Numerical trouble (a singular extended Jacobian, a coupled joint
        crossing zero, a blow-up) ends the solve with the matching status, not an
        exception.
    """
    settings = settings or SolverSettings()
    if overrides:
        settings = SolverSettings(**{**settings.to_dict(), **overrides})
    kin = problem.kinematics(rtol=settings.rtol, atol=settings.atol)
    h0 = np.asarray(problem.map.value(problem.z0), dtype=float)
    run = _Run(problem, kin, h0, progress, flow=settings.algorithm != "discrete")
    try:  # also loads the compiled kernel outside the timed solve
        kin.evaluate(problem.z0)
    except IntegrationError as exc:
        raise ProblemError(
            f"the initial configuration cannot be integrated ({exc})",
            key="controls.lambda0",
            value=problem.lambda0.tolist(),
            source=problem.source,
        ) from None
    start = time.perf_counter()
    try:
        status, message = _ALGORITHMS[settings.algorithm](run, settings)
    except _StopError as exc:
        status, message = exc.status, exc.message
    except SingularError as exc:
        status, message = Status.SINGULAR, str(exc)
    seconds = time.perf_counter() - start
    if run.evaluation is None:
        raise ProblemError(f"the initial configuration cannot be evaluated: {message}", key="arm.x0")
    ev = run.evaluation
    s = problem.basis.size
    problem_dict = problem.to_dict()
    problem_dict["urdf_text"] = problem.arm.text
    return Result(
        status=status,
        iterations=len(run.errors) - 1,
        error=run.errors[-1],
        error_history=np.asarray(run.errors),
        lam=ev.z[:s].copy(),
        x=ev.z[s:].copy(),
        q_final=ev.q_final.copy(),
        manifold_drift=max(run.drift),
        drift_history=np.asarray(run.drift),
        iterates=np.asarray(run.iterates),
        message=message,
        events=tuple(run.events),
        seconds=seconds,
        problem=problem_dict,
        settings=settings.to_dict(),
    )
