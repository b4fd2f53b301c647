"""One input's lean record: what a user of a batch needs of its result, without the iterates.

A batch file (``mobile-ik batch``, :mod:`mobile_ik.files.batch_records`) holds the problem and
the solver settings once and a :class:`BatchRecord` per input; ``--full`` writes whole results
instead, one a line, as files did before lean records.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .._values import fields_equal
from ..limits import Violation
from ..obstacles import Clearance
from ..problem import Problem
from ..results import Result, Search
from ..settings import REPEATABLE_DRIFT, SolverSettings, Status

__all__ = ["BatchRecord"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BatchRecord:
    """An input's result, lean: its status, errors, answer, drift, search and clearance.

    Attributes:
        input: the input's number in the batch (0-based, input order).
        status, iterations, error, verified_error, position_error, orientation_error,
        verified_position_error, verified_orientation_error, limits, search, clearance,
        verified_clearance, seconds, message: as the :class:`~mobile_ik.Result`'s.
        lam: control coefficients λ.
        x: joint positions.
        q_final: platform state ``q(T)``.
        final_drift: ``‖H(z) − H(z0)‖∞`` at the answer.
        manifold_drift: its largest value over the iterates.
        problem: the input's problem (its target and start; shared otherwise).
        settings: the solver settings of every input.
    """

    input: int
    status: Status
    iterations: int
    error: float
    verified_error: float | None
    position_error: float
    orientation_error: float | None
    verified_position_error: float | None
    verified_orientation_error: float | None
    lam: FloatArray
    x: FloatArray
    q_final: FloatArray
    final_drift: float
    manifold_drift: float
    limits: tuple[Violation, ...]
    search: Search | None
    clearance: Clearance | None
    verified_clearance: Clearance | None
    seconds: float
    message: str
    problem: Problem = field(repr=False)
    settings: SolverSettings = field(repr=False)

    def __post_init__(self) -> None:
        for name in ("lam", "x", "q_final"):
            getattr(self, name).setflags(write=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BatchRecord):
            return NotImplemented
        return fields_equal(self, other)

    @classmethod
    def of(cls, result: Result, input: int) -> BatchRecord:
        """The lean record of input ``input``'s ``result``."""
        return cls(
            input=input,
            status=result.status,
            iterations=result.iterations,
            error=result.error,
            verified_error=result.verified_error,
            position_error=result.position_error,
            orientation_error=result.orientation_error,
            verified_position_error=result.verified_position_error,
            verified_orientation_error=result.verified_orientation_error,
            lam=result.lam,
            x=result.x,
            q_final=result.q_final,
            final_drift=result.final_drift,
            manifold_drift=result.manifold_drift,
            limits=result.limits,
            search=result.search,
            clearance=result.clearance,
            verified_clearance=result.verified_clearance,
            seconds=result.seconds,
            message=result.message,
            problem=result.problem,
            settings=result.settings,
        )

    @property
    def converged(self) -> bool:
        """Whether the tolerance was reached."""
        return self.status is Status.CONVERGED

    @property
    def repeatable(self) -> bool:
        """Whether the answer lies on the start's level (final drift ≤ 1e-9)."""
        return bool(self.final_drift <= REPEATABLE_DRIFT)

    @property
    def found_by(self) -> str:
        """How the answer was found: ``"continuation from input i"`` (a batch's continuation on
        the shared level, :mod:`mobile_ik.batch`) or ``"solve from z0"``."""
        origin = None if self.search is None else self.search.origin
        return "solve from z0" if origin is None else f"continuation from input {origin}"

    @property
    def z(self) -> FloatArray:
        """The answer ``(λ, x)``."""
        return np.concatenate([self.lam, self.x])
