"""Time laws: when a motion passes each point of its path, and the least duration under limits.

The platform is driftless (``q̇ = G(q) u``), so any increasing ``s(t)`` from ``s(0) = 0`` to
``s(D) = T`` keeps the path (docs/design.md §1.12): ``q(t) = q_path(s(t))``, the controls
``u_path(s(t)) ṡ(t)``, the arm's joints ``x0 + (s/T)(x − x0)``.  A law is
``s(t) = T φ(t / D)`` for a shape ``φ`` on ``[0, 1]`` with ``φ(0) = 0`` and ``φ(1) = 1``:

* ``linear``: ``φ(τ) = τ`` (the path's own timing when ``D = T``; the default);
* ``rest``: the quintic ``φ(τ) = τ³ (10 − 15 τ + 6 τ²)``, ``φ'(τ) = 30 τ² (1 − τ)²``,
  ``φ''(τ) = 60 τ (1 − τ)(1 − 2 τ)``: ``ṡ = s̈ = 0`` at both ends, so every velocity starts and
  ends at exactly zero; its peak rate is ``φ'(1/2) = 15/8``.

Every velocity of the motion is a path quantity times ``ṡ = (T/D) φ'(τ)``, every acceleration
of the joints one times ``s̈ = (T/D²) φ''(τ)``: at fixed ``τ`` samples a velocity scales as
``1/D`` and an acceleration as ``1/D²``, and :func:`least_duration` is a maximum over the path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError
from .validate import number

if TYPE_CHECKING:
    from .problem import Problem

__all__ = [
    "FIT_MARGIN",
    "MAX_DURATION",
    "TIME_LAWS",
    "Limit",
    "Timing",
    "duration",
    "least_duration",
    "time_law",
    "timing",
]

FloatArray = NDArray[np.float64]

#: The time laws by name, and what each is (written into a motion file's header).
TIME_LAWS = {
    "linear": "linear: s(t) = T t / D",
    "rest": (
        "rest to rest: s(t) = T phi(t / D), phi(r) = r^3 (10 - 15 r + 6 r^2), "
        "ds/dt = d2s/dt2 = 0 at both ends"
    ),
}
#: The share a fitted duration exceeds the least one by (rounding in the rescaled motion's
#: arithmetic, a few 1e-16, must not put the binding sample over its bound).
FIT_MARGIN = 1e-12
#: The longest duration accepted, seconds (a day).
MAX_DURATION = 86_400.0


@dataclass(frozen=True)
class Timing:
    """A time law sampled at N evenly spaced times of ``[0, D]``.

    Attributes:
        t: the times, seconds, ``0 … D`` (N,).
        s: the path time ``s(t)``, ``0 … T`` (N,), increasing.
        rate: ``ṡ(t)`` (N,), dimensionless.
        acceleration: ``s̈(t)`` (N,), 1/s.
        law: the law's name (a key of :data:`TIME_LAWS`).
    """

    t: FloatArray
    s: FloatArray
    rate: FloatArray
    acceleration: FloatArray
    law: str


def time_law(name: object, key: str = "time_law") -> str:
    """``name`` if it names a time law; otherwise a :class:`ProblemError` naming ``key``."""
    if not isinstance(name, str) or name not in TIME_LAWS:
        raise ProblemError(f"must be one of {', '.join(TIME_LAWS)}", key=key, value=name)
    return name


def duration(value: object, key: str = "duration") -> float:
    """A duration in seconds: a finite number > 0, at most :data:`MAX_DURATION`."""
    return number(value, key, positive=True, at_most=MAX_DURATION)


def timing(law: str, samples: int, horizon: float, seconds: float) -> Timing:
    """The law ``law`` from path time ``0 … horizon`` over ``seconds``, at ``samples`` times.

    ``linear`` at ``seconds == horizon`` gives ``t = s`` exactly (``numpy.linspace``) and
    ``ṡ = 1``: the path's own timing, bit for bit.
    """
    t = np.linspace(0.0, seconds, samples)
    if law == "linear":
        s = t.copy() if seconds == horizon else np.linspace(0.0, horizon, samples)
        rate = np.full(samples, horizon / seconds)
        return Timing(t, s, rate, np.zeros(samples), law)
    tau = np.linspace(0.0, 1.0, samples)
    shape = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    s = np.clip(horizon * shape, 0.0, horizon)
    s[-1] = horizon
    rate = horizon / seconds * 30.0 * tau**2 * (1.0 - tau) ** 2
    acceleration = horizon / seconds**2 * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return Timing(t, s, rate, acceleration, law)


@dataclass(frozen=True)
class Limit:
    """One bound on the absolute value of a column of a motion.

    Attributes:
        key: where it comes from (``"platform.max_speed"``, ``"x1 velocity (URDF)"``).
        group: the motion's array it bounds (``"u"``, ``"state_rates"``, ``"joint_rates"``,
            ``"joint_accelerations"``).
        column: the column of that array.
        value: the bound, > 0 (units of the column).
        order: 1 for a velocity (scales as ``1/D``), 2 for an acceleration (``1/D²``).
    """

    key: str
    group: str
    column: int
    value: float
    order: int


def least_duration(peaks: Sequence[tuple[Limit, float]], seconds: float) -> tuple[float, Limit]:
    """The least duration at which every limit holds, and the limit that binds.

    Args:
        peaks: each limit with the largest absolute value of its column over the samples of
            the motion at duration ``seconds``.
        seconds: that motion's duration.

    Returns:
        ``D = max(seconds · peak / value)`` over velocities and ``seconds · √(peak / value)``
        over accelerations, raised by :data:`FIT_MARGIN` so that rounding cannot put a sample
        over its bound (the binding limit is met to that share); at least 1 µs.
    """
    best, binding = 0.0, peaks[0][0]
    for limit, peak in peaks:
        ratio = peak / limit.value
        needed = seconds * (ratio if limit.order == 1 else math.sqrt(ratio))
        if needed > best:
            best, binding = needed, limit
    return max(best * (1.0 + FIT_MARGIN), 1e-6), binding


def limits(problem: Problem) -> list[Limit]:
    """The limits a motion of ``problem`` is fitted to: the platform's rate limits given
    (:attr:`Platform.rate_limits`, :attr:`Platform.drive`), the URDF's joint velocity limits
    (:attr:`Arm.velocity_limits`, the finite ones) and the arm's acceleration bounds
    (:attr:`Problem.max_acceleration`)."""
    platform, arm = problem.platform, problem.arm
    out = []
    for key, (group, name) in platform.rate_limits.items():
        if key in platform.drive:
            names = platform.controls if group == "controls" else platform.state
            array = "u" if group == "controls" else "state_rates"
            out.append(Limit(f"platform.{key}", array, names.index(name), platform.drive[key], 1))
    for j, bound in enumerate(arm.velocity_limits):
        if np.isfinite(bound):
            key = f"the URDF velocity limit of joint {arm.joint_names[j]}"
            out.append(Limit(key, "joint_rates", j, float(bound), 1))
    for name, bound in problem.max_acceleration:
        key = f"arm.max_acceleration.{name}"
        out.append(Limit(key, "joint_accelerations", arm.joint_names.index(name), bound, 2))
    return out
