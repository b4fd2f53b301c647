"""Meshcat playback (mobile_ik.viz): scene contents, standalone HTML and the live viewer in Chromium."""

from __future__ import annotations

import dataclasses
import io
import json
import os
import re
import shutil
import socket
import tempfile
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


# -- results to draw -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unicycle_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "unicycle_rtr.toml"))


@pytest.fixture(scope="module")
def rrr_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "rrr_car.toml"))


def test_rrr_example_converges(rrr_result: mi.Result) -> None:
    assert rrr_result.status.value == "converged"
    assert rrr_result.problem["arm"]["urdf"].endswith("rrr.urdf")
    assert len(rrr_result.x) == 3
    assert mi.verify(rrr_result).verified_error < 1e-9


def _recorded(result: mi.Result, **options: Any) -> tuple[Any, viz.SceneSummary]:
    meshcat = viz._import_meshcat()

    window = viz._SceneRecorder()
    vis = meshcat.Visualizer(window=window)
    return vis, viz.scene(result, vis, **options)


# -- (c) scenes of a car, a unicycle and the RRR arm ---------------------------------------------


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
        vis, summary = _recorded(result)
    objects = set(summary.objects)
    base = "/meshcat/mobile_ik"
    assert {f"{base}/target", f"{base}/motion/tool_path", f"{base}/motion/platform_path"} <= objects
    for part in parts:
        assert f"{base}/motion/platform/{part}/shape" in objects
        assert f"{base}/motion/platform/{part}" in summary.animated
        assert f"{base}/iterations/platform/{part}/shape" in objects
    for name in arm_visuals:
        assert f"{base}/motion/mount/arm/{name}/shape" in objects
        assert f"{base}/iterations/mount/arm/{name}" in summary.animated
    assert f"{base}/motion/mount" in summary.animated
    assert summary.arm == "visuals" and summary.notes == ()
    # one iterate path per sampled iterate, the first and the solution among them
    assert summary.iterates[0] == 0 and summary.iterates[-1] == result.iterations
    paths = [o for o in objects if o.startswith(f"{base}/iterations/paths/") and o.endswith("/platform_path")]
    assert len(paths) == len(summary.iterates)
    # the window received exactly these objects and one animation
    window = vis.window
    assert window.counts["set_object"] == len(summary.objects)
    assert window.counts["set_animation"] == 1


def test_mesh_of_the_rrr_arm_is_embedded(rrr_result: mi.Result) -> None:
    vis, _ = _recorded(rrr_result)
    shoulder = vis.window.tree["meshcat"]["mobile_ik"]["motion"]["mount"]["arm"]["turret_1"]["shape"].object
    assert b"_meshfile" in shoulder and b"stl" in shoulder  # the STL from urdf/meshes/, not a primitive


def test_motion_ends_at_the_solution(fig2_result: mi.Result) -> None:
    """The drawing's motion ends at q(T), and the arm drawn on the mount there puts the tool on the target."""
    drawing = viz._Drawing.of(fig2_result)
    _, qs, _ = drawing.motion(np.array([0.0, 1.0]))
    np.testing.assert_allclose(qs[-1], fig2_result.q_final, atol=1e-6)
    tool = drawing.mount(qs[-1]) @ np.append(drawing.arm.position(fig2_result.x), 1.0)
    np.testing.assert_allclose(tool[:3], fig2_result.problem["task"]["target"], atol=1e-6)


def test_iterations_clip_is_sampled(fig3_result: mi.Result) -> None:
    assert fig3_result.iterations > 400
    _, summary = _recorded(fig3_result, max_iterates=60)
    assert len(summary.iterates) <= 60
    assert summary.iterates[0] == 0 and summary.iterates[-1] == fig3_result.iterations
    assert list(summary.iterates) == sorted(set(summary.iterates))


def test_iterations_hidden_unless_asked(fig2_result: mi.Result) -> None:
    import umsgpack

    for show in (False, True):
        vis, _ = _recorded(fig2_result, show_iterations=show)
        props = [
            umsgpack.unpackb(p) for p in vis.window.tree["meshcat"]["mobile_ik"]["iterations"].properties
        ]
        assert {"property": "visible", "value": show} in [
            {k: p[k] for k in ("property", "value")} for p in props
        ]


# -- (d) bad input -------------------------------------------------------------------------------


def test_platform_plugin_not_installed(fig2_result: mi.Result) -> None:
    problem = dict(fig2_result.problem)
    problem["platform"] = {**problem["platform"], "name": "hovercraft"}
    alien = dataclasses.replace(fig2_result, problem=problem)
    with pytest.raises(mi.ResultFileError, match="hovercraft") as info:
        viz.write_html(alien, Path(tempfile.gettempdir()) / "never.html")
    assert "\n" not in str(info.value) and "available: " in str(info.value)


def _with_urdf(result: mi.Result, urdf: Path) -> mi.Result:
    problem = dict(result.problem)
    problem["arm"] = {**problem["arm"], "urdf": str(urdf)}
    problem["urdf_text"] = urdf.read_text()
    return dataclasses.replace(result, problem=problem)


def test_missing_mesh_falls_back_to_the_skeleton(rrr_result: mi.Result, tmp_path: Path) -> None:
    urdf = tmp_path / "rrr.urdf"
    shutil.copy(ROOT / "urdf" / "rrr.urdf", urdf)  # without its meshes/ folder
    with pytest.warns(viz.VizWarning, match=r"rrr\.urdf.*meshes/rrr_shoulder\.stl.*skeleton"):
        _, summary = _recorded(_with_urdf(rrr_result, urdf))
    assert summary.arm == "skeleton"
    assert any("skeleton" in note for note in summary.notes)
    objects = set(summary.objects)
    for joint in ("yaw", "shoulder", "elbow"):  # lines from each joint frame to the next (and the tool)
        assert f"/meshcat/mobile_ik/motion/mount/arm/skeleton_{joint}/shape" in objects
    for joint in ("base", "yaw", "shoulder", "elbow"):
        assert f"/meshcat/mobile_ik/motion/mount/arm/joint_{joint}/shape" in objects
    assert not any(o.endswith("turret_1/shape") for o in objects)


def test_package_url_meshes_resolve(rrr_result: mi.Result, tmp_path: Path) -> None:
    package = tmp_path / "ros" / "my_arm"
    (package / "urdf").mkdir(parents=True)
    shutil.copytree(ROOT / "urdf" / "meshes", package / "meshes")
    text = (ROOT / "urdf" / "rrr.urdf").read_text()
    text = text.replace('filename="meshes/', 'filename="package://my_arm/meshes/')
    urdf = package / "urdf" / "rrr.urdf"
    urdf.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        _, summary = _recorded(_with_urdf(rrr_result, urdf))
    assert summary.arm == "visuals"
    assert "/meshcat/mobile_ik/motion/mount/arm/turret_1/shape" in summary.objects


def test_platform_without_visuals_is_a_box(
    unicycle_result: mi.Result, monkeypatch: pytest.MonkeyPatch
) -> None:
    cls = type(mi.make_platform("unicycle"))
    monkeypatch.delattr(cls, "visual_parts")
    monkeypatch.delattr(cls, "visual_poses")
    _, summary = _recorded(unicycle_result)
    assert "/meshcat/mobile_ik/motion/platform/body/shape" in summary.objects
    assert any("drawn as a box" in note for note in summary.notes)


def test_bad_port_and_bad_options(fig2_result: mi.Result) -> None:
    with pytest.raises(viz.ViewerError, match="port"):
        viz.serve(fig2_result, port=70000)
    with pytest.raises(viz.ViewerError, match="duration"):
        viz.write_html(fig2_result, Path(tempfile.gettempdir()) / "never.html", duration=0.0)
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
            assert viewer.url == f"http://127.0.0.1:{viewer.port}/static/"


def test_notebook_entry_is_standalone(fig2_result: mi.Result) -> None:
    cell = viz.notebook(fig2_result, height=300)
    page = cell._repr_html_()
    assert page.startswith("<div") and "srcdoc=" in page and "height: 300px" in page
    assert "MeshCat.Viewer" in cell.html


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
        assert {s.getsockname()[0] for s in viewer._sockets} == {"127.0.0.1"}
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
        assert url.startswith("http://127.0.0.1:") and f":{taken}/" not in url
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
