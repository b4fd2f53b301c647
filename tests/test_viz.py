"""Meshcat playback (mobile_ik.viz): scene contents, meshes, camera, standalone HTML and the live viewer."""

from __future__ import annotations

import base64
import dataclasses
import http.client
import io
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import viz

from .conftest import EXAMPLES, ROOT

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
HAVE_BROWSER = os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)
# Browser tests run wherever Chromium is; in CI (CI set) they must run, so a missing
# browser fails there instead of skipping.
needs_browser = pytest.mark.skipif(
    not HAVE_BROWSER and not os.environ.get("CI"),
    reason="chromium and chromium-driver are not installed (apt-get install -y chromium chromium-driver)",
)

CHROMIUM_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--window-size=800,600",
]
BASE = "/meshcat/mobile_ik"


# -- results to draw -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unicycle_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "unicycle_rtr.toml"))


@pytest.fixture(scope="module")
def rrr_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "rrr_car.toml"))


def test_rrr_example_converges(rrr_result: mi.Result) -> None:
    assert rrr_result.status.value == "converged"
    assert rrr_result.problem.arm.path.name == "rrr.urdf"
    assert len(rrr_result.x) == 3
    assert mi.verify(rrr_result).verified_error < 1e-9


def _recorded(result: mi.Result, **options: Any) -> tuple[viz.Recorder, viz.SceneSummary]:
    recorder = viz.Recorder()
    return recorder, viz.scene(result, recorder.visualizer, **options)


def _points(recorder: viz.Recorder, path: str) -> np.ndarray:
    """The vertices of a recorded line (meshcat packs them as float32, one point per row)."""
    attributes = recorder.node(path).object["geometries"][0]["data"]["attributes"]  # type: ignore[index]
    return np.frombuffer(attributes["position"]["array"].data, dtype=np.float32).reshape(-1, 3)


def _pose(key: dict[str, Any], quaternion: dict[str, Any]) -> np.ndarray:
    """4 × 4 transform of an animation key (position) and its quaternion key (x, y, z, w)."""
    x, y, z, w = quaternion["value"]
    out = np.eye(4)
    out[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    out[:3, 3] = key["value"]
    return out


def _keys(recorder: viz.Recorder, path: str) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    clip = next(c["clip"] for c in recorder.animation() if c["path"] == path)
    tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
    return tracks[".position"], tracks[".quaternion"]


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


# -- meshes: the URDF's folder and the declared package folders only -----------------------------

MARKER = "mobile-ik-secret-7d1c0e"
SECRET_STL = f"solid {MARKER}\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\n"
SECRET_STL += f"endloop\nendfacet\nendsolid {MARKER}\n"


def _with_urdf(result: mi.Result, urdf: Path, text: str | None = None) -> mi.Result:
    """``result`` with its arm read from ``urdf`` (or carrying ``text`` while naming ``urdf``)."""
    arm = mi.Arm(urdf, result.problem.arm.tip, text=text)
    return dataclasses.replace(result, problem=dataclasses.replace(result.problem, arm=arm))


def _rrr_naming(tmp_path: Path, mesh: str) -> Path:
    """The RRR arm in tmp_path/robot/, its shoulder mesh named ``mesh``."""
    folder = tmp_path / "robot"
    folder.mkdir(exist_ok=True)
    text = (
        (ROOT / "urdf" / "rrr.urdf")
        .read_text()
        .replace('filename="meshes/rrr_shoulder.stl"', f'filename="{mesh}"')
    )
    (folder / "rrr.urdf").write_text(text)
    return folder / "rrr.urdf"


def _page_payloads(page: str) -> bytes:
    """Every base64 payload of a page, decoded and joined (meshcat's messages, meshes included)."""
    return b"".join(base64.b64decode(m) for m in re.findall(r"base64,([A-Za-z0-9+/=]+)", page))


@pytest.fixture()
def secret(tmp_path: Path) -> Path:
    """A mesh file outside the URDF's folder, with a marker in its bytes."""
    (tmp_path / "outside").mkdir()
    path = tmp_path / "outside" / "secret.stl"
    path.write_text(SECRET_STL)
    return path


def test_a_mesh_in_the_urdf_folder_is_embedded(rrr_result: mi.Result, tmp_path: Path) -> None:
    """The positive control of the refusals below: the marker is found when the mesh is allowed."""
    urdf = _rrr_naming(tmp_path, "meshes/secret.stl")
    (urdf.parent / "meshes").mkdir()
    (urdf.parent / "meshes" / "secret.stl").write_text(SECRET_STL)
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        page = viz.write_html(_with_urdf(rrr_result, urdf), tmp_path / "page.html").read_text()
    assert MARKER.encode() in _page_payloads(page)


@pytest.mark.parametrize("form", ["absolute", "dotdot", "file-url", "package-url", "symlink", "elsewhere"])
def test_a_mesh_outside_the_roots_is_refused(
    rrr_result: mi.Result, tmp_path: Path, secret: Path, form: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    package_dirs: list[Path] = []
    name = {
        "absolute": str(secret),
        "dotdot": "../outside/secret.stl",
        "file-url": secret.as_uri(),
        "package-url": "package://robot/../../outside/secret.stl",
        "symlink": "meshes/link.stl",
        "elsewhere": "meshes/secret.stl",
    }[form]
    urdf = _rrr_naming(tmp_path, name)
    result = _with_urdf(rrr_result, urdf)
    if form == "package-url":
        package_dirs = [tmp_path / "packages"]
        (tmp_path / "packages" / "robot").mkdir(parents=True)
    if form == "symlink":
        (urdf.parent / "meshes").mkdir()
        (urdf.parent / "meshes" / "link.stl").symlink_to(secret)
    if form == "elsewhere":  # a result that names this URDF's path but carries another text
        (secret.parent / "meshes").mkdir()
        shutil.copy(secret, secret.parent / "meshes" / "secret.stl")
        result = _with_urdf(rrr_result, secret.parent / "rrr.urdf", text=urdf.read_text())
    with pytest.warns(viz.VizWarning) as caught:
        page = viz.write_html(result, tmp_path / "page.html", package_dirs=package_dirs).read_text()
    assert MARKER.encode() not in _page_payloads(page) and MARKER not in page
    messages = [str(w.message) for w in caught]
    assert any(name in m and "not drawn" in m for m in messages), messages
    # the arm is drawn without that one visual
    with pytest.warns(viz.VizWarning):
        recorder, summary = _recorded(result, package_dirs=package_dirs)
    assert summary.arm == "visuals"
    assert not any(o.endswith("/turret_1/shape") for o in summary.objects)
    for visual in ("base_link_0", "turret_0", "upper_arm_0", "upper_arm_1", "forearm_0", "tool_0"):
        assert f"{BASE}/motion/mount/arm/{visual}/shape" in summary.objects
    assert not any(MARKER.encode() in m for m in recorder.messages())


def test_a_missing_mesh_leaves_out_its_visual_only(rrr_result: mi.Result, tmp_path: Path) -> None:
    urdf = tmp_path / "rrr.urdf"
    shutil.copy(ROOT / "urdf" / "rrr.urdf", urdf)  # without its meshes/ folder
    with pytest.warns(viz.VizWarning, match=r"rrr\.urdf.*meshes/rrr_shoulder\.stl.*not found"):
        _, summary = _recorded(_with_urdf(rrr_result, urdf))
    assert summary.arm == "visuals"
    assert f"{BASE}/motion/mount/arm/turret_0/shape" in summary.objects
    assert not any(o.endswith("turret_1/shape") for o in summary.objects)


def test_an_arm_without_a_drawable_visual_is_its_skeleton(rrr_result: mi.Result, tmp_path: Path) -> None:
    urdf = tmp_path / "robot" / "rrr.urdf"
    urdf.parent.mkdir()
    text = (ROOT / "urdf" / "rrr.urdf").read_text()
    text = re.sub(r"<geometry>.*?</geometry>", '<geometry><mesh filename="/etc/passwd"/></geometry>', text)
    urdf.write_text(text)
    with pytest.warns(viz.VizWarning) as caught:
        _, summary = _recorded(_with_urdf(rrr_result, urdf))
    messages = [str(w.message) for w in caught]
    assert any(re.search(r"'/etc/passwd' is refused", m) for m in messages), messages
    assert any(
        m.endswith("no visual can be drawn; drawing the arm as its kinematic skeleton") for m in messages
    )
    assert summary.arm == "skeleton"
    assert any("skeleton" in note for note in summary.notes)
    objects = set(summary.objects)
    for joint in ("yaw", "shoulder", "elbow"):  # lines from each joint frame to the next (and the tool)
        assert f"{BASE}/motion/mount/arm/skeleton_{joint}/shape" in objects
    for joint in ("base", "yaw", "shoulder", "elbow"):
        assert f"{BASE}/motion/mount/arm/joint_{joint}/shape" in objects


def _ros_package(tmp_path: Path) -> Path:
    package = tmp_path / "ros" / "my_arm"
    (package / "urdf").mkdir(parents=True)
    shutil.copytree(ROOT / "urdf" / "meshes", package / "meshes")
    text = (ROOT / "urdf" / "rrr.urdf").read_text()
    (package / "urdf" / "rrr.urdf").write_text(
        text.replace('filename="meshes/', 'filename="package://my_arm/meshes/')
    )
    return package / "urdf" / "rrr.urdf"


@pytest.mark.parametrize("declared", ["package_dirs", "ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"])
def test_package_url_meshes_resolve_in_declared_folders(
    rrr_result: mi.Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, declared: str
) -> None:
    result = _with_urdf(rrr_result, _ros_package(tmp_path))
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    options: dict[str, Any] = {}
    if declared == "package_dirs":
        options["package_dirs"] = [tmp_path / "ros"]
    elif declared == "ROS_PACKAGE_PATH":
        monkeypatch.setenv(
            "ROS_PACKAGE_PATH", os.pathsep.join([str(tmp_path / "nothing"), str(tmp_path / "ros")])
        )
    else:  # <prefix>/share/<package>
        (tmp_path / "prefix").mkdir()
        (tmp_path / "ros").rename(tmp_path / "prefix" / "share")
        result = _with_urdf(rrr_result, tmp_path / "prefix" / "share" / "my_arm" / "urdf" / "rrr.urdf")
        monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        _, summary = _recorded(result, **options)
    assert summary.arm == "visuals"
    assert f"{BASE}/motion/mount/arm/turret_1/shape" in summary.objects


def test_package_dirs_of_a_problem_file_resolve_its_meshes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``[arm] package_dirs``, relative to the problem file, travels with the problem and its result."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    _ros_package(tmp_path)
    text = (EXAMPLES / "rrr_car.toml").read_text()
    text = text.replace(
        'urdf = "../urdf/rrr.urdf"', 'urdf = "ros/my_arm/urdf/rrr.urdf"\npackage_dirs = ["ros"]'
    )
    (tmp_path / "p.toml").write_text(text)
    problem, settings = mi.load_problem(tmp_path / "p.toml")
    assert problem.arm.package_dirs == (tmp_path / "ros",)
    result = mi.solve(problem, settings)
    result.save(tmp_path / "r.json")
    for drawn in (result, mi.Result.load(tmp_path / "r.json")):
        with warnings.catch_warnings():
            warnings.simplefilter("error", viz.VizWarning)
            _, summary = _recorded(drawn)
        assert f"{BASE}/motion/mount/arm/turret_1/shape" in summary.objects


def test_package_url_is_not_searched_in_the_urdf_ancestors(
    rrr_result: mi.Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.warns(
        viz.VizWarning, match=r"package://my_arm/meshes/rrr_shoulder\.stl.*not found.*package_dirs"
    ):
        _, summary = _recorded(_with_urdf(rrr_result, _ros_package(tmp_path)))
    assert not any(o.endswith("turret_1/shape") for o in summary.objects)


@pytest.mark.parametrize("folder", ["root", "dotdot"])
def test_a_result_file_names_no_folder_meshes_are_read_from(
    rrr_result: mi.Result,
    tmp_path: Path,
    secret: Path,
    monkeypatch: pytest.MonkeyPatch,
    folder: str,
) -> None:
    """A result's ``package_dirs`` count only below the result file's own folder: ``/`` (or
    ``../../…``) and a ``package://`` mesh naming a file there embedded its bytes in the page."""
    from mobile_ik.cli import main

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    (tmp_path / "results").mkdir()
    result_file = tmp_path / "results" / "r.json"
    rrr_result.save(result_file)
    data = json.loads(result_file.read_text())
    mesh = "package://" + str(secret).lstrip("/")  # package "tmp" (or the like) in the folder "/"
    data["problem"]["arm"]["package_dirs"] = {"root": ["/"], "dotdot": ["/".join([".."] * 40)]}[folder]
    data["problem"]["urdf_text"] = (
        (ROOT / "urdf" / "rrr.urdf")
        .read_text()
        .replace('filename="meshes/rrr_shoulder.stl"', f'filename="{mesh}"')
    )
    result_file.write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path)
    page = tmp_path / "page.html"
    with pytest.warns(viz.VizWarning) as caught:
        assert main(["view", str(result_file), "--html", str(page)]) == 0
    assert MARKER.encode() not in _page_payloads(page.read_text()) and MARKER not in page.read_text()
    (message,) = [str(w.message) for w in caught]
    assert mesh in message and "not drawn" in message and "outside the result file's folder" in message
    loaded = mi.Result.load(result_file)
    with pytest.warns(viz.VizWarning, match=re.escape(mesh)):
        recorder, summary = _recorded(loaded)
    assert not any(MARKER.encode() in m for m in recorder.messages())
    assert summary.arm == "visuals"  # the other visuals drawn
    # the folders are the result's still (saved again as they were), only not read from
    assert loaded.to_dict()["problem"]["arm"]["package_dirs"] == data["problem"]["arm"]["package_dirs"]
    # the user's own folder, given as package_dirs=, is read from
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        recorder, _ = _recorded(loaded, package_dirs=["/"])
    assert any(MARKER.encode() in m for m in recorder.messages())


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


# -- options and ports ---------------------------------------------------------------------------


def test_bad_port_and_bad_options(fig2_result: mi.Result) -> None:
    with pytest.raises(viz.ViewerError, match="port"):
        viz.serve(fig2_result, port=70000)
    with pytest.raises(viz.ViewerError, match="duration"):
        viz.write_html(fig2_result, Path(tempfile.gettempdir()) / "never.html", duration=0.0)
    with pytest.raises(mi.ResultFileError, match=r"expected a mobile_ik\.Result"):
        viz.write_html({"problem": {}}, Path(tempfile.gettempdir()) / "never.html")  # type: ignore[arg-type]
    assert issubclass(viz.ViewerError, mi.MobileIKError)


def test_port_in_use_picks_another(fig2_result: mi.Result) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        with pytest.warns(viz.VizWarning, match=f"port {taken} is in use"):
            viewer = viz.serve(fig2_result, port=taken)
        with viewer:
            assert viewer.port != taken and viewer.note and str(viewer.port) in viewer.note
            assert viewer.url == f"http://127.0.0.1:{viewer.port}/static/?token={viewer.token}"
            assert viewer.addresses == ("127.0.0.1",)


def test_notebook_entry_is_standalone(fig2_result: mi.Result) -> None:
    cell = viz.notebook(fig2_result, height=300)
    page = cell._repr_html_()
    assert page.startswith("<div") and "srcdoc=" in page and "height: 300px" in page
    assert "MeshCat.Viewer" in cell.html


# -- the live viewer: Host header, token, shutdown ------------------------------------------------

UPGRADE = {
    "Upgrade": "websocket",
    "Connection": "Upgrade",
    "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    "Sec-WebSocket-Version": "13",
}


def _status(port: int, path: str, **headers: str) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path, headers={"Host": f"127.0.0.1:{port}", **headers})
        return conn.getresponse().status
    finally:
        conn.close()


@pytest.fixture(scope="module")
def live(unicycle_result: mi.Result) -> Iterator[viz.Viewer]:
    with viz.serve(unicycle_result, port=0) as viewer:
        yield viewer


def test_live_viewer_needs_its_token(live: viz.Viewer) -> None:
    token, port = live.token, live.port
    assert len(token) >= 20 and f"token={token}" in live.url
    for path in ("/static/", "/static/main.min.js", "/"):
        extra = UPGRADE if path == "/" else {}
        ok = 101 if path == "/" else 200
        assert _status(port, f"{path}?token={token}", **extra) == ok, path
        assert _status(port, path, **extra) == 403, path
        assert _status(port, f"{path}?token=wrong{token[5:]}", **extra) == 403, path
        assert _status(port, f"{path}?token=", **extra) == 403, path
    assert _status(port, f"/static/animation-dev.html?token={token}") == 404  # only what the page needs


@pytest.mark.parametrize(
    "host", ["127.0.0.1", "localhost", "LOCALHOST:7000", "[::1]", "[::1]:8000", "127.0.0.1:{port}"]
)
def test_live_viewer_accepts_loopback_names(live: viz.Viewer, host: str) -> None:
    host = host.format(port=live.port)
    assert _status(live.port, f"/static/?token={live.token}", Host=host) == 200
    assert _status(live.port, f"/?token={live.token}", Host=host, **UPGRADE) == 101


@pytest.mark.parametrize(
    "host",
    ["evil.example", "evil.example:{port}", "127.0.0.1.evil.example", "localhost.evil", "10.0.0.1", ""],
)
def test_live_viewer_refuses_a_forged_host(live: viz.Viewer, host: str) -> None:
    host = host.format(port=live.port)
    assert _status(live.port, f"/static/?token={live.token}", Host=host) == 403
    assert _status(live.port, f"/static/main.min.js?token={live.token}", Host=host) == 403
    assert _status(live.port, f"/?token={live.token}", Host=host, **UPGRADE) == 403


def test_live_viewer_refuses_a_cross_origin_websocket(live: viz.Viewer) -> None:
    path = f"/?token={live.token}"
    assert _status(live.port, path, Origin="http://evil.example", **UPGRADE) == 403
    assert _status(live.port, path, Origin=f"http://127.0.0.1:{live.port}", **UPGRADE) == 101


def _view(result_file: Path, *, python: str | None = None) -> subprocess.Popen[str]:
    command = ["-m", "mobile_ik", "view", str(result_file), "--port", "0"]
    return subprocess.Popen(
        [sys.executable, *(["-c", python, *command[2:]] if python else command)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow
def test_view_command_stops_on_sigterm_with_a_pending_connection(
    fig2_result: mi.Result, tmp_path: Path
) -> None:
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    proc = _view(result_file)
    pending = []
    try:
        line = proc.stderr.readline()  # type: ignore[union-attr]
        url = line.split()[1]
        port = int(url.split(":")[2].split("/")[0])
        for partial in (b"", b"GET /static/ HTTP/1.1\r\nHost: 127.0.0.1\r\n"):
            connection = socket.create_connection(("127.0.0.1", port))
            connection.sendall(partial)
            pending.append(connection)
        backlog = socket.socket()  # one more connecting as the signal arrives
        backlog.setblocking(False)
        backlog.connect_ex(("127.0.0.1", port))
        pending.append(backlog)
        proc.send_signal(signal.SIGTERM)
        _out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        for connection in pending:
            connection.close()
    assert proc.returncode == 0, err
    assert "viewer stopped" in err and "Traceback" not in err and "Bad file descriptor" not in err


# Ctrl-C inside trimesh's `try: from scipy.sparse import ...; except BaseException` (trimesh.base).
SIGINT_IN_TRIMESH = textwrap.dedent(
    """
    import builtins, os, signal, sys
    real_import = builtins.__import__
    def hooked(name, globals=None, *args, **kwargs):
        importer = (globals or {}).get("__name__", "")
        if name.startswith("scipy") and importer == "trimesh.base" and not getattr(hooked, "sent", False):
            hooked.sent = True
            os.kill(os.getpid(), signal.SIGINT)
        return real_import(name, globals, *args, **kwargs)
    builtins.__import__ = hooked
    from mobile_ik.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)
# Ctrl-C some time after the CLI is imported (the viewer's start-up).
SIGINT_AFTER = textwrap.dedent(
    """
    import os, signal, sys, threading
    from mobile_ik.cli import main
    threading.Timer(float(os.environ["SIGINT_AFTER"]), os.kill, (os.getpid(), signal.SIGINT)).start()
    sys.exit(main(sys.argv[1:]))
    """
)


# The bug these reproduce is outside mobile_ik.viz: the result's Arm is validated by yourdfpy (which
# imports trimesh) in Result.load, which cli._cmd_view runs before _serve installs its flag handler.


@pytest.mark.slow
@pytest.mark.parametrize(
    "when",
    [
        "trimesh",
        "0.3",
        "1.0",
    ],
)
def test_view_command_stops_on_a_first_ctrl_c_during_start_up(
    fig2_result: mi.Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, when: str
) -> None:
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    if when == "trimesh":  # a cold cache: the URDF is validated, which imports trimesh
        monkeypatch.setenv("MOBILE_IK_CACHE_DIR", str(tmp_path / "cache"))
    else:
        monkeypatch.setenv("SIGINT_AFTER", when)
    proc = _view(result_file, python=SIGINT_IN_TRIMESH if when == "trimesh" else SIGINT_AFTER)
    try:
        _out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _out, err = proc.communicate()
        pytest.fail(f"the viewer kept running after a Ctrl-C: {err}")
    assert proc.returncode in (0, 130), err
    assert "Traceback" not in err, err


# -- (a) standalone HTML and (b) the live viewer, in headless Chromium -------------------------


# A URL with a host name; XML namespaces (www.w3.org) are names, never fetched, and meshcat's
# ws://${location.host} (live viewer only) names no host.
NETWORK_URL = re.compile(r"(?:https?|wss?|ftp)://(?!www\.w3\.org/)[A-Za-z0-9][^\s\"'<>)`]*")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not HAVE_BROWSER:
        pytest.fail("chromium and chromium-driver are required in CI")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="mobile_ik-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in [*CHROMIUM_FLAGS, f"--user-data-dir={profile}"]:
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_script_timeout(20)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def _wait(driver: Any, script: str, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if driver.execute_script(script):
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for: {script}")


SCENE_LOADED = (
    "return typeof viewer !== 'undefined' && viewer.animator.actions.length > 0"
    " && viewer.scene_tree.find(['meshcat', 'mobile_ik', 'motion', 'platform', 'body', 'shape', '<object>'])"
    ".object.type === 'Mesh'"
)


def _screenshot_at(driver: Any, seconds: float, path: Path) -> Any:
    """Stop the clip at ``seconds`` (meshcat's animator: play to bind the actions, pause, seek)."""
    from PIL import Image

    driver.execute_script(
        f"viewer.animator.play(); viewer.animator.pause(); viewer.animator.seek({seconds});"
    )
    driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "requestAnimationFrame(() => requestAnimationFrame(() => done()));"
    )
    png = driver.get_screenshot_as_png()
    path.write_bytes(png)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _check_two_times(driver: Any, duration: float, tmp_path: Path, stem: str) -> None:
    start = _screenshot_at(driver, 0.0, tmp_path / f"{stem}_start.png")
    end = _screenshot_at(driver, duration, tmp_path / f"{stem}_end.png")
    for image in (start, end):  # not blank: many colours, real contrast
        assert image.std() > 10.0
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50
    changed = np.abs(start - end).max(axis=2) > 30
    assert changed.mean() > 0.002, "the platform did not move between the two screenshots"
    position = driver.execute_script(
        "return viewer.scene_tree.find(['meshcat', 'mobile_ik', 'motion', 'mount']).object.position.toArray()"
    )
    assert np.isfinite(position).all()


@pytest.mark.slow
@needs_browser
def test_standalone_html_plays_offline(browser: Any, fig2_result: mi.Result, tmp_path: Path) -> None:
    page = viz.write_html(fig2_result, tmp_path / "fig2.html", play=False, duration=4.0)
    text = page.read_text()
    assert NETWORK_URL.findall(text) == []
    assert "<script src" not in text and "<link" not in text
    browser.get(page.as_uri())
    _wait(browser, "return window.mobile_ik_ready === true")
    _wait(browser, SCENE_LOADED)
    assert browser.execute_script("return viewer.animator.duration") == pytest.approx(4.0)
    _check_two_times(browser, 4.0, tmp_path, "html")
    loaded = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert all(re.match(r"(data|file|blob):", name) for name in loaded), loaded


@pytest.mark.slow
@needs_browser
def test_live_viewer_on_loopback(browser: Any, unicycle_result: mi.Result, tmp_path: Path) -> None:
    viewer = viz.serve(unicycle_result, play=False, duration=3.0)
    try:
        assert viewer.running
        assert viewer.url.startswith("http://127.0.0.1:")
        assert viewer.addresses == ("127.0.0.1",)
        browser.get(viewer.url)
        _wait(browser, SCENE_LOADED)
        _check_two_times(browser, 3.0, tmp_path, "live")
        # drawing after the page connected reaches it at once
        viewer.visualizer["mobile_ik/extra"].set_object(__import__("meshcat").geometry.Sphere(0.2))
        extra = "viewer.scene_tree.find(['meshcat', 'mobile_ik', 'extra', '<object>']).object"
        _wait(browser, f"return {extra}.type === 'Mesh'")
    finally:
        viewer.close()
    assert not viewer.running
    browser.get("about:blank")
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        again = viz.serve(unicycle_result, port=viewer.port)  # the port is free again
    again.close()
    assert again.port == viewer.port and again.note is None and not again.running


@pytest.mark.slow
@needs_browser
def test_view_command_serves_on_loopback_and_exits_cleanly(
    browser: Any, fig2_result: mi.Result, tmp_path: Path
) -> None:
    import signal
    import socket
    import subprocess
    import sys

    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    taken = busy.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobile_ik", "view", str(result_file), "--port", str(taken)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        warning = proc.stderr.readline()
        assert "warning" in warning and str(taken) in warning  # the port was in use: said so
        line = proc.stderr.readline()
        url = line.split()[1]
        assert url.startswith("http://127.0.0.1:") and f":{taken}/" not in url and "?token=" in url
        browser.get(url)
        _wait(browser, SCENE_LOADED)
        duration = browser.execute_script("return viewer.animator.duration")
        _check_two_times(browser, duration, tmp_path, "cli")
    finally:
        browser.get("about:blank")
        proc.send_signal(signal.SIGTERM)
        _out, err = proc.communicate(timeout=30)
        busy.close()
    assert proc.returncode == 0
    assert "viewer stopped" in err and "Traceback" not in err


def test_view_command_writes_html_and_refuses_bad_input(fig2_result: mi.Result, tmp_path: Path) -> None:
    from mobile_ik.cli import main

    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    page = tmp_path / "fig2.html"
    assert main(["view", str(result_file), "--html", str(page)]) == 0
    assert page.read_text().lstrip().lower().startswith("<!doctype html") or "<html" in page.read_text()[:200]
    solved = tmp_path / "solved.html"
    assert (
        main(
            [
                "solve",
                str(Path(__file__).parents[1] / "examples" / "paper_fig2.toml"),
                "--quiet",
                "--html",
                str(solved),
            ]
        )
        == 0
    )
    assert solved.stat().st_size > 10_000
    assert main(["view", str(tmp_path / "absent.json")]) == 2
    assert main(["view", str(result_file), "--port", "70000"]) == 2
    data = json.loads(result_file.read_text())
    data["problem"]["platform"]["name"] = "hovercraft"
    alien = tmp_path / "alien.json"
    alien.write_text(json.dumps(data))
    assert main(["view", str(alien), "--html", str(tmp_path / "alien.html")]) == 2
    assert not (tmp_path / "alien.html").exists()


# -- path results --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def circle_path() -> mi.PathResult:
    """The circle example, 6 samples per lap, 2 laps, by the pseudo-inverse (it does not close)."""
    from mobile_ik.files import load_path_problem

    problem, settings, spec = load_path_problem(EXAMPLES / "circle_follow.toml")
    return mi.follow(
        problem, dataclasses.replace(spec, samples=6, laps=2), settings, algorithm="pseudoinverse"
    )


def test_path_scene_poses_the_arm_at_each_sample(circle_path: mi.PathResult) -> None:
    """Frame j: the mount at q(T) of sample k's solution, each arm visual at Pinocchio's placement for
    configurations[k] (an independent forward kinematics), the tool on targets[k]."""
    import pinocchio as pin

    recorder = viz.Recorder()
    summary = viz.path_scene(circle_path, recorder.visualizer)
    assert summary.samples == tuple(range(13)) and summary.iterates == ()
    problem = circle_path.problem
    s, horizon = problem.basis.size, problem.basis.horizon
    model = pin.buildModelFromUrdf(str(problem.arm.path))
    geom = pin.buildGeomFromUrdf(model, str(problem.arm.path), pin.GeometryType.VISUAL)
    data, gdata = model.createData(), pin.GeometryData(geom)
    mount_keys = _keys(recorder, f"{BASE}/path/mount")
    visuals = [g.name for g in geom.geometryObjects]
    assert {f"{BASE}/path/mount/arm/{name}" for name in visuals} <= set(summary.animated)
    arm_keys = {name: _keys(recorder, f"{BASE}/path/mount/arm/{name}") for name in visuals}
    step = summary.duration / 12
    for j, k in enumerate(summary.samples):
        z = circle_path.configurations[k]
        _, qs, _ = mi.simulate(problem, z, np.array([0.0, horizon]))
        positions, quaternions = mount_keys
        assert positions[j]["time"] == pytest.approx(j * step)
        mount = _pose(positions[j], quaternions[j])
        np.testing.assert_allclose(mount, problem.manipulator.base_transform(qs[-1]), atol=1e-6)
        pin.updateGeometryPlacements(model, data, geom, gdata, z[s:])
        for name in visuals:
            expected = gdata.oMg[geom.getGeometryId(name)].homogeneous
            np.testing.assert_allclose(_pose(*(keys[j] for keys in arm_keys[name])), expected, atol=1e-6)
        tool = mount @ np.append(problem.arm.position(z[s:]), 1.0)
        np.testing.assert_allclose(tool[:3], circle_path.targets[k], atol=1e-6)
    target_positions, _ = _keys(recorder, f"{BASE}/path/target")
    np.testing.assert_allclose([key["value"] for key in target_positions], circle_path.targets, atol=1e-6)
    np.testing.assert_allclose(_points(recorder, f"{BASE}/path/targets"), circle_path.targets, atol=1e-6)
    assert len(_points(recorder, f"{BASE}/path/platform_path")) == 13


def test_path_scene_is_thinned_and_written(circle_path: mi.PathResult, tmp_path: Path) -> None:
    recorder = viz.Recorder()
    summary = viz.path_scene(circle_path, recorder.visualizer, max_samples=5, duration=2.0)
    assert summary.samples[0] == 0 and summary.samples[-1] == 12 and len(summary.samples) == 5
    assert summary.duration == 2.0
    positions, _ = _keys(recorder, f"{BASE}/path/mount")
    assert [key["time"] for key in positions] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])
    page = viz.write_html(circle_path, tmp_path / "path.html")
    assert page.read_text().lstrip().lower().startswith("<!doctype html")
    with pytest.raises(viz.ViewerError):
        viz.path_scene(circle_path, viz.Recorder().visualizer, max_samples=1)
    with pytest.raises(viz.ViewerError, match="path_scene"):
        viz.scene(circle_path, viz.Recorder().visualizer)  # type: ignore[arg-type]
    # a path file draws the same as the path result it was saved from, live too
    loaded = tmp_path / "path.json"
    circle_path.save(loaded)
    original, again = viz.Recorder(), viz.Recorder()
    viz.path_scene(circle_path, original.visualizer)
    viz.path_scene(mi.PathResult.load(loaded), again.visualizer)
    for name in ("path/mount", "path/mount/arm/tool_0", "path/platform/body"):
        for mine, theirs in zip(_keys(original, f"{BASE}/{name}"), _keys(again, f"{BASE}/{name}")):
            np.testing.assert_array_equal([k["value"] for k in mine], [k["value"] for k in theirs])
    with viz.serve(circle_path, port=0) as viewer:
        assert viewer.summary.samples == tuple(range(13))
