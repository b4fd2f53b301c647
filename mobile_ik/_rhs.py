"""Calling a right-hand side from compiled code: by its address, as a first-class ``cfunc``, or
penalised (:mod:`._penalty`); and the states its step-size control counts.  Used by the
integrator (:mod:`._kernel`) and its generated stages (:mod:`._dop853`).
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.extending import overload

from ._calls import call_address
from ._penalty import _penalty

__all__ = ["call_rhs", "controlled_states"]


def call_rhs(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    """``rhs(t, y, prm, dy, work)`` for an address or a first-class cfunc (compiled only)."""
    raise NotImplementedError("only callable from compiled code")


@overload(call_rhs, inline="always")
def _call_rhs_overload(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    if isinstance(rhs, types.Array):  # a penalised right-hand side (:func:`penalised`)

        def penalised(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
            call_address(np.int64(rhs[0]), t, y, prm, dy, work)
            _penalty(rhs, y, dy)

        return penalised
    if isinstance(rhs, types.Integer):

        def by_address(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
            call_address(rhs, t, y, prm, dy, work)

        return by_address

    def first_class(rhs, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
        rhs(t, y.ctypes, prm.ctypes, dy.ctypes, work.ctypes)

    return first_class


def controlled_states(rhs, size):  # type: ignore[no-untyped-def]
    """The leading states the step-size control's error norm counts (compiled only): all of
    them, or of a penalised state ``(q, vec S, ξ, ∂ξ/∂λ)`` the ``(q, vec S)``.  The penalty ``ξ``'s
    local error is bounded too, but not counted in the norm's size, and its sensitivity's is
    not bounded: where the penalty is zero along the motion, the steps are those of the plain
    integration to the bit, and where it is not, they are shortened where ``ξ`` needs it."""
    raise NotImplementedError("only callable from compiled code")


@overload(controlled_states, inline="always")
def _controlled_overload(rhs, size):  # type: ignore[no-untyped-def]
    if isinstance(rhs, types.Array):

        def penalised(rhs, size):  # type: ignore[no-untyped-def]
            n = int(rhs[2])
            return size - 1 - (size - n - 1) // (n + 1)

        return penalised
    return lambda rhs, size: size
