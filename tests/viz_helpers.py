"""What the viz test modules share: the recorded scene read back, the browser's settings and waits."""

from __future__ import annotations

import dataclasses
import io
import os
import re
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import viz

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


# A URL with a host name; XML namespaces (www.w3.org) are names, never fetched, and meshcat's
# ws://${location.host} (live viewer only) names no host.
NETWORK_URL = re.compile(r"(?:https?|wss?|ftp)://(?!www\.w3\.org/)[A-Za-z0-9][^\s\"'<>)`]*")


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


def _with_urdf(result: mi.Result, urdf: Path, text: str | None = None) -> mi.Result:
    """``result`` with its arm read from ``urdf`` (or carrying ``text`` while naming ``urdf``)."""
    arm = mi.Arm(urdf, result.problem.arm.tip, text=text)
    return dataclasses.replace(result, problem=dataclasses.replace(result.problem, arm=arm))
