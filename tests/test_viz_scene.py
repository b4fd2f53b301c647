"""mobile_ik.viz.scene: what a result's scene holds (platform, arm, target, paths), its clips and
camera, and a platform plugin's drawing."""

from __future__ import annotations

import dataclasses
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import viz

from .conftest import ROOT
from .viz_helpers import (
    BASE,
    _keys,
    _points,
    _pose,
    _recorded,
)


def test_rrr_example_converges(rrr_result: mi.Result) -> None:
    assert rrr_result.status.value == "converged"
    assert rrr_result.problem.arm.path.name == "rrr.urdf"
    assert len(rrr_result.x) == 3
    assert mi.verify(rrr_result).verified_error < 1e-9


# -- scenes of a car, a unicycle and the RRR arm -------------------------------------------------


WHEELS = ["wheel_rear_left", "wheel_rear_right", "wheel_front_left", "wheel_front_right"]


@pytest.mark.parametrize(
    ("which", "parts", "arm_visuals"),
    [
        ("fig2_result", ["body", *WHEELS], ["base_link_0", "column_0", "slider_0", "forearm_0", "tool_0"]),
        (
            "unicycle_result",
            ["body", "wheel"],
            ["base_link_0", "column_0", "slider_0", "forearm_0", "tool_0"],
        ),
        ("rrr_result", ["body", *WHEELS], ["turret_0", "turret_1", "upper_arm_0", "forearm_0", "tool_0"]),
    ],
)
def test_scene_has_platform_arm_target_and_paths(
    request: pytest.FixtureRequest, which: str, parts: list[str], arm_visuals: list[str]
) -> None:
    result = request.getfixturevalue(which)
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)  # nothing falls back
        recorder, summary = _recorded(result)
    objects = set(summary.objects)
    assert {f"{BASE}/target", f"{BASE}/motion/tool_path", f"{BASE}/motion/platform_path"} <= objects
    for part in parts:
        assert f"{BASE}/motion/platform/{part}/shape" in objects
        assert f"{BASE}/motion/platform/{part}" in summary.animated
        assert f"{BASE}/iterations/platform/{part}/shape" in objects
    for name in arm_visuals:
        assert f"{BASE}/motion/mount/arm/{name}/shape" in objects
        assert f"{BASE}/iterations/mount/arm/{name}" in summary.animated
    assert f"{BASE}/motion/mount" in summary.animated
    assert summary.arm == "visuals" and summary.notes == ()
    # one iterate path per sampled iterate, the first and the solution among them
    assert summary.iterates[0] == 0 and summary.iterates[-1] == result.iterations
    paths = [o for o in objects if o.startswith(f"{BASE}/iterations/paths/") and o.endswith("/platform_path")]
    assert len(paths) == len(summary.iterates)
    # the window received exactly these objects and one animation
    assert recorder.counts["set_object"] == len(summary.objects)
    assert recorder.counts["set_animation"] == 1


def test_mesh_of_the_rrr_arm_is_embedded(rrr_result: mi.Result) -> None:
    recorder, _ = _recorded(rrr_result)
    shoulder = recorder.node(f"{BASE}/motion/mount/arm/turret_1/shape").object
    assert shoulder is not None
    geometry = shoulder["geometries"][0]
    assert geometry["type"] == "_meshfile" and geometry["format"] == "stl"  # the STL of urdf/meshes/
    assert geometry["data"].data == (ROOT / "urdf" / "meshes" / "rrr_shoulder.stl").read_bytes()


def test_motion_ends_at_the_solution(fig2_result: mi.Result) -> None:
    """The motion clip ends with the mount at q(T); the arm drawn on it there puts the tool on the target."""
    recorder, summary = _recorded(fig2_result)
    positions, quaternions = _keys(recorder, f"{BASE}/motion/mount")
    assert positions[-1]["time"] == pytest.approx(summary.duration)
    mount = _pose(positions[-1], quaternions[-1])
    expected = fig2_result.problem.manipulator.base_transform(fig2_result.q_final)
    np.testing.assert_allclose(mount, expected, atol=1e-6)
    tool = mount @ np.append(fig2_result.problem.arm.position(fig2_result.x), 1.0)
    np.testing.assert_allclose(tool[:3], fig2_result.problem.target, atol=1e-6)
    target = recorder.node(f"{BASE}/target").transform
    np.testing.assert_allclose(target[:3, 3], fig2_result.problem.target)  # type: ignore[index]


@pytest.mark.slow
def test_iterations_clip_is_sampled(fig3_result: mi.Result) -> None:
    assert fig3_result.iterations > 400
    _, summary = _recorded(fig3_result, max_iterates=60)
    assert len(summary.iterates) <= 60
    assert summary.iterates[0] == 0 and summary.iterates[-1] == fig3_result.iterations
    assert list(summary.iterates) == sorted(set(summary.iterates))


@pytest.mark.slow
def test_iterations_hidden_unless_asked(fig2_result: mi.Result) -> None:
    for show in (False, True):
        recorder, _ = _recorded(fig2_result, show_iterations=show)
        assert recorder.node(f"{BASE}/iterations").properties["visible"] is show


# -- the camera ----------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["fig2_result", "rrr_result"])
def test_camera_frames_the_paths_the_arm_and_the_target(request: pytest.FixtureRequest, which: str) -> None:
    """The camera looks at the centre of the drawn points, from far enough to have them all in view."""
    result = request.getfixturevalue(which)
    recorder, summary = _recorded(result)
    # the drawn points, read back from the recording: paths, target, arm shapes at start and end
    points = [
        _points(recorder, f"{BASE}/motion/tool_path"),
        _points(recorder, f"{BASE}/motion/platform_path"),
    ]
    points.append(recorder.node(f"{BASE}/target").transform[None, :3, 3])  # type: ignore[index]
    positions, quaternions = _keys(recorder, f"{BASE}/motion/mount")
    arm = [o[: -len("/shape")] for o in summary.objects if o.startswith(f"{BASE}/motion/mount/arm/")]
    for key, quaternion in ((positions[0], quaternions[0]), (positions[-1], quaternions[-1])):
        mount = _pose(key, quaternion)
        points.append(np.array([(mount @ recorder.node(a).transform)[:3, 3] for a in arm]))  # type: ignore[operator]
    drawn = np.vstack(points).astype(float)
    low, high = drawn.min(axis=0), drawn.max(axis=0)
    # the drawing is shifted so that meshcat's origin (where its camera looks) is the centre of the box
    look_at = np.array(summary.look_at)
    assert np.all(low - 1e-6 <= look_at) and np.all(look_at <= high + 1e-6)
    root = recorder.node(BASE).transform
    np.testing.assert_allclose(root[:3, 3], -look_at, atol=1e-9)  # type: ignore[index]
    np.testing.assert_allclose(root[:3, :3], np.eye(3))  # type: ignore[index]
    # the camera (three.js y-up: world (x, y, z) is (x, z, -y)) is at summary.camera - look_at
    cx, cy, cz = recorder.node("/Cameras/default/rotated/<object>").properties["position"]
    camera = np.array([cx, -cz, cy])
    np.testing.assert_allclose(camera, np.array(summary.camera) - look_at, atol=1e-9)
    # every drawn point is within the field of view (75°), inside the far plane, and the box
    # centre (within the drawn points' box up to the platform parts) is what it looks at
    half_fov = np.radians(viz.CAMERA_FOV) / 2
    rays = drawn - look_at - camera
    cosines = (rays @ -camera) / (np.linalg.norm(rays, axis=1) * np.linalg.norm(camera))
    assert np.all(cosines >= np.cos(half_fov)), np.degrees(np.arccos(cosines.min()))
    extent = np.max(np.linalg.norm(drawn - look_at, axis=1))
    assert np.linalg.norm(camera) * np.sin(half_fov) >= extent
    assert (
        recorder.node("/Cameras/default/rotated/<object>").properties["far"] > np.linalg.norm(camera) + extent
    )
    assert np.linalg.norm(look_at - (low + high) / 2) < 0.5  # the platform parts add at most their size
    # the grid stays under the drawing
    assert recorder.node("/Grid").transform[2, 3] == pytest.approx(-look_at[2])  # type: ignore[index]


# -- platform plugins ----------------------------------------------------------------------------


def _platform_result(result: mi.Result, name: str, **methods: Any) -> mi.Result:
    """``result`` on a registered car platform whose drawing methods are ``methods``."""
    car = type(result.problem.platform)
    cls = type(f"VizTest_{name.replace('-', '_')}", (car,), dict(methods))
    mi.register_platform(name, replace=True)(cls)
    platform = mi.make_platform(name)
    return dataclasses.replace(result, problem=dataclasses.replace(result.problem, platform=platform))


def test_platform_without_visuals_is_a_box(
    unicycle_result: mi.Result, monkeypatch: pytest.MonkeyPatch
) -> None:
    cls = type(mi.make_platform("unicycle"))
    monkeypatch.delattr(cls, "visual_parts")
    monkeypatch.delattr(cls, "visual_poses")
    _, summary = _recorded(unicycle_result)
    assert f"{BASE}/motion/platform/body/shape" in summary.objects
    assert any("drawn as a box" in note for note in summary.notes)


@pytest.mark.parametrize(
    ("method", "returns", "got"),
    [
        ("visual_poses", lambda self, q: [np.eye(4)], "got list"),
        ("visual_poses", lambda self, q: {"body": np.eye(3)}, "shape (3, 3) for 'body'"),
        (
            "visual_poses",
            lambda self, q: {"body": np.full((4, 4), np.nan)},
            "non-finite transform for 'body'",
        ),
        ("visual_poses", lambda self, q: {}, "none for 'body'"),
        ("visual_parts", lambda self: [{"name": "body"}], "holding dict"),
        ("visual_parts", lambda self: "body", "got str"),
    ],
)
def test_a_plugin_drawing_the_wrong_kind_is_refused(
    fig2_result: mi.Result, tmp_path: Path, method: str, returns: Any, got: str
) -> None:
    result = _platform_result(fig2_result, "viz-test-boxcar", **{method: returns})
    with pytest.raises(viz.PluginError, match=re.escape(got)) as info:
        viz.write_html(result, tmp_path / "page.html")
    message = str(info.value)
    assert message.startswith(f"platform 'viz-test-boxcar': {method}(")
    assert info.value.platform == "viz-test-boxcar" and isinstance(info.value, mi.MobileIKError)
    assert not (tmp_path / "page.html").exists()
    if method == "visual_poses" and got == "got list":
        assert message == (
            "platform 'viz-test-boxcar': visual_poses(q) must return a mapping of part name "
            "to a 4×4 transform, got list"
        )
        from mobile_ik.cli import main

        result.save(tmp_path / "boxcar.json")
        assert main(["view", str(tmp_path / "boxcar.json"), "--html", str(tmp_path / "page.html")]) == 2
