"""Joint limits and platform state bounds: how a solve treats them, and what a result reports.

``[arm] limits`` (:data:`MODES`):

* ``"enforce"``: iterates stay inside the joints' position limits (each trial point is
  projected onto the box of the limits); the default of the algorithms that can
  (``auto``, ``newton``, ``pseudoinverse``);
* ``"check"``: the solve ignores them and the result reports the violations; the default of
  the paper's algorithms (``discrete``, ``continuous``, ``reduced``), which cannot bound
  their steps;
* ``"ignore"``: neither (the result's ``limits`` entry stays empty).

Joint limits come from the URDF (a continuous joint has none).  A platform may declare
bounds on its state (:meth:`mobile_ik.Platform.state_bounds`, e.g. the car's steering
angle); they are checked along the trajectory ``q(t)`` at every step of the solver's
compiled integration of the returned iterate (its extremes are recorded as it steps) and
re-checked at 1,001 times of the independent integration by :func:`mobile_ik.verify`, in every
mode but ``"ignore"``, and reported the same way.  Under ``"enforce"`` the avoiding algorithms
(``auto``, ``pseudoinverse``, ``level-search``) also keep them over the whole motion, by the
penalty integral of docs/design.md §1.11.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import printable

if TYPE_CHECKING:
    from .arm import Arm
    from .platforms import Platform

__all__ = [
    "MODES",
    "Violation",
    "extreme_violations",
    "joint_violations",
    "sampled_extremes",
    "violations",
    "wrapped",
]

FloatArray = NDArray[np.float64]

#: ``[arm] limits`` values.
MODES = ("enforce", "check", "ignore")


@dataclass(frozen=True)
class Violation:
    """A joint outside its limits at the solution, or a platform state outside its bounds.

    Attributes:
        kind: ``"joint"`` or ``"state"``.
        name: the joint's URDF name, or the state's name (``"phi"``).
        value: the joint position, or the state's worst value along the trajectory.
        lower: the lower limit.
        upper: the upper limit.
        time: when a state is at its worst (None for a joint).
    """

    kind: str
    name: str
    value: float
    lower: float
    upper: float
    time: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``time`` null for a joint)."""
        return {
            "kind": self.kind,
            "name": self.name,
            "value": self.value,
            "lower": self.lower,
            "upper": self.upper,
            "time": self.time,
        }

    def __str__(self) -> str:
        when = "" if self.time is None else f" at t = {self.time:.4g} s"
        bounds = f"[{self.lower:.6g}, {self.upper:.6g}]"
        return f"{self.kind} {printable(self.name)} = {self.value:.6g}{when} outside {bounds}"


def joint_violations(arm: Arm, x: FloatArray) -> list[Violation]:
    """The joints of ``x`` outside the arm's limits, in joint order."""
    names, lower, upper = arm.joint_names, arm.lower, arm.upper
    outside = (x < lower) | (x > upper)
    if not outside.any():  # mostly: a few µs less than the empty list below (a batch checks thousands)
        return []
    return [
        Violation("joint", names[j], float(x[j]), float(lower[j]), float(upper[j]))
        for j in np.flatnonzero(outside)
    ]


def sampled_extremes(times: FloatArray, qs: FloatArray) -> FloatArray:
    """The extremes of sampled states ``qs`` (k × n) at ``times``, in the integrator's form:
    rows least value, when, greatest value, when (4 × n); of a stack of them (N × k × n), one
    such block each (N × 4 × n)."""
    low, high = np.argmin(qs, axis=-2), np.argmax(qs, axis=-2)
    least = np.take_along_axis(qs, low[..., None, :], axis=-2)[..., 0, :]
    most = np.take_along_axis(qs, high[..., None, :], axis=-2)[..., 0, :]
    return np.stack([least, times[low], most, times[high]], axis=-2)


def extreme_violations(
    state: tuple[str, ...], bounds: Mapping[str, tuple[float, float]], extremes: FloatArray
) -> list[Violation]:
    """Per bounded state, its worst excursion outside its bounds along ``q(t)``, if any, from
    the extremes of ``q(t)`` (rows: min, t_min, max, t_max; :func:`sampled_extremes`, or as the
    compiled integrator records them over its steps)."""
    out = []
    for name, (low, high) in bounds.items():
        i = state.index(name)
        below, above = low - extremes[0, i], extremes[2, i] - high
        if max(below, above) > 0.0:
            row = 0 if below >= above else 2
            out.append(
                Violation("state", name, float(extremes[row, i]), low, high, float(extremes[row + 1, i]))
            )
    return out


def violations(
    arm: Arm,
    platform: Platform,
    x: FloatArray,
    extremes: FloatArray,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> tuple[Violation, ...]:
    """What a result reports: the joints of ``x`` outside their limits, then the platform's
    states whose extremes along ``q(t)`` leave their bounds (``bounds``: the problem's,
    :meth:`mobile_ik.Problem.state_bounds`; default the platform's own)."""
    found = joint_violations(arm, x)
    found += extreme_violations(
        platform.state, platform.state_bounds() if bounds is None else bounds, extremes
    )
    return tuple(found)


def wrapped(angle: FloatArray) -> FloatArray:
    """Angles wrapped to (−π, π]."""
    out = np.asarray(np.remainder(angle + math.pi, 2.0 * math.pi) - math.pi, dtype=float)
    out[out == -math.pi] = math.pi
    return out
