"""mobile_ik.viz.shapes: the arm drawn by its URDF visuals, or as its skeleton where none can be drawn."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import mobile_ik as mi
from mobile_ik import viz

from .conftest import ROOT
from .viz_helpers import (
    BASE,
    _recorded,
    _with_urdf,
)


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
