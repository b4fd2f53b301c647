"""The value types every layer may use: how to solve (:class:`SolverSettings`, the option
schema), how a solve ended (:class:`Status`), and the repeatability threshold.

A leaf module: it imports only :mod:`mobile_ik.errors`, :mod:`mobile_ik.validate` and
:mod:`mobile_ik.persistence`. The algorithms themselves sit above it, an open set: each
algorithm's module declares its name and the options of :data:`OPTIONS` it takes, in the
registry of :mod:`mobile_ik.algorithms`. What settings validation needs of them is read from
that registry, which the package records in :mod:`mobile_ik.persistence` (the inversion
``Result.save`` uses to reach its format): this module names no layer above it.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

from .errors import ProblemError
from .persistence import format_module
from .validate import number, whole_number

__all__ = [
    "ALGORITHMS",
    "ALGORITHM_OPTIONS",
    "DEFAULT_ATOL",
    "DEFAULT_GAMMA",
    "DEFAULT_RTOL",
    "DEFAULT_STARTS",
    "MAX_ITERATIONS",
    "MAX_STARTS",
    "MAX_TOTAL_ITERATIONS",
    "OPTIONS",
    "PROJECTIONS",
    "REPEATABLE_DRIFT",
    "SETTINGS_FIELDS",
    "SolverSettings",
    "Status",
    "algorithm_options",
    "check_total_iterations",
]

#: Default local-error tolerances of the compiled integrator.  At these values the error
#: reported by a solve and the error re-checked by :func:`mobile_ik.verify` agree to
#: better than 1e-11 on the paper's problems (README, "Accuracy").
DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-12
#: The ranges of the integrator's tolerances.  Its step control squares each state's error
#: over ``atol + rtol |y|``: a state at 0 with ``atol`` below about 1e-154 overflows that
#: square on round-off alone, and every step is rejected (Fig. 2 and 3 fail from 1e-160;
#: they solve alike down to 1e-150), so ``atol`` ≥ 1e-100 keeps fifty orders of margin; an
#: ``rtol`` below the double precision's 2.2e-16 asks what no step can give.  Above 1 neither
#: bounds anything.
INTEGRATOR_TOLERANCES = {"rtol": (1e-16, 1.0), "atol": (1e-100, 1.0)}
#: A solution is repeatable when ``‖H(z) − H(z0)‖∞`` is at most this.
REPEATABLE_DRIFT = 1e-9
#: Largest ``max_iterations`` accepted (with the kept history, memory stays bounded).
MAX_ITERATIONS = 100_000
#: Iterations one command may ask for in all: a path's samples (a map's points) times
#: ``max_iterations`` (``follow``, ``reach``), so that the whole command is bounded, not each solve.
MAX_TOTAL_ITERATIONS = 1_000_000
#: The gain of the paper's algorithms when none is given.
DEFAULT_GAMMA = 0.4
#: Starts the search of the start's level tries when ``[solver] search_starts`` is not given.
DEFAULT_STARTS = 32
#: The largest ``search_starts`` accepted.
MAX_STARTS = 10_000
#: ``[solver] projection`` values.
PROJECTIONS = ("none", "orthogonal")
#: The settings that are options of some algorithms only (None where not given).
OPTIONS = ("gamma", "projection", "search_starts")


def algorithm_options() -> dict[str, frozenset[str]]:
    """Each algorithm :func:`mobile_ik.solve` runs (``[solver] algorithm``; the default first)
    and the options of :data:`OPTIONS` it takes, as its module declares them (the registry of
    :mod:`mobile_ik.algorithms`, :data:`~mobile_ik.algorithms.ALGORITHM_REGISTRY`)."""
    registry = _registry()
    return {name: registry.get(name).options for name in registry.in_order()}


def _registry() -> Any:
    """The algorithms' registry, found through :mod:`mobile_ik.persistence` (no import up)."""
    return format_module("algorithms").ALGORITHM_REGISTRY


def _options_of(algorithm: Any) -> frozenset[str] | None:
    """The options ``algorithm`` takes, or None where no algorithm has that name."""
    registry = _registry()
    if not isinstance(algorithm, str) or algorithm not in registry:
        return None
    options: frozenset[str] = registry.get(algorithm).options
    return options


class _Names(Sequence[str]):
    """The registered algorithms' names, the default first: a live, read-only view of the
    registry (an algorithm registered later is among them)."""

    def __getitem__(self, index: Any) -> Any:
        return tuple(algorithm_options())[index]

    def __len__(self) -> int:
        return len(algorithm_options())

    def __contains__(self, name: object) -> bool:
        return _options_of(name) is not None

    def __eq__(self, other: object) -> bool:
        return tuple(self) == (tuple(other) if isinstance(other, _Names) else other)

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return repr(tuple(self))


class _Options(Mapping[str, frozenset[str]]):
    """:func:`algorithm_options` as a live, read-only mapping."""

    def __getitem__(self, name: str) -> frozenset[str]:
        options = _options_of(name)
        if options is None:
            raise KeyError(name)
        return options

    def __iter__(self) -> Iterator[str]:
        return iter(algorithm_options())

    def __len__(self) -> int:
        return len(algorithm_options())

    def __repr__(self) -> str:
        return repr(algorithm_options())


#: Names of the algorithms :func:`mobile_ik.solve` runs (``[solver] algorithm``), the default
#: first: the registry's, read when used.
ALGORITHMS: Sequence[str] = _Names()
#: Each algorithm and the options of :data:`OPTIONS` it takes, as its module declares them: the
#: registry's, read when used.
ALGORITHM_OPTIONS: Mapping[str, frozenset[str]] = _Options()


class Status(StrEnum):
    """How a solve ended."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    SINGULAR = "singular"
    ZERO_JOINT = "zero_joint"
    DIVERGED = "diverged"
    STALLED = "stalled"
    #: the solve spent its bound on the integrator's work (:data:`mobile_ik.algorithms.WORK_BOUND`)
    WORK_BOUND = "work_bound"
    #: under ``limits = "enforce"`` a platform state leaves its bound along the motion: the task
    #: was reached by an algorithm that only checks the bounds, or an avoiding one (``auto``,
    #: ``pseudoinverse``, ``level-search``) could not keep the motion within them: not converged
    STATE_BOUND = "state_bound"
    #: the target was not reached with the platform's footprint clear of the obstacles at
    #: every instant of the motion (the message names the obstacle): not converged
    BLOCKED = "blocked"


@dataclass(frozen=True)
class SolverSettings:
    """How to solve: algorithm, its options, stopping rule, integrator accuracy.

    Errors name the field (``"gamma"``); a problem file's ``[solver]`` table has the same keys.
    Every field is stored as a plain Python value (``float``, ``int``, ``str``), whatever it was
    given (a NumPy integer or float, say), so settings compare, print and save alike.

    Attributes:
        algorithm: a registered algorithm (:data:`ALGORITHMS`); default ``"auto"``.
        gamma: the gain γ > 0 of the paper's algorithms (eqs. 15, 17, 19); None: their
            default :data:`DEFAULT_GAMMA`.  Refused for the others.
        projection: ``discrete`` only: ``"none"`` (the paper's scheme, the default) or
            ``"orthogonal"`` (each iterate projected onto the initial invariant manifold).
        search_starts: ``auto`` and ``level-search``: the starts the search of the start's
            invariant level may try, a whole number in 1 … :data:`MAX_STARTS`; None: their
            default :data:`DEFAULT_STARTS`, or twice that where the search designs over more
            than 4 joints (:func:`mobile_ik.algorithms.level_search.budget_of`).  Refused for
            the others.
        tolerance: stop when ``|K(z) − y_d| < tolerance`` (Euclidean norm, metres; the pose
            error for a pose task): :meth:`reached`, the one stop rule.
        max_iterations: bound on the iterations, at most :data:`MAX_ITERATIONS`; it bounds
            the work too (evaluations of ``K`` are capped at a fixed multiple of it).
        rtol: relative local-error tolerance of the platform integrator.
        atol: absolute local-error tolerance of the platform integrator.
    """

    algorithm: str = "auto"
    gamma: float | None = None
    projection: str | None = None
    search_starts: int | None = None
    tolerance: float = 1e-10
    max_iterations: int = 1000
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL

    def __post_init__(self) -> None:
        takes = _options_of(self.algorithm)
        if takes is None:
            raise ProblemError(
                f"unknown algorithm; available: {', '.join(algorithm_options())}",
                key="algorithm",
                value=self.algorithm,
            )
        object.__setattr__(self, "algorithm", str(self.algorithm))  # plain Python values only
        for option in OPTIONS:
            if getattr(self, option) is not None and option not in takes:
                users = ", ".join(name for name, its in algorithm_options().items() if option in its)
                raise ProblemError(
                    f"algorithm '{self.algorithm}' takes no {option} (it is an option of {users})",
                    key=option,
                    value=getattr(self, option),
                )
        if self.gamma is not None:
            object.__setattr__(self, "gamma", number(self.gamma, "gamma", positive=True))
        if self.projection is not None and self.projection not in PROJECTIONS:
            raise ProblemError(
                f"must be one of {', '.join(PROJECTIONS)}", key="projection", value=self.projection
            )
        if self.projection is not None:
            object.__setattr__(self, "projection", str(self.projection))
        if self.search_starts is not None:
            starts = whole_number(self.search_starts, "search_starts", at_most=MAX_STARTS)
            object.__setattr__(self, "search_starts", starts)
        for name in ("tolerance", "rtol", "atol"):
            object.__setattr__(self, name, number(getattr(self, name), name, positive=True))
        for name, (low, high) in INTEGRATOR_TOLERANCES.items():
            if not low <= getattr(self, name) <= high:
                raise ProblemError(
                    f"must be within [{low:g}, {high:g}] (the integrator's range)",
                    key=name,
                    value=getattr(self, name),
                )
        iterations = whole_number(self.max_iterations, "max_iterations", at_most=MAX_ITERATIONS)
        object.__setattr__(self, "max_iterations", iterations)

    def reached(self, error: float) -> bool:
        """Whether a task error ``‖e‖`` ends the solve: the stop rule of every algorithm,
        ``error < tolerance`` (NaN never does)."""
        return error < self.tolerance

    @property
    def effective_gamma(self) -> float:
        """The gain γ the paper's algorithms use: :attr:`gamma`, or :data:`DEFAULT_GAMMA` where
        it is not given."""
        return DEFAULT_GAMMA if self.gamma is None else self.gamma

    def to_dict(self) -> dict[str, Any]:
        """The ``[solver]`` table (options not given are left out)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}

    def with_changes(self, **changes: Any) -> SolverSettings:
        """These settings with some fields changed; a new ``algorithm`` drops the options of
        the old one that it does not take (options given in ``changes`` are checked)."""
        current = self.to_dict()
        algorithm = changes.get("algorithm", self.algorithm)
        takes = _options_of(algorithm)
        if takes is not None and algorithm != self.algorithm:
            current = {k: v for k, v in current.items() if k not in OPTIONS or k in takes}
        return SolverSettings(**{**current, **changes})


#: The keys of a ``[solver]`` table.
SETTINGS_FIELDS = tuple(f.name for f in fields(SolverSettings))


def check_total_iterations(count: int, what: str, settings: SolverSettings, source: str = "") -> None:
    """Refuse ``count`` solves (``what``: "path samples", "grid points") of ``settings`` whose
    iterations exceed :data:`MAX_TOTAL_ITERATIONS` in all, before any is solved (``source``:
    the problem's file, for the message).

    Raises:
        ProblemError: keyed ``max_iterations``, saying the product and the bound.
    """
    total = count * settings.max_iterations
    if total > MAX_TOTAL_ITERATIONS:
        raise ProblemError(
            f"{count} {what} × max_iterations {settings.max_iterations} = {total} iterations; at most "
            f"{MAX_TOTAL_ITERATIONS} in one command (fewer {what} or a lower max_iterations)",
            key="max_iterations",
            value=settings.max_iterations,
            source=source,
        )
