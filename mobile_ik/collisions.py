"""The arm's links and the platform's body among the obstacles in space, and of one another
(docs/design.md §1.11, "Whole-body collisions").

The arm's geometry is the URDF's ``<collision>`` elements, read by Pinocchio
(``buildGeomFromUrdfString(..., pin.COLLISION)``) into a ``GeometryModel``; the platform's body is
a box (``[platform] body = [length, width, height]`` standing on the floor about the reference
point, or the box part named ``body`` of the plugin's drawing); the obstacles are their kinds'
coal geometries (:meth:`mobile_ik.obstacles.ObstacleKind.geometry`).  Distances are coal's
(``coal.distance``: signed for primitives, negative by the penetration depth; a mesh is its
surface).  The pairs checked:

* every link and the platform's body against every obstacle in space;
* every two links that are not adjacent in the URDF (one the other's parent), do not move as one
  (on the same joint) and are not disabled by the SRDF's ``disable_collisions``;
* the platform's body against every link but the root link and the links of the joints attached
  to it (they stand on the mount), unless disabled (an SRDF may name the body ``platform``).

Over a motion the arm's joints move linearly in time from ``x0`` to ``x`` (as exported,
:data:`mobile_ik.motion.INTERPOLATION`) while the platform follows ``q(t)``.  The distance is
sampled at the given instants; the **sweep allowance** closes the gaps between them: at sample
``k`` a body's distance is lowered by half the largest displacement of any of its points towards
the neighbouring samples, bounded by ``|Δc| + r·|Δφ|`` (``c``, ``r`` its bounding sphere's centre
and radius, ``Δφ`` the angle of its rotation between the samples; for a pair of the robot's bodies
both allowances).  The distance is 1-Lipschitz in the points' displacements, so what is reported
bounds the distance between the samples from below wherever the motion between two samples is
about straight (2,001 samples: an allowance of millimetres).

coal and the geometry are loaded only for a problem that checks collisions
(:attr:`mobile_ik.Problem.collides`).
"""

from __future__ import annotations

import functools
import math
import threading
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _contacts
from ._joints import joints_of
from .errors import ProblemError
from .obstacles import Clearance, Obstacle
from .visuals import PlatformLook, planar_transform

__all__ = [
    "PLATFORM",
    "Body",
    "CollisionScene",
    "Compiled",
    "has_collision_geometry",
    "joints_along",
    "primitive",
    "srdf_pairs",
]

FloatArray = NDArray[np.float64]

#: The platform's body as a clearance and an SRDF name it.
PLATFORM = "platform"
#: coal's GJK and EPA tolerance (its default, 1e-6, would leave the distance's derivative to
#: finite differences of 1e-6 in noise).
TOLERANCE = 1e-10
#: The largest SRDF read, bytes.
MAX_SRDF_BYTES = 20 << 20


def joints_along(x0: FloatArray, x: FloatArray, times: FloatArray) -> FloatArray:
    """The arm's joints at ``times`` (k × p) as the exported motion moves them: linearly in time
    from ``x0`` at ``t = 0`` to ``x`` at the last time, the ends exactly
    (:data:`mobile_ik.motion.INTERPOLATION`)."""
    times = np.asarray(times, dtype=float)
    horizon = float(times[-1]) if times.size and times[-1] > 0 else 1.0
    out = x0 + (times / horizon)[:, None] * (np.asarray(x, dtype=float) - x0)
    out[0] = x0
    if times.size > 1:
        out[-1] = x
    return out


def has_collision_geometry(text: str) -> bool:
    """Whether a URDF text gives any link a ``<collision>`` element (read without Pinocchio)."""
    try:
        robot = ET.fromstring(text)
    except ET.ParseError:
        return False
    return any(link.find("collision") is not None for link in robot.iter("link"))


def srdf_pairs(path: Path, links: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """The ``disable_collisions`` pairs of an SRDF file, each naming links of ``links`` (or
    ``platform``).

    Raises:
        ProblemError: key ``srdf``: the file cannot be read, is not XML, or names a link the
            URDF lacks.
    """
    try:
        if path.stat().st_size > MAX_SRDF_BYTES:
            raise ProblemError(
                f"larger than {MAX_SRDF_BYTES >> 20} MiB; not read", key="srdf", value=str(path)
            )
        root = ET.fromstring(path.read_bytes())
    except OSError as exc:
        raise ProblemError(f"cannot be read: {exc.strerror or exc}", key="srdf", value=str(path)) from None
    except ET.ParseError as exc:
        raise ProblemError(f"not an SRDF (XML): {exc}", key="srdf", value=str(path)) from None
    known = {*links, PLATFORM}
    out = []
    for element in root.iter("disable_collisions"):
        pair = (element.get("link1", ""), element.get("link2", ""))
        for name in pair:
            if name not in known:
                raise ProblemError(
                    f"disable_collisions names link '{name}', which the URDF lacks",
                    key="srdf",
                    value=str(path),
                )
        out.append(pair)
    return tuple(out)


@dataclass(frozen=True)
class Body:
    """One collision body of the robot.

    Attributes:
        name: the link's name, or ``platform``.
        geometry: its coal geometry.
        joint: its Pinocchio joint (−1: the platform's body).
        local: 4 × 4 placement in its joint's frame (the body's: in the platform part's frame).
        centre: its bounding sphere's centre in its own frame.
        radius: its bounding sphere's radius.
    """

    name: str
    geometry: Any
    joint: int
    local: FloatArray
    centre: FloatArray
    radius: float


def _bounding(geometry: Any) -> tuple[FloatArray, float]:
    geometry.computeLocalAABB()
    return np.asarray(geometry.aabb_center, dtype=float).copy(), float(geometry.aabb_radius)


class CollisionScene:
    """The robot's bodies and the obstacles in space, and the pairs to check (see the module).

    Args:
        problem: the problem (its manipulator, obstacles, platform body, disabled pairs).
    """

    def __init__(self, problem: Any) -> None:
        import coal  # noqa: F401  (the geometry's library: loaded here, only for collisions)
        import pinocchio as pin

        self.problem = problem
        arm = problem.arm
        self.model = arm.model
        self.geom = pin.buildGeomFromUrdfString(
            arm.model, arm.text, pin.COLLISION, package_dirs=[str(d) for d in arm.mesh_dirs]
        )
        self.bodies: list[Body] = []
        for obj in self.geom.geometryObjects:
            centre, radius = _bounding(obj.geometry)
            link = arm.model.frames[obj.parentFrame].name
            local = np.asarray(obj.placement.homogeneous, dtype=float)
            self.bodies.append(Body(link, obj.geometry, int(obj.parentJoint), local, centre, radius))
        self.links = len(self.bodies)
        self.look, self.box = _platform_body(problem)
        centre, radius = _bounding(self.box)
        self.bodies.append(Body(PLATFORM, self.box, -1, np.eye(4), centre, radius))
        self.obstacles = [
            (j, *shape.geometry()) for j, shape in enumerate(problem.obstacles) if shape.spatial
        ]
        self.spheres = [_obstacle_sphere(problem.obstacles[j]) for j, _, _ in self.obstacles]
        self.pairs = _self_pairs(self.model, self.bodies, set(map(frozenset, problem.disable_collisions)))
        self.compiled = _compile(self)
        self._local = (
            threading.local()
        )  # each thread's Pinocchio data (Kinematics.evaluate may run in several)

    # -- placements ---------------------------------------------------------------------------
    def placements(self, qs: FloatArray, xs: FloatArray) -> FloatArray:
        """The bodies' world placements at platform states ``qs`` (k × n) and joints ``xs``
        (k × p): k × bodies × 4 × 4 (compiled, :meth:`placed`, where the scene is; else
        Pinocchio's)."""
        if self.compiled is not None:
            return self.placed(qs, xs)[0]
        return self._pinocchio_placements(qs, xs)

    def placed(self, states: FloatArray, xs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The compiled placement (:func:`mobile_ik._contacts.place`) at platform states
        ``states[:, :n]`` and joints ``xs``: the bodies' poses (k × bodies × 4 × 4), the joints'
        world frames (k × joints × 3 × 4) and the mount poses with their Jacobians (k × (3 + 3n))."""
        compiled = self.compiled
        assert compiled is not None
        states = np.ascontiguousarray(states, dtype=float)
        xs = np.ascontiguousarray(xs, dtype=float)
        k, n = len(states), self.problem.platform.n
        poses = np.empty((k, len(self.bodies), 4, 4))
        frames = np.empty((k, compiled.chain[0].size, 3, 4))
        mounts = np.empty((k, 3 + 3 * n))
        given = compiled.no_poses
        if compiled.height < 0.0:  # the drawing's body part, posed by the plugin's look
            given = np.ascontiguousarray([self._platform_pose(q) for q in states[:, :n]])
        _contacts.place(
            compiled.mount,
            compiled.prm,
            states,
            xs,
            compiled.offset,
            compiled.rotation,
            compiled.chain,
            compiled.bodies,
            (compiled.height, given),
            frames,
            mounts,
            poses,
        )
        return poses, frames, mounts

    def _pinocchio_placements(self, qs: FloatArray, xs: FloatArray) -> FloatArray:
        import pinocchio as pin

        problem, model = self.problem, self.model
        data = model.createData()
        joints = sorted({body.joint for body in self.bodies[: self.links]})
        at = np.empty((len(qs), model.njoints, 4, 4))
        base = problem.manipulator.base_transforms(qs)
        out = np.empty((len(qs), len(self.bodies), 4, 4))
        for k, (q, x) in enumerate(zip(qs, xs)):
            pin.forwardKinematics(model, data, problem.arm.configuration(x))
            for j in joints:
                at[k, j] = data.oMi[j].homogeneous
            out[k, -1] = self._platform_pose(q)
        for b, body in enumerate(self.bodies[: self.links]):
            out[:, b] = base @ at[:, body.joint] @ body.local
        return out

    def _platform_pose(self, q: FloatArray) -> FloatArray:
        if self.look is None:  # [platform] body: a box standing on the floor about the reference point
            x, y, heading = (float(v) for v in self.problem.platform.mount_pose(q))
            return planar_transform(x, y, heading, z=self.problem.body[2] / 2.0)
        return self.look.poses(q)["body"]

    # -- distances ----------------------------------------------------------------------------
    def motion(self, qs: FloatArray, xs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The bodies' placements (:meth:`placements`), their bounding spheres' centres
        (k × bodies × 3) and the most any of their points moves to the next sample ((k − 1) × bodies)."""
        poses = self.placements(qs, xs)
        centres = np.einsum("kbij,bj->kbi", poses[:, :, :3, :3], np.array([b.centre for b in self.bodies]))
        centres += poses[:, :, :3, 3]
        return poses, centres, _steps(poses, centres, np.array([b.radius for b in self.bodies]))

    def pairs_of(
        self, poses: FloatArray, centres: FloatArray, steps: FloatArray, *, uncompiled: bool = False
    ) -> list[_Pair]:
        """The checked pairs over a sampled motion (:meth:`motion`), each with a lower bound of its
        distance at every sample and its sweep allowance; ``uncompiled``: only those the compiled
        penalty does not take (:attr:`Compiled.python`)."""
        pairs = []
        for b, body in enumerate(self.bodies):
            for o, (j, geometry, placement) in enumerate(self.obstacles):
                if uncompiled and o not in self.compiled.python:  # type: ignore[union-attr]
                    continue
                bound = self._bound(o, centres[:, b]) - body.radius
                pairs.append(_Pair.of(b, geometry, placement, j, None, bound, steps[:, b]))
        if uncompiled:
            return pairs
        for a, b in self.pairs:
            bound = np.linalg.norm(centres[:, a] - centres[:, b], axis=1)
            bound -= self.bodies[a].radius + self.bodies[b].radius
            other = self.bodies[b]
            pairs.append(_Pair.of(a, other.geometry, b, -1, other.name, bound, steps[:, a] + steps[:, b]))
        return pairs

    def clearances(
        self,
        times: FloatArray,
        qs: FloatArray,
        xs: FloatArray,
        *,
        per_body: bool = True,
        compiled: bool = False,
    ) -> dict[str, Clearance]:
        """Each body's :class:`Clearance` over the samples (the least over the obstacles and the
        bodies it is paired with, the sweep allowance included); bodies with nothing to check are
        left out.  ``per_body=False``: only the least of all, under the key ``""`` (far fewer
        exact distances: one threshold for every pair).

        ``compiled``: the primitive pairs' distances by the compiled contacts
        (:func:`mobile_ik._contacts.least`: the same bounds and order, GJK's distances, equal to
        coal's to about 1e-12 m), coal's only where a pair's cores overlap, GJK hands it back or
        an obstacle is a mesh — the solver's own check (:meth:`mobile_ik.Problem.clearance_of`);
        the default, coal's distances alone, is the independent re-check's
        (:func:`mobile_ik.verify`).
        """
        best: dict[str, Clearance] = {}
        if compiled and self.compiled is not None:
            self._compiled_least(best, times, qs, xs, per_body)
            if not self.compiled.python:
                return best
        poses, centres, steps = self.motion(qs, xs)
        pairs = self.pairs_of(poses, centres, steps, uncompiled=compiled and self.compiled is not None)
        for pair in sorted(pairs, key=lambda pair: float(pair.bound.min(initial=math.inf))):
            self._least(best, self.bodies[pair.body].name if per_body else "", pair, poses, times, qs)
        return best

    def nearer_than(
        self, times: FloatArray, qs: FloatArray, xs: FloatArray, distance: float
    ) -> Clearance | None:
        """Whether the motion comes nearer than ``distance``: a :class:`Clearance` under it (the
        first found, not the least), or None where it keeps that far — by the compiled contacts
        with ``distance`` the threshold from the start, which rules most samples out: a quick
        check of a whole motion."""
        best: dict[str, Clearance] = {}
        if self.compiled is None or self.compiled.python:
            found = self.nearest(times, qs, xs, compiled=True)
        else:
            self._compiled_least(best, times, qs, xs, False, bound=distance)
            found = best.get("")
        return found if found is not None and found.distance < distance else None

    def _compiled_least(
        self,
        best: dict[str, Clearance],
        times: FloatArray,
        qs: FloatArray,
        xs: FloatArray,
        per_body: bool,
        bound: float = math.inf,
    ) -> None:
        """:meth:`clearances`' compiled share (:func:`mobile_ik._contacts.least`) into ``best``:
        its primitive pairs, coal's distance at the samples it hands back; a finite ``bound``: only
        whether something comes nearer than it (the first found, not the least)."""
        compiled = self.compiled
        assert compiled is not None
        poses = self.placed(np.asarray(qs, dtype=float), xs)[0]
        names = [body.name if per_body else "" for body in self.bodies]
        index = {name: i for i, name in enumerate(dict.fromkeys(names))}
        keys = np.array([index[names[a]] for a in compiled.pairs[:, 0]], dtype=np.int64)
        least = np.full(len(index), bound)
        at = np.full((len(index), 2), -1, dtype=np.int64)
        handed = np.full((len(compiled.pairs), len(times)), np.nan)
        _contacts.least(
            poses,
            compiled.centres,
            compiled.radii,
            compiled.shapes,
            compiled.obstacles,
            compiled.obstacle_rotations,
            compiled.obstacle_translations,
            compiled.pairs,
            keys,
            least,
            at,
            handed,
            -math.inf if math.isinf(bound) else bound,
        )
        for m, k in zip(*np.nonzero(~np.isnan(handed))):  # coal's, where GJK handed them back
            pair = self.compiled_pair(int(m))
            # coal's EPA fails on some deep overlaps (−1.8e308): never below the bounding spheres'
            distance = max(self.witness(pair, poses, int(k))[0], self._sphere_bound(pair, poses[k]))
            distance -= handed[m, k]
            key = keys[m]
            if distance < least[key]:
                least[key], at[key] = distance, (m, k)
        for name, key in index.items():
            m, k = (int(v) for v in at[key])
            if m >= 0:
                pair = self.compiled_pair(m)
                x, y, _ = self.problem.platform.mount_pose(qs[k])
                found = (float(least[key]), pair.obstacle, float(times[k]), (float(x), float(y)))
                best[name] = Clearance(*found, int(times.size), self.bodies[pair.body].name, pair.other)

    def series(self, qs: FloatArray, xs: FloatArray) -> dict[str, FloatArray]:
        """Each body's least distance to what it is checked against at every sample (k,), coal's
        exact distances without the sweep allowance (what :func:`mobile_ik.plots.figure` draws)."""
        poses, centres, steps = self.motion(qs, xs)
        out: dict[str, FloatArray] = {}
        for pair in self.pairs_of(poses, centres, steps):
            found = np.array([self.witness(pair, poses, k)[0] for k in range(len(qs))])
            for name in (self.bodies[pair.body].name, pair.other):
                if name is not None:
                    out[name] = np.minimum(out[name], found) if name in out else found
        return out

    def compiled_pair(self, m: int) -> _Pair:
        """The compiled penalty's pair ``m`` (a row of :attr:`Compiled.pairs`), without bounds."""
        compiled = self.compiled
        assert compiled is not None
        a, other = (int(v) for v in compiled.pairs[m])
        none = np.zeros(0)
        if other >= 0:
            o = compiled.obstacles_of[other]
            j, geometry, placement = self.obstacles[o]
            return _Pair(a, geometry, placement, j, None, none, none, none)
        b = -other - 1
        return _Pair(a, self.bodies[b].geometry, b, -1, self.bodies[b].name, none, none, none)

    def witness(
        self, pair: _Pair, poses: FloatArray, k: int
    ) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """The pair's distance at sample ``k``, coal's witness points on its two bodies and the
        normal from the first to the second (world frame)."""
        second = poses[k, pair.other_pose] if isinstance(pair.other_pose, int) else pair.other_pose
        return _witness(self.bodies[pair.body].geometry, poses[k, pair.body], pair.geometry, second)

    def witnesses(self, q: FloatArray, x: FloatArray, clearance: Clearance) -> FloatArray | None:
        """coal's witness points (2 × 3, world frame: on the body, on the obstacle or the other
        body) of the pair ``clearance`` names, at platform state ``q`` and joints ``x`` (of a
        link with several collision elements, the nearest's); None where no checked pair matches."""
        poses, centres, steps = self.motion(q[None, :], x[None, :])
        found: tuple[float, FloatArray] | None = None
        for pair in self.pairs_of(poses, centres, steps):
            name = self.bodies[pair.body].name
            if (name, pair.obstacle, pair.other) != (clearance.body, clearance.obstacle, clearance.other):
                continue
            distance, first, second, _ = self.witness(pair, poses, 0)
            if found is None or distance < found[0]:
                found = (distance, np.vstack([first, second]))
        return None if found is None else found[1]

    def joint_jacobian(self, x: FloatArray, joint: int) -> FloatArray:
        """Pinocchio's Jacobian (6 × p) of ``joint`` at joints ``x``, in the arm base's axes."""
        import pinocchio as pin

        data = self._kinematics(x)
        return np.asarray(
            pin.getJointJacobian(self.model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        )

    def joint_origin(self, x: FloatArray, joint: int) -> FloatArray:
        """Where ``joint``'s frame is at joints ``x``, arm base frame."""
        return np.asarray(self._kinematics(x).oMi[joint].translation, dtype=float)

    def _kinematics(self, x: FloatArray) -> Any:
        """Pinocchio's data with the joint Jacobians at ``x`` (the last one kept)."""
        import pinocchio as pin

        local = self._local
        if not hasattr(local, "data"):
            local.data, local.at = self.model.createData(), b""
        key = np.asarray(x, dtype=float).tobytes()
        if local.at != key:
            pin.computeJointJacobians(self.model, local.data, self.problem.arm.configuration(x))
            local.at = key
        return local.data

    def _sphere_bound(self, pair: _Pair, poses: FloatArray) -> float:
        """A lower bound of ``pair``'s distance with the bodies at ``poses`` (bodies × 4 × 4): its
        first body's bounding sphere against the obstacle (:meth:`_bound`) or the other's sphere."""

        def centre(b: int) -> FloatArray:
            return poses[b, :3, :3] @ self.bodies[b].centre + poses[b, :3, 3]

        first = self.bodies[pair.body]
        if isinstance(pair.other_pose, int):
            other = self.bodies[pair.other_pose]
            gap = float(np.linalg.norm(centre(pair.body) - centre(pair.other_pose)))
            return gap - first.radius - other.radius
        o = next(o for o, (j, _, _) in enumerate(self.obstacles) if j == pair.obstacle)
        return float(self._bound(o, centre(pair.body)[None, :])[0]) - first.radius

    def _bound(self, o: int, points: FloatArray) -> FloatArray:
        """A lower bound of the distance from the points to obstacle ``o``: its closed form where
        it has one, else the distance to its bounding sphere."""
        exact = self.problem.obstacles[self.obstacles[o][0]].distance(points)
        if exact is not None:
            return exact
        centre, radius = self.spheres[o]
        return np.linalg.norm(points - centre, axis=1) - radius

    def _least(
        self,
        best: dict[str, Clearance],
        key: str,
        pair: _Pair,
        poses: FloatArray,
        times: FloatArray,
        qs: FloatArray,
    ) -> None:
        """The pair's exact distances, nearest lower bound first, until the bound passes the least
        found under ``key``; each exact distance ``d`` at sample ``k`` bounds the others from
        below by ``d − (the displacement between the samples)`` (the distance is 1-Lipschitz in
        the bodies' displacements), so few are computed.  The record updated where nearer."""
        current = best.get(key)
        least = math.inf if current is None else current.distance
        along = np.concatenate([[0.0], np.cumsum(pair.step)])  # how far the pair has moved
        allowance = pair.allowance
        low = pair.bound - allowance
        body = self.bodies[pair.body]
        while True:
            k = int(np.argmin(low))
            if not low[k] < least:
                return
            second = poses[k, pair.other_pose] if isinstance(pair.other_pose, int) else pair.other_pose
            raw = _distance(body.geometry, poses[k, pair.body], pair.geometry, second)
            if raw - allowance[k] < least:
                least = float(raw - allowance[k])
                x, y, _ = self.problem.platform.mount_pose(qs[k])
                best[key] = Clearance(
                    least,
                    pair.obstacle,
                    float(times[k]),
                    (float(x), float(y)),
                    int(times.size),
                    body.name,
                    pair.other,
                )
            np.maximum(low, raw - np.abs(along - along[k]) - allowance, out=low)
            low[k] = math.inf

    def nearest(
        self, times: FloatArray, qs: FloatArray, xs: FloatArray, *, compiled: bool = False
    ) -> Clearance | None:
        """The least of :meth:`clearances` (None: nothing to check; ``compiled`` as there)."""
        return self.clearances(times, qs, xs, per_body=False, compiled=compiled).get("")


@dataclass(frozen=True)
class _Pair:
    """A body and what it keeps clear of: an obstacle's geometry and placement, or another body
    (its index into the placements); ``bound`` a lower bound of their distance at each sample,
    ``step`` the most any point of the pair moves from each sample to the next, ``allowance``
    the sweep allowance at each sample (half the larger of its two steps)."""

    body: int
    geometry: Any
    other_pose: FloatArray | int
    obstacle: int
    other: str | None
    bound: FloatArray
    step: FloatArray
    allowance: FloatArray

    @classmethod
    def of(
        cls,
        body: int,
        geometry: Any,
        other_pose: FloatArray | int,
        obstacle: int,
        other: str | None,
        bound: FloatArray,
        step: FloatArray,
    ) -> _Pair:
        allowance = np.zeros(step.size + 1)
        if step.size:
            allowance[:-1] = step
            allowance[1:] = np.maximum(allowance[1:], step)
        return cls(body, geometry, other_pose, obstacle, other, bound, step, allowance / 2.0)


@dataclass(frozen=True)
class Compiled:
    """The scene as the compiled contact work takes it (:mod:`mobile_ik._contacts`).

    Attributes:
        mount: the platform's compiled mount pose (its address) and ``prm`` its parameters.
        offset: the mount offset; ``rotation`` the mount rotation (3 × 3).
        chain: the arm's joints (:func:`_chain`).
        bodies: each body's joint (−1: the platform's body), rotation and translation in it.
        height: the platform's body's centre over the floor (−1: posed by the plugin's look).
        shapes: each body's primitive row (:mod:`mobile_ik._contacts`); ``centres``, ``radii``
            its bounding sphere in its own frame.
        obstacles: the primitive obstacles' rows, ``obstacle_rotations``, ``obstacle_translations`` their
            placements; ``obstacles_of`` their indices into :attr:`CollisionScene.obstacles`.
        python: the indices into :attr:`CollisionScene.obstacles` of those coal alone measures.
        pairs: the compiled pairs, rows ``(body, other)`` (``other ≥ 0``: a compiled obstacle;
            ``< 0``: the body ``−other − 1``).
    """

    mount: int
    prm: FloatArray
    offset: FloatArray
    rotation: FloatArray
    chain: tuple[Any, ...]
    bodies: tuple[Any, ...]
    height: float
    shapes: FloatArray
    centres: FloatArray
    radii: FloatArray
    obstacles: FloatArray
    obstacle_rotations: FloatArray
    obstacle_translations: FloatArray
    obstacles_of: tuple[int, ...]
    python: frozenset[int]
    pairs: NDArray[np.int64]
    no_poses: FloatArray


def primitive(geometry: Any) -> tuple[float, float, float, float] | None:
    """The compiled shape row of a coal geometry (a sphere, capsule, box or cylinder), or None."""
    import coal

    if isinstance(geometry, coal.Sphere):
        return (_contacts.SPHERE, float(geometry.radius), 0.0, 0.0)
    if isinstance(geometry, coal.Capsule):
        return (_contacts.CAPSULE, float(geometry.radius), float(geometry.halfLength), 0.0)
    if isinstance(geometry, coal.Box):
        return (_contacts.BOX, *(float(v) for v in geometry.halfSide))  # type: ignore[return-value]
    if isinstance(geometry, coal.Cylinder):
        return (_contacts.CYLINDER, float(geometry.radius), float(geometry.halfLength), 0.0)
    return None


def _compile(scene: CollisionScene) -> Compiled | None:
    """The scene for the compiled contact work, None where a body is not a primitive or a joint
    not revolute or prismatic (then coal and Pinocchio alone: the same figures, slower)."""
    shapes = [primitive(body.geometry) for body in scene.bodies]
    chain = joints_of(scene.model)
    if chain is None or any(shape is None for shape in shapes):
        return None
    problem = scene.problem
    rows: list[tuple[float, float, float, float]] = []
    rotations: list[FloatArray] = []
    translations: list[FloatArray] = []
    of: list[int] = []
    python: set[int] = set()
    for o, (_, geometry, placement) in enumerate(scene.obstacles):
        placement = np.asarray(placement, dtype=float)
        row = primitive(geometry)
        if row is None:
            python.add(o)
            continue
        rows.append(row)
        rotations.append(placement[:3, :3])
        translations.append(placement[:3, 3])
        of.append(o)
    pairs = [(b, c) for b in range(len(scene.bodies)) for c in range(len(rows))]
    pairs += [(a, -b - 1) for a, b in scene.pairs]
    manipulator = problem.manipulator
    rotation = np.eye(3) if manipulator.mount_rotation is None else manipulator.mount_rotation
    arm = scene.bodies[: scene.links]
    return Compiled(
        int(problem.platform.kernels_for(problem.basis.harmonics)[1].address),
        np.array(problem.platform.parameter_vector, dtype=float),
        np.array(manipulator.mount, dtype=float),
        np.ascontiguousarray(rotation, dtype=float),
        chain,
        (
            np.array([b.joint for b in arm] + [-1], dtype=np.int64),
            np.ascontiguousarray([b.local[:3, :3] for b in scene.bodies], dtype=float),
            np.ascontiguousarray([b.local[:3, 3] for b in scene.bodies], dtype=float),
        ),
        -1.0 if scene.look is not None else problem.body[2] / 2.0,
        np.array(shapes, dtype=float),
        np.array([b.centre for b in scene.bodies], dtype=float),
        np.array([b.radius for b in scene.bodies], dtype=float),
        np.array(rows, dtype=float).reshape(-1, 4),
        np.ascontiguousarray(rotations, dtype=float).reshape(-1, 3, 3),
        np.ascontiguousarray(translations, dtype=float).reshape(-1, 3),
        tuple(of),
        frozenset(python),
        np.array(pairs, dtype=np.int64).reshape(-1, 2),
        np.zeros((0, 4, 4)),
    )


def _distance(g1: Any, m1: FloatArray, g2: Any, m2: FloatArray) -> float:
    """coal's distance between two geometries at world placements (4 × 4)."""
    return _witness(g1, m1, g2, m2)[0]


@functools.cache
def _request() -> Any:
    """coal's distance request at :data:`TOLERANCE` (read only by ``coal.distance``)."""
    import coal

    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = TOLERANCE
    request.gjk_max_iterations = request.epa_max_iterations = 1000
    return request


def _witness(
    g1: Any, m1: FloatArray, g2: Any, m2: FloatArray
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """coal's distance, witness points and normal (from the first to the second) of two
    geometries at world placements (4 × 4)."""
    import coal

    request, result = _request(), coal.DistanceResult()
    t1 = coal.Transform3s(np.ascontiguousarray(m1[:3, :3]), np.ascontiguousarray(m1[:3, 3]))
    t2 = coal.Transform3s(np.ascontiguousarray(m2[:3, :3]), np.ascontiguousarray(m2[:3, 3]))
    distance = float(coal.distance(g1, t1, g2, t2, request, result))
    first, second = np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())
    return distance, first, second, np.array(result.normal)


def _steps(poses: FloatArray, centres: FloatArray, radii: FloatArray) -> FloatArray:
    """The most any point of each body moves from each sample to the next ((k − 1) × bodies):
    ``|Δc| + r·Δφ`` (the module's sweep allowance is half the larger of a sample's two)."""
    if poses.shape[0] < 2:
        return np.zeros((0, poses.shape[1]))
    moved = np.linalg.norm(np.diff(centres, axis=0), axis=2)
    relative = np.einsum("kbji,kbjl->kbil", poses[:-1, :, :3, :3], poses[1:, :, :3, :3])
    cosine = np.clip((np.trace(relative, axis1=2, axis2=3) - 1.0) / 2.0, -1.0, 1.0)
    return np.asarray(moved + radii * np.arccos(cosine))


def _obstacle_sphere(shape: Obstacle) -> tuple[FloatArray, float]:
    lo, hi = shape.bounds()
    return (lo + hi) / 2.0, float(np.linalg.norm(hi - lo) / 2.0)


def _platform_body(problem: Any) -> tuple[PlatformLook | None, Any]:
    """The platform's body: the drawing's part ``body`` where it is a box and no ``[platform]
    body`` is given (the look that poses it), else the given box standing on the floor."""
    import coal

    if problem.body is not None:
        return None, coal.Box(*problem.body)
    look = PlatformLook(problem.platform)
    part = next((p for p in look.parts if p.name == "body" and p.shape == "box"), None)
    if part is None:
        raise ProblemError(
            "the platform's drawing has no box named 'body': give [platform] body = [length, width, height]",
            key="platform_options.body",
        )
    return look, coal.Box(*part.size)


def _self_pairs(model: Any, bodies: Sequence[Body], disabled: set[frozenset[str]]) -> list[tuple[int, int]]:
    """The pairs of the robot's bodies to check (indices into ``bodies``; see the module)."""
    adjacent = set()
    for frame in model.frames:  # a link's parent link, through the joint frame between them
        joint = model.frames[frame.parentFrame]
        if joint.type in (pin_type("JOINT"), pin_type("FIXED_JOINT")):
            above = model.frames[joint.parentFrame].name
            adjacent.add(frozenset((frame.name, above)))
    # the root's links and the links of the joints attached to it stand on the mount
    mounted = {b.name for b in bodies if b.joint == 0 or (b.joint > 0 and model.parents[b.joint] == 0)}
    pairs = []
    for a in range(len(bodies)):
        for b in range(a + 1, len(bodies)):
            first, second = bodies[a], bodies[b]
            names = frozenset((first.name, second.name))
            if len(names) == 1 or names in disabled or names in adjacent:
                continue
            if second.name == PLATFORM:
                if first.name not in mounted:
                    pairs.append((a, b))
            elif first.joint != second.joint:
                pairs.append((a, b))
    return pairs


def pin_type(name: str) -> Any:
    """Pinocchio's frame type of ``name`` (``JOINT``, ``FIXED_JOINT``, ``BODY``)."""
    import pinocchio as pin

    return getattr(pin.FrameType, name)
