"""The algorithms and their settings; :func:`solve`.

The algorithms are an open set, :data:`ALGORITHM_REGISTRY` (:mod:`.base`): each module declares
its own — its name, the options it takes, its entry — and the shipped ones are registered here
in their order, the default first: ``auto`` (:mod:`.auto`), ``level-search``
(:mod:`.level_search`), ``newton`` (:mod:`.newton`), ``pseudoinverse`` (:mod:`.pseudoinverse`)
and the paper's ``discrete``, ``continuous`` and ``reduced`` (:mod:`.paper`); the user guide's
table says what each does.  Every algorithm takes ``tolerance``, ``max_iterations``, ``rtol``
and ``atol``; an option an algorithm does not take is refused, and an algorithm that needs a
map capability the problem's map lacks is refused before it starts.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..engine import SingularError
from ..errors import ProblemError
from ..kinematics import Evaluation, IntegrationError, Kinematics
from ..limits import joint_violations
from ..maps import Projection
from ..problem import Problem
from ..results import Result
from ..settings import (
    ALGORITHMS,
    DEFAULT_GAMMA,
    DEFAULT_STARTS,
    MAX_ITERATIONS,
    MAX_STARTS,
    OPTIONS,
    PROJECTIONS,
    REPEATABLE_DRIFT,
    SETTINGS_FIELDS,
    SolverSettings,
    Status,
)
from . import auto, level_search, newton, paper, pseudoinverse
from ._accuracy import Accuracy
from ._run import KEPT_ITERATES, Progress, Run, StopError
from .base import ALGORITHM_REGISTRY, Algorithm, register_algorithm

__all__ = [
    "ALGORITHMS",
    "ALGORITHM_REGISTRY",
    "DEFAULT_GAMMA",
    "DEFAULT_STARTS",
    "KEPT_ITERATES",
    "MAX_ITERATIONS",
    "MAX_STARTS",
    "OPTIONS",
    "PROJECTIONS",
    "REPEATABLE_DRIFT",
    "SETTINGS_FIELDS",
    "Algorithm",
    "Progress",
    "SolverSettings",
    "register_algorithm",
    "solve",
]

FloatArray = NDArray[np.float64]

#: An evaluation may take this many times the integration steps of the start (at least
#: :data:`MIN_STEP_BOUND`); controls that need more have run away (status ``diverged``).
#: Besides bounding the cost of a wild iterate, the bound keeps results checkable: with a
#: looser one (25,000 steps) two "converged" discrete results of the robustness benchmark
#: re-integrated to errors above 1e-9.
STEP_GROWTH = 200
MIN_STEP_BOUND = 10_000


#: The shipped algorithms, registered in this order (the default first); each module declares its own.
for _shipped in (
    auto.ALGORITHM,
    level_search.ALGORITHM,
    newton.ALGORITHM,
    pseudoinverse.ALGORITHM,
    paper.DISCRETE,
    paper.CONTINUOUS,
    paper.REDUCED,
):
    register_algorithm(_shipped)


def settings_for(problem: Problem, settings: SolverSettings | None, **overrides: Any) -> SolverSettings:
    """The settings a solve of ``problem`` runs with: ``settings`` (default
    :class:`SolverSettings`) changed by ``overrides``, checked against the problem's map.

    Raises:
        ProblemError: a problem without a map, or a map without a capability the algorithm needs.
    """
    return _checked(problem, settings, overrides)[0]


def _checked(
    problem: Problem, settings: SolverSettings | None, overrides: dict[str, Any]
) -> tuple[SolverSettings, str]:
    """:func:`settings_for` and the :func:`limits_mode` it checked; a refusal names the
    problem's source (the file it was read from)."""
    settings = settings or SolverSettings()
    if overrides:
        settings = settings.with_changes(**overrides)
    try:
        if problem.map is None:
            raise ProblemError(
                "this problem's map was not saved with it (it declared no spec); give a map", key="map"
            )
        _check_capabilities(problem, settings)
        return settings, limits_mode(problem, settings)
    except ProblemError as exc:
        raise exc.rekeyed(source=problem.source) from None


def limits_mode(problem: Problem, settings: SolverSettings) -> str:
    """How a solve of ``problem`` treats the joint limits: ``[arm] limits``, or the
    algorithm's default (``enforce`` where it can keep iterates within them, else ``check``).

    Raises:
        ProblemError: ``enforce`` asked of an algorithm that cannot, or a start outside the
            limits it would enforce.
    """
    bounded = ALGORITHM_REGISTRY.get(settings.algorithm).bounded
    mode = problem.limits or ("enforce" if bounded else "check")
    if mode == "enforce" and not bounded:
        able = ", ".join(
            name for name in ALGORITHM_REGISTRY.in_order() if ALGORITHM_REGISTRY.get(name).bounded
        )
        raise ProblemError(
            f"algorithm '{settings.algorithm}' cannot keep its iterates within the joint limits "
            f'(algorithms that can: {able}); set limits = "check"',
            key="limits",
            value=mode,
        )
    if mode == "enforce":
        outside = joint_violations(problem.arm, problem.x0)
        if outside:
            raise ProblemError(
                f"the start is outside the joint limits that are enforced: {outside[0]}; "
                'start inside them, or set [arm] limits = "check"',
                key="x0",
                value=problem.x0.tolist(),
            )
    return mode


def _check_capabilities(problem: Problem, settings: SolverSettings) -> None:
    needs = list(ALGORITHM_REGISTRY.get(settings.algorithm).needs)
    if settings.projection == "orthogonal":
        needs.append(Projection)
    for capability in needs:
        if not isinstance(problem.map, capability):
            name = (problem.map_spec or {}).get("name", type(problem.map).__name__)
            what = (
                "projection = 'orthogonal'"
                if capability is Projection
                else f"algorithm '{settings.algorithm}'"
            )
            methods = ", ".join(
                m for m in capability.__dict__ if not m.startswith("_") and callable(capability.__dict__[m])
            )
            raise ProblemError(
                f"{what} needs a map with {methods}(); map '{name}' has none",
                key="projection" if capability is Projection else "algorithm",
                value=settings.projection if capability is Projection else settings.algorithm,
            )


def solve(
    problem: Problem,
    settings: SolverSettings | None = None,
    *,
    progress: Progress | None = None,
    level: FloatArray | None = None,
    **overrides: Any,
) -> Result:
    """Solve an inverse kinematics problem.

    Args:
        problem: the problem.
        settings: solver settings (defaults: :class:`SolverSettings`, algorithm ``auto``).
        progress: called as ``progress(iteration, error)`` after every accepted iterate.
        level: the invariant level ``c`` the repeatable algorithms keep and the drift is
            measured from; default ``H(z0)``.  (Path following fixes it at the first point.)
        **overrides: fields of :class:`SolverSettings` to change, e.g. ``gamma=0.05``.

    Returns:
        The result; its status says how the solve ended, and its fields hold the last
        good iterate.  Numerical trouble (a singular extended Jacobian, a coupled joint
        crossing zero, a blow-up, no descent) ends the solve with the matching status, not an
        exception.

    Raises:
        ProblemError: the settings or the map do not suit the algorithm, or the initial
            configuration cannot be integrated.
    """
    settings, mode = _checked(problem, settings, overrides)
    hmap = problem.map
    assert hmap is not None  # settings_for refused a problem without one
    algorithm = ALGORITHM_REGISTRY.get(settings.algorithm)
    kin = problem.kinematics(
        rtol=settings.rtol, atol=settings.atol, avoid=algorithm.avoids, bounded=mode == "enforce"
    )
    start_evaluation = _start(problem, kin)
    accuracy = None
    if algorithm.forcing is not None:
        accuracy = Accuracy(kin, settings.tolerance, guarded=algorithm.forcing == "guarded")
    run = Run(
        problem,
        kin,
        hmap,
        np.asarray(hmap.value(problem.z0) if level is None else level, dtype=float),
        progress,
        flow=algorithm.flow,
        guard_domain=algorithm.uses_map,
        box=_joint_box(problem) if mode == "enforce" else None,
        accuracy=accuracy,
        looseness=0 if accuracy is None else accuracy.looseness_for(_norm(start_evaluation.e), []),
    )
    _prepare(algorithm, run, start_evaluation)
    start = time.perf_counter()
    try:
        status, message = algorithm.run(run, settings)
    except StopError as exc:
        status, message = exc.status, exc.message
    except SingularError as exc:
        status, message = Status.SINGULAR, str(exc)
    status, message = run.settle(status, message)
    seconds = time.perf_counter() - start
    if run.evaluation is None:
        raise ProblemError(
            f"the initial configuration cannot be evaluated: {message}", key="x0", source=problem.source
        )
    return run.result(status, message, seconds=seconds, settings=settings, limits_mode=mode)


def _start(problem: Problem, kin: Kinematics) -> Evaluation:
    """The start's evaluation (which loads the compiled kernel outside the timed solve); the
    integrator's step bound of ``kin`` set from its steps (:data:`STEP_GROWTH`).

    Raises:
        ProblemError: the initial configuration cannot be integrated.
    """
    try:
        evaluation = kin.evaluate(problem.z0)
    except IntegrationError as exc:
        raise ProblemError(
            f"the initial configuration cannot be integrated ({exc})",
            key="lambda0",
            value=problem.lambda0.tolist(),
            source=problem.source,
        ) from None
    kin.max_steps = min(kin.max_steps, max(MIN_STEP_BOUND, STEP_GROWTH * evaluation.steps))
    return evaluation


def _joint_box(problem: Problem) -> tuple[FloatArray, FloatArray]:
    """The bounds on ``z`` that enforced joint limits give: the arm's limits on ``x``, none on λ."""
    s = problem.basis.size
    lower, upper = np.full(problem.layout.dim, -np.inf), np.full(problem.layout.dim, np.inf)
    lower[s:], upper[s:] = problem.arm.lower, problem.arm.upper
    return lower, upper


def _norm(e: FloatArray) -> float:
    return math.sqrt(float(e @ e))


#: The kinds of solve whose compiled steps are loaded in this process (see :func:`_prepare`).
_PREPARED: set[tuple[Any, ...]] = set()


def _prepare(algorithm: Algorithm, run: Run, start: Evaluation) -> None:
    """:attr:`Algorithm.prepare`, once per process for each kind of solve: the algorithm, the
    map's class, the task's size and whether joint limits bound the iterates (what decides the
    types, and so the compiled code, of the steps)."""
    kind = (algorithm, type(run.hmap), run.problem.task.r, run.box is None, run.kin.penalty is None)
    if algorithm.prepare is None or kind in _PREPARED:
        return
    algorithm.prepare(run, start)
    _PREPARED.add(kind)
