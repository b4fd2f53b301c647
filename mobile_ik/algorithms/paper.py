"""The paper's algorithms: ``discrete`` (eq. 19, optionally projected), ``continuous``
(eqs. 15/16) and ``reduced`` (eq. 17).  They take the gain γ; none is globalised, so each
may end ``diverged``, ``singular`` or ``zero_joint`` (the paper's behaviour, reported)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..engine import SingularError, extended_jacobian, solve_checked
from ..kinematics import Evaluation
from ..maps import InvariantManifold, Projection
from ..settings import Status
from ._run import Run, StopError
from .base import Algorithm

if TYPE_CHECKING:
    from . import SolverSettings

FloatArray = NDArray[np.float64]

#: A continuous flow that stalls where the extended Jacobian's condition number exceeds
#: this has run into a singularity (det E changes sign across it).
STALL_CONDITION = 1e6
#: Evaluations of ``K`` the continuous flow may spend per allowed step (RK45 takes six per
#: step, rejected steps more).
FLOW_EVALUATIONS_PER_STEP = 12
#: Evaluations the continuous flow remembers (an accepted point reuses its last stage).
_FLOW_CACHE = 32

Step = Callable[[Evaluation, FloatArray], FloatArray]


def iterate(run: Run, settings: SolverSettings, step: Step) -> tuple[Status, str]:
    """``z ← step(evaluation(z), e(z))`` from ``z0`` until the tolerance or the iteration bound."""
    err = run.accept(run.evaluate(run.problem.z0))
    for _ in range(settings.max_iterations):
        if settings.reached(err):
            break
        assert run.evaluation is not None
        err = run.accept(run.evaluate(step(run.evaluation, run.error_vector())))
    if settings.reached(err):
        return Status.CONVERGED, f"converged in {run.iterations} iterations"
    return Status.MAX_ITERATIONS, f"error {err:.3g} after {settings.max_iterations} iterations"


def discrete(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """``z ← z − γ J^{E#}(z) e(z)``, then (``projection = "orthogonal"``) onto ``H = H(z0)``.

    With the hyperbolic map's structured inverse this is the paper's eq. (19): the joint part
    of ``J^{E#} e`` is ``E⁻¹ e`` (eq. 16) and its λ-part is ``(λ^i / x_j) (E⁻¹ e)_j``, so
    ``x⁺ = x − γ E⁻¹ e`` and ``λ^i⁺ = λ^i (1 − (x_j⁺ − x_j)/x_j) = λ^i (2 − x_j⁺ / x_j)``.
    The projection (the paper's proposed remedy, docs/design.md §1.5) keeps each coupled
    joint on the branch of the current iterate.
    """
    gamma = settings.effective_gamma
    zeros = np.zeros(run.level.size)
    project = settings.projection == "orthogonal"
    assert not project or isinstance(run.hmap, Projection)

    def step(ev: Evaluation, e: FloatArray) -> FloatArray:
        z = ev.z - gamma * run.solve_extended(ev, zeros, e)
        if project:
            return run.hmap.project(z, run.level, ev.z)  # type: ignore[attr-defined, no-any-return]
        return z

    return iterate(run, settings, step)


def reduced(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """Eq. (17) iterated: ``x ← x − γ E⁻¹ e`` and ``λ = λ(c, x)`` on the initial manifold."""
    hmap = run.hmap
    assert isinstance(hmap, InvariantManifold)
    s, c, gamma = run.problem.basis.size, run.level, settings.effective_gamma

    free = np.asarray(hmap.free_joints, dtype=np.intp)

    def step(ev: Evaluation, e: FloatArray) -> FloatArray:
        E = hmap.reduced_matrix(ev)
        x_new = ev.z[s:].copy()
        x_new[free] -= gamma * solve_checked(E, e, "the matrix E of eq. (17)")
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.concatenate([hmap.on_manifold(c, x_new), x_new])

    return iterate(run, settings, step)


def prepare_reduced(run: Run, evaluation: Evaluation) -> None:
    """One solve of eq. (17)'s system at ``evaluation``, discarded: it loads the compiled LU
    before the solve is timed (:attr:`mobile_ik.algorithms.Algorithm.prepare`)."""
    hmap = run.hmap
    assert isinstance(hmap, InvariantManifold)
    try:
        solve_checked(hmap.reduced_matrix(evaluation), evaluation.e, "the matrix E of eq. (17)")
    except SingularError:
        pass


def continuous(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """The flow ``dz/dθ = −γ J^{E#} e`` (eqs. 15/16) by SciPy's RK45, one accepted step an iteration.

    The flow stops at the first accepted point below the tolerance, after ``max_iterations``
    steps, or when it has spent ``FLOW_EVALUATIONS_PER_STEP × max_iterations`` evaluations.
    """
    from scipy.integrate import RK45

    err0 = run.accept(run.evaluate(run.problem.z0))
    if settings.reached(err0):
        return Status.CONVERGED, "converged at the initial configuration"
    gamma = settings.effective_gamma
    run.budget = run.evaluations + FLOW_EVALUATIONS_PER_STEP * settings.max_iterations
    zeros = np.zeros(run.level.size)
    stop: list[StopError] = []
    #: the latest evaluations of the flow, by z: an accepted point (FSAL) reuses its stage
    seen: dict[bytes, Evaluation] = {}

    def evaluation(z: FloatArray) -> Evaluation:
        key = z.tobytes()
        if key not in seen:
            seen[key] = run.evaluate(z)
            if len(seen) > _FLOW_CACHE:
                del seen[next(iter(seen))]
        return seen[key]

    def rhs(_theta: float, z: FloatArray) -> FloatArray:
        if stop:  # a zero field ends the flow at once; the reason is raised below
            return np.zeros_like(z)
        try:
            ev = evaluation(z)
            return -gamma * run.solve_extended(ev, zeros, run.error_vector(ev))
        except (StopError, SingularError) as exc:
            stop.append(exc if isinstance(exc, StopError) else StopError(Status.SINGULAR, str(exc)))
            return np.zeros_like(z)

    theta_end = 2.0 * np.log(max(err0, settings.tolerance) / settings.tolerance) / gamma + 10.0 / gamma
    flow = RK45(rhs, 0.0, run.problem.z0, theta_end, rtol=1e-9, atol=1e-12)
    err, message = err0, ""
    while run.iterations < settings.max_iterations and not settings.reached(err) and flow.status == "running":
        message = flow.step() or ""
        if stop:
            raise stop[0]
        if flow.status == "failed":
            break
        err = run.accept(evaluation(flow.y))
    if settings.reached(err):
        return Status.CONVERGED, f"converged at θ = {flow.t:.4g} after {run.iterations} steps"
    if run.iterations >= settings.max_iterations:
        return Status.MAX_ITERATIONS, f"error {err:.3g} after {settings.max_iterations} steps"
    assert run.evaluation is not None
    condition = float(np.linalg.cond(extended_jacobian(run.hmap, run.evaluation)))
    if condition > STALL_CONDITION:
        return Status.SINGULAR, (
            f"the flow ran into a singularity of the extended Jacobian "
            f"(condition number {condition:.3g} at error {err:.3g})"
        )
    if flow.status == "finished":  # the θ span is spent: the flow was too slow, not divergent
        return Status.MAX_ITERATIONS, f"the flow reached θ = {flow.t:.4g}, its end, at error {err:.3g}"
    return Status.DIVERGED, f"the flow stopped at error {err:.3g}: {message or flow.status}"


#: ``discrete``: ``gamma`` and ``projection``; a fixed-gain scheme.
DISCRETE = Algorithm("discrete", discrete, options=frozenset({"gamma", "projection"}), forcing="unguarded")
#: ``continuous``: ``gamma``; a flow (a pole of the map stops it).
CONTINUOUS = Algorithm("continuous", continuous, options=frozenset({"gamma"}), flow=True, forcing="unguarded")
#: ``reduced``: ``gamma``; a flow on the initial manifold (it needs the map's).
REDUCED = Algorithm(
    "reduced",
    reduced,
    options=frozenset({"gamma"}),
    needs=(InvariantManifold,),
    flow=True,
    prepare=prepare_reduced,
    forcing="unguarded",
)
