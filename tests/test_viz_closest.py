"""mobile_ik.viz.closest: the marker of a motion's closest approach to the obstacles, in the scene."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import viz

from .conftest import ROOT
from .viz_helpers import BASE, _points, _recorded


@pytest.fixture(scope="module")
def obstacles_result() -> mi.Result:
    return mi.solve(*mi.load_problem(ROOT / "examples" / "obstacles.toml"))


@pytest.fixture(scope="module")
def table_result() -> mi.Result:
    return mi.solve(*mi.load_problem(ROOT / "examples" / "table.toml"))


def _closest(summary: viz.SceneSummary) -> list[str]:
    return sorted(o for o in summary.objects if o.startswith(f"{BASE}/closest/"))


def _visibility(recorder: viz.Recorder, path: str) -> list[dict[str, object]]:
    clip = next(c["clip"] for c in recorder.animation() if c["path"] == path)
    (track,) = clip["tracks"]
    assert track["name"] == ".visible" and track["type"] == "boolean"
    return list(track["keys"])


def _check_marker(result: mi.Result, name: str) -> tuple[viz.Recorder, viz.SceneSummary]:
    """The sphere stands at the clearance's point, hidden before the approach's clip time and shown
    from it on (the linear law: clip time = time × duration / horizon)."""
    clearance = result.clearance
    assert clearance is not None
    recorder, summary = _recorded(result)
    group = f"{BASE}/closest/{name}"
    marker = recorder.node(f"{group}/point").transform
    assert marker is not None
    np.testing.assert_allclose(marker[:3, 3], [*clearance.point, 0.0], rtol=0, atol=1e-12)
    when = clearance.time * summary.duration / result.problem.basis.horizon
    keys = _visibility(recorder, group)
    assert keys[0] == {"time": 0.0, "value": when <= 0.0}
    assert keys[-1]["value"] is True and keys[-1]["time"] == pytest.approx(when, abs=1e-12)
    assert group in summary.animated
    assert recorder.node(group).properties["visible"] is True  # shown where the clip does not play
    return recorder, summary


def test_footprint_approach_is_marked(obstacles_result: mi.Result) -> None:
    clearance = obstacles_result.clearance
    assert clearance is not None and clearance.body == "footprint"
    name = f"footprint-obstacle{clearance.obstacle}"
    _, summary = _check_marker(obstacles_result, name)
    assert _closest(summary) == [f"{BASE}/closest/{name}/point"]  # no witness points for a footprint


def test_whole_body_approach_is_marked_with_witness_points(table_result: mi.Result) -> None:
    clearance = table_result.clearance
    assert clearance is not None and clearance.body not in ("footprint", "platform")
    assert clearance.other is None and clearance.obstacle >= 0
    name = f"{clearance.body}-obstacle{clearance.obstacle}"
    recorder, summary = _check_marker(table_result, name)
    group = f"{BASE}/closest/{name}"
    assert _closest(summary) == [
        f"{group}/{p}" for p in ("point", "witness", "witness_body", "witness_other")
    ]
    segment = _points(recorder, f"{group}/witness").astype(float)
    ends = [recorder.node(f"{group}/{end}").transform[:3, 3] for end in ("witness_body", "witness_other")]  # type: ignore[index]
    np.testing.assert_allclose(segment, ends, atol=1e-6)  # float32 vertices
    # coal's distance at the instant: the reported clearance is it less a sweep allowance of millimetres
    length = float(np.linalg.norm(ends[1] - ends[0]))
    assert clearance.distance - 1e-9 <= length <= clearance.distance + 5e-3
    # the point on the obstacle (the table top, a box) is on its surface, the link's is outside it
    top = table_result.problem.obstacles[clearance.obstacle]
    on_top, on_link = (float(top.distance(p[None, :])[0]) for p in (ends[1], ends[0]))  # type: ignore[index]
    assert abs(on_top) < 1e-7
    assert on_link == pytest.approx(length, abs=1e-7)


def test_no_marker_without_obstacles(fig2_result: mi.Result) -> None:
    assert not fig2_result.problem.obstacles and fig2_result.clearance is None
    recorder, summary = _recorded(fig2_result)
    assert _closest(summary) == []
    assert not any("/closest" in c["path"] for c in recorder.animation())


def test_approach_name_of_a_self_collision() -> None:
    from mobile_ik.viz.closest import approach_name

    touching = mi.obstacles.Clearance(-0.01, -1, 0.5, (0.0, 0.0), 11, body="forearm", other="column")
    assert approach_name(touching) == "forearm-column"
    near = mi.obstacles.Clearance(0.2, 3, 0.5, (0.0, 0.0), 11, body="platform")
    assert approach_name(near) == "platform-obstacle3"


def test_a_verified_result_marks_the_verified_clearance(obstacles_result: mi.Result) -> None:
    verified = mi.verify(obstacles_result)
    checked = verified.verified_clearance
    assert checked is not None and checked.samples > obstacles_result.clearance.samples  # type: ignore[union-attr]
    recorder, _ = _recorded(verified)
    marker = recorder.node(f"{BASE}/closest/footprint-obstacle{checked.obstacle}/point").transform
    np.testing.assert_allclose(marker[:3, 3], [*checked.point, 0.0], rtol=0, atol=1e-12)  # type: ignore[index]
