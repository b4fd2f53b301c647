"""The paper-style figure shows the result's numbers: data read back from the figure's artists."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import plots

from .conftest import EXAMPLES

pytest.importorskip("matplotlib")

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_FIGURES: dict[int, Any] = {}


@pytest.fixture(scope="module")
def unicycle_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "unicycle_rtr.toml"))


@pytest.fixture(params=["fig2_result", "fig3_result", "unicycle_result"])
def result(request: pytest.FixtureRequest) -> mi.Result:
    return request.getfixturevalue(request.param)


@pytest.fixture(params=["fig2_result", "fig3_result"])
def paper_result(request: pytest.FixtureRequest) -> mi.Result:
    return request.getfixturevalue(request.param)


def figure_of(result: mi.Result) -> Any:
    """One figure per result object, drawn once for the module."""
    if id(result) not in _FIGURES:
        _FIGURES[id(result)] = (result, plots.figure(result))
    return _FIGURES[id(result)][1]


def artists(fig: Any) -> dict[str, Any]:
    """Every line, patch and text of the figure with a gid, by gid."""
    found: dict[str, Any] = {}
    for ax in fig.axes:
        for artist in [*ax.lines, *ax.patches, *ax.texts]:
            gid = artist.get_gid()
            if gid:
                assert gid not in found, f"gid {gid} used twice"
                found[gid] = artist
    return found


def data(line: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def coupled(result: mi.Result) -> list[int]:
    return list(result.problem.map.joints)


def test_four_panels(result: mi.Result) -> None:
    fig = figure_of(result)
    assert [ax.get_gid() for ax in fig.axes] == [
        "panel:path",
        "panel:error",
        "panel:controls",
        "panel:invariants",
    ]
    assert [ax.get_title(loc="left")[:3] for ax in fig.axes] == ["(a)", "(b)", "(c)", "(d)"]


def test_error_line_is_the_error_history(result: mi.Result) -> None:
    x, y = data(artists(figure_of(result))["error"])
    assert np.array_equal(x, np.arange(result.iterations + 1))
    assert np.array_equal(y, result.error_history)
    assert figure_of(result).axes[1].get_yscale() == "log"


def test_invariant_lines_are_x_j_times_lambda_i(result: mi.Result) -> None:
    found = artists(figure_of(result))
    basis = result.problem.basis
    s, joints = basis.size, coupled(result)
    lines = [gid for gid in found if gid.startswith("invariant:")]
    assert len(lines) == s
    for i, block in enumerate(basis.blocks()):
        for k in range(block.stop - block.start):
            x, y = data(found[f"invariant:{i}:{k}"])
            expected = result.iterates[:, s + joints[i]] * result.iterates[:, block.start + k]
            assert np.array_equal(x, np.arange(result.iterates.shape[0]))
            np.testing.assert_allclose(y, expected, rtol=0, atol=0)


def test_paths_are_the_trajectory(result: mi.Result) -> None:
    found = artists(figure_of(result))
    _, q, y = mi.trajectory(result, plots.SAMPLES)
    px, py = data(found["platform-path"])
    tx, ty = data(found["tool-path"])
    np.testing.assert_allclose(px, q[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(py, q[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tx, y[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ty, y[:, 1], rtol=0, atol=1e-12)
    # the tool ends at the target, the platform at q_final
    target = result.problem.target
    assert np.hypot(tx[-1] - target[0], ty[-1] - target[1]) < 1e-9
    assert np.allclose([px[-1], py[-1]], result.q_final[:2], atol=1e-9)
    assert np.array_equal(np.concatenate(data(found["target"])), target[:2])


def test_outlines_are_the_plugins_parts_at_q0_and_q_final(result: mi.Result) -> None:
    """Each part flattened to the plane: centred at its pose, its sides its sizes along its axes."""
    found = artists(figure_of(result))
    platform = result.problem.platform
    for which, q in (("start", result.problem.q0), ("final", result.q_final)):
        base = result.problem.manipulator.base_transform(q)[:2, 3]
        assert np.allclose(np.concatenate(data(found[f"pose:{which}"])), base, atol=1e-12)
        poses = platform.visual_poses(q)
        for part in platform.visual_parts():
            outline = found[f"part:{which}:{part.name}"].get_xy()[:-1]
            pose = poses[part.name]
            along = pose[:2, 0] / np.linalg.norm(pose[:2, 0])  # the part's x axis stays horizontal
            across = np.array([-along[1], along[0]])
            local = (outline - pose[:2, 3]) @ np.column_stack([along, across])
            if part.shape == "box":
                expected = part.size[:2]
            else:  # a cylinder lying on its side: diameter ahead, length across
                radius, length = part.size
                expected = (2 * radius, length)
            np.testing.assert_allclose(np.ptp(local, axis=0), expected, rtol=0, atol=1e-12)
            np.testing.assert_allclose(local.max(axis=0) + local.min(axis=0), 0.0, atol=1e-12)


def test_controls_are_the_solution_controls(result: mi.Result) -> None:
    found = artists(figure_of(result))
    basis = result.problem.basis
    for i in range(basis.m):
        t, u = data(found[f"control:{i}"])
        assert t[0] == 0.0 and t[-1] == basis.horizon
        np.testing.assert_allclose(u, basis.controls(result.lam, t)[:, i], rtol=0, atol=1e-12)


def test_another_registered_map_plots_its_H(fig2_result: mi.Result) -> None:
    hmap = mi.make_map("hyperbolic-eps", fig2_result.problem.layout, joints=[0, 1], eps=0.25)
    other = replace(fig2_result, problem=replace(fig2_result.problem, map=hmap))
    found = artists(plots.figure(other))
    z, s = other.iterates, 2
    for row, j in enumerate((0, 1)):
        _, y = data(found[f"invariant:{row}"])
        np.testing.assert_allclose(y, (z[:, s + j] ** 2 + 0.25) * z[:, row], rtol=1e-15, atol=0)


def test_a_map_object_without_spec_plots_its_H(fig2_result: mi.Result) -> None:
    class Plain:  # value and jacobian only: no spec, not registered
        def __init__(self, inner: Any) -> None:
            self.inner = inner

        def value(self, z: np.ndarray) -> np.ndarray:
            return self.inner.value(z)

        def jacobian(self, z: np.ndarray) -> np.ndarray:
            return self.inner.jacobian(z)

    problem = replace(fig2_result.problem, map=Plain(fig2_result.problem.map))
    other = replace(fig2_result, problem=problem)
    found = artists(plots.figure(other))
    for row in range(2):
        expected = [fig2_result.problem.map.value(z)[row] for z in other.iterates]
        np.testing.assert_array_equal(data(found[f"invariant:{row}"])[1], expected)


def test_a_result_without_its_map_skips_the_panel_with_a_note(fig2_result: mi.Result) -> None:
    other = replace(fig2_result, problem=replace(fig2_result.problem, map=None))
    found = artists(plots.figure(other))
    assert "invariants-note" in found
    assert not [gid for gid in found if gid.startswith("invariant:")]
    assert plots.invariants(other) is None


def test_invariants_function_matches_the_panel(fig3_result: mi.Result) -> None:
    keys, values = plots.invariants(fig3_result)  # type: ignore[misc]
    found = artists(figure_of(fig3_result))
    for c, key in enumerate(keys):
        assert np.array_equal(data(found[f"invariant:{key}"])[1], values[:, c])


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".png", ".svg", ".pdf", ".PNG"])
def test_save_writes_a_valid_file(fig2_result: mi.Result, tmp_path: Path, suffix: str) -> None:
    import matplotlib.image

    path = tmp_path / f"fig2{suffix}"
    assert plots.save(fig2_result, path) == path
    raw = path.read_bytes()
    if suffix.lower() == ".png":
        assert raw.startswith(PNG_SIGNATURE)
        image = matplotlib.image.imread(path)
        assert image.ndim == 3 and image.shape[0] > 500 and image.shape[1] > 800
        assert len(raw) < 300_000
    elif suffix == ".svg":
        root = ET.fromstring(raw)
        assert root.tag.endswith("svg")
        ids = {el.get("id") for el in root.iter()}
        assert {"error", "platform-path", "tool-path", "part:start:body", "invariant:0:0"} <= ids
    else:
        assert raw.startswith(b"%PDF-") and raw.rstrip().endswith(b"%%EOF")
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left


def test_unknown_extension_is_refused(fig2_result: mi.Result, tmp_path: Path) -> None:
    path = tmp_path / "fig2.jpeg"
    with pytest.raises(plots.PlotFormatError) as info:
        plots.save(fig2_result, path)
    assert isinstance(info.value, mi.MobileIKError)
    message = str(info.value)
    assert "\n" not in message and ".jpeg" in message and ".png" in message
    assert not list(tmp_path.iterdir())


def test_save_is_whole_or_not_at_all(fig2_result: mi.Result, tmp_path: Path, monkeypatch: Any) -> None:
    from matplotlib.figure import Figure

    path = tmp_path / "fig2.png"
    path.write_bytes(b"old")

    def broken(self: Any, fh: Any, **kwargs: Any) -> None:
        fh.write(b"half a PNG")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        plots.save(fig2_result, path)
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_a_saved_and_loaded_result_plots_the_same(fig3_result: mi.Result, tmp_path: Path) -> None:
    fig3_result.save(tmp_path / "r.json")
    loaded = mi.Result.load(tmp_path / "r.json")
    a, b = artists(figure_of(fig3_result)), artists(plots.figure(loaded))
    for gid in ("error", "platform-path", "tool-path", "invariant:1:2", "control:0"):
        np.testing.assert_allclose(data(a[gid])[1], data(b[gid])[1], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_import_mobile_ik_does_not_load_matplotlib() -> None:
    code = "import sys, mobile_ik, mobile_ik.plots; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.slow
def test_example_regenerates_both_paper_figures(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "plot_paper_figures.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("paper_fig2.png", "paper_fig3.png"):
        raw = (tmp_path / name).read_bytes()
        assert raw.startswith(PNG_SIGNATURE) and len(raw) < 300_000
    assert proc.stdout.count("converged") == 2


# -- path results ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pinv_path() -> mi.PathResult:
    """The circle example, 5 samples per lap, 3 laps, by the pseudo-inverse (its gap grows)."""
    from mobile_ik.files import load_path_problem

    problem, settings, spec = load_path_problem(EXAMPLES / "circle_follow.toml")
    spec = replace(spec, samples=5)
    return mi.follow(problem, spec, settings, algorithm="pseudoinverse")


def test_path_figure_shows_error_drift_and_gaps(pinv_path: mi.PathResult) -> None:
    fig = plots.path_figure(pinv_path)
    panels = {ax.get_gid() for ax in fig.axes}
    assert panels == {"panel:path-error", "panel:drift", "panel:gaps"}
    found = artists(fig)
    samples = np.arange(16)
    x, y = data(found["path-error"])
    np.testing.assert_array_equal(x, samples)
    np.testing.assert_array_equal(y, pinv_path.errors)
    x, y = data(found["drift"])
    np.testing.assert_array_equal(x, samples)
    np.testing.assert_array_equal(y, pinv_path.drift)
    assert data(found["tolerance"])[1][0] == pinv_path.settings.tolerance
    heights = [found[f"lap-gap:{lap}"].get_height() for lap in (1, 2, 3)]
    np.testing.assert_array_equal(heights, pinv_path.lap_gaps)
    assert heights[0] < heights[1] < heights[2]
    for panel in ("error", "drift"):
        assert [data(found[f"lap:{panel}:{lap}"])[0][0] for lap in (1, 2, 3)] == [5, 10, 15]


def test_an_open_path_has_no_gap_panel(pinv_path: mi.PathResult) -> None:
    problem = pinv_path.problem
    open_path = mi.follow(problem, pinv_path.targets[:4], pinv_path.settings)
    found = artists(plots.path_figure(open_path))
    assert "gaps-note" in found and not any(gid.startswith(("lap-gap:", "lap:")) for gid in found)
    np.testing.assert_array_equal(data(found["path-error"])[1], open_path.errors)


@pytest.mark.slow
def test_save_of_a_path_result(pinv_path: mi.PathResult, tmp_path: Path) -> None:
    out = plots.save(pinv_path, tmp_path / "path.svg")
    root = ET.parse(out).getroot()
    ids = {element.get("id") for element in root.iter()}
    assert {"path-error", "drift", "lap-gap:3"} <= ids
