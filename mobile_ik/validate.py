"""Strict checks of user-given numbers and vectors, for the core and for plugins.

A bool is not a number, a string is not a number, an integer too large for a float is
refused rather than overflowing, and nothing non-finite passes.  Each check raises
:class:`~mobile_ik.errors.ProblemError` naming the key it was given (relative to the
object being built, e.g. ``"length"`` for a platform parameter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError

__all__ = ["MAX_VECTOR_LENGTH", "is_number", "number", "vector", "whole_number"]

FloatArray = NDArray[np.float64]

#: Entries a vector may have (a longer one is refused before it is converted).
MAX_VECTOR_LENGTH = 10_000

_NUMBER_TYPES = (int, float, np.integer, np.floating)


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number type (``bool`` is not)."""
    return isinstance(value, _NUMBER_TYPES) and not isinstance(value, (bool, np.bool_))


def number(value: Any, key: str, *, positive: bool = False, at_most: float | None = None) -> float:
    """``value`` as a finite float; ``positive``: > 0; ``at_most``: ≤ that bound."""
    if not is_number(value):
        raise ProblemError("must be a number", key=key, value=value)
    try:
        out = float(value)
    except OverflowError:
        raise ProblemError("must be a finite number", key=key, value=value) from None
    if not math.isfinite(out):
        raise ProblemError("must be finite", key=key, value=value)
    if positive and not out > 0:
        raise ProblemError("must be > 0", key=key, value=value)
    if at_most is not None and out > at_most:
        raise ProblemError(f"must be ≤ {at_most:g}", key=key, value=value)
    return out


def whole_number(value: Any, key: str, *, minimum: int = 1, at_most: int | None = None) -> int:
    """``value`` as an int ≥ ``minimum`` (and ≤ ``at_most``); floats such as 3.0 are refused."""
    if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
        raise ProblemError(f"must be a whole number ≥ {minimum}", key=key, value=value)
    if value < minimum:
        raise ProblemError(f"must be a whole number ≥ {minimum}", key=key, value=value)
    if at_most is not None and value > at_most:
        raise ProblemError(f"must be ≤ {at_most}", key=key, value=value)
    return int(value)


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
