"""The checked linear solve: LU with a condition estimate (compiled, :mod:`mobile_ik._lapack`),
never a silent NaN.  The engine solves the extended Jacobian with it where the map has no
structured solve, and the level search the matrix ``E`` of eq. (16); the coupling maps' structured
solve calls the same routines, and the other phases of the algorithms solve in their own
compiled steps (:mod:`mobile_ik.algorithms._steps`)."""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from ._lapack import CHECKED_LU, checked_lu_solve
from .errors import MobileIKError

__all__ = ["SINGULAR_CONDITION", "SingularError", "check_condition", "solve_checked"]

FloatArray = NDArray[np.float64]

#: A square matrix whose (estimated) 1-norm condition number exceeds this is singular.
SINGULAR_CONDITION = 1e12


class SingularError(MobileIKError):
    """The extended Jacobian (or the reduced matrix ``E``) is singular at the iterate."""

    def __init__(self, what: str, condition: float) -> None:
        self.condition = condition
        super().__init__(f"{what} is singular (condition number {condition:.3g})")


def solve_checked(matrix: FloatArray, rhs: FloatArray, what: str) -> FloatArray:
    """``matrix⁻¹ rhs``, raising :class:`SingularError` for an ill-conditioned matrix.

    LAPACK's LU factorisation (``dgetrf``) and 1-norm condition estimate (``dgecon``),
    called from compiled code (:func:`mobile_ik._lapack.checked_lu_solve`): a matrix whose
    estimated condition number exceeds :data:`SINGULAR_CONDITION`, or with non-finite
    entries, is singular.
    """
    solution, rcond = checked_lu_solve(
        *CHECKED_LU, np.asarray(matrix, dtype=float), np.asarray(rhs, dtype=float)
    )
    check_condition(rcond, what)
    return cast(FloatArray, solution)


def check_condition(rcond: float, what: str) -> None:
    """Raise :class:`SingularError` for a reciprocal condition estimate ``rcond`` (of
    :func:`mobile_ik._lapack.checked_lu_solve`) beyond :data:`SINGULAR_CONDITION`."""
    if not rcond * SINGULAR_CONDITION > 1.0:
        raise SingularError(what, 1.0 / rcond if rcond > 0 else float("inf"))
