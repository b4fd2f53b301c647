"""mobile_ik.viz.path: a path result's scene, its samples posed and thinned."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import viz

from .conftest import EXAMPLES
from .viz_helpers import (
    BASE,
    _keys,
    _points,
    _pose,
)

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
