"""Obstacles, the footprint radius and state bounds in the file layer: the problem file's
``[[obstacles]]`` and ``[platform] radius``/``bounds``, a result's ``clearance`` and
``verified_clearance``, the batch rows' ``clearance`` column, and what the CLI prints and exits.

Every refused file is one line naming the file, the key and the value (exit 2, no traceback);
every accepted one reads back equal to what was written.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import tomllib
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik import files
from mobile_ik.cli import main
from mobile_ik.cli.reports import _summary
from mobile_ik.errors import ResultFileError
from mobile_ik.files.rows import flat_record

from .conftest import EXAMPLES, RTR, X0, toml_text

EXAMPLE = EXAMPLES / "obstacles.toml"


def example_tables() -> dict[str, Any]:
    """The obstacle example's tables, its URDF path absolute."""
    tables = tomllib.loads(EXAMPLE.read_text())
    tables["arm"]["urdf"] = str(RTR)
    return tables


def write(tmp_path: Path, tables: dict[str, Any], name: str = "problem.toml") -> Path:
    path = tmp_path / name
    path.write_text(toml_text(**tables))
    return path


def refused(capsys: Any, *args: str) -> str:
    """Run the CLI in-process; it must exit 2 with one line on stderr, which is returned."""
    code = main(list(args))
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def obstacle_problem(**kw: Any) -> mi.Problem:
    return mi.Problem.create(
        platform="unicycle",
        q0=[0.0, 0.0, 0.0],
        urdf=RTR,
        x0=X0,
        harmonics=[1, 1],
        lambda0=[1.0, 1.0, 1.0, -0.1, -0.1, -0.1],
        target=[7.0, 0.0, 1.0],
        **kw,
    )


# -- the problem file ---------------------------------------------------------------------


def test_the_example_loads_its_obstacles_radius_and_harmonics() -> None:
    problem, _ = mi.load_problem(EXAMPLE)
    assert problem.obstacles == (
        mi.Disc((2.0, 0.2), 0.6),
        mi.Disc((3.8, -0.3), 0.5),
        mi.Box((5.0, -0.6), (5.4, 0.6)),
    )
    assert problem.radius == 0.4 and problem.footprint == 0.4
    assert problem.basis.harmonics == (1, 1)
    assert problem.platform.name == "unicycle" and problem.q0.tolist() == [0.0, 0.0, 0.0]
    assert problem.bounds == ()


def test_obstacles_radius_and_bounds_round_trip_through_toml(tmp_path: Path) -> None:
    problem = obstacle_problem(
        obstacles=[mi.Disc((2.0, 0.2), 0.6), {"kind": "box", "min": [5.0, -0.6], "max": [5.4, 0.6]}],
        platform_options={"radius": 0.4, "bounds": {"x": (-5.0, 15.0), "theta": [-1.0, 1.0]}},
    )
    tables = files.problem_tables(problem)
    assert tables["obstacles"] == [
        {"kind": "disc", "center": [2.0, 0.2], "radius": 0.6},
        {"kind": "box", "min": [5.0, -0.6], "max": [5.4, 0.6]},
    ]
    assert tables["platform"] == {
        "name": "unicycle",
        "q0": [0.0, 0.0, 0.0],
        "radius": 0.4,
        "bounds": {"x": [-5.0, 15.0], "theta": [-1.0, 1.0]},
    }
    path = write(tmp_path, tables)
    text = path.read_text()
    assert text.count("[[obstacles]]\n") == 2
    assert '[[obstacles]]\nkind = "box"\nmin = [5.0, -0.6]\nmax = [5.4, 0.6]\n' in text
    assert "radius = 0.4\nbounds = { x = [-5.0, 15.0], theta = [-1.0, 1.0] }\n" in text
    back, _ = mi.load_problem(path)
    assert back == problem
    assert back.obstacles == problem.obstacles and back.radius == 0.4
    assert back.bounds == (("x", -5.0, 15.0), ("theta", -1.0, 1.0))
    assert files.problem_tables(back) == tables


def test_a_problem_without_obstacles_writes_none_of_the_keys() -> None:
    problem = obstacle_problem()
    tables = files.problem_tables(problem)
    assert "obstacles" not in tables
    assert set(tables["platform"]) == {"name", "q0"}
    back, _ = files.problem_from_tables(tables, base=None, source="dumped")
    assert back == problem and back.obstacles == () and back.radius is None and back.bounds == ()


def _obstacle(i: int, **changes: Any) -> Any:
    def edit(tables: dict[str, Any]) -> None:
        tables["obstacles"][i].update(changes)

    return edit


def _platform(**changes: Any) -> Any:
    def edit(tables: dict[str, Any]) -> None:
        tables["platform"].update(changes)

    return edit


def _drop_key(i: int, key: str) -> Any:
    def edit(tables: dict[str, Any]) -> None:
        del tables["obstacles"][i][key]

    return edit


def _obstacles(value: Any) -> Any:
    def edit(tables: dict[str, Any]) -> None:
        tables["obstacles"] = value

    return edit


def _many(tables: dict[str, Any]) -> None:
    tables["obstacles"] += [{"kind": "disc", "center": [20.0 + i, 9.0], "radius": 0.1} for i in range(998)]


BAD_PROBLEMS = [
    (_obstacle(1, radius=-0.5), "key 'obstacles[1].radius', value -0.5: must be > 0"),
    (_obstacle(0, radius=0.0), "key 'obstacles[0].radius', value 0.0: must be > 0"),
    (_obstacle(0, radius=float("nan")), "key 'obstacles[0].radius', value nan: must be finite"),
    (_obstacle(0, radius=float("inf")), "key 'obstacles[0].radius', value inf: must be finite"),
    (
        _obstacle(2, kind="cone"),
        "key 'obstacles[2].kind', value 'cone': must be one of box, cylinder, disc, mesh, sphere",
    ),
    (
        _obstacle(2, max=[5.0, 0.6]),
        "key 'obstacles[2].max', value [5.0, 0.6]: must exceed min = [5.0, -0.6] in x and y",
    ),
    (
        _obstacle(2, min=[5.0, 0.7]),
        "key 'obstacles[2].max', value [5.4, 0.6]: must exceed min = [5.0, 0.7] in x and y",
    ),
    (_drop_key(1, "center"), "key 'obstacles[1].center': a disc needs 'center'"),
    (
        _obstacle(0, height=1.0),
        "key 'obstacles[0].height': unknown key for a disc (it takes center, radius)",
    ),
    (_obstacle(0, center="a"), "key 'obstacles[0].center', value 'a': must be a list of numbers"),
    (_many, "key 'obstacles': 1001 obstacles; at most 1000 are accepted"),
    (
        _obstacle(0, center=[0.5, 0.3]),
        "key 'platform.q0', value [0.0, 0.0, 0.0]: the start's footprint (radius 0.4) is inside "
        "obstacle 0 (disc at (0.5, 0.3) of radius 0.6) by 0.417 m",
    ),
    (
        _platform(radius=1.5),
        "key 'platform.q0', value [0.0, 0.0, 0.0]: the start's footprint (radius 1.5) is inside "
        "obstacle 0 (disc at (2, 0.2) of radius 0.6) by 0.09 m",
    ),
    (_platform(radius=-0.4), "key 'platform.radius', value -0.4: must be ≥ 0"),
    (
        _platform(bounds={"psi": [-1.0, 1.0]}),
        "key 'platform.bounds.psi': must name a state of the platform (x, y, theta)",
    ),
    (
        _platform(bounds={"theta": [1.0, -1.0]}),
        "key 'platform.bounds.theta', value [1.0, -1.0]: the lower bound must be below the upper one",
    ),
    (_platform(bounds=3), "key 'platform.bounds', value 3: must be a table of state = [lower, upper]"),
]


@pytest.mark.parametrize(("edit", "words"), BAD_PROBLEMS, ids=[w[:48] for _, w in BAD_PROBLEMS])
def test_bad_obstacles_and_platform_keys_are_named_by_file_key_and_value(
    tmp_path: Path, capsys: Any, edit: Any, words: str
) -> None:
    tables = example_tables()
    edit(tables)
    path = write(tmp_path, tables)
    with pytest.raises(mi.ProblemError) as caught:
        mi.load_problem(path)
    assert str(caught.value) == f"{path}, {words}"
    line = refused(capsys, "solve", str(path), "--out", str(tmp_path / "r.json"))
    assert line == f"mobile-ik: error: {path}, {words}"
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ('[obstacles]\nkind = "disc"\ncenter = [2.0, 0.0]\nradius = 0.5\n', "{'kind': 'disc', "),
        ("obstacles = [1, 2]\n", "[1, 2]"),
        ("obstacles = 5\n", "5"),
    ],
)
def test_obstacles_that_are_not_an_array_of_tables_are_refused(
    tmp_path: Path, capsys: Any, text: str, value: str
) -> None:
    tables = example_tables()
    del tables["obstacles"]
    path = tmp_path / "problem.toml"
    path.write_text(
        text + toml_text(**tables) if text.startswith("obstacles") else toml_text(**tables) + text
    )
    line = refused(capsys, "solve", str(path))
    assert line.startswith(f"mobile-ik: error: {path}, key 'obstacles', value {value}")
    assert line.endswith(": must be an array of tables ([[obstacles]])")


# -- the result file ----------------------------------------------------------------------

CLEARANCE = mi.Clearance(distance=0.0123, obstacle=1, time=0.42, point=(3.1, 0.35), samples=301)
VERIFIED = mi.Clearance(distance=-0.0625, obstacle=2, time=0.875, point=(4.875, 0.25), samples=1001)


@pytest.fixture(scope="module")
def blocked() -> mi.Result:
    """A result of the example with a clearance and a verified one, its status ``blocked``."""
    problem, settings = mi.load_problem(EXAMPLE)
    result = mi.solve(problem, settings, max_iterations=1)
    return dataclasses.replace(
        result,
        status=mi.Status.BLOCKED,
        message="the footprint enters obstacle 2",
        clearance=CLEARANCE,
        verified_clearance=VERIFIED,
        verified_error=result.error,
    )


def test_a_result_with_clearances_round_trips_exactly(tmp_path: Path, blocked: mi.Result) -> None:
    data = blocked.to_dict()
    assert data["clearance"] == {
        "distance": 0.0123,
        "obstacle": 1,
        "time": 0.42,
        "point": [3.1, 0.35],
        "samples": 301,
    }
    assert data["verified_clearance"] == VERIFIED.to_dict()
    assert data["status"] == "blocked" and data["converged"] is False
    assert data["problem"]["obstacles"] == files.problem_tables(blocked.problem)["obstacles"]
    assert data["problem"]["platform"]["radius"] == 0.4
    blocked.save(tmp_path / "r.json")
    back = mi.Result.load(tmp_path / "r.json")
    assert back.clearance == CLEARANCE and back.verified_clearance == VERIFIED
    assert back.status is mi.Status.BLOCKED
    assert back.problem == blocked.problem and back.problem.obstacles == blocked.problem.obstacles
    assert back.to_json() == blocked.to_json()


def test_a_result_written_before_obstacles_loads_without_clearances(blocked: mi.Result) -> None:
    old = json.loads(blocked.to_json())
    del old["clearance"], old["verified_clearance"]
    back = mi.Result.from_dict(old)
    assert back.clearance is None and back.verified_clearance is None
    old["format"] = "mobile_ik.result/1"
    assert mi.Result.from_dict(old).clearance is None


def test_a_clearance_of_none_is_written_as_null(blocked: mi.Result) -> None:
    plain = dataclasses.replace(blocked, clearance=None, verified_clearance=None)
    data = json.loads(plain.to_json())
    assert data["clearance"] is None and data["verified_clearance"] is None
    assert mi.Result.from_dict(data).to_json() == plain.to_json()


def test_a_null_distance_reads_back_as_written(blocked: mi.Result) -> None:
    odd = dataclasses.replace(blocked, clearance=dataclasses.replace(CLEARANCE, distance=float("nan")))
    data = json.loads(odd.to_json())
    assert data["clearance"]["distance"] is None
    assert mi.Result.from_dict(data).to_json() == odd.to_json()


_FIELDS = "distance, obstacle, time, point, samples"
BAD_CLEARANCES = [
    ("clearance", 5, "key 'clearance', value 5: must be null or a table with the keys " + _FIELDS),
    (
        "clearance",
        {"distance": 0.1},
        "key 'clearance', value {'distance': 0.1}: must be null or a table with the keys " + _FIELDS,
    ),
    ("clearance.obstacle", 3, "key 'clearance.obstacle', value 3: must be a whole number in 0..2"),
    ("clearance.obstacle", -1, "key 'clearance.obstacle', value -1: must be a whole number in 0..2"),
    ("clearance.obstacle", True, "key 'clearance.obstacle', value True: must be a whole number in 0..2"),
    (
        "verified_clearance.obstacle",
        1.0,
        "key 'verified_clearance.obstacle', value 1.0: must be a whole number in 0..2",
    ),
    ("clearance.samples", 0, "key 'clearance.samples', value 0: must be a whole number in 1..10000000"),
    ("clearance.distance", "near", "key 'clearance.distance', value 'near': must be a number"),
    ("clearance.time", 1.5, "key 'clearance.time', value 1.5: must be a time in [0, 1] s"),
    ("clearance.time", None, "key 'clearance.time': must be a time in [0, 1] s"),
    (
        "verified_clearance.time",
        -0.1,
        "key 'verified_clearance.time', value -0.1: must be a time in [0, 1] s",
    ),
    ("clearance.point", [1.0], "key 'clearance.point': needs 2 entries for this problem, got 1"),
    ("clearance.point", [1.0, None], "key 'clearance.point[1]': must be a list of numbers"),
]


@pytest.mark.parametrize(
    ("key", "value", "words"), BAD_CLEARANCES, ids=[f"{k}={v!r}" for k, v, _ in BAD_CLEARANCES]
)
def test_bad_clearances_are_named_by_key_and_value(
    tmp_path: Path, capsys: Any, blocked: mi.Result, key: str, value: Any, words: str
) -> None:
    data = json.loads(blocked.to_json())
    *parents, last = key.split(".")
    node = data
    for part in parents:
        node = node[part]
    node[last] = value
    with pytest.raises(ResultFileError) as caught:
        mi.Result.from_dict(data, source="r.json")
    assert str(caught.value) == f"r.json: {words}"
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data))
    assert refused(capsys, "verify", str(path)) == f"mobile-ik: error: {path}: {words}"


def test_a_clearance_without_obstacles_is_refused(fig2_result: mi.Result) -> None:
    data = json.loads(fig2_result.to_json())
    assert data["clearance"] is None and data["verified_clearance"] is None
    data["verified_clearance"] = CLEARANCE.to_dict()
    with pytest.raises(ResultFileError) as caught:
        mi.Result.from_dict(data, source="r.json")
    assert str(caught.value) == (
        "r.json: key 'verified_clearance', value {'distance': 0.0123, 'obstacle': 1, 'time': 0.42, "
        "'point': [3.1, 0.35], 'samples': 301}: must be null: the problem has no obstacles"
    )


# -- the batch rows -----------------------------------------------------------------------


def test_the_batch_row_has_the_clearance_distance(blocked: mi.Result, fig2_result: mi.Result) -> None:
    row = flat_record(blocked.to_dict())
    assert row["clearance"] == 0.0123 and row["verified_clearance"] == -0.0625
    assert row["clearance.obstacle"] == 1 and row["clearance.time"] == 0.42
    assert row["clearance.point"] == [3.1, 0.35] and row["clearance.samples"] == 301
    assert row["verified_clearance.obstacle"] == 2
    assert "clearance.distance" not in row
    assert row["problem.obstacles"] == blocked.to_dict()["problem"]["obstacles"]
    assert row["problem.platform.radius"] == 0.4
    plain = flat_record(fig2_result.to_dict())
    assert plain["clearance"] is None and plain["verified_clearance"] is None
    assert not any(key.startswith("clearance.") for key in plain)


def test_the_parquet_table_has_a_clearance_column(tmp_path: Path, blocked: mi.Result) -> None:
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    plain = dataclasses.replace(blocked, clearance=None, verified_clearance=None)
    files.rows.write_parquet([blocked.to_dict(), plain.to_dict()], tmp_path / "r.parquet")
    table = pq.read_table(tmp_path / "r.parquet")
    assert table.column("clearance").to_pylist() == [0.0123, None]
    assert table.column("verified_clearance").to_pylist() == [-0.0625, None]
    assert table.column("clearance.obstacle").to_pylist() == [1, None]
    assert table.schema.field("clearance").type == pa.float64()


# -- the CLI ------------------------------------------------------------------------------


def test_solve_prints_the_clearances_and_a_blocked_result_exits_1(
    tmp_path: Path, capsys: Any, monkeypatch: pytest.MonkeyPatch, blocked: mi.Result
) -> None:
    monkeypatch.setattr(mi, "solve", lambda *_args, **_kw: blocked)
    monkeypatch.setattr(mi, "verify", lambda result, **_kw: result)
    assert main(["solve", str(EXAMPLE), "--out", str(tmp_path / "r.json")]) == 1
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == "status:         blocked (the footprint enters obstacle 2)"
    assert "obstacles:      3 (footprint radius 0.4 m)" in lines
    assert (
        "clearance:      clearance 0.0123 m from obstacle 1 (disc at (3.8, -0.3) of radius 0.5) "
        "at t = 0.42 s, (3.1, 0.35)  (301 samples)"
    ) in lines
    assert (
        "verified:       the footprint enters obstacle 2 (box [5, 5.4] × [-0.6, 0.6]) by 0.0625 m "
        "at t = 0.875 s, (4.875, 0.25)  (1001 samples)"
    ) in lines
    assert mi.Result.load(tmp_path / "r.json").status is mi.Status.BLOCKED


def test_verify_prints_the_clearances(
    tmp_path: Path, capsys: Any, monkeypatch: pytest.MonkeyPatch, blocked: mi.Result
) -> None:
    blocked.save(tmp_path / "r.json")
    monkeypatch.setattr(
        mi, "verify", lambda result, **_kw: dataclasses.replace(result, verified_clearance=None)
    )
    code = main(["verify", str(tmp_path / "r.json")])
    lines = capsys.readouterr().out.splitlines()
    assert code == 1  # a blocked result re-checks as such, but is no solution (issue 30)
    assert lines[0] == "status:         blocked (the footprint enters obstacle 2)"
    assert "verified:       not run" in lines
    assert any(line.startswith("clearance:      clearance 0.0123 m from obstacle 1") for line in lines)
    assert lines[-1].startswith("verification: not a solution: the result is blocked")


def test_a_summary_without_obstacles_has_no_clearance_lines(
    blocked: mi.Result, fig2_result: mi.Result
) -> None:
    assert not any(
        line.startswith(("obstacles:", "clearance:")) for line in _summary(fig2_result).splitlines()
    )
    missing = dataclasses.replace(blocked, clearance=None, verified_clearance=None)
    lines = _summary(missing).splitlines()
    assert "clearance:      not computed" in lines and "verified:       not run" in lines


def test_a_copy_of_the_tables_is_not_changed_by_loading() -> None:
    tables = example_tables()
    before = copy.deepcopy(tables)
    files.problem_from_tables(tables, base=None, source="tables")
    assert tables == before
