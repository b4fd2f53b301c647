"""Path following (mobile_ik.paths): circle targets, the repeatable inverse closes the loop and the
pseudo-inverse does not, path files, the follow command and its bad input, plot and view of a path."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.cli import main
from mobile_ik.files import PATH_FORMAT, load_path_problem, load_path_result, path_result_from_dict

from .conftest import EXAMPLES, RTR, paper_tables, toml_text

EXAMPLE = EXAMPLES / "circle_follow.toml"
PATH_KEYS = {
    "format",
    "status",
    "algorithm",
    "samples",
    "laps",
    "closed",
    "gap",
    "lap_gaps",
    "max_error",
    "configurations",
    "targets",
    "errors",
    "drift",
    "statuses",
    "seconds",
    "problem",
    "solver",
}


@pytest.fixture(scope="module")
def example() -> tuple[mi.Problem, mi.SolverSettings, mi.PathSpec]:
    return load_path_problem(EXAMPLE)


@pytest.fixture(scope="module")
def newton_path(example: tuple[mi.Problem, mi.SolverSettings, mi.PathSpec]) -> mi.PathResult:
    problem, settings, spec = example
    assert settings.algorithm == "newton"
    return mi.follow(problem, spec, settings)


@pytest.fixture(scope="module")
def pinv_path(example: tuple[mi.Problem, mi.SolverSettings, mi.PathSpec]) -> mi.PathResult:
    problem, settings, spec = example
    return mi.follow(problem, spec, settings, algorithm="pseudoinverse")


# -- the targets -----------------------------------------------------------------------------------


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (1.0, 2.0, -0.5), (3.0, 0.1, 0.0), (0.0, 0.0, -2.0)])
def test_circle_targets_lie_on_the_circle_and_close(normal: tuple[float, float, float]) -> None:
    center = np.array([0.5, -1.0, 0.8])
    spec = mi.PathSpec("circle", center=center, radius=0.3, normal=normal, samples=7, laps=3)
    targets = spec.targets()
    assert targets.shape == (7 * 3 + 1, 3)
    n = np.asarray(normal) / np.linalg.norm(normal)
    offsets = targets - center
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), 0.3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(offsets @ n, 0.0, atol=1e-15)
    for lap in range(4):  # every lap ends exactly on the first point
        np.testing.assert_array_equal(targets[7 * lap], targets[0])
    u, v = spec.axes
    np.testing.assert_allclose(targets[0], center + 0.3 * u, atol=1e-15)
    np.testing.assert_allclose([u @ n, v @ n, u @ v, u @ u, v @ v], [0, 0, 0, 1, 1], atol=1e-15)
    # counter-clockwise seen from the tip of the normal; evenly spaced (chord 2 r sin(π / 7))
    assert np.cross(offsets[0], offsets[1]) @ n > 0
    chords = np.linalg.norm(np.diff(targets, axis=0), axis=1)
    np.testing.assert_allclose(chords, 2 * 0.3 * math.sin(math.pi / 7), atol=1e-14)


def test_the_first_point_is_along_world_x_projected() -> None:
    spec = mi.PathSpec("circle", center=[0, 0, 0], radius=2.0, normal=[0, 1, 1])
    np.testing.assert_allclose(spec.targets()[0], [2.0, 0.0, 0.0], atol=1e-15)
    assert spec.samples == 100 and spec.laps == 1 and spec.closed
    near_x = mi.PathSpec("circle", center=[0, 0, 0], radius=1.0, normal=[1, 0, 0])
    np.testing.assert_allclose(near_x.targets()[0], [0.0, 1.0, 0.0], atol=1e-15)


def test_points_path_open_and_closed() -> None:
    points = [[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.1, 0.1, 1.0]]
    open_ = mi.PathSpec("points", points=points)
    np.testing.assert_array_equal(open_.targets(), points)
    assert (open_.samples, open_.laps, open_.closed) == (3, 1, False)
    closed = mi.PathSpec("points", points=points, closed=True)
    np.testing.assert_array_equal(closed.targets(), [*points, points[0]])
    assert closed.samples == 3


# -- following: repeatable and not -----------------------------------------------------------------


def test_newton_returns_to_its_start_after_three_laps(newton_path: mi.PathResult) -> None:
    path = newton_path
    assert path.status is mi.Status.CONVERGED and path.converged
    assert (path.samples, path.laps, path.closed, len(path.statuses)) == (50, 3, True, 151)
    assert path.gap is not None and path.gap <= 1e-8
    assert path.lap_gaps.shape == (3,) and np.all(path.lap_gaps <= 1e-8)
    assert path.gap == path.lap_gaps[-1] == np.max(np.abs(path.configurations[-1] - path.configurations[0]))
    assert np.all(path.drift <= 1e-9)  # every sample on the first point's invariant level
    assert path.max_error < 1e-10 and path.max_error == np.max(path.errors)
    level = path.problem.map.value(path.problem.z0)
    for k in (0, 17, 50, 99, 150):
        result = path.results[k]
        np.testing.assert_array_equal(result.problem.target, path.targets[k])
        np.testing.assert_array_equal(result.z, path.configurations[k])
        assert np.max(np.abs(path.problem.map.value(result.z) - level)) <= 1e-9
        assert mi.verify(result).verified_error <= 1e-9


def test_each_sample_is_warm_started_from_the_previous(newton_path: mi.PathResult) -> None:
    results = newton_path.results
    np.testing.assert_array_equal(results[0].problem.z0, newton_path.problem.z0)
    for k in (1, 2, 75, 150):
        np.testing.assert_array_equal(results[k].problem.z0, results[k - 1].z)
    assert max(r.iterations for r in results[1:]) <= 5  # small steps
    assert newton_path.algorithm == "newton" and newton_path.seconds > 0


@pytest.mark.parametrize("name", ["circle_follow.toml", "paper_fig3.toml"])
def test_auto_starts_on_the_level_and_closes_three_laps(name: str) -> None:
    """With auto the first sample is solved by the search of the start's level where Newton from
    z0 stalls (Fig. 3), so the whole path lies on one level and closes lap after lap."""
    problem, _ = mi.load_problem(EXAMPLES / name)
    center = problem.target - np.array([0.3, 0.0, 0.0])
    spec = mi.PathSpec("circle", center=center, radius=0.3, samples=50, laps=3)
    path = mi.follow(problem, spec, algorithm="auto")
    assert path.status is mi.Status.CONVERGED
    assert path.lap_gaps.shape == (3,) and np.all(path.lap_gaps <= 1e-8)
    assert np.max(path.drift) <= 1e-9


def test_pseudoinverse_drifts_lap_after_lap(pinv_path: mi.PathResult, newton_path: mi.PathResult) -> None:
    assert pinv_path.status is mi.Status.CONVERGED and pinv_path.max_error < 1e-10
    assert pinv_path.gap is not None and pinv_path.gap > 1e-4
    gaps = pinv_path.lap_gaps
    assert gaps[0] > 1e-4 and np.all(np.diff(gaps) > 1e-4), gaps
    # the same targets, reached both times: only the configurations differ
    np.testing.assert_array_equal(pinv_path.targets, newton_path.targets)


def test_status_is_the_first_failing_sample(newton_path: mi.PathResult) -> None:
    statuses = list(newton_path.statuses)
    statuses[40], statuses[90] = mi.Status.STALLED, mi.Status.SINGULAR
    failed = dataclasses.replace(newton_path, statuses=tuple(statuses))
    assert failed.status is mi.Status.STALLED and not failed.converged


def test_an_array_of_targets_is_one_lap(example: tuple[mi.Problem, mi.SolverSettings, mi.PathSpec]) -> None:
    problem, settings, spec = example
    targets = spec.targets()[:6]
    open_ = mi.follow(problem, targets, settings)
    assert (open_.samples, open_.laps, open_.closed, open_.gap) == (6, 1, False, None)
    assert open_.lap_gaps.shape == (0,)
    loop = np.vstack([targets, targets[:1]])
    closed = mi.follow(problem, loop, settings)
    assert (closed.samples, closed.laps, closed.closed) == (6, 1, True)
    assert closed.gap is not None and closed.gap <= 1e-8
    np.testing.assert_array_equal(open_.configurations, closed.configurations[:6])
    with pytest.raises(mi.ProblemError, match="k × 3"):
        mi.follow(problem, [[0.0, 1.0]], settings)


# -- path files --------------------------------------------------------------------------------------


def test_json_round_trip(pinv_path: mi.PathResult, tmp_path: Path) -> None:
    out = tmp_path / "pinv.json"
    pinv_path.save(out)
    back = mi.PathResult.load(out)
    for name in ("targets", "configurations", "errors", "drift", "lap_gaps"):
        np.testing.assert_array_equal(getattr(back, name), getattr(pinv_path, name))
    assert back.statuses == pinv_path.statuses and back.gap == pinv_path.gap
    assert (back.samples, back.laps, back.closed, back.seconds) == (50, 3, True, pinv_path.seconds)
    assert back.problem == pinv_path.problem and back.settings == pinv_path.settings
    assert back.results == ()
    data = json.loads(out.read_text())
    assert set(data) == PATH_KEYS and data["format"] == PATH_FORMAT
    assert data["problem"]["urdf_text"] == RTR.read_text()
    assert back.to_dict() == data  # loading is the inverse of saving


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda d: d.update(format="mobile_ik.result/2"), ["not a mobile_ik path result"]),
        (lambda d: d.update(gap=1e-3), ["key 'gap'", "does not match"]),
        (lambda d: d["lap_gaps"].pop(), ["key 'lap_gaps'"]),
        (lambda d: d["configurations"][3].pop(), ["key 'configurations[3]'", "needs 9 entries"]),
        (lambda d: d["statuses"].__setitem__(2, "fine"), ["key 'statuses[2]'", "'fine'"]),
        (lambda d: d["errors"].pop(), ["key 'errors'", "one entry per configuration"]),
        (lambda d: d.update(laps=2), ["do not fit"]),
        (lambda d: d.update(samples=10**6), ["key 'samples'", "1..10000"]),
        (lambda d: d.update(closed="yes"), ["key 'closed'"]),
        (lambda d: d.update(samples=5000, laps=3), ["key 'laps'", "at most 10000"]),
        (lambda d: d.update(algorithm="reduced"), ["key 'algorithm'"]),
        (lambda d: d.update(status="converged", statuses=["stalled"] * 151), ["key 'status'"]),
        (lambda d: d["problem"]["platform"].update(name="hovercraft"), ["problem.platform.name"]),
        (lambda d: d["solver"].pop("tolerance"), ["solver.tolerance", "missing key"]),
    ],
)
def test_a_malformed_path_file_is_one_line(pinv_path: mi.PathResult, tmp_path: Path, change, words) -> None:
    data = pinv_path.to_dict()
    change(data)
    with pytest.raises(mi.ResultFileError) as info:
        path_result_from_dict(json.loads(json.dumps(data)), source="bad.json")
    message = str(info.value)
    assert len(message.splitlines()) == 1 and message.startswith("bad.json")
    for word in words:
        assert word in message, (word, message)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(mi.ResultFileError):
        load_path_result(bad)


def test_load_problem_ignores_the_path_table(
    example: tuple[mi.Problem, mi.SolverSettings, mi.PathSpec],
) -> None:
    problem, settings = mi.load_problem(EXAMPLE)
    assert problem == example[0] and settings == example[1]
    with pytest.raises(mi.ProblemError, match="key 'path': missing table"):
        load_path_problem(EXAMPLES / "unicycle_rtr.toml")


def test_a_circle_centre_defaults_to_the_target(tmp_path: Path) -> None:
    file = tmp_path / "p.toml"
    file.write_text(toml_text(**paper_tables(path={"kind": "circle", "radius": 0.2, "samples": 4})))
    problem, _, spec = load_path_problem(file)
    np.testing.assert_array_equal(spec.center, problem.target)
    np.testing.assert_array_equal(spec.normal, [0.0, 0.0, 1.0])
    assert spec.samples == 4 and spec.laps == 1


# -- the follow command --------------------------------------------------------------------------------


def _small(tmp_path: Path, max_iterations: int = 1000) -> Path:
    """The example with 4 samples per lap, 2 laps."""
    text = EXAMPLE.read_text().replace("samples = 50", "samples = 4").replace("laps = 3", "laps = 2")
    text = text.replace('urdf = "../urdf/rtr.urdf"', f'urdf = "{RTR}"')
    text = text.replace("max_iterations = 1000", f"max_iterations = {max_iterations}")
    file = tmp_path / "small.toml"
    file.write_text(text)
    return file


def test_follow_command_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    file = _small(tmp_path)
    out = tmp_path / "path.json"
    assert main(["follow", str(file), "--json", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == PATH_KEYS
    assert printed["status"] == "converged" and printed["samples"] == 4 and printed["laps"] == 2
    assert len(printed["configurations"]) == 9 and printed["gap"] <= 1e-8
    assert json.loads(out.read_text()) == printed  # the file is the whole result
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left
    assert main(["follow", str(file), "--quiet"]) == 0
    summary = capsys.readouterr().out
    for word in (
        "status:     converged",
        "algorithm:  newton",
        "4 per lap, 2 laps",
        "gap:",
        "lap gaps:",
        "max error:",
    ):
        assert word in summary, (word, summary)


def test_follow_exits_1_when_a_sample_does_not_converge(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    file = _small(tmp_path, max_iterations=1)
    out = tmp_path / "path.json"
    assert main(["follow", str(file), "--json", "--out", str(out)]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "max_iterations" and data["statuses"][0] == "max_iterations"
    assert mi.PathResult.load(out).status is mi.Status.MAX_ITERATIONS


BAD_PATHS = [
    (
        {"kind": "points", "points": [[0.0, 0.0, 1.0]]},
        "path.points",
        "[[0.0, 0.0, 1.0]]",
        "at least 2 points",
    ),
    ({"kind": "circle", "radius": 0.0}, "path.radius", "0.0", "> 0"),
    ({"kind": "circle", "radius": -0.3}, "path.radius", "-0.3", "> 0"),
    (
        {"kind": "points", "points": [[0.0, 0.0, 1.0], [0.0, math.nan, 1.0]]},
        "path.points[1]",
        "[0.0, nan, 1.0]",
        "finite",
    ),
    ({"kind": "circle", "radius": 0.3, "samples": 2}, "path.samples", "2", "≥ 3"),
    ({"kind": "circle", "radius": 0.3, "laps": 0}, "path.laps", "0", "≥ 1"),
    ({"kind": "spiral", "radius": 0.3}, "path.kind", "'spiral'", "circle, points"),
    ({"kind": "circle", "radius": 0.3, "normal": [0.0, 0.0, 0.0]}, "path.normal", "[0.0, 0.0, 0.0]", "zero"),
    (
        {"kind": "circle", "radius": 0.3, "points": [[0.0, 0.0, 1.0]] * 2},
        "path.points",
        "[[0.0",
        "kind 'points'",
    ),
    (
        {"kind": "points", "points": [[0.0, 0.0, 1.0]] * 2, "radius": 0.3},
        "path.radius",
        "0.3",
        "kind 'circle'",
    ),
    ({"kind": "circle", "radius": 0.3, "samples": 200, "laps": 51}, "path.samples", "200", "10000"),
    ({"kind": "circle", "radius": 0.3, "samples": 4.0}, "path.samples", "4.0", "whole number"),
    ({"kind": "circle"}, "path.radius", None, "missing key"),
    ({"radius": 0.3}, "path.kind", None, "missing key"),
    ({"kind": "points", "points": [[0.0, 0.0, 1.0]] * 2, "closed": 1}, "path.closed", "1", "true or false"),
]


@pytest.mark.parametrize(("table", "key", "value", "reason"), BAD_PATHS)
def test_bad_path_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], table: dict, key: str, value: str | None, reason: str
) -> None:
    file = tmp_path / "problem.toml"
    file.write_text(toml_text(**paper_tables(path=table)))
    out, page = tmp_path / "out.json", tmp_path / "out.html"
    assert main(["follow", str(file), "--out", str(out), "--html", str(page)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and captured.out == "", captured
    assert str(file) in lines[0] and f"key '{key}'" in lines[0] and reason in lines[0], lines[0]
    if value is not None:
        assert f"value {value}" in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["problem.toml"]  # nothing written


def test_follow_without_a_path_table_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["follow", str(EXAMPLES / "unicycle_rtr.toml")]) == 2
    err = capsys.readouterr().err
    assert "unicycle_rtr.toml" in err and "key 'path'" in err and "missing table" in err


# -- plot and view of a path file ------------------------------------------------------------------------


@pytest.mark.slow
def test_plot_and_view_of_a_path_file(pinv_path: mi.PathResult, tmp_path: Path) -> None:
    file = tmp_path / "pinv.json"
    pinv_path.save(file)
    figure, page = tmp_path / "pinv.png", tmp_path / "pinv.html"
    assert main(["plot", str(file), "-o", str(figure)]) == 0
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["view", str(file), "--html", str(page)]) == 0
    text = page.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") and len(text) > 100_000
    broken = tmp_path / "broken.json"
    broken.write_text(file.read_text().replace('"laps": 3', '"laps": 0'))
    assert main(["plot", str(broken), "-o", str(tmp_path / "b.png")]) == 2
    assert main(["view", str(broken), "--html", str(tmp_path / "b.html")]) == 2
    assert not (tmp_path / "b.png").exists() and not (tmp_path / "b.html").exists()


# -- the whole command bounded; a sample its warm start cannot start --------------------------------


def test_a_path_beyond_the_total_iterations_is_refused_before_any_solve(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
) -> None:
    """10,000 samples of 1000 iterations each (a runaway problem: about 58 hours) are refused."""
    import mobile_ik.algorithms

    monkeypatch.setattr(mobile_ik.algorithms, "solve", lambda *a, **k: pytest.fail("solved"))
    table = {"kind": "circle", "radius": 0.3, "samples": 5000, "laps": 2}
    file = tmp_path / "problem.toml"
    file.write_text(toml_text(**paper_tables(path=table, solver={"max_iterations": 1000})))
    out = tmp_path / "out.json"
    assert main(["follow", str(file), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert str(file) in err and "key 'solver.max_iterations', value 1000" in err, err
    bound = mi.settings.MAX_TOTAL_ITERATIONS
    assert f"10001 path samples × max_iterations 1000 = 10001000 iterations; at most {bound}" in err
    assert not out.exists()
    problem, settings, spec = load_path_problem(file)
    calls: list[int] = []
    with pytest.raises(mi.ProblemError) as info:
        mi.follow(
            problem, spec, settings, max_iterations=1000, progress=lambda done, total: calls.append(done)
        )
    assert info.value.key == "max_iterations" and info.value.value == 1000 and calls == []
    assert mi.settings.MAX_TOTAL_ITERATIONS // 1000 == 1000  # 1000 samples of 1000 iterations are not


def test_a_sample_its_warm_start_cannot_start_is_solved_from_the_previous_start(
    example: tuple[mi.Problem, mi.SolverSettings, mi.PathSpec], monkeypatch
) -> None:
    """Sample 3 is solved from sample 2's start, and the path goes on; it ended with exit 2 for
    the whole path, blaming ``controls.lambda0`` with a value that is not the file's."""
    import mobile_ik.algorithms

    problem, settings, _ = example
    spec = mi.PathSpec(kind="circle", center=[-0.3, 0.0, 1.0], radius=0.3, samples=12)
    solve = mobile_ik.algorithms.solve
    starts: list[np.ndarray] = []

    def failing_warm_start(current: mi.Problem, *args: object, **kwargs: object) -> mi.Result:
        starts.append(current.z0)
        if len(starts) == 4:  # sample 3 from sample 2's solution: as an integration that fails
            raise mi.ProblemError(
                "the initial configuration cannot be integrated",
                key="lambda0",
                value=current.lambda0.tolist(),
            )
        return solve(current, *args, **kwargs)

    monkeypatch.setattr(mobile_ik.algorithms, "solve", failing_warm_start)
    with pytest.warns(UserWarning) as caught:
        path = mi.follow(problem, spec, settings)
    (warning,) = caught
    message = str(warning.message)
    assert message.startswith("path sample 3: the previous sample's solution cannot start it (lambda0 = [")
    assert repr(float(path.results[2].lam[0]))[:10] in message and "\n" not in message
    monkeypatch.undo()
    assert len(path.statuses) == 13 and path.converged and path.gap is not None and path.gap < 1e-8
    np.testing.assert_array_equal(path.results[3].problem.z0, path.results[1].z)  # sample 2's start
    np.testing.assert_array_equal(path.results[4].problem.z0, path.results[3].z)  # then warm again
    level = problem.map.value(problem.z0)
    again = mi.solve(path.results[2].problem.replace(target=path.targets[3]), settings, level=level)
    np.testing.assert_array_equal(path.configurations[3], again.z)
    assert path.errors[3] < settings.tolerance and mi.verify(path.results[3]).verified_error < 1e-9
