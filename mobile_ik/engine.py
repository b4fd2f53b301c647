"""The generic extended-Jacobian engine (eqs. 8, 10, 14).

``J^{E#} η = [DH; J]^{-1} (0, η)`` for any augmenting map; the engine never asks which
map it runs.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from .errors import MobileIKError
from .kinematics import Evaluation
from .maps import AugmentingMap

__all__ = ["SINGULAR_CONDITION", "SingularError", "extended_inverse", "extended_jacobian"]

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

    LAPACK's LU factorisation (``dgetrf``) and 1-norm condition estimate (``dgecon``):
    a matrix whose estimated condition number exceeds :data:`SINGULAR_CONDITION`, or
    with non-finite entries, is singular.
    """
    lu, piv, info = lapack.dgetrf(matrix)
    if info > 0:
        raise SingularError(what, float("inf"))
    rcond, _ = lapack.dgecon(lu, lapack.dlange("1", matrix), norm="1")
    if not rcond * SINGULAR_CONDITION > 1.0:
        raise SingularError(what, 1.0 / rcond if rcond > 0 else float("inf"))
    solution, _ = lapack.dgetrs(lu, piv, rhs)
    return cast(FloatArray, solution)


def extended_jacobian(hmap: AugmentingMap, evaluation: Evaluation) -> FloatArray:
    """``J̄ = [DH; J]``, square of size s + p (eq. 8)."""
    return np.vstack([hmap.jacobian(evaluation.z), evaluation.J])


def extended_inverse(hmap: AugmentingMap, evaluation: Evaluation, eta: FloatArray) -> FloatArray:
    """``J^{E#} η = J̄^{-1} (0, η)`` (eq. 10).

    Raises:
        SingularError: where ``J̄`` is not invertible.
    """
    jbar = extended_jacobian(hmap, evaluation)
    rhs = np.zeros(jbar.shape[0])
    rhs[-eta.size :] = eta
    return solve_checked(jbar, rhs, "the extended Jacobian")


def direction(hmap: AugmentingMap, evaluation: Evaluation, eta: FloatArray) -> FloatArray:
    """``J^{E#} η``, by the map's structured formula when it has one, else generically."""
    structured = getattr(hmap, "structured_direction", None)
    if structured is not None:
        return np.asarray(structured(evaluation, eta), dtype=float)
    return extended_inverse(hmap, evaluation, eta)
