"""What is drawn: the platform, the arm, the target, the paths, the obstacles and the two clips.

The drawing lives under ``/meshcat/mobile_ik`` (:data:`ROOT`).  One meshcat animation,
with meshcat's play / pause / scrub controls (the "Animations" folder), carries two clips
of the same length:

* ``motion``: the platform driving from ``q0`` to ``q(T)``, the arm fixed at ``x``;
* ``iterations``: the platform and the arm at ``T`` of each iterate, with its paths, from the
  first to the solution (at most ``max_iterates`` of them, evenly sampled).  This group is
  hidden unless ``show_iterations=True``; tick it in meshcat's "Scene" folder.

A problem with obstacles also has them on the floor (``obstacles/<k>``), the platform's
footprint moving with its reference point in the motion clip (``motion/footprint``) and the
outline of the region it sweeps (``motion/footprint_outline``): see :mod:`.floor`; and a
marker at the motion's closest approach to them (``closest/<body>-obstacle<k>``), shown from
that instant of the motion clip on: see :mod:`.closest`.

The camera is framed on the motion: see :func:`_frame`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ResultFileError
from ..paths import PathResult
from ..results import Result
from ..timing import time_law as check_time_law
from ..timing import timing
from ..visuals import PlatformLook, VisualPart, rotation_x
from ._meshcat import quiet_meshcat
from .closest import CLOSEST_COLOUR, MARKER_RADIUS, approach
from .errors import ViewerError, VizWarning
from .floor import (
    FOOTPRINT_COLOUR,
    footprint_object,
    footprint_pose,
    obstacle_objects,
    obstacle_points,
    swept_outline,
)
from .meshes import MeshRoots
from .model import _Model
from .shapes import ArmLook, ArmShape, arm_look

__all__ = ["CAMERA_FOV", "ROOT", "SceneSummary", "scene"]

FloatArray = NDArray[np.float64]

#: Group of everything drawn, under the visualizer's path (``/meshcat/mobile_ik``).
ROOT = "mobile_ik"
#: Vertical field of view of meshcat's default camera, degrees.
CAMERA_FOV = 75.0
#: Direction from the point looked at to the camera (world frame): ahead-right and above.
_VIEW = np.array([0.25, -1.0, 0.6]) / np.linalg.norm([0.25, -1.0, 0.6])

_TOOL_PATH_COLOUR = 0xF28C28
_PLATFORM_PATH_COLOUR = 0x2060C0
_TARGET_COLOUR = 0xD02020
#: Length of the axes drawn for a pose target and the tip frame, metres.
_TRIAD_LENGTH = 0.25


@dataclass(frozen=True)
class SceneSummary:
    """What :func:`scene` drew.

    Attributes:
        objects: scene paths that received an object (``set_object``), e.g.
            ``"/meshcat/mobile_ik/motion/platform/body/shape"``.
        animated: scene paths animated by the clips.
        arm: ``"visuals"`` (URDF visuals) or ``"skeleton"`` (lines between joint frames).
        iterates: iteration numbers (``result.iterate_numbers``) shown by the iterations clip
            (empty for a path result's scene).
        duration: playback length of both clips, seconds.
        notes: what fell back or was left out, one line each (those that change the picture
            are also issued as :class:`VizWarning`).
        look_at: the point the camera looks at, world frame (m): the centre of the bounding
            box of the framed points (paths, target, platform parts and arm at start and end).
        camera: the camera's position, world frame (m).
        samples: the path samples shown by a path result's scene, one per frame (empty for
            a solve result's scene).
    """

    objects: tuple[str, ...]
    animated: tuple[str, ...]
    arm: Literal["visuals", "skeleton"]
    iterates: tuple[int, ...]
    duration: float
    notes: tuple[str, ...]
    look_at: tuple[float, float, float]
    camera: tuple[float, float, float]
    samples: tuple[int, ...] = ()


def scene(
    result: Result,
    vis: Any,
    *,
    duration: float = 4.0,
    samples: int = 121,
    max_iterates: int = 60,
    show_iterations: bool = False,
    play: bool = True,
    package_dirs: Sequence[str | Path] = (),
    time_law: str = "linear",
) -> SceneSummary:
    """Draw ``result`` into the meshcat visualizer ``vis`` and load its animation.

    Args:
        result: a solve result (from :func:`mobile_ik.solve` or :meth:`Result.load`).
        vis: a ``meshcat.Visualizer`` (e.g. :attr:`Recorder.visualizer`, or a live one).
        duration: playback length of each clip in seconds (the motion's ``[0, T]`` is
            stretched to it; an exported motion's duration plays it at its timing).
        time_law: ``"linear"`` or ``"rest"``: when the motion clip passes each point of the path
            (:mod:`mobile_ik.timing`, as ``mobile-ik export --time-law``).
        samples: time samples of the motion clip and of the paths.
        max_iterates: at most this many iterates in the iterations clip (evenly sampled,
            the first and the last always included).
        show_iterations: make the iterations group visible from the start.
        play: start playing when the page loads.
        package_dirs: folders holding URDF packages, for ``package://NAME/…`` meshes
            (besides ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``); see :mod:`.meshes`.

    Returns:
        A :class:`SceneSummary`.

    Raises:
        ViewerError: a bad ``duration``, ``samples`` or ``max_iterates``.
        ResultFileError: the result cannot be drawn (its platform plugin is not
            installed, its problem tables are incomplete, its controls cannot be integrated).
        PluginError: the platform plugin's drawing methods return the wrong kind of value.
    """
    quiet_meshcat()
    import meshcat.animation as ma

    if isinstance(result, PathResult):
        raise ViewerError("scene() draws a mobile_ik.Result; draw a PathResult with path_scene()")
    if not duration > 0 or not math.isfinite(duration):
        raise ViewerError(f"duration must be a positive number of seconds, got {duration!r}")
    if samples < 2 or max_iterates < 2:
        raise ViewerError(f"samples and max_iterates must be at least 2, got {samples}, {max_iterates}")
    writer = _writer(vis, _Model(result, package_dirs))
    anim = ma.Animation(default_framerate=1)  # key times in seconds
    law = check_time_law(time_law)
    framed = writer.motion(anim, samples=samples, duration=duration, law=law)
    indices = _sample_iterates(len(result.iterates), max_iterates)
    shown = writer.iterations(
        anim, indices, duration=duration, visible=show_iterations, samples=min(samples, 61)
    )
    look_at, camera = _frame(vis, framed)
    vis.set_animation(anim, play=play, repetitions=1)
    notes = writer.all_notes()
    return SceneSummary(
        objects=tuple(writer.objects),
        animated=tuple(f"{writer.root.path.lower()}/{p}" for p in sorted(writer.animated)),
        arm=writer.arm_look.mode,
        iterates=tuple(shown),
        duration=float(duration),
        notes=tuple(notes),
        look_at=look_at,
        camera=camera,
    )


def _writer(vis: Any, model: _Model) -> _SceneWriter:
    """The writer of ``model``'s drawing under ``vis``'s root; the arm's fallbacks warned."""
    source = model.arm  # a result file's folders count below its own folder only (Arm.mesh_dirs)
    withheld = len(source.mesh_dirs) < len(source.package_dirs)
    dirs = (*model.package_dirs, *source.mesh_dirs)
    vouched = source.mesh_digests if source.recorded_digests else None  # a result's own meshes
    roots = MeshRoots.of(
        source.path, source.text, dirs, withheld=withheld, vouched=vouched, recorded=source.package_dirs
    )
    arm = arm_look(source, roots)
    for why in arm.warnings:
        warnings.warn(why, VizWarning, stacklevel=3)
    return _SceneWriter(vis[ROOT], model, PlatformLook(model.platform), arm)


class _SceneWriter:
    """Sets objects and transforms under the root, and remembers what it did."""

    def __init__(self, root: Any, model: _Model, platform: PlatformLook, arm: ArmLook) -> None:
        self.root = root
        self.model = model
        self.look = platform
        self.arm_look = arm
        self.arm_shapes = arm.shapes
        self.objects: list[str] = []
        self.animated: set[str] = set()
        self.notes: list[str] = []

    def all_notes(self) -> list[str]:
        """What fell back: the platform's look, the arm's meshes and visuals, the drawing."""
        look, arm = self.look, self.arm_look
        return [*([look.note] if look.note else []), *arm.warnings, *arm.notes, *self.notes]

    # -- the two parts of the scene
    def motion(self, anim: Any, *, samples: int, duration: float, law: str) -> FloatArray:
        """Target, paths and the motion clip (key frames at the law's times, the path at its path
        times); returns the points the camera frames."""
        model = self.model
        target = model.target
        self.sphere("target", 0.06, _TARGET_COLOUR, translation=target)
        self.line("target_drop", np.array([[target[0], target[1], 0.0], target]), _TARGET_COLOUR, opacity=0.5)
        if model.target_pose is not None:  # a pose task: the target's axes, and the tip's along the motion
            self.triad("target_frame", model.target_pose)
            self.triad("motion/mount/tip_frame", model.tip_placement(model.result.x))
        timed = timing(law, samples, model.horizon, duration)
        _, qs, ys = model.motion(timed.s)
        ground = model.ground_path(qs)
        self.line("motion/tool_path", ys, _TOOL_PATH_COLOUR)
        self.line("motion/platform_path", ground, _PLATFORM_PATH_COLOUR)
        mounts = model.mount_poses(qs)
        floor = self.floor("motion", mounts[0])
        if model.obstacles:
            outline = swept_outline(mounts, model.footprint)
            self.line("motion/footprint_outline", outline, FOOTPRINT_COLOUR, opacity=0.6)
            floor = np.vstack([floor, outline])
        x = model.result.x
        self.platform("motion/platform", self.look.parts)
        self.arm("motion/mount/arm", self.arm_shapes)
        arm_poses = self.arm_poses(x)
        self.pose_arm("motion/mount/arm", arm_poses)
        for frame, q, mount in zip(timed.t, qs, mounts):
            with anim.at_frame(self.root, float(frame)) as f:
                for name, pose in self.look.poses(q).items():
                    self.animate(f, f"motion/platform/{name}", pose)
                self.animate(f, "motion/mount", model.base_transform(q))
                if model.obstacles:
                    self.animate(f, "motion/footprint", footprint_pose(mount))
        self.pose_platform("motion/platform", self.look.poses(qs[0]))
        self.transform("motion/mount", model.base_transform(qs[0]))
        framed = [ys, ground, target[None, :], floor, self.closest(anim, timed.s, timed.t)]
        for q in (qs[0], qs[-1]):  # the platform parts and the arm's shapes at the start and at the end
            framed.append(np.array([pose[:3, 3] for pose in self.look.poses(q).values()]))
            base = model.base_transform(q)
            framed.append(np.array([(base @ pose)[:3, 3] for pose in arm_poses.values()]))
        return np.vstack(framed)

    def iterations(
        self, anim: Any, indices: Sequence[int], *, duration: float, visible: bool, samples: int
    ) -> list[int]:
        """Ghost platform and arm at ``q(T)`` of each sampled iterate; its paths, one per frame."""
        frames = self._iterate_frames(indices, samples)
        if not frames:
            return []
        self.root["iterations"].set_property("visible", bool(visible))
        self.platform("iterations/platform", self.look.parts, opacity=0.55)
        self.arm("iterations/mount/arm", self.arm_shapes, opacity=0.55)
        step = duration / max(len(frames) - 1, 1)
        count = len(frames)
        for j, (k, x, q_end, ground, ys) in enumerate(frames):
            shade = j / max(count - 1, 1)
            path = f"iterations/paths/{k:05d}"
            self.line(f"{path}/platform_path", ground, _blend(0x9A9A9A, 0x20A050, shade))
            self.line(f"{path}/tool_path", ys, _blend(0xC0C0C0, _TOOL_PATH_COLOUR, shade))
            self.root[path].set_property("visible", j == 0)
            with anim.at_frame(self.root, j * step) as f:
                for name, pose in self.look.poses(q_end).items():
                    self.animate(f, f"iterations/platform/{name}", pose)
                self.animate(f, "iterations/mount", self.model.base_transform(q_end))
                for name, pose in self.arm_poses(x).items():
                    self.animate(f, f"iterations/mount/arm/{name}", pose)
            # each path is visible during its own frame only (boolean tracks are discrete)
            for when, shown in _visibility_keys(j, count, step):
                with anim.at_frame(self.root, when) as f:
                    f[path].set_property("visible", "boolean", shown)
            self.animated.add(path)
        _, x0, q0_end, _, _ = frames[0]
        self.pose_platform("iterations/platform", self.look.poses(q0_end))
        self.transform("iterations/mount", self.model.base_transform(q0_end))
        self.pose_arm("iterations/mount/arm", self.arm_poses(x0))
        return [f[0] for f in frames]

    def _iterate_frames(
        self, indices: Sequence[int], samples: int
    ) -> list[tuple[int, FloatArray, FloatArray, FloatArray, FloatArray]]:
        """``(iteration, x, q(T), ground path, tool path)`` of the rows of ``iterates`` that integrate."""
        model = self.model
        times = np.linspace(0.0, model.horizon, samples)
        numbers = model.result.iterate_numbers
        frames, skipped = [], []
        for row in indices:
            k = int(numbers[row])
            z = np.asarray(model.result.iterates[row], dtype=float)
            try:
                if not np.all(np.isfinite(z)):
                    raise ResultFileError("not finite")
                _, qs, ys = model.motion(times, z)
            except ResultFileError:
                skipped.append(k)
                continue
            if not (np.all(np.isfinite(qs)) and np.all(np.isfinite(ys))):
                skipped.append(k)
                continue
            frames.append((k, z[model.s :], qs[-1], model.ground_path(qs), ys))
        if skipped:
            self.notes.append(
                f"iterates {skipped} cannot be integrated and are left out of the iterations clip"
            )
        return frames

    def closest(self, anim: Any, path_times: FloatArray, clip_times: FloatArray) -> FloatArray:
        """The marker of the closest approach (:mod:`.closest`), shown in the motion clip from the
        clip time of its path time on; returns the points the camera frames (none without it)."""
        found = approach(self.model)
        if found is None:
            return np.zeros((0, 3))
        group = f"closest/{found.name}"
        self.sphere(f"{group}/point", MARKER_RADIUS, CLOSEST_COLOUR, translation=found.point)
        framed = [found.point[None, :]]
        if found.witnesses is not None:
            self.line(f"{group}/witness", found.witnesses, CLOSEST_COLOUR)
            for end, at in zip(("witness_body", "witness_other"), found.witnesses):
                self.sphere(f"{group}/{end}", MARKER_RADIUS / 2.0, CLOSEST_COLOUR, translation=at)
            framed.append(found.witnesses)
        when = float(np.interp(found.clearance.time, path_times, clip_times))
        self.root[group].set_property("visible", True)  # shown where the clip does not play
        for at, shown in ((0.0, when <= 0.0), (when, True)):
            with anim.at_frame(self.root, at) as f:
                f[group].set_property("visible", "boolean", shown)
        self.animated.add(group)
        return np.vstack(framed)

    def floor(self, group: str, mount: FloatArray) -> FloatArray:
        """The obstacles and ``<group>/footprint`` at the mount pose ``mount`` (:mod:`.floor`),
        nothing without obstacles; returns the points the camera frames (k × 3, maybe none)."""
        obstacles = self.model.obstacles
        if not obstacles:
            return np.zeros((0, 3))
        for obj in (*obstacle_objects(obstacles), footprint_object(group, self.model.footprint)):
            self._set(obj.path, obj.geometry, obj.material)
            self.transform(obj.path, obj.transform)
        self.transform(f"{group}/footprint", footprint_pose(mount))
        return obstacle_points(obstacles)

    # -- meshcat commands
    def _set(self, path: str, obj: Any, material: Any = None) -> None:
        node = self.root[path]
        node.set_object(obj, material)
        self.objects.append(str(node.path.lower()))

    def transform(self, path: str, matrix: FloatArray) -> None:
        self.root[path].set_transform(np.asarray(matrix, dtype=float))

    def animate(self, frame: Any, path: str, matrix: FloatArray) -> None:
        frame[path].set_transform(np.asarray(matrix, dtype=float))
        self.animated.add(path)

    def sphere(self, path: str, radius: float, colour: int, *, translation: FloatArray) -> None:
        import meshcat.geometry as mg

        self._set(path, mg.Sphere(radius), mg.MeshLambertMaterial(color=colour))
        self.transform(path, _translation(*translation))

    def triad(self, path: str, pose: FloatArray) -> None:
        """The axes of a frame (x red, y green, z blue), :data:`_TRIAD_LENGTH` long, at ``pose``."""
        import meshcat.geometry as mg

        self._set(path, mg.triad(_TRIAD_LENGTH))
        self.transform(path, pose)

    def line(self, path: str, points: FloatArray, colour: int, *, opacity: float = 1.0) -> None:
        import meshcat.geometry as mg

        geometry = mg.PointsGeometry(np.asarray(points, dtype=np.float32).T)
        self._set(path, mg.Line(geometry, mg.LineBasicMaterial(color=colour, linewidth=2, opacity=opacity)))

    def platform(self, path: str, parts: Sequence[VisualPart], *, opacity: float = 1.0) -> None:
        import meshcat.geometry as mg

        for part in parts:
            if part.shape == "box":
                geometry, intrinsic = mg.Box(list(part.size)), np.eye(4)
            elif part.shape == "cylinder":
                geometry, intrinsic = mg.Cylinder(part.size[1], part.size[0]), rotation_x(math.pi / 2)
            else:
                geometry, intrinsic = mg.Sphere(part.size[0]), np.eye(4)
            self._set(f"{path}/{part.name}/shape", geometry, _material(part.colour, opacity))
            self.transform(f"{path}/{part.name}/shape", intrinsic)

    def pose_platform(self, path: str, poses: dict[str, FloatArray]) -> None:
        for name, pose in poses.items():
            self.transform(f"{path}/{name}", pose)

    def arm(self, path: str, shapes: Sequence[ArmShape], *, opacity: float = 1.0) -> None:
        import meshcat.geometry as mg

        for shape in shapes:
            node = f"{path}/{shape.name}/shape"
            if isinstance(shape.geometry, mg.Object):  # lines of the skeleton carry their material
                self._set(node, shape.geometry)
            else:
                self._set(node, shape.geometry, _material(shape.colour, opacity))
            self.transform(node, shape.intrinsic)

    def arm_poses(self, x: FloatArray) -> dict[str, FloatArray]:
        """Shape name → transform in the arm's base frame at joint positions ``x``."""
        joints = self.model.joint_placements(x)
        return {s.name: joints[s.joint] @ s.placement for s in self.arm_shapes}

    def pose_arm(self, path: str, poses: dict[str, FloatArray]) -> None:
        for name, pose in poses.items():
            self.transform(f"{path}/{name}", pose)


def _frame(vis: Any, points: FloatArray) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Aim meshcat's camera at the centre of ``points`` from far enough to see them all.

    meshcat 0.3's orbit controls always look at the scene's origin, so the drawing (and the
    grid, vertically) is shifted by minus the centre ``c`` of the points' bounding box; the
    camera (``/Cameras/default/rotated/<object>``, in three.js's y-up frame: world
    ``(x, y, z)`` is ``(x, z, −y)`` there) stands along :data:`_VIEW` at the distance where the
    sphere about ``c`` through the farthest point fits in the vertical field of view.

    Returns:
        ``c`` and the camera position, world frame.
    """
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) == 0:
        points = np.zeros((1, 3))
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    radius = max(float(np.max(np.linalg.norm(points - centre, axis=1))), 0.5) * 1.1
    distance = radius / math.sin(math.radians(CAMERA_FOV) / 2.0)
    offset = distance * _VIEW
    vis[ROOT].set_transform(_translation(*(-centre)))
    vis["/Grid"].set_transform(_translation(0.0, 0.0, -centre[2]))
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    camera.set_property("far", float(max(100.0, 4.0 * distance)))
    look_at = (float(centre[0]), float(centre[1]), float(centre[2]))
    position = centre + offset
    return look_at, (float(position[0]), float(position[1]), float(position[2]))


def _visibility_keys(j: int, count: int, step: float) -> list[tuple[float, bool]]:
    keys = [(0.0, j == 0)]
    if j > 0:
        keys.append((j * step, True))
    if j < count - 1:
        keys.append(((j + 1) * step, False))
    if count > 1 and (count - 1) * step > keys[-1][0]:
        keys.append(((count - 1) * step, j == count - 1))
    return keys


def _sample_iterates(count: int, at_most: int) -> list[int]:
    if count <= at_most:
        return list(range(count))
    return sorted({round(float(v)) for v in np.linspace(0, count - 1, at_most)})


def _material(colour: Sequence[float], opacity: float = 1.0) -> Any:
    import meshcat.geometry as mg

    r, g, b, a = (float(c) for c in colour)
    alpha = a * opacity
    rgb = (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255)
    return mg.MeshLambertMaterial(color=rgb, opacity=alpha, transparent=alpha < 1.0)


def _blend(a: int, b: int, w: float) -> int:
    out = 0
    for shift in (16, 8, 0):
        ca, cb = (a >> shift) & 0xFF, (b >> shift) & 0xFF
        out |= round(ca + (cb - ca) * w) << shift
    return out


def _translation(x: float, y: float, z: float) -> FloatArray:
    out = np.eye(4)
    out[:3, 3] = (float(x), float(y), float(z))
    return out
