"""The generic extended-Jacobian engine (eqs. 8, 10, 14).

``J^{E#} η = [DH; J]^{-1} (0, η)`` for any augmenting map; the engine never asks which
map it runs.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from .errors import MobileIKError
from .kinematics import Evaluation
from .maps import AugmentingMap

__all__ = ["SINGULAR_CONDITION", "SingularError", "extended_inverse", "extended_jacobian"]

FloatArray = NDArray[np.float64]

#: A square matrix whose 1-norm condition number exceeds this is treated as singular.
SINGULAR_CONDITION = 1e12


class SingularError(MobileIKError):
    """The extended Jacobian (or the reduced matrix ``E``) is singular at the iterate."""

    def __init__(self, what: str, condition: float) -> None:
        self.condition = condition
        super().__init__(f"{what} is singular (condition number {condition:.3g})")


def solve_checked(matrix: FloatArray, rhs: FloatArray, what: str) -> FloatArray:
    """``matrix⁻¹ rhs``, raising :class:`SingularError` for an ill-conditioned matrix.

    The test is the 1-norm condition number ``‖M‖₁ ‖M⁻¹‖₁`` against
    :data:`SINGULAR_CONDITION` (non-finite entries count as singular).
    """
    try:
        inverse = np.linalg.inv(matrix)
    except np.linalg.LinAlgError:
        raise SingularError(what, float("inf")) from None
    condition = float(np.abs(matrix).sum(axis=0).max() * np.abs(inverse).sum(axis=0).max())
    if not condition < SINGULAR_CONDITION:
        raise SingularError(what, condition)
    return cast(FloatArray, inverse @ rhs)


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
