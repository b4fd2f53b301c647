"""The level search's design of starts: the Halton sequence over each free joint's range, the
coupled joints' in a share of the points evenly in ``log |x|`` on each side of their pole
(docs/design.md §1.10)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..problem import Problem

__all__ = [
    "COUPLED_REACH",
    "POLE_FLOOR",
    "POLE_SHARE",
    "PRISMATIC_RANGE",
    "coupled_design",
    "design",
    "design_ranges",
    "halton",
    "prismatic",
    "toward_poles",
]

FloatArray = NDArray[np.float64]

#: The design's range of a prismatic joint without nearer URDF limits, metres (± this).
PRISMATIC_RANGE = 2.0
#: A coupled joint's range is this many times another's (``±3π``, ``±6`` m): on a level its
#: coefficients are ``c / w(x)``, small far from the pole, and solutions lie there too.
COUPLED_REACH = 3.0
#: The design's least ``|x|`` of a coupled joint (rad or m): near the pole its coefficients are
#: large (a start beyond ``LARGEST_CONTROL`` is skipped by the search).
POLE_FLOOR = 0.01
#: The share of the design's points whose coupled joints lie evenly in ``log |x|`` (the others
#: evenly in ``x``), chosen by a further Halton coordinate: a quarter found most of the random
#: problems' solutions near the poles without delaying the real arms', away from them (§1.10).
POLE_SHARE = 0.25


def design(start: int, count: int, dims: int) -> FloatArray:
    """Points ``start … start + count − 1`` of the search's design in ``[0, 1)^dims``."""
    return halton(start, count, dims)


@functools.lru_cache(maxsize=256)
def halton(start: int, count: int, dims: int) -> FloatArray:
    """Points ``start … start + count − 1`` of the Halton sequence in ``[0, 1)^dims`` (the radical
    inverses of the index in the first ``dims`` primes), as :class:`scipy.stats.qmc.Halton`
    without scrambling gives them (tested equal); computed here because importing
    ``scipy.stats`` takes about 0.6 s, more than a whole solve process should.  Read-only, and
    kept for the next search of as many joints (the same blocks of points every search).
    """
    index = np.arange(start, start + count, dtype=np.int64)
    out = np.empty((count, dims))
    for k, base in enumerate(_primes(dims)):
        value, scale, rest = np.zeros(count), 1.0 / base, index.copy()
        while rest.any():
            value += scale * (rest % base)
            rest //= base
            scale /= base
        out[:, k] = value
    out.setflags(write=False)
    return out


def _primes(count: int) -> list[int]:
    """The first ``count`` primes."""
    found: list[int] = []
    candidate = 2
    while len(found) < count:
        if all(candidate % p for p in found if p * p <= candidate):
            found.append(candidate)
        candidate += 1
    return found


def design_ranges(
    problem: Problem, box: tuple[FloatArray, FloatArray] | None, coupled: Sequence[int] = ()
) -> tuple[FloatArray, FloatArray]:
    """Each joint's range in the design: ``[−π, π]`` or ``±PRISMATIC_RANGE``, ``COUPLED_REACH``
    times that for the ``coupled`` joints, cut to its URDF limits and to ``box`` (the joints'
    enforced limits), or these where they lie outside it."""
    arm = problem.arm
    reach = np.where(prismatic(problem), PRISMATIC_RANGE, math.pi)
    reach[list(coupled)] *= COUPLED_REACH
    lower, upper = np.maximum(-reach, arm.lower), np.minimum(reach, arm.upper)
    empty = ~(lower < upper)  # limits away from the range: the limits themselves, or around x0
    x0 = problem.x0
    lower[empty] = np.where(np.isfinite(arm.lower), arm.lower, x0 - reach)[empty]
    upper[empty] = np.where(np.isfinite(arm.upper), arm.upper, x0 + reach)[empty]
    if box is not None:
        lower, upper = np.maximum(lower, box[0]), np.minimum(upper, box[1])
    return lower, upper


def coupled_design(u: FloatArray, choice: FloatArray, lower: float, upper: float) -> FloatArray:
    """A coupled joint's design from coordinates ``u`` in ``[0, 1)`` on its range ``[lower,
    upper]``: :func:`toward_poles` at the points whose further coordinate ``choice`` is below
    :data:`POLE_SHARE`, evenly over the range at the others."""
    evenly = lower + u * (upper - lower)
    return np.where(choice < POLE_SHARE, toward_poles(u, lower, upper), evenly)


def toward_poles(u: FloatArray, lower: float, upper: float) -> FloatArray:
    """Design coordinates ``u`` in ``[0, 1)`` on a coupled joint's range ``[lower, upper]``,
    evenly in ``log |x|`` down to ``POLE_FLOOR`` from its pole at 0: ``u < ½`` on the negative
    side, ``u ≥ ½`` on the positive one, each from the pole outwards (a range on one side of 0
    takes all of ``u`` there)."""
    if lower >= 0.0 or upper <= 0.0:
        sign = 1.0 if lower >= 0.0 else -1.0
        near, far = sorted((abs(lower), abs(upper)))
        return sign * _logarithmic(u, max(near, POLE_FLOOR), far)
    negative = u < 0.5
    t = np.abs(2.0 * u - 1.0)
    return np.where(negative, -_logarithmic(t, POLE_FLOOR, -lower), _logarithmic(t, POLE_FLOOR, upper))


def _logarithmic(t: FloatArray, near: float, far: float) -> FloatArray:
    """``near (far / near)^t``: ``t`` in ``[0, 1]`` evenly in ``log`` from ``near`` to ``far``
    (``near`` itself where ``far`` is nearer)."""
    return near * (max(far, near) / near) ** t


def prismatic(problem: Problem) -> NDArray[np.bool_]:
    """Which joints of the problem's arm are prismatic (Pinocchio's joint models)."""
    model = problem.arm.model
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    return np.array(["JointModelP" in k and "Planar" not in k for k in kinds], dtype=bool)
