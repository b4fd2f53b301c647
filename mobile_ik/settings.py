"""The value types every layer may use: how to solve (:class:`SolverSettings`, the option
schema), how a solve ended (:class:`Status`), and the repeatability threshold.

A leaf module: it imports only :mod:`mobile_ik.errors` and :mod:`mobile_ik.validate`. The
algorithms themselves (:mod:`mobile_ik.algorithms`) sit above it; what settings validation
needs of them — their names and the options each takes — is data here, and the algorithm
table checks at import that it runs exactly these algorithms.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

from .errors import ProblemError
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
    "OPTIONS",
    "PROJECTIONS",
    "REPEATABLE_DRIFT",
    "SETTINGS_FIELDS",
    "SolverSettings",
    "Status",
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
#: Each algorithm :func:`mobile_ik.solve` runs (the default first) and the options of
#: :data:`OPTIONS` it takes; the algorithm table (:mod:`mobile_ik.algorithms`) holds the rest.
ALGORITHM_OPTIONS: dict[str, frozenset[str]] = {
    "auto": frozenset({"search_starts"}),
    "level-search": frozenset({"search_starts"}),
    "newton": frozenset(),
    "pseudoinverse": frozenset(),
    "discrete": frozenset({"gamma", "projection"}),
    "continuous": frozenset({"gamma"}),
    "reduced": frozenset({"gamma"}),
}
#: Names of the algorithms :func:`mobile_ik.solve` runs (``[solver] algorithm``), the default first.
ALGORITHMS = tuple(ALGORITHM_OPTIONS)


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

    Attributes:
        algorithm: one of :data:`ALGORITHMS`; default ``"auto"``.
        gamma: the gain γ > 0 of the paper's algorithms (eqs. 15, 17, 19); None: their
            default :data:`DEFAULT_GAMMA`.  Refused for the others.
        projection: ``discrete`` only: ``"none"`` (the paper's scheme, the default) or
            ``"orthogonal"`` (each iterate projected onto the initial invariant manifold).
        search_starts: ``auto`` and ``level-search``: the starts the search of the start's
            invariant level may try, a whole number in 1 … :data:`MAX_STARTS`; None: their
            default :data:`DEFAULT_STARTS`.  Refused for the others.
        tolerance: stop when ``|K(z) − y_d| < tolerance`` (Euclidean norm, metres).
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
        if not isinstance(self.algorithm, str) or self.algorithm not in ALGORITHM_OPTIONS:
            raise ProblemError(
                f"unknown algorithm; available: {', '.join(ALGORITHMS)}",
                key="algorithm",
                value=self.algorithm,
            )
        takes = ALGORITHM_OPTIONS[self.algorithm]
        for option in OPTIONS:
            if getattr(self, option) is not None and option not in takes:
                users = ", ".join(name for name, its in ALGORITHM_OPTIONS.items() if option in its)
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
        if self.search_starts is not None:
            whole_number(self.search_starts, "search_starts", at_most=MAX_STARTS)
        for name in ("tolerance", "rtol", "atol"):
            object.__setattr__(self, name, number(getattr(self, name), name, positive=True))
        for name, (low, high) in INTEGRATOR_TOLERANCES.items():
            if not low <= getattr(self, name) <= high:
                raise ProblemError(
                    f"must be within [{low:g}, {high:g}] (the integrator's range)",
                    key=name,
                    value=getattr(self, name),
                )
        whole_number(self.max_iterations, "max_iterations", at_most=MAX_ITERATIONS)

    @property
    def effective_gamma(self) -> float:
        """The gain γ the paper's algorithms use: :attr:`gamma`, or :data:`DEFAULT_GAMMA` where
        it is not given."""
        return DEFAULT_GAMMA if self.gamma is None else self.gamma

    @property
    def gain(self) -> float:
        """Deprecated: :attr:`effective_gamma` (one setting, one name)."""
        warnings.warn(
            "SolverSettings.gain is deprecated; use SolverSettings.effective_gamma",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.effective_gamma

    def to_dict(self) -> dict[str, Any]:
        """The ``[solver]`` table (options not given are left out)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}

    def with_changes(self, **changes: Any) -> SolverSettings:
        """These settings with some fields changed; a new ``algorithm`` drops the options of
        the old one that it does not take (options given in ``changes`` are checked)."""
        current = self.to_dict()
        algorithm = changes.get("algorithm", self.algorithm)
        if algorithm in ALGORITHM_OPTIONS and algorithm != self.algorithm:
            takes = ALGORITHM_OPTIONS[algorithm]
            current = {k: v for k, v in current.items() if k not in OPTIONS or k in takes}
        return SolverSettings(**{**current, **changes})


#: The keys of a ``[solver]`` table.
SETTINGS_FIELDS = tuple(f.name for f in fields(SolverSettings))
