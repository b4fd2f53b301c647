"""``newton``: Newton's method on the extended system, the repeatable solution at quadratic speed.

``F(z) = (H(z) − c, K(z) − y_d)`` is square and its Jacobian is exactly the extended Jacobian
``J̄ = [DH; J]`` (eq. 8), so the Newton step ``−J̄⁻¹ F`` is the paper's extended Jacobian
inverse applied to the task error plus a term that pulls the iterate back onto the invariant
manifold ``H = c`` (``c = H(z0)``): every solution it finds is repeatable (docs/design.md §1.6).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..engine import SingularError, extended_jacobian
from ..kinematics import Evaluation
from ..settings import REPEATABLE_DRIFT, Status
from ._run import Run, largest_magnitude
from .base import Algorithm

if TYPE_CHECKING:
    from . import SolverSettings

FloatArray = NDArray[np.float64]

#: Initial trust radius (largest change of any entry of ``z`` in one step).
_INITIAL_RADIUS = 3.0
#: A radius below this (relative to ``1 + ‖z‖∞``): no step decreases ``‖F‖``.
_SMALLEST_RADIUS = 1e-12
#: ``‖F‖²`` above this share of the previous one for this many steps in a row: stalled.
_SLOW, _SLOW_STEPS = 0.81, 6
#: ``‖F‖`` not halved in this many steps: stalled (a creep of short steps, clipped or not).
_CREEP_STEPS = 20
#: Impatient (``auto``'s Newton): stalled at the first accepted step that decreases ``‖F‖²`` by
#: less than this share — no sign of Newton's quadratic convergence.
_IMPATIENT_SHARE = 0.05


def newton(run: Run, settings: SolverSettings, *, impatient: bool = False) -> tuple[Status, str]:
    """Newton's method on ``F = (H − c, K − y_d)`` in a trust region, so that ``‖F‖`` never grows.

    Each iteration takes the Newton step ``d = −J̄⁻¹ F`` (the map's structured solve where it
    has one; a slightly damped Gauss–Newton step where ``J̄`` is singular), shortened to the
    trust radius (no entry of ``z`` changes by more than it), and accepts it when ``‖F‖``
    decreases; the radius grows after good steps and shrinks after poor ones (the gain
    ratio of the actual to the predicted decrease).  Far steps would also be wild for the
    platform (huge controls), so the radius starts at :data:`_INITIAL_RADIUS`.

    It converges when the task error is below the tolerance and the drift below
    :data:`REPEATABLE_DRIFT`; it ends ``stalled`` when the radius collapses (no step
    decreases ``‖F‖``), when ``‖F‖`` decreases by less than 10 % in :data:`_SLOW_STEPS`
    full steps in a row, or when it is not halved in :data:`_CREEP_STEPS` steps — a local
    minimum of ``‖F‖`` with ``F ≠ 0``: the initial invariant manifold has no solution
    reachable from ``z0``.  ``impatient`` (``auto``'s first phase) also ends it ``stalled`` at
    the first accepted step that decreases ``‖F‖²`` by less than :data:`_IMPATIENT_SHARE`:
    where Newton converges it mostly does so without such a step, and ``auto`` has better
    uses for the evaluations (docs/design.md §1.7).
    """
    run.budget = run.evaluations + 4 * settings.max_iterations + 1
    ev = run.evaluation if run.evaluation is not None else run.evaluate(run.problem.z0)
    if run.evaluation is None:
        run.accept(ev)
    first = run.iterations
    F = _residual(run, ev)
    phi = float(F @ F)
    radius, slow = _INITIAL_RADIUS, 0
    history = [phi]
    newton_step: tuple[FloatArray, FloatArray, float] | None = None  # (d, J̄ d, max |d|) at ev
    while run.iterations - first < settings.max_iterations:
        if _done(run, settings):
            return Status.CONVERGED, f"converged in {run.iterations} iterations (repeatable)"
        if newton_step is None:  # a rejected step leaves ev, F and so the Newton step as they were
            d, JF = _direction(run, ev, F)
            newton_step = (d, JF, largest_magnitude(d))
        d, JF, full = newton_step
        clipped = full > radius
        if clipped:
            d, JF = d * (radius / full), JF * (radius / full)
        length = min(full, radius)
        linear = F + JF
        predicted = phi - float(linear @ linear)
        found = _trial(run, ev.z + d)
        if found is None or not found[2] < phi or predicted <= 0.0:
            radius = 0.25 * length
            if radius < _SMALLEST_RADIUS * (1.0 + float(np.abs(ev.z).max())):
                return Status.STALLED, _stalled(run, "no step decreases ‖F‖")
            continue
        ratio = (phi - found[2]) / predicted  # the gain ratio ρ (γ is the paper's gain)
        if ratio > 0.75 and clipped:
            radius *= 2.0
        elif ratio < 0.25:
            radius = 0.25 * length
        ev, F, phi_new = found
        newton_step = None
        run.accept(ev, F[: run.level.size])
        # slow progress counts only where the radius did not cut the step short
        slow = slow + 1 if phi_new > _SLOW * phi and not (clipped and ratio > 0.25) else 0
        hesitant = phi_new > (1.0 - _IMPATIENT_SHARE) * phi
        phi = phi_new
        if run.evaluation is not ev:  # re-evaluated at a tighter tolerance (Run.accept)
            ev = run.accepted
            F = _residual(run, ev)
            phi = float(F @ F)
        history.append(phi)
        if _done(run, settings):
            continue
        if impatient and hesitant:
            share = f"{100 * _IMPATIENT_SHARE:g} %"
            return Status.STALLED, _stalled(run, f"a step decreased ‖F‖² by less than {share}")
        if slow >= _SLOW_STEPS:
            return Status.STALLED, _stalled(run, f"‖F‖ decreased by less than 10 % in {slow} steps")
        if len(history) > _CREEP_STEPS and phi > 0.25 * history[-1 - _CREEP_STEPS]:
            return Status.STALLED, _stalled(run, f"‖F‖ was not halved in {_CREEP_STEPS} steps")
    if _done(run, settings):
        return Status.CONVERGED, f"converged in {run.iterations} iterations (repeatable)"
    return Status.MAX_ITERATIONS, (
        f"error {run.errors[-1]:.3g}, drift {run.drift[-1]:.3g} after {settings.max_iterations} iterations"
    )


def _done(run: Run, settings: SolverSettings) -> bool:
    return settings.reached(run.errors[-1]) and run.drift[-1] <= REPEATABLE_DRIFT


def _residual(run: Run, ev: Evaluation) -> FloatArray:
    return np.concatenate([run.h_residual(ev.z), run.error_vector(ev)])


def _stalled(run: Run, why: str) -> str:
    return (
        f"{why} at task error {run.errors[-1]:.3g}, drift {run.drift[-1]:.3g}: "
        "the initial invariant manifold has no solution reachable from z0"
    )


def _direction(run: Run, ev: Evaluation, F: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The Newton step ``−J̄⁻¹ F`` and ``J̄ d`` (``= −F``); where ``J̄`` is singular, the
    Gauss–Newton step damped by ``μ = 1e-8 · max diag(J̄ᵀJ̄)`` and its ``J̄ d``."""
    h_size = run.level.size
    minus = -F
    try:
        return run.solve_extended(ev, minus[:h_size], minus[h_size:]), minus
    except SingularError:
        pass
    from scipy.linalg import LinAlgError, solve  # here: its import is 0.19 s of a command's start

    jbar = extended_jacobian(run.hmap, ev)
    normal = jbar.T @ jbar
    mu = 1e-8 * max(float(np.max(np.diag(normal))), 1e-300)
    try:
        d = -solve(normal + mu * np.eye(normal.shape[0]), jbar.T @ F, assume_a="pos")
    except LinAlgError:  # not even damped: the steepest descent direction of ‖F‖²
        d = -jbar.T @ F
    return d, jbar @ d


def _trial(run: Run, z: FloatArray) -> tuple[Evaluation, FloatArray, float] | None:
    """``(evaluation, F, ‖F‖²)`` at ``z``, or None where ``z`` cannot be evaluated."""
    ev = run.attempt(z)
    if ev is None:
        return None  # outside the map's domain, or the platform cannot be integrated
    F = _residual(run, ev)
    phi = float(F @ F)
    return (ev, F, phi) if math.isfinite(phi) else None


#: ``newton``: no option of its own; it keeps its iterates within the joint limits.
ALGORITHM = Algorithm("newton", newton, bounded=True)
