"""Problems: the mobile manipulator, its controls, the start, the target and the map.

A :class:`Problem` is validated once, by :meth:`Problem.create`; its errors name the
argument at fault (``"q0"``, ``"harmonics[1]"``, ``"map_options.joints"``,
``"platform_options.length"``).  Problem files are read and written by
:mod:`mobile_ik.files`, which names file keys instead.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .arm import Arm
from .collision_penalty import BodyPenalty
from .collisions import CollisionScene, has_collision_geometry, srdf_pairs
from .controls import FourierBasis
from .errors import ProblemError, UnknownNameError, rekeying
from .kinematics import DEFAULT_ATOL, DEFAULT_RTOL, Kinematics
from .limits import MODES
from .manipulator import MobileManipulator
from .maps import AugmentingMap, Layout, check_shape, make_map, map_spec
from .obstacles import (
    FOOTPRINT,
    MARGIN,
    Clearance,
    Obstacle,
    centres,
    clearance,
    default_radius,
    footprint_radius,
    packed,
)
from .obstacles import obstacles as checked_obstacles
from .platforms import Platform, make_platform
from .tasks import Task, target_rotation
from .validate import flag, number, vector
from .validate import harmonics as valid_harmonics

__all__ = ["MAX_MAGNITUDE", "SIZE_CAPS", "Problem"]

FloatArray = NDArray[np.float64]

#: The largest sizes a problem may have, so that no input makes a solve allocate or run without
#: bound: harmonics per control, control coefficients ``s`` in all, the horizon ``T`` in seconds.
SIZE_CAPS: dict[str, int] = {"harmonics": 50, "coefficients": 400, "horizon": 10_000}
#: The largest magnitude of an entry of ``q0``, ``x0``, ``lambda0`` and ``target`` (metres,
#: radians, control units): far beyond any robot's, and far enough below the largest float
#: that no product of a solve overflows (a target of 1e308 printed overflow warnings).
MAX_MAGNITUDE = 1e9
#: A solve that keeps a state within its bounds keeps it this share of their width inside
#: them (as :data:`mobile_ik.obstacles.MARGIN` keeps the footprint off the obstacles).
BOUND_MARGIN = 1e-3


@dataclass(frozen=True, eq=False)
class Problem:
    """An inverse kinematics problem of a mobile manipulator.

    Build with :meth:`create` (validates every entry) or :func:`mobile_ik.load_problem`.
    Two problems are equal when every entry is (same platform class and parameters, same
    URDF text and tip, same arrays, same map spec).

    Attributes:
        platform: the platform plugin instance.
        arm: the onboard arm.
        basis: the control basis.
        q0: initial platform state.
        x0: initial joint positions.
        lambda0: initial control coefficients.
        target: desired tool position ``y_d`` (world frame), metres.
        mount: arm base offset in the platform mount frame, metres.
        mount_rpy: arm base orientation in the platform mount frame, roll-pitch-yaw, radians.
        map: the augmenting map (an object with ``value`` and ``jacobian``); None only for
            a problem read back from a result whose map declared no spec.
        source: where the problem was read from.
        orientation: desired tool orientation ``R_d`` (3 × 3, world frame) of a pose task,
            or None for a position task.
        limits: how the joint limits are treated, one of :data:`mobile_ik.limits.MODES`, or
            None for the algorithm's default (:mod:`mobile_ik.limits`).
        obstacles: discs and boxes on the floor the platform's footprint keeps out of
            (:mod:`mobile_ik.obstacles`).
        radius: the footprint's radius as given (``platform_options["radius"]``), metres; None:
            the platform's own (:attr:`footprint`).
        bounds: bounds on platform states given with the problem (``platform_options["bounds"]``),
            ``(state, lower, upper)`` each, beside the platform's own (:meth:`state_bounds`).
        body: the platform's body as a box ``(length, width, height)`` standing on the floor
            about the reference point (``platform_options["body"]``); None: the box part
            ``body`` of the plugin's drawing (:mod:`mobile_ik.collisions`).
        collisions: whether the arm's links and the platform's body are checked against the
            obstacles in space and one another; None: where the URDF has collision geometry
            and the problem has an obstacle in space (:attr:`collides`).
        disable_collisions: pairs of bodies (link names, ``"platform"``) never checked (an
            SRDF's ``disable_collisions``).
        max_acceleration: bounds on the arm's joint accelerations (``[arm] max_acceleration``),
            ``(joint, bound)`` each, rad/s² or m/s², > 0: what a motion fitted to its limits keeps
            (:mod:`mobile_ik.timing`).
    """

    platform: Platform
    arm: Arm
    basis: FourierBasis
    q0: FloatArray
    x0: FloatArray
    lambda0: FloatArray
    target: FloatArray
    mount: FloatArray
    map: AugmentingMap | None
    source: str = field(default="<python>", compare=False)
    mount_rpy: FloatArray = field(default_factory=lambda: np.zeros(3))
    orientation: FloatArray | None = None
    limits: str | None = None
    obstacles: tuple[Obstacle, ...] = ()
    radius: float | None = None
    bounds: tuple[tuple[str, float, float], ...] = ()
    body: tuple[float, float, float] | None = None
    collisions: bool | None = None
    disable_collisions: tuple[tuple[str, str], ...] = ()
    max_acceleration: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        for array in (self.q0, self.x0, self.lambda0, self.target, self.mount, self.mount_rpy):
            array.setflags(write=False)
        if self.orientation is not None:
            self.orientation.setflags(write=False)

    @classmethod
    def create(
        cls,
        *,
        platform: Platform | str,
        q0: Sequence[float] | FloatArray,
        urdf: str | Path | Arm,
        tip: str = "tool",
        x0: Sequence[float] | FloatArray,
        harmonics: Sequence[int],
        lambda0: Sequence[float] | FloatArray,
        target: Sequence[float] | FloatArray,
        quaternion: Sequence[float] | FloatArray | None = None,
        rpy: Sequence[float] | FloatArray | None = None,
        rotation: Sequence[Sequence[float]] | FloatArray | None = None,
        horizon: float = 1.0,
        mount: Sequence[float] | FloatArray = (0.0, 0.0, 0.0),
        mount_rpy: Sequence[float] | FloatArray = (0.0, 0.0, 0.0),
        map: AugmentingMap | str | None = "hyperbolic",
        map_options: Mapping[str, Any] | None = None,
        platform_options: Mapping[str, Any] | None = None,
        lock: Mapping[str, float] | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        limits: str | None = None,
        obstacles: Sequence[Obstacle | Mapping[str, Any]] | None = None,
        collisions: bool | None = None,
        srdf: str | Path | None = None,
        disable_collisions: Sequence[Sequence[str]] | None = None,
        max_acceleration: float | Mapping[str, float] | None = None,
        source: str = "<python>",
    ) -> Problem:
        """Validate and assemble a problem.

        ``target`` is the tool position at time T; an orientation — at most one of
        ``quaternion`` ``(x, y, z, w)``, ``rpy`` (roll, pitch, yaw) or ``rotation`` (3 × 3) —
        makes it a pose task (r = 6, :mod:`mobile_ik.tasks`).  ``limits`` is ``"enforce"``,
        ``"check"`` or ``"ignore"`` (None: the algorithm's default, :mod:`mobile_ik.limits`).
        ``obstacles`` are :class:`~mobile_ik.Disc` and :class:`~mobile_ik.Box` objects (or their
        tables); ``platform_options`` may also give the footprint's ``radius`` and ``bounds`` on
        the platform's states, ``{"x": (lower, upper), …}`` (:mod:`mobile_ik.obstacles`), and
        its ``body`` ``(length, width, height)``; ``collisions``, ``srdf`` (a file whose
        ``disable_collisions`` pairs are added to ``disable_collisions``) say how the arm's
        links are checked (:mod:`mobile_ik.collisions`).
        the platform's states, ``{"x": (lower, upper), …}`` (:mod:`mobile_ik.obstacles`), and the
        rate limits and wheel dimensions the platform declares (:attr:`Platform.drive_keys`).
        ``max_acceleration`` bounds the arm's joint accelerations: one number for every joint or
        ``{joint: bound}``.

        Raises:
            ProblemError: naming the offending argument (``key``) and value.
        """
        options = dict(platform_options or {})
        radius = options.pop("radius", None)
        bounds = options.pop("bounds", None)
        body = options.pop("body", None)
        plat = _platform(platform, options if platform_options is not None else None)
        radius_ = None if radius is None else footprint_radius(radius, "platform_options.radius")
        bounds_ = _bounds(plat, bounds)
        obstacles_ = checked_obstacles(obstacles)
        arm = _arm(urdf, tip, lock, package_dirs)
        body_ = None if body is None else _body(body)
        pairs = _disabled(arm, disable_collisions, srdf)
        if collisions is not None:
            collisions = flag(collisions, "collisions")
        basis = _basis(harmonics, horizon)
        if basis.m != plat.m:
            raise ProblemError(
                f"platform '{plat.name}' has {plat.m} controls {plat.controls}; "
                "give one harmonics entry per control",
                key="harmonics",
                value=list(harmonics),
            )
        checked = _vectors(plat, arm, basis, q0=q0, x0=x0, lambda0=lambda0, target=target)
        mount_ = vector(mount, "mount", 3, " (dx, dy, dz)")
        rpy_ = vector(mount_rpy, "mount_rpy", 3, " (roll, pitch, yaw)")
        orientation = target_rotation(quaternion, rpy, rotation)
        if limits is not None and limits not in MODES:
            raise ProblemError(f"must be one of {', '.join(MODES)}", key="limits", value=limits)
        layout = Layout(basis, tuple(arm.joint_names), 3 if orientation is None else 6)
        hmap = _map(map, map_options, layout)
        problem = cls(
            plat,
            arm,
            basis,
            mount=mount_,
            map=hmap,
            source=source,
            mount_rpy=rpy_,
            orientation=orientation,
            limits=limits,
            obstacles=obstacles_,
            radius=radius_,
            bounds=bounds_,
            body=body_,
            collisions=collisions,
            disable_collisions=pairs,
            max_acceleration=_accelerations(arm, max_acceleration),
            **checked,
        )
        problem._check_domain()
        problem._check_start_clear()
        problem._check_start_within_bounds()
        return problem

    def _check_start_within_bounds(self) -> None:
        """Refuse a start outside the problem's own :attr:`bounds` (naming the state and ``q0``),
        as a start inside an obstacle is: no motion from it keeps the state within them at t = 0."""
        for name, low, high in self.bounds:
            value = float(self.q0[self.platform.state.index(name)])
            if not low <= value <= high:
                raise ProblemError(
                    f"the start's {name} = {value:g} is outside its bounds [{low:g}, {high:g}]",
                    key="q0",
                    value=self.q0.tolist(),
                )

    def _check_start_clear(self) -> None:
        """Refuse a start whose footprint, platform body or arm is inside an obstacle, or whose
        arm is in collision with itself or the platform's body (naming both bodies, and ``q0``
        or ``x0``)."""
        if not self.obstacles and not self.collides:
            return
        start = self.clearance_of(np.zeros(1), self.q0[None], self.x0[None])
        if start is None or start.clear:
            return
        if start.body == FOOTPRINT:
            k = start.obstacle
            raise ProblemError(
                f"the start's footprint (radius {self.footprint:g}) is inside obstacle {k} "
                f"({self.obstacles[k]}) by {-start.distance:.3g} m",
                key="q0",
                value=self.q0.tolist(),
            )
        key, value = ("q0", self.q0) if start.body == "platform" and start.other is None else ("x0", self.x0)
        raise ProblemError(
            f"the start is in collision: {start.describe(self.obstacles)}", key=key, value=value.tolist()
        )

    @cached_property
    def collides(self) -> bool:
        """Whether the arm's links and the platform's body are checked (:attr:`collisions`; by
        default where the URDF has collision geometry and an obstacle stands in space)."""
        if self.collisions is not None:
            return self.collisions
        return any(shape.spatial for shape in self.obstacles) and has_collision_geometry(self.arm.text)

    @cached_property
    def collision_scene(self) -> CollisionScene:
        """The robot's bodies and the obstacles in space, built on first use (coal loaded then)."""
        return CollisionScene(self)

    def clearance_of(
        self,
        times: FloatArray,
        qs: FloatArray,
        xs: FloatArray,
        *,
        compiled: bool = False,
        below: float | None = None,
    ) -> Clearance | None:
        """The least clearance of the motion sampled at ``times``: platform states ``qs``
        (k × n), joints ``xs`` (k × p): the footprint's and, where :attr:`collides`, every
        checked body's (:mod:`mobile_ik.collisions`); None where nothing is checked.
        ``compiled``: the bodies' distances by the compiled contacts where they serve (the
        solver's check; :meth:`CollisionScene.clearances`), else coal's (the re-check's).
        ``below``: only whether the motion comes nearer than this (by the compiled contacts):
        a clearance under it, None where it keeps that far (:meth:`CollisionScene.nearer_than`)."""
        found = []
        if self.obstacles:
            found.append(clearance(self.obstacles, self.footprint, times, centres(self.platform, qs)))
        if self.collides and below is not None:
            found.append(self.collision_scene.nearer_than(times, qs, xs, below))
        elif self.collides:
            found.append(self.collision_scene.nearest(times, qs, xs, compiled=compiled))
        present = [c for c in found if c is not None and (below is None or c.distance < below)]
        return min(present, key=lambda c: c.distance) if present else None

    @cached_property
    def footprint(self) -> float:
        """The radius of the disc the platform occupies about its reference point (metres):
        :attr:`radius` where given, else the platform's own (:func:`mobile_ik.obstacles.default_radius`)."""
        return self.radius if self.radius is not None else default_radius(self.platform)

    def state_bounds(self) -> dict[str, tuple[float, float]]:
        """The bounds on the platform's states: its own (:meth:`Platform.state_bounds`) and those
        given with the problem (:attr:`bounds`), the tighter of the two where both bound a state."""
        out = dict(self.platform.state_bounds())
        for name, low, high in self.bounds:
            own = out.get(name)
            out[name] = (low, high) if own is None else (max(own[0], low), min(own[1], high))
        return out

    def _check_domain(self) -> None:
        """Refuse a start outside the map's domain (naming ``x0``)."""
        domain_error = getattr(self.map, "domain_error", None)
        reason = domain_error(self.z0) if domain_error is not None else None
        if reason:
            reason = f"the initial configuration is outside the map's domain: {reason}"
            raise ProblemError(reason, key="x0", value=self.x0.tolist())

    @cached_property
    def layout(self) -> Layout:
        """Shape of ``z``."""
        return Layout(self.basis, tuple(self.arm.joint_names), self.task.r)

    @property
    def z0(self) -> FloatArray:
        """The initial endogenous configuration ``(λ0, x0)``."""
        return np.concatenate([self.lambda0, self.x0])

    @cached_property
    def task(self) -> Task:
        """The target at time T: the position, and the orientation of a pose task."""
        return Task(self.target, self.orientation)

    @cached_property
    def manipulator(self) -> MobileManipulator:
        """Platform, mount and arm: where the arm base and the tool are (one owner)."""
        return MobileManipulator(self.platform, self.arm, self.mount, self.mount_rpy)

    @property
    def map_spec(self) -> dict[str, Any] | None:
        """The ``[map]`` table that rebuilds the map (name and options), or None."""
        return None if self.map is None else map_spec(self.map)

    def kinematics(
        self,
        *,
        rtol: float = DEFAULT_RTOL,
        atol: float = DEFAULT_ATOL,
        avoid: bool = False,
        bounded: bool = False,
        obstacles: bool = True,
        whole_body: bool = True,
    ) -> Kinematics:
        """The kinematics of this problem at the given integrator accuracy; ``avoid``: with the
        penalty integral of the obstacles (and, where :attr:`collides`, the whole-body penalty of
        :mod:`mobile_ik.collision_penalty`), and ``bounded`` of the state bounds too (what a solve
        that keeps clear of them needs, docs/design.md §1.11); ``obstacles=False``: as if the
        problem had none (the state bounds' penalty alone: what the obstacle-free solve evaluates);
        ``whole_body=False``: the footprint's penalty alone, not the whole body's."""
        penalty = self.penalty(bounded, obstacles=obstacles) if avoid else None
        collides = self.collides and obstacles and whole_body
        bodies = BodyPenalty(self.collision_scene, self.x0) if avoid and collides else None
        return Kinematics(
            self.manipulator,
            self.basis,
            self.q0,
            task=self.task,
            rtol=rtol,
            atol=atol,
            penalty=penalty,
            bodies=bodies,
        )

    def penalty(self, bounded: bool, *, obstacles: bool = True) -> tuple[FloatArray, FloatArray] | None:
        """What the penalty integral keeps out of (:class:`~mobile_ik.Kinematics`): the obstacles
        inflated by the footprint and :data:`~mobile_ik.obstacles.MARGIN` (``obstacles=False``:
        none, nor the whole body), and, where ``bounded``, the state bounds narrowed by
        :data:`BOUND_MARGIN` of their width; None where neither is."""
        rows = []
        if bounded:
            state = self.platform.state
            for name, (low, high) in self.state_bounds().items():
                margin = BOUND_MARGIN * (high - low) if math.isfinite(high - low) else 0.0
                rows.append((float(state.index(name)), low + margin, high - margin))
        kept = self.obstacles if obstacles else ()
        reach = self.footprint + MARGIN if kept else MARGIN  # no outline to hull without obstacles
        shapes = packed(kept, reach)
        if not len(shapes) and not rows and not (self.collides and obstacles):
            return None
        return shapes, np.array(rows, dtype=float).reshape(-1, 3)

    def replace(self, **changes: Any) -> Problem:
        """A problem with some arrays changed (``q0``, ``x0``, ``lambda0``, ``target``), each
        validated as :meth:`create` does (and the start against the map's domain)."""
        unknown = set(changes) - {"q0", "x0", "lambda0", "target"}
        if unknown:
            names = ", ".join(sorted(unknown))
            raise TypeError(f"Problem.replace() takes q0, x0, lambda0, target; not {names}")
        problem = dataclasses.replace(self, **_vectors(self.platform, self.arm, self.basis, **changes))
        if "x0" in changes or "lambda0" in changes:
            problem._check_domain()
        if "q0" in changes:
            problem._check_start_clear()
            problem._check_start_within_bounds()
        for shared in (
            "manipulator",
            "layout",
            "footprint",
            "collides",
            "collision_scene",
        ):  # built once (a batch replaces per target)
            if shared in self.__dict__:
                problem.__dict__[shared] = self.__dict__[shared]
        return problem

    def structure(self) -> tuple[Any, ...]:
        """What this problem shares with every :meth:`replace` of it: all but ``q0``, ``x0``,
        ``lambda0`` and ``target`` (hashable; equal for equal platforms, arms, bases, mounts,
        target orientations and maps)."""
        plat = self.platform
        return (
            type(plat),
            tuple(sorted(plat.values.items())),
            tuple(sorted(plat.drive.items())),
            self.arm.text,
            self.arm.tip,
            tuple(sorted(self.arm.lock.items())),
            self.basis,
            self.mount.tobytes(),
            self.mount_rpy.tobytes(),
            None if self.orientation is None else self.orientation.tobytes(),
            self.limits,
            repr(self.map_spec) if self.map_spec is not None else id(self.map),
            self.obstacles,
            self.radius,
            self.bounds,
            self.body,
            self.collisions,
            self.disable_collisions,
            self.max_acceleration,
        )

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle holds (a batch's worker gets the problem): all but the collision scene,
        built again on first use (coal's geometry and per-thread data do not travel)."""
        return {k: v for k, v in self.__dict__.items() if k != "collision_scene"}

    def _identity(self) -> tuple[Any, ...]:
        return (*self.structure(), *(a.tobytes() for a in (self.q0, self.x0, self.lambda0, self.target)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Problem):
            return NotImplemented
        return self is other or self._identity() == other._identity()

    def __hash__(self) -> int:
        return hash(self._identity())


def _platform(platform: Platform | str, options: Mapping[str, Any] | None) -> Platform:
    """The platform of :meth:`Problem.create`: the object, or one made by name from ``options``."""
    if not isinstance(platform, str):
        return platform
    try:
        with rekeying(under="platform_options"):
            return make_platform(platform, **dict(options or {}))
    except UnknownNameError as exc:
        raise exc.rekeyed("platform") from None


def _arm(
    urdf: str | Path | Arm,
    tip: str,
    lock: Mapping[str, float] | None,
    package_dirs: Sequence[str | Path] | None,
) -> Arm:
    """The arm of :meth:`Problem.create`: the object (its locks and package folders are its own),
    or one built from the URDF file."""
    if not isinstance(urdf, Arm):
        return Arm(urdf, tip, lock=lock, package_dirs=package_dirs or ())
    if lock is not None and dict(lock) != urdf.lock:
        raise ProblemError("lock the joints when the Arm is built: Arm(..., lock=...)", key="lock")
    if package_dirs is not None and tuple(Path(d) for d in package_dirs) != urdf.package_dirs:
        raise ProblemError(
            "give the package folders when the Arm is built: Arm(..., package_dirs=...)",
            key="package_dirs",
        )
    return urdf


def _map(
    hmap: AugmentingMap | str | None, options: Mapping[str, Any] | None, layout: Layout
) -> AugmentingMap | None:
    """The map of :meth:`Problem.create`: one made by name for ``layout``, the object (its shape
    checked), or None."""
    if isinstance(hmap, str):
        try:
            return make_map(hmap, layout, **dict(options or {}))
        except ProblemError as exc:  # the map's name is the argument ``map``
            raise (exc.rekeyed("map") if exc.key == "name" else exc.rekeyed(under="map_options")) from None
    if hmap is not None:
        with rekeying(under="map_options"):
            check_shape(hmap, layout)
    return hmap


def _bounds(platform: Platform, given: Any) -> tuple[tuple[str, float, float], ...]:
    """``platform_options["bounds"]``: ``{state: (lower, upper)}`` with lower < upper, each state the
    platform's."""
    if given is None:
        return ()
    key = "platform_options.bounds"
    if not isinstance(given, Mapping):
        raise ProblemError("must be a table of state = [lower, upper]", key=key, value=given)
    out = []
    for name, pair in given.items():
        if name not in platform.state:
            raise ProblemError(
                f"must name a state of the platform ({', '.join(platform.state)})", key=f"{key}.{name}"
            )
        low, high = vector(pair, f"{key}.{name}", 2, " (lower, upper)", bound=MAX_MAGNITUDE)
        if not low < high:
            raise ProblemError(
                "the lower bound must be below the upper one", key=f"{key}.{name}", value=list(pair)
            )
        out.append((str(name), float(low), float(high)))
    return tuple(out)


def _accelerations(arm: Arm, given: Any) -> tuple[tuple[str, float], ...]:
    """``max_acceleration``: one bound > 0 for every joint, or ``{joint: bound}``."""
    key = "max_acceleration"
    if given is None:
        return ()
    if not isinstance(given, Mapping):
        bound = number(given, key, positive=True)
        return tuple((name, bound) for name in arm.joint_names)
    out = []
    for name, bound in given.items():
        if name not in arm.joint_names:
            reason = f"must name a joint of the arm ({', '.join(arm.joint_names)})"
            raise ProblemError(reason, key=f"{key}.{name}", value=bound)
        out.append((str(name), number(bound, f"{key}.{name}", positive=True)))
    return tuple(out)


def _basis(harmonics: Sequence[int], horizon: float) -> FourierBasis:
    """The control basis, within :data:`SIZE_CAPS`."""
    caps = SIZE_CAPS
    counts = valid_harmonics(harmonics, at_most=caps["harmonics"], max_controls=caps["coefficients"])
    size = sum(1 + 2 * h for h in counts)
    if size > SIZE_CAPS["coefficients"]:
        raise ProblemError(
            f"{size} control coefficients; at most {SIZE_CAPS['coefficients']} are accepted",
            key="harmonics",
            value=list(counts),
        )
    return FourierBasis(counts, number(horizon, "horizon", positive=True, at_most=SIZE_CAPS["horizon"]))


def _vectors(platform: Platform, arm: Arm, basis: FourierBasis, **given: Any) -> dict[str, Any]:
    """The start and target arrays among ``given`` (``q0``, ``x0``, ``lambda0``, ``target``),
    validated for their sizes (errors name the key)."""
    shapes = {
        "q0": (platform.n, f" (states {', '.join(platform.state)})"),
        "x0": (arm.p, f" (joints {', '.join(arm.joint_names)})"),
        "lambda0": (basis.size, f" for harmonics {list(basis.harmonics)}"),
        "target": (3, ""),
    }
    return {key: vector(value, key, *shapes[key], bound=MAX_MAGNITUDE) for key, value in given.items()}


def _body(value: Any) -> tuple[float, float, float]:
    """The platform body's ``(length, width, height)``: three numbers > 0 (metres)."""
    size = vector(value, "platform_options.body", 3, " (length, width, height)", bound=1e3)
    if not np.all(size > 0):
        raise ProblemError(
            "each of length, width, height must be > 0", key="platform_options.body", value=size.tolist()
        )
    return (float(size[0]), float(size[1]), float(size[2]))


def _disabled(
    arm: Arm, pairs: Sequence[Sequence[str]] | None, srdf: str | Path | None
) -> tuple[tuple[str, str], ...]:
    """The body pairs never checked: ``pairs`` (each two link names or ``platform``) and the
    ``disable_collisions`` of the SRDF file ``srdf``."""
    links = [f.name for f in arm.model.frames if f.name != "universe"]
    out: list[tuple[str, str]] = []
    if pairs is not None:
        if isinstance(pairs, (str, bytes)) or not isinstance(pairs, Sequence):
            raise ProblemError("must be a list of [link, link] pairs", key="disable_collisions", value=pairs)
        for i, pair in enumerate(pairs):
            key = f"disable_collisions[{i}]"
            if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise ProblemError("must be a pair [link, link]", key=key, value=pair)
            for name in pair:
                if name != "platform" and name not in links:
                    raise ProblemError(f"no link '{name}' in the URDF", key=key, value=list(pair))
            out.append((str(pair[0]), str(pair[1])))
    if srdf is not None:
        out.extend(srdf_pairs(Path(srdf), links))
    return tuple(dict.fromkeys(out))
