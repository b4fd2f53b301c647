"""Reachability maps: the grid, the solves behind each point, the figure's data, the ``reach`` command."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.cli import main

from .conftest import EXAMPLES, forbid, without_module

FIG2 = EXAMPLES / "paper_fig2.toml"
#: Six targets around the paper's (0, 0, 1): the discrete scheme converges on most of them.
GRID = "-0.1:0.1:3, -0.05:0.05:2, 1"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def fig2_map() -> mi.ReachabilityMap:
    problem, settings = mi.load_problem(FIG2)
    return mi.reachability(problem, GRID, settings, workers=1)


def test_a_grid_from_its_text() -> None:
    grid = mi.ReachGrid.parse(" -1:1:5 ,0:2:3,  0.75 ")
    assert (grid.x0, grid.x1, grid.nx, grid.y0, grid.y1, grid.ny, grid.z) == (-1.0, 1.0, 5, 0.0, 2.0, 3, 0.75)
    np.testing.assert_array_equal(grid.xs, [-1.0, -0.5, 0.0, 0.5, 1.0])
    np.testing.assert_array_equal(grid.ys, [0.0, 1.0, 2.0])
    targets = grid.targets()
    assert targets.shape == (15, 3)
    np.testing.assert_array_equal(targets[1], [-0.5, 0.0, 0.75])  # row by row: x varies first
    np.testing.assert_array_equal(targets[5], [-1.0, 1.0, 0.75])
    assert mi.ReachGrid.parse(grid.text) == grid
    assert mi.ReachGrid.parse("0:1:1, 0:1:1, 0").targets().tolist() == [[0.0, 0.0, 0.0]]  # lower ends


BAD_GRIDS = {
    "0:1:0, 0:1:5, 1": "nx must be a whole number ≥ 1",
    "0:1:5, 0:1:-2, 1": "ny must be a whole number ≥ 1",
    "1:0:5, 0:1:5, 1": "x0 must be less than x1",
    "0:1:5, 2:2:5, 1": "y0 must be less than y1",
    "0:1:5, 0:1:5": "must be of the form 'x0:x1:nx, y0:y1:ny, z' (three parts separated by commas)",
    "0:1:5, 0:1:5, 1, 2": "three parts separated by commas",
    "0:1, 0:1:5, 1": "the x range must be x0:x1:nx (two numbers and a count)",
    "0:1:x, 0:1:5, 1": "nx is 'x', not a whole number ≥ 1",
    "0:1:2.5, 0:1:5, 1": "nx is '2.5', not a whole number ≥ 1",
    "0:1:5, 0:one:5, 1": "y1 is 'one', not a number",
    "0:1:5, 0:1:5, inf": "z must be a finite number",
    "nan:1:5, 0:1:5, 1": "x0 must be a finite number",
    "0:1:400, 0:1:400, 1": "400 × 400 = 160000 points; at most 100000 are accepted",
    "": "three parts separated by commas",
}


@pytest.mark.parametrize("text", BAD_GRIDS)
def test_a_bad_grid_names_the_grid_and_what_is_wrong(text: str) -> None:
    with pytest.raises(mi.ProblemError) as caught:
        mi.ReachGrid.parse(text)
    assert caught.value.key == "grid" and caught.value.value == text
    assert caught.value.reason.startswith(BAD_GRIDS[text]) or BAD_GRIDS[text] in caught.value.reason


def test_a_grid_built_in_python_is_checked_too() -> None:
    with pytest.raises(mi.ProblemError, match="nx must be a whole number ≥ 1"):
        mi.ReachGrid(0.0, 1.0, 2.5, 0.0, 1.0, 2, 1.0)  # type: ignore[arg-type]
    with pytest.raises(mi.ProblemError, match="nx must be a whole number ≥ 1"):
        mi.ReachGrid(0.0, 1.0, True, 0.0, 1.0, 2, 1.0)
    with pytest.raises(mi.ProblemError, match="z must be a finite number"):
        mi.ReachGrid(0.0, 1.0, 2, 0.0, 1.0, 2, "1")  # type: ignore[arg-type]


def test_each_point_is_the_solve_of_its_target(fig2_map: mi.ReachabilityMap) -> None:
    problem, settings = mi.load_problem(FIG2)
    grid = fig2_map.grid
    assert fig2_map.success.shape == (grid.ny, grid.nx) == (2, 3)
    np.testing.assert_array_equal(fig2_map.xs, [-0.1, 0.0, 0.1])
    np.testing.assert_array_equal(fig2_map.ys, [-0.05, 0.05])
    assert fig2_map.z == 1.0 and fig2_map.algorithm == "discrete"
    for i, y in enumerate(fig2_map.ys):
        for j, x in enumerate(fig2_map.xs):
            solo = mi.solve(problem.replace(target=[x, y, 1.0]), settings)
            assert fig2_map.status[i, j] == solo.status.value
            assert fig2_map.iterations[i, j] == solo.iterations
            assert fig2_map.success[i, j] == solo.converged
            assert fig2_map.repeatable[i, j] == (solo.converged and solo.repeatable)
            assert fig2_map.error[i, j] == solo.error  # bit for bit
            assert fig2_map.final_drift[i, j] == solo.final_drift
    assert fig2_map.success.sum() >= 3  # not a vacuous map
    with pytest.raises(ValueError, match="read-only"):
        fig2_map.success[0, 0] = False


def test_a_repeatable_map() -> None:
    problem, _ = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    grid = "-0.01:0.01:2, -0.01:0.01:1, 1"
    found = mi.reachability(problem, grid, mi.SolverSettings(), workers=1, continuation=False)
    for j, x in enumerate(found.xs):
        solo = mi.solve(problem.replace(target=[x, -0.01, 1.0]))
        assert (found.status[0, j], found.iterations[0, j]) == (solo.status.value, solo.iterations)
        assert found.repeatable[0, j] == (solo.converged and solo.repeatable)
    assert found.repeatable.any()  # Newton from z0 keeps the manifold near Fig. 3's target


def test_a_map_by_continuation_keeps_the_level_and_the_repeatable_count() -> None:
    problem, _ = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    grid = "-0.3:0.3:4, -0.3:0.3:3, 1"
    settings = mi.SolverSettings()
    alone = mi.reachability(problem, grid, settings, workers=1, continuation=False)
    found = mi.reachability(problem, grid, settings, workers=1)
    assert found.repeatable.sum() >= alone.repeatable.sum() and found.repeatable.sum() == 12
    assert (found.final_drift[found.repeatable] <= 1e-9).all() and found.success.all()
    assert (found.iterations <= alone.iterations).sum() >= 9  # most from a neighbour, in a few steps


def test_the_data_dict(fig2_map: mi.ReachabilityMap) -> None:
    data = fig2_map.to_dict()
    assert data["format"] == "mobile_ik.reach/1"
    assert mi.ReachGrid.parse(data["grid"]) == fig2_map.grid
    assert data["points"] == 6 and data["converged"] == int(fig2_map.success.sum())
    assert data["status"] == fig2_map.status.tolist()
    assert data["iterations"] == fig2_map.iterations.tolist()
    assert data["success"] == fig2_map.success.tolist()
    assert data["start"] == {"q0": [-9.0, 0.0, 0.0, 0.0], "x0": fig2_map.problem.x0.tolist()}
    json.dumps(data, allow_nan=False)


def mesh(fig: Any, gid: str) -> Any:
    for ax in fig.axes:
        for artist in ax.collections:
            if artist.get_gid() == gid:
                return artist
    raise AssertionError(f"no {gid}")


def test_the_figure_shows_the_maps_numbers_and_the_start(fig2_map: mi.ReachabilityMap) -> None:
    pytest.importorskip("matplotlib")
    from mobile_ik import plots

    fig = plots.reach_figure(fig2_map)
    assert [ax.get_gid() for ax in fig.axes[:3]] == ["panel:success", "panel:iterations", "panel:drift"]
    outcome = np.asarray(mesh(fig, "reach:success").get_array())
    np.testing.assert_array_equal(outcome, fig2_map.success.astype(int) + fig2_map.repeatable.astype(int))
    iterations = mesh(fig, "reach:iterations").get_array()
    np.testing.assert_array_equal(iterations.mask, ~fig2_map.success)
    np.testing.assert_array_equal(iterations.data[fig2_map.success], fig2_map.iterations[fig2_map.success])
    drift = mesh(fig, "reach:drift").get_array()
    np.testing.assert_array_equal(drift.data[fig2_map.success], fig2_map.final_drift[fig2_map.success])
    edges = mesh(fig, "reach:success").get_coordinates()  # cell corners around the grid points
    np.testing.assert_allclose(edges[0, :, 0], [-0.15, -0.05, 0.05, 0.15], atol=1e-15)
    np.testing.assert_allclose(edges[:, 0, 1], [-0.1, 0.0, 0.1], atol=1e-15)
    gids = {patch.get_gid() for ax in fig.axes for patch in ax.patches}
    parts = ("success:part:body", "drift:part:wheel_front_left", "iterations:part:wheel_rear_right")
    assert {f"start:{part}" for part in parts} <= gids
    body = next(p for p in fig.axes[0].patches if p.get_gid() == "start:success:part:body")
    centre = body.get_xy()[:-1].mean(axis=0)
    assert abs(centre[0] - -9.0) < 1.0 and abs(centre[1]) < 0.5  # the car at q0 = (-9, 0, 0, 0)


def reach(*args: str) -> list[str]:
    return ["reach", str(FIG2), "--grid", GRID, "--workers", "1", *args]


def test_cli_png_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fig2_map: mi.ReachabilityMap
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "map.png"
    assert main(reach("--out", str(out))) == 0
    captured = capsys.readouterr()
    assert out.read_bytes().startswith(PNG_SIGNATURE)
    converged = int(fig2_map.success.sum())
    assert f"converged:  {converged} of 6" in captured.out
    assert f"wrote {out}" in captured.out
    assert "\r" not in captured.err  # no progress bar off a terminal
    assert [p.name for p in tmp_path.iterdir()] == ["map.png"]  # no temporary file left


def test_cli_json_is_the_python_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fig2_map: mi.ReachabilityMap
) -> None:
    assert main(reach("--json")) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = fig2_map.to_dict()
    assert {k: v for k, v in printed.items() if k != "seconds"} == {
        k: v for k, v in expected.items() if k != "seconds"
    }
    out = tmp_path / "map.json"
    assert main(reach("--out", str(out), "--quiet")) == 0
    written = json.loads(out.read_text())
    assert written["status"] == expected["status"] and written["iterations"] == expected["iterations"]


def bad(tmp_path: Path, capsys: pytest.CaptureFixture[str], *args: str) -> str:
    out = tmp_path / "map.png"
    code = main(["reach", str(FIG2), "--workers", "1", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists() and list(tmp_path.iterdir()) == []
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mobile-ik: error: "), err
    return lines[0]


@pytest.mark.parametrize("text", ["0:1:0, 0:1:5, 1", "1:0:5, 0:1:5, 1", "0:1:5; 0:1:5; 1", "0:1:x, 0:1:5, 1"])
def test_cli_bad_grid_exits_2_naming_the_option_and_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str
) -> None:
    line = bad(tmp_path, capsys, "--grid", text)
    assert line.startswith(f"mobile-ik: error: --grid '{text}': ")
    reason = BAD_GRIDS.get(text, "three parts separated by commas")
    assert reason in line


def test_cli_bad_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = bad(tmp_path, capsys, "--grid", GRID, "--workers", "0")
    assert "--workers: must be a whole number ≥ 1, got 0" in line
    code = main(["reach", str(FIG2), "--grid", GRID, "--out", str(tmp_path / "map.txt")])
    assert code == 2 and "--out: unknown format '.txt'" in capsys.readouterr().err
    missing = tmp_path / "no-such-folder" / "map.png"
    assert main(["reach", str(FIG2), "--grid", GRID, "--out", str(missing)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not missing.parent.exists()


def test_cli_png_without_matplotlib_names_the_extra_before_solving(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    without_module(monkeypatch, "matplotlib")
    forbid(monkeypatch, "mobile_ik.reachability", "solved before saying the extra is missing")
    line = bad(tmp_path, capsys, "--grid", GRID)
    assert 'this command needs the "viz" extra' in line and 'pip install "mobile-ik[viz]"' in line


def test_a_map_beyond_the_total_iterations_is_refused_before_any_solve(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
) -> None:
    import mobile_ik.batch

    monkeypatch.setattr(mobile_ik.batch, "solve_many", lambda *a, **k: pytest.fail("solved"))
    out = tmp_path / "map.json"
    assert (
        main(["reach", str(FIG2), "--grid", "0:1:100, 0:1:100, 1", "--out", str(out), "--workers", "1"]) == 2
    )
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert str(FIG2) in err and "key 'solver.max_iterations', value 1000" in err, err
    assert "10000 grid points × max_iterations 1000 = 10000000 iterations; at most 1000000" in err, err
    assert not out.exists()
    problem, settings = mi.load_problem(FIG2)
    small = mi.SolverSettings(algorithm=settings.algorithm, max_iterations=100)
    with pytest.raises(mi.ProblemError, match="at most 1000000") as info:
        mi.reachability(problem, "0:1:100, 0:1:101, 1", small, workers=1)
    assert info.value.key == "max_iterations" and info.value.value == 100
