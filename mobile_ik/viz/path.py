"""The scene of a path result: the platform and the arm at each path sample, over the targets.

Under ``/meshcat/mobile_ik`` (:data:`~.scene.ROOT`), :func:`path_scene` draws

* ``path/targets``: the targets as a polyline, and ``path/target``, a marker on the current
  sample's target (animated);
* ``path/platform_path``: the arm base's ground position at ``q(T)`` of each shown sample (it
  closes for a repeatable inverse and wanders lap after lap for the pseudo-inverse);
* ``path/platform`` and ``path/mount/arm``: the platform at ``q(T)`` of each sample's solution
  and the arm at its ``x``, one animation frame per shown sample (clip ``path``);
* for a problem with obstacles, ``obstacles/<k>`` on the floor and ``path/footprint``, the
  platform's footprint at each sample's ``q(T)`` (:mod:`.floor`).

The scene machinery (platform look, arm shapes, camera framing) is :mod:`.scene`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ResultFileError
from ..paths import PathResult
from ._meshcat import quiet_meshcat
from .errors import ViewerError
from .floor import footprint_pose
from .model import _Model
from .scene import SceneSummary, _frame, _sample_iterates, _SceneWriter, _translation, _writer

__all__ = ["MAX_FRAMES", "path_scene"]

FloatArray = NDArray[np.float64]

#: Default bound on the frames of a path scene (samples beyond it are evenly thinned out).
MAX_FRAMES = 400
#: Playback seconds per frame when no duration is given (at least 4 s in all).
_SECONDS_PER_FRAME = 0.06

_TARGETS_COLOUR = 0xD02020
_PLATFORM_PATH_COLOUR = 0x2060C0


def path_scene(
    result: PathResult,
    vis: Any,
    *,
    duration: float | None = None,
    max_samples: int = MAX_FRAMES,
    play: bool = True,
    package_dirs: Sequence[str | Path] = (),
) -> SceneSummary:
    """Draw a path result into the meshcat visualizer ``vis`` and load its animation.

    Frame j shows sample ``summary.samples[j]``: the platform at ``q(T)`` of that sample's
    solution (re-integrated by SciPy from its configuration) with the arm at its ``x``.

    Args:
        result: a path result (from :func:`mobile_ik.follow` or :meth:`PathResult.load`).
        vis: a ``meshcat.Visualizer`` (e.g. :attr:`Recorder.visualizer`, or a live one).
        duration: playback length in seconds; default 0.06 s per frame, at least 4 s.
        max_samples: at most this many frames (evenly sampled, the first and the last sample
            always included).
        play: start playing when the page loads.
        package_dirs: folders holding URDF packages (see :func:`~.scene.scene`).

    Returns:
        A :class:`~.scene.SceneSummary` whose ``samples`` are the samples shown.

    Raises:
        ViewerError: a bad ``duration`` or ``max_samples``.
        ResultFileError: not a path result, or a configuration cannot be integrated.
        PluginError: the platform plugin's drawing methods return the wrong kind of value.
    """
    quiet_meshcat()
    import meshcat.animation as ma

    if not isinstance(result, PathResult):
        raise ResultFileError(f"expected a mobile_ik.PathResult, got {type(result).__name__}")
    if isinstance(max_samples, bool) or not isinstance(max_samples, int) or max_samples < 2:
        raise ViewerError(f"max_samples must be a whole number ≥ 2, got {max_samples!r}")
    shown = _sample_iterates(len(result.statuses), max_samples)
    if duration is None:
        duration = max(4.0, _SECONDS_PER_FRAME * len(shown))
    if not duration > 0 or not math.isfinite(duration):
        raise ViewerError(f"duration must be a positive number of seconds, got {duration!r}")
    writer = _writer(vis, _Model(result, package_dirs))
    anim = ma.Animation(default_framerate=1)  # key times in seconds
    framed = _draw(writer, anim, result, shown, duration)
    look_at, camera = _frame(vis, framed)
    vis.set_animation(anim, play=play, repetitions=1)
    notes = writer.all_notes()
    return SceneSummary(
        objects=tuple(writer.objects),
        animated=tuple(f"{writer.root.path.lower()}/{p}" for p in sorted(writer.animated)),
        arm=writer.arm_look.mode,
        iterates=(),
        duration=float(duration),
        notes=tuple(notes),
        look_at=look_at,
        camera=camera,
        samples=tuple(shown),
    )


def _draw(
    writer: _SceneWriter, anim: Any, result: PathResult, shown: list[int], duration: float
) -> FloatArray:
    """The path's objects and its clip; returns the points the camera frames."""
    model = writer.model
    ends = np.array([0.0, model.horizon])
    q_ends = np.array([model.motion(ends, result.configurations[k])[1][-1] for k in shown])
    if not np.all(np.isfinite(q_ends)):
        raise ResultFileError("a path sample's configuration cannot be integrated for drawing")
    targets = np.asarray(result.targets, dtype=float)
    ground = model.ground_path(q_ends)
    writer.line("path/targets", targets, _TARGETS_COLOUR)
    writer.line("path/platform_path", ground, _PLATFORM_PATH_COLOUR)
    writer.sphere("path/target", 0.03, _TARGETS_COLOUR, translation=targets[shown[0]])
    mounts = model.mount_poses(q_ends)
    floor = writer.floor("path", mounts[0])
    writer.platform("path/platform", writer.look.parts)
    writer.arm("path/mount/arm", writer.arm_shapes)
    oriented = model.target_pose is not None  # a pose task: the target's and the tip's axes move along
    if oriented:
        writer.triad("path/target_frame", _target_pose(model.target_pose, targets[shown[0]]))
        writer.triad("path/mount/tip_frame", model.tip_placement(result.configurations[shown[0], model.s :]))
    step = duration / max(len(shown) - 1, 1)
    framed = [targets, ground, floor]
    for j, (k, q, mount) in enumerate(zip(shown, q_ends, mounts)):
        x = result.configurations[k, model.s :]
        arm_poses = writer.arm_poses(x)
        base = model.base_transform(q)
        platform_poses = writer.look.poses(q)
        with anim.at_frame(writer.root, j * step) as frame:
            for name, pose in platform_poses.items():
                writer.animate(frame, f"path/platform/{name}", pose)
            writer.animate(frame, "path/mount", base)
            for name, pose in arm_poses.items():
                writer.animate(frame, f"path/mount/arm/{name}", pose)
            writer.animate(frame, "path/target", _translation(*targets[k]))
            if model.obstacles:
                writer.animate(frame, "path/footprint", footprint_pose(mount))
            if oriented:
                writer.animate(frame, "path/target_frame", _target_pose(model.target_pose, targets[k]))
                writer.animate(frame, "path/mount/tip_frame", model.tip_placement(x))
        if j == 0:
            writer.pose_platform("path/platform", platform_poses)
            writer.transform("path/mount", base)
            writer.pose_arm("path/mount/arm", arm_poses)
        framed.append(np.array([pose[:3, 3] for pose in platform_poses.values()]))
        framed.append(np.array([(base @ pose)[:3, 3] for pose in arm_poses.values()]))
    return np.vstack(framed)


def _target_pose(pose: FloatArray | None, target: FloatArray) -> FloatArray:
    """The target's orientation of a pose task at a path sample's target position."""
    assert pose is not None
    out = pose.copy()
    out[:3, 3] = target
    return out
