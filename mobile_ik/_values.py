"""Equality of the value types that hold arrays (:class:`~mobile_ik.Result`,
:class:`~mobile_ik.PathResult`, :class:`~mobile_ik.Motion`).

A dataclass's generated ``__eq__`` compares its fields as a tuple, which raises on NumPy arrays
(``bool`` of an array of many entries is ambiguous).  These value types compare by value
instead: two are equal when they are of the same class and every field is — an array when its
shape and dtype are the same and every entry is equal, NaN equal to NaN (a result's undefined
numbers, such as the orientation error of a position task); a float the same way.  A leaf
module: it imports nothing of the package.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

__all__ = ["fields_equal", "same_value"]


def same_value(a: Any, b: Any) -> bool:
    """Whether ``a`` and ``b`` are equal by value: arrays entry by entry (same shape and dtype,
    NaN equal to NaN), floats with NaN equal to NaN, tuples and lists item by item, anything else
    by ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return False
        if a.shape != b.shape or a.dtype != b.dtype:
            return False
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(map(same_value, a, b))
    return bool(a == b)


def fields_equal(a: Any, b: Any) -> bool:
    """Whether two dataclasses of one class are equal, every field :func:`same_value`."""
    return a is b or all(same_value(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
