"""Strict checks of user-given values, one per kind, for the core, the file layer and plugins.

The one owner of what a number, a whole number, a flag, a vector and a control basis's
harmonics are: a bool is not a number, a string is not a number, an integer too large for a
float is refused rather than overflowing, and nothing non-finite passes (unless asked).  Each
check raises :class:`~mobile_ik.errors.ProblemError` naming the key it was given (relative to
the object being built, e.g. ``"length"`` for a platform parameter); the predicates
(:func:`is_number`, :func:`is_whole_number`, :func:`is_finite_number`) serve a caller whose
message names more than one key (a reach grid's text, a CSV cell).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError

__all__ = [
    "MAX_VECTOR_LENGTH",
    "flag",
    "harmonics",
    "is_finite_number",
    "is_number",
    "is_whole_number",
    "number",
    "vector",
    "whole_number",
]

FloatArray = NDArray[np.float64]

#: Entries a vector may have (a longer one is refused before it is converted).
MAX_VECTOR_LENGTH = 10_000

_NUMBER_TYPES = (int, float, np.integer, np.floating)


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number type (``bool`` is not)."""
    return isinstance(value, _NUMBER_TYPES) and not isinstance(value, (bool, np.bool_))


def is_whole_number(value: Any) -> bool:
    """Whether ``value`` is an integer type (``bool`` is not; neither is the float ``3.0``)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def is_finite_number(value: Any) -> TypeGuard[float]:
    """Whether ``value`` is a number (:func:`is_number`) whose float is finite (for a type
    checker: a float, as an int or a NumPy number acts)."""
    if not is_number(value):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an int beyond the float range
        return False


def number(
    value: Any, key: str, *, positive: bool = False, at_most: float | None = None, finite: bool = True
) -> float:
    """``value`` as a finite float; ``positive``: > 0; ``at_most``: ≤ that bound; ``finite=False``:
    inf and NaN pass (a file's number that may be undefined); an int beyond the float range never does."""
    if not is_number(value):
        raise ProblemError("must be a number", key=key, value=value)
    try:
        out = float(value)
    except OverflowError:
        raise ProblemError("must be a finite number", key=key, value=value) from None
    if finite and not math.isfinite(out):
        raise ProblemError("must be finite", key=key, value=value)
    if positive and not out > 0:
        raise ProblemError("must be > 0", key=key, value=value)
    if at_most is not None and out > at_most:
        raise ProblemError(f"must be ≤ {at_most:g}", key=key, value=value)
    return out


def whole_number(value: Any, key: str, *, minimum: int = 1, at_most: int | None = None) -> int:
    """``value`` as an int ≥ ``minimum`` (and ≤ ``at_most``); floats such as 3.0 are refused.

    The message names the whole range: ``must be a whole number ≥ 1``, or with ``at_most``
    ``must be a whole number in 0..50``.
    """
    if not is_whole_number(value) or value < minimum or (at_most is not None and value > at_most):
        span = f"≥ {minimum}" if at_most is None else f"in {minimum}..{at_most}"
        raise ProblemError(f"must be a whole number {span}", key=key, value=value)
    return int(value)


def flag(value: Any, key: str) -> bool:
    """``value`` as a bool: ``True`` or ``False`` only (``1`` and ``"yes"`` are refused)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ProblemError("must be true or false", key=key, value=value)
    return bool(value)


def harmonics(
    value: Any,
    key: str = "harmonics",
    *,
    controls: int | None = None,
    at_most: int | None = None,
    max_controls: int | None = None,
) -> tuple[int, ...]:
    """``value`` as the harmonics ``s_i`` of a control basis: a non-empty list of whole numbers
    ≥ 0 (each ≤ ``at_most``; at most ``max_controls`` of them; exactly ``controls``, if given).

    The one harmonics check: :class:`~mobile_ik.controls.FourierBasis`,
    :meth:`~mobile_ik.problem.Problem.create` and a platform's generated kernels use it.
    """
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ProblemError("must be a list of whole numbers", key=key, value=value)
    if not value:
        raise ProblemError("at least one control is needed", key=key, value=[])
    if len(value) > min(max_controls or MAX_VECTOR_LENGTH, MAX_VECTOR_LENGTH):
        raise ProblemError(f"{len(value)} controls are too many", key=key)
    out = tuple(whole_number(h, f"{key}[{i}]", minimum=0, at_most=at_most) for i, h in enumerate(value))
    if controls is not None and len(out) != controls:
        raise ProblemError(
            f"needs {controls} entries (one per control), got {len(out)}", key=key, value=list(out)
        )
    return out


def vector(
    value: Any, key: str, length: int | None = None, what: str = "", *, bound: float | None = None
) -> FloatArray:
    """``value`` as a 1-D float array of finite numbers (``length`` entries, if given; each
    within ``±bound``, if given).

    ``what`` is appended to the length message, e.g. ``" (states x, y, theta)"``.
    """
    if isinstance(value, np.ndarray):
        if value.ndim != 1 or not (np.issubdtype(value.dtype, np.number) and value.dtype != np.bool_):
            raise ProblemError("must be a list of numbers", key=key, value=value.tolist())
        items: Sequence[Any] = value.tolist()
    elif isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ProblemError("must be a list of numbers", key=key, value=value)
    else:
        items = value
    if len(items) > MAX_VECTOR_LENGTH:
        raise ProblemError(f"has {len(items)} entries; at most {MAX_VECTOR_LENGTH} are accepted", key=key)
    if not all(is_number(item) for item in items):
        raise ProblemError("must be a list of numbers", key=key, value=list(items))
    try:
        arr = np.array([float(item) for item in items], dtype=float)
    except OverflowError:
        raise ProblemError("must be finite numbers", key=key, value=list(items)) from None
    if not np.all(np.isfinite(arr)):
        raise ProblemError("must be finite numbers", key=key, value=list(items))
    if length is not None and arr.size != length:
        raise ProblemError(f"needs {length} entries{what}, got {arr.size}", key=key, value=list(items))
    if bound is not None and arr.size and float(np.max(np.abs(arr))) > bound:
        i = int(np.argmax(np.abs(arr)))
        raise ProblemError(f"must be within ±{bound:g}", key=f"{key}[{i}]", value=float(arr[i]))
    return arr
