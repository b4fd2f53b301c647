"""The motion of a solution, ready to execute: ``t``, ``q(t)``, ``u(t)``, ``x(t)``, their rates,
the wheel commands and the tool pose at N evenly spaced times on ``[0, D]``.

The motion follows the solution's path under a time law ``s(t)`` from path time 0 to ``T`` over
``D`` seconds (:mod:`mobile_ik.timing`; ``linear`` over ``D = T`` by default, the path's own
timing, docs/design.md §1.12):

* ``q(t) = q_path(s(t))``: the platform's states, from the independent integration
  :func:`mobile_ik.simulate` (SciPy's DOP853 on the plain-Python vector fields at
  ``rtol = atol = 1e-13``, not the solver's compiled kernel) at the path times ``s(t)``;
* ``u(t) = P(s) λ ṡ``: the platform's controls, from the Fourier basis, scaled by the law's rate;
* ``q̇(t) = G(q(t)) u(t)``: the state rates, from the vector fields (exact, not differences);
* ``x(t)``: the arm's joints.  A solution fixes them at the path's end only; the motion moves
  them **linearly in path time** from the start ``x0`` to the solution ``x``,
  ``x = x0 + (s / T)(x − x0)`` (:data:`INTERPOLATION`), the end points exactly; their rates
  ``(ṡ / T)(x − x0)`` and accelerations ``(s̈ / T)(x − x0)``;
* the base twist: the platform pose's velocity in its own axes (forward, lateral, yaw rate),
  from the pose Jacobian; the wheel commands the platform declares (:meth:`Platform.wheels`);
* the tool pose: position (metres, world frame) and orientation as a unit quaternion
  ``(x, y, z, w)``, placed by Pinocchio at each sample's ``q`` and ``x``
  (:meth:`mobile_ik.MobileManipulator.tool_poses`); the quaternions' signs are chosen
  continuous along the motion, the first with ``w ≥ 0``.

``fit_limits`` picks the least ``D`` at which every limit holds at every sample
(:func:`limits`: the platform's rate limits, the URDF's joint velocity limits, the arm's
acceleration bounds; :func:`mobile_ik.timing.least_duration`).

A motion is checked by default: its own integration must bring the tool to the target, a task
error at ``T`` of at most :data:`CHECK_TOLERANCE`.  That error is the one :func:`mobile_ik.verify`
computes (the same integration, so the same number); ``check=False`` exports a result that does
not verify.  The files (CSV, JSON ``mobile_ik.motion/1``, ROS 2 YAML) are written by
:mod:`mobile_ik.export`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ._sampled import PathSamples, end_states
from ._values import fields_equal
from .errors import MobileIKError, ProblemError
from .timing import Limit, least_duration, limits, timing
from .timing import duration as checked_duration
from .timing import time_law as check_time_law
from .validate import whole_number

if TYPE_CHECKING:
    from .paths import PathResult
    from .problem import Problem
    from .results import Result

__all__ = [
    "CHECK_TOLERANCE",
    "INTERPOLATION",
    "MAX_SAMPLES",
    "TWIST_COLUMNS",
    "Motion",
    "NotVerifiedError",
    "limits",
    "motion",
    "motion_at",
    "path_motion",
    "path_motions",
]

FloatArray = NDArray[np.float64]

#: Samples a motion may have at most (100,000 samples of the paper's problem are about 30 MB
#: of CSV and 12 s: the integrator's dense output and Pinocchio, sample by sample).
MAX_SAMPLES = 100_000
#: The task error at ``T`` a checked motion may have at most (its own integration).
CHECK_TOLERANCE = 1e-9
#: How the arm's joints move between ``x0`` at ``s = 0`` and ``x`` at ``s = T``.
INTERPOLATION = "linear in time: x(t) = x0 + (t / T) (x - x0)"
#: The same for a motion under a time law other than the path's own timing.
INTERPOLATION_TIMED = "linear in path time: x(t) = x0 + (s(t) / T) (x - x0)"
#: The fewest samples a duration is fitted on: the motion's samples and as many between each two
#: (peaks between the samples of a coarse motion are kept too; 101 samples fitted alone went
#: up to 4.4 % over a limit between them on random car problems, docs/design.md §1.12).
FIT_SAMPLES = 2001
#: The tool pose columns after the states, controls and joints.
TOOL_COLUMNS = ("tool_x", "tool_y", "tool_z", "tool_qx", "tool_qy", "tool_qz", "tool_qw")
#: The base twist's columns: the platform pose's velocity in its own axes (m/s, m/s, rad/s).
TWIST_COLUMNS = ("forward", "lateral", "yaw_rate")


class NotVerifiedError(MobileIKError, ValueError):
    """A motion's integration does not bring the tool to the target (``check=True``).

    Attributes:
        error: the task error at ``T`` of the motion's integration (NaN if it failed).
        tolerance: the error allowed (:data:`CHECK_TOLERANCE`).
    """

    def __init__(self, error: float, tolerance: float = CHECK_TOLERANCE) -> None:
        self.error = error
        self.tolerance = tolerance
        super().__init__(
            f"the result does not verify: re-integrated task error {error:.6g} > {tolerance:g} "
            "(export it anyway with check=False, or --no-check)"
        )


#: The arrays of a motion beside ``t`` that a file of the first version may lack (None then).
RATES = ("s", "state_rates", "joint_rates", "joint_accelerations", "twist", "wheels")


@dataclass(frozen=True, eq=False)
class Motion:
    """Named arrays of a solution's motion at N samples (see the module docstring).

    Attributes:
        t: sample times, seconds, (N,), evenly spaced from 0 to the duration ``D``.
        q: platform states ``q(t)``, (N, n), in the order of ``state_names``.
        u: controls ``u(t)``, (N, m), in the order of ``control_names``.
        x: arm joints ``x(t)``, (N, p), in the order of ``joint_names`` (radians or metres).
        position: tool position, metres, world frame, (N, 3).
        quaternion: tool orientation, unit quaternion ``(x, y, z, w)``, world frame, (N, 4).
        state_names: the platform's state names (:attr:`mobile_ik.Platform.state`).
        control_names: the platform's control names (:attr:`mobile_ik.Platform.controls`).
        joint_names: the arm's joint names (:attr:`mobile_ik.Arm.joint_names`).
        error: the task error at ``T`` of this motion's integration (what ``check`` bounds).
        source: where the problem came from.
        interpolation: how ``x(t)`` moves between its ends (:data:`INTERPOLATION`).
        time_law: the time law (a key of :data:`mobile_ik.timing.TIME_LAWS`).
        path_horizon: ``T``, the path time the motion covers, seconds (None: ``D``, the path's
            own timing).
        s: the path time ``s(t)`` of each sample, (N,).
        state_rates: ``q̇(t) = G(q) u``, (N, n).
        joint_rates: ``ẋ(t)``, (N, p).
        joint_accelerations: ``ẍ(t)``, (N, p).
        twist: the base twist, (N, 3), columns :data:`TWIST_COLUMNS`.
        wheels: the wheel commands, (N, w), columns ``wheel_names`` (:meth:`Platform.wheels`).
        wheel_names: the wheel commands' names; empty for a platform without them.
        fitted: the limit that set the duration of a motion fitted to its limits, else empty.

    The arrays of :data:`RATES` are None for a motion read from a file written before they were.
    """

    t: FloatArray
    q: FloatArray
    u: FloatArray
    x: FloatArray
    position: FloatArray
    quaternion: FloatArray
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    error: float
    source: str = "<python>"
    interpolation: str = INTERPOLATION
    time_law: str = "linear"
    path_horizon: float | None = None
    s: FloatArray | None = None
    state_rates: FloatArray | None = None
    joint_rates: FloatArray | None = None
    joint_accelerations: FloatArray | None = None
    twist: FloatArray | None = None
    wheels: FloatArray | None = None
    wheel_names: tuple[str, ...] = ()
    fitted: str = ""

    def __post_init__(self) -> None:
        k = self.t.shape[0]
        widths = {
            "q": len(self.state_names),
            "u": len(self.control_names),
            "x": len(self.joint_names),
            "position": 3,
            "quaternion": 4,
            "s": None,
            "state_rates": len(self.state_names),
            "joint_rates": len(self.joint_names),
            "joint_accelerations": len(self.joint_names),
            "twist": len(TWIST_COLUMNS),
            "wheels": len(self.wheel_names),
        }
        for name, width in widths.items():
            array = getattr(self, name)
            if array is None and name in RATES:
                continue
            shape = (k,) if width is None else (k, width)
            if array.shape != shape:
                raise ValueError(f"{name} has shape {array.shape}, expected {shape}")
        for name in ("t", *widths):
            if getattr(self, name) is not None:
                getattr(self, name).setflags(write=False)

    def __eq__(self, other: object) -> bool:
        """Equal when every field is (arrays entry by entry, NaN equal to NaN)."""
        if not isinstance(other, Motion):
            return NotImplemented
        return fields_equal(self, other)

    @property
    def samples(self) -> int:
        """N, the number of samples."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """``D``, seconds: the time of the last sample."""
        return float(self.t[-1])

    @property
    def horizon(self) -> float:
        """``T``, seconds: the path time the motion covers (:attr:`path_horizon`, else ``D``)."""
        return self.duration if self.path_horizon is None else float(self.path_horizon)

    @property
    def columns(self) -> tuple[str, ...]:
        """The column names: ``t``, the states, the controls, the joints, then :data:`TOOL_COLUMNS`."""
        return ("t", *self.state_names, *self.control_names, *self.joint_names, *TOOL_COLUMNS)

    def table(self) -> FloatArray:
        """The motion as one (N, columns) array, in the order of :attr:`columns`."""
        return np.column_stack([self.t, self.q, self.u, self.x, self.position, self.quaternion])

    def rotations(self) -> FloatArray:
        """The tool orientations as rotation matrices, (N, 3, 3)."""
        import pinocchio as pin

        return np.array([pin.Quaternion(np.asarray(c, dtype=float)).matrix() for c in self.quaternion])


def motion(
    result: Result,
    samples: int = 101,
    *,
    check: bool = True,
    duration: float | None = None,
    time_law: str = "linear",
    fit_limits: bool = False,
) -> Motion:
    """The motion of a result: from ``q0`` and the problem's ``x0`` to ``q(T)`` and ``x``.

    Args:
        result: a solve's result (or one read from a file).
        samples: N, from 2 to :data:`MAX_SAMPLES`.
        check: refuse a result whose motion does not reach the target (error at ``T`` above
            :data:`CHECK_TOLERANCE`).
        duration: ``D``, seconds (default: the problem's horizon ``T``).
        time_law: ``"linear"`` or ``"rest"`` (:data:`mobile_ik.timing.TIME_LAWS`).
        fit_limits: choose the least ``D`` that keeps every limit (:func:`limits`) at every
            sample, instead of ``duration``.

    Raises:
        ProblemError: ``samples``, ``duration`` or ``time_law`` out of range, ``fit_limits``
            with a duration or without a limit (key named).
        NotVerifiedError: ``check`` and the result does not verify.
        IntegrationError: the platform cannot be integrated at the result's controls.
    """
    return motion_at(
        result.problem,
        result.z,
        samples,
        check=check,
        duration=duration,
        time_law=time_law,
        fit_limits=fit_limits,
    )


def motion_at(
    problem: Problem,
    z: Sequence[float] | FloatArray,
    samples: int = 101,
    *,
    start: Sequence[float] | FloatArray | None = None,
    check: bool = True,
    duration: float | None = None,
    time_law: str = "linear",
    fit_limits: bool = False,
) -> Motion:
    """The motion at the configuration ``z = (λ, x)`` of ``problem`` (see :func:`motion`).

    Args:
        problem: the problem (platform, arm, mount, basis, ``q0``, target).
        z: the configuration ``(λ, x)``.
        samples: N, from 2 to :data:`MAX_SAMPLES`.
        start: the joints at ``t = 0`` (default: the problem's ``x0``).
        check: refuse a configuration whose motion does not reach the problem's target.
        duration, time_law, fit_limits: as :func:`motion`.
    """
    samples = whole_number(samples, "samples", minimum=2, at_most=MAX_SAMPLES)
    seconds, law, bounds = _timing_options(problem, duration, time_law, fit_limits)
    z = np.asarray(z, dtype=float)
    horizon = problem.basis.horizon

    def build(count: int) -> PathSamples:
        return PathSamples.at(problem, z, timing(law, count, horizon, horizon), start)

    out = _fitted(build, samples, seconds, bounds)
    if check and not out.error <= CHECK_TOLERANCE:
        raise NotVerifiedError(out.error)
    return out


def _timing_options(
    problem: Problem, duration: float | None, time_law: str, fit_limits: bool
) -> tuple[float, str, list[Limit]]:
    """The duration, the law and (``fit_limits``) the limits to fit, each checked."""
    law = check_time_law(time_law)
    if fit_limits and duration is not None:
        raise ProblemError("give a duration or fit the limits, not both", key="duration", value=duration)
    seconds = problem.basis.horizon if duration is None else checked_duration(duration)
    bounds = limits(problem) if fit_limits else []
    if fit_limits and not bounds:
        raise ProblemError(
            "no limit to fit: the problem gives no rate limit ([platform] "
            f"{', '.join(problem.platform.rate_limits) or 'none offered'}), no URDF joint velocity "
            "limit and no [arm] max_acceleration",
            key="fit_limits",
            value=True,
        )
    return seconds, law, bounds


def _timed(path: PathSamples, seconds: float, *, fitted: str = "") -> Motion:
    """The motion along ``path`` over ``seconds``: every velocity the path's times ``ṡ``, every
    joint acceleration ``x'' ṡ² + x' s̈`` (docs/design.md §1.12)."""
    horizon = path.horizon
    same = seconds == horizon
    law = path.timing if same else timing(path.timing.law, path.q.shape[0], horizon, seconds)
    rate, acceleration = law.rate[:, None], law.acceleration[:, None]
    u = path.controls * rate + 0.0  # + 0.0: an end at rest is 0.0, not -0.0
    platform, arm = path.problem.platform, path.problem.arm
    wheels = platform.wheels(path.q, u)
    own = law.law == "linear" and same
    return Motion(
        t=law.t,
        q=path.q,
        u=u,
        x=path.x,
        position=path.position,
        quaternion=path.quaternion,
        state_names=tuple(platform.state),
        control_names=tuple(platform.controls),
        joint_names=tuple(arm.joint_names),
        error=path.error,
        source=path.problem.source,
        interpolation=path.interpolation or (INTERPOLATION if own else INTERPOLATION_TIMED),
        time_law=law.law,
        path_horizon=horizon,
        s=law.s,
        state_rates=path.rates * rate + 0.0,
        joint_rates=path.dx * rate + 0.0,
        joint_accelerations=path.ddx * rate**2 + path.dx * acceleration + 0.0,
        twist=path.twist * rate + 0.0,
        wheels=np.column_stack(list(wheels.values())) if wheels else np.zeros((law.t.size, 0)),
        wheel_names=tuple(wheels),
        fitted=fitted,
    )


def _fitted(build: Callable[[int], PathSamples], samples: int, seconds: float, bounds: list[Limit]) -> Motion:
    """The motion of ``build(samples)`` over ``seconds``, or, with ``bounds``, over the least
    duration that keeps them (every velocity scales as 1/D, every acceleration as 1/D²) at every
    sample of a grid at least :data:`FIT_SAMPLES` fine that holds the motion's samples."""
    path = build(samples)
    if not bounds:
        return _timed(path, seconds)
    fine = (
        path if samples >= FIT_SAMPLES else build((samples - 1) * -(-(FIT_SAMPLES - 1) // (samples - 1)) + 1)
    )
    trial = _timed(fine, fine.horizon)
    peaks = [(b, float(np.max(np.abs(getattr(trial, b.group)[:, b.column])))) for b in bounds]
    least, binding = least_duration(peaks, fine.horizon)
    return _timed(path, least, fitted=f"{binding.key} = {binding.value!r}")


def path_motion(
    path: PathResult,
    samples: int = 101,
    *,
    check: bool = True,
    duration: float | None = None,
    time_law: str = "rest",
    fit_limits: bool = False,
) -> Motion:
    """One motion over all the samples of a path result: through each sample's end
    configuration ``(q(T), x)`` in path order, ``duration`` seconds (or fitted to the limits),
    at rest at both ends by default (``time_law="rest"``).

    The path time ``s`` counts path samples (``0 … K − 1``); states and joints between samples
    are a spline, quintic where there are six or more (:meth:`PathSamples.sweep`).  A
    nonholonomic platform's end states are not in general a motion of its vector fields: the
    controls are the least-squares ones, the base twist shows the lateral speed, and the
    interpolation text states the residual.  The check:
    every sample's end configuration reaches its target (error at most :data:`CHECK_TOLERANCE`).
    """
    samples = whole_number(samples, "samples", minimum=2, at_most=MAX_SAMPLES)
    problem = path.problem
    if duration is None and not fit_limits:
        raise ProblemError("a motion over a path's samples needs a duration or fit_limits", key="duration")
    seconds, law, bounds = _timing_options(problem, duration, time_law, fit_limits)
    horizon = float(len(path.statuses) - 1)
    ends = end_states(problem, path.configurations)

    def build(count: int) -> PathSamples:
        law_at = timing(law, count, horizon, horizon)
        return PathSamples.sweep(problem, path.targets, path.configurations, ends, law_at)

    out = _fitted(build, samples, seconds, bounds)
    if check and not out.error <= CHECK_TOLERANCE:
        raise NotVerifiedError(out.error)
    return out


def path_motions(
    path: PathResult,
    samples: int = 101,
    *,
    check: bool = True,
    duration: float | None = None,
    time_law: str = "linear",
) -> list[Motion]:
    """One motion per sample of a path result, in path order.

    Sample k's motion runs the platform from the problem's ``q0`` under sample k's controls
    and moves the arm from the joints it started from (sample k − 1's solution, the problem's
    ``x0`` for sample 0: the start :func:`mobile_ik.follow` solved it from) to its own; the
    check is against sample k's target.  Works alike for a path result read from a file.
    ``duration`` and ``time_law`` time each motion as :func:`motion` does.  ``samples`` times the
    path's samples is at most :data:`MAX_SAMPLES` (a :class:`ProblemError` keyed ``samples``).
    """
    samples = whole_number(samples, "samples", minimum=2, at_most=MAX_SAMPLES)
    count = len(path.statuses)
    if samples * count > MAX_SAMPLES:  # bounded before any work: time and memory grow with the rows
        raise ProblemError(
            f"{samples} samples x {count} path samples = {samples * count:,} rows; at most "
            f"{MAX_SAMPLES:,} in all (at most {max(MAX_SAMPLES // count, 1)} samples for this path, or one "
            "motion over the whole path with a duration)",
            key="samples",
            value=samples,
        )
    problem = path.problem
    s = problem.basis.size
    out = []
    for k, (target, z) in enumerate(zip(path.targets, path.configurations)):
        start = problem.x0 if k == 0 else path.configurations[k - 1][s:]
        sample = problem.replace(target=target)
        out.append(
            motion_at(sample, z, samples, start=start, check=check, duration=duration, time_law=time_law)
        )
    return out
