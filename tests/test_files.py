"""The file layer: hostile and malformed problem and result files, limits, and round trips.

Every refused file ends with one line naming the file, the key and the value, exit 2 and
nothing written; every accepted one reads back equal to what was written.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mobile_ik as mi
from mobile_ik import files, kinematics
from mobile_ik.cli import main

from .conftest import EXAMPLES, RTR, X0, paper_tables, toml_text

HUGE = 10**400


@contextmanager
def integrations() -> Iterator[list[int]]:
    """Every integration run in the block: the solver's evaluations (0 each) and the independent
    check's (:func:`mobile_ik.simulate`, its SciPy steps each), so that a test asserts what a
    command did instead of how long it took."""
    done: list[int] = []
    evaluate, integrate = kinematics.Kinematics.evaluate, kinematics._integrate

    def counted_evaluate(self: Any, *args: Any, **kwargs: Any) -> Any:
        done.append(0)
        return evaluate(self, *args, **kwargs)

    def counted_integrate(problem: Any, solver: Any, t: Any) -> Any:
        try:
            return integrate(problem, solver, t)
        finally:
            done.append(solver.nfev)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(kinematics.Kinematics, "evaluate", counted_evaluate)
        patch.setattr(kinematics, "_integrate", counted_integrate)
        yield done


def test_the_integrations_are_counted(tmp_path: Path, capsys: Any) -> None:
    """The counter of :func:`integrations` sees a solve and its verification."""
    path = write(tmp_path, toml_text(**paper_tables()))
    with integrations() as done:
        assert main(["solve", str(path), "--out", str(tmp_path / "r.json")]) == 0
    assert done.count(0) > 10 and [n for n in done if n > 0]


def refused(capsys: Any, *args: str) -> str:
    """Run the CLI in-process; it must exit 2 with one line on stderr, which is returned."""
    code = main(list(args))
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def write(tmp_path: Path, text: str | bytes, name: str = "problem.toml") -> Path:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


# -- problem files ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"solver": {"gamma": HUGE}}, "solver.gamma"),
        ({"platform": {"q0": [HUGE, 0, 0, 0]}}, "platform.q0"),
        ({"controls": {"horizon": HUGE}}, "controls.horizon"),
        ({"solver": {"max_iterations": HUGE}}, "solver.max_iterations"),
        ({"platform": {"length": HUGE}}, "platform.length"),
        ({"platform": {"length": True}}, "platform.length"),
        ({"platform": {"length": "1"}}, "platform.length"),
        ({"map": {"name": "hyperbolic-eps", "eps": True}}, "map.eps"),
        ({"map": {"joints": 5}}, "map.joints"),
        ({"map": {"layout": 1}}, "map.layout"),
        ({"controls": {"harmonics": [2000, 2000], "lambda0": [1.0, 1.0]}}, "controls.harmonics[0]"),
        ({"controls": {"harmonics": [6000, 6000], "lambda0": [1.0, 1.0]}}, "controls.harmonics[0]"),
        ({"controls": {"harmonics": [0, 51], "lambda0": [1.0, 1.0]}}, "controls.harmonics[1]"),
        ({"controls": {"horizon": 1e9}}, "controls.horizon"),
        ({"solver": {"max_iterations": 10**9}}, "solver.max_iterations"),
        ({"solver": {"tolerance": True}}, "solver.tolerance"),
        ({"solver": {"gama": 0.4}}, "solver.gama"),
        ({"platform": {"name": "tank"}}, "platform.name"),
        ({"arm": {"x0": "1, 2, 3"}}, "arm.x0"),
        ({"task": {"target": [0, 0, True]}}, "task.target"),
    ],
)
def test_hostile_values_are_refused_naming_the_key(
    tmp_path: Path, capsys: Any, changes: dict, key: str
) -> None:
    path = write(tmp_path, toml_text(**paper_tables(**changes)))
    with integrations() as done:
        line = refused(capsys, "solve", str(path), "--out", str(tmp_path / "out.json"))
    assert done == []  # refused up front: nothing was solved
    assert str(path) in line and f"key '{key}'" in line, line
    assert len(line) < 400
    assert not (tmp_path / "out.json").exists()


def test_an_integer_of_400_digits_is_not_echoed(tmp_path: Path, capsys: Any) -> None:
    path = write(tmp_path, toml_text(**paper_tables(solver={"gamma": HUGE})))
    assert "400 digits" in refused(capsys, "solve", str(path))


def test_invalid_utf8_problem_file(tmp_path: Path, capsys: Any) -> None:
    path = write(tmp_path, toml_text(**paper_tables()).encode() + b"\n# \xff\xfe broken\n")
    assert "not UTF-8" in refused(capsys, "solve", str(path))


def test_invalid_utf8_urdf(tmp_path: Path, capsys: Any) -> None:
    urdf = tmp_path / "broken.urdf"
    urdf.write_bytes(RTR.read_bytes().replace(b"<robot", b"<robot \xff", 1))
    path = write(tmp_path, toml_text(**paper_tables(arm={"urdf": str(urdf)})))
    line = refused(capsys, "solve", str(path))
    assert "arm.urdf" in line and "UTF-8" in line


def test_deeply_nested_problem_file(tmp_path: Path, capsys: Any) -> None:
    nested = "[" * 5000 + "]" * 5000
    path = write(tmp_path, toml_text(**paper_tables()) + f"\n[extra]\nx = {nested}\n")
    line = refused(capsys, "solve", str(path))
    assert str(path) in line


def test_a_huge_target_is_refused_quickly_in_one_short_line(tmp_path: Path, capsys: Any) -> None:
    huge = "target = [" + "1.0, " * 400_000 + "1.0]"
    text = toml_text(**paper_tables()).replace("target = [0.0, 0.0, 1.0]", huge)
    path = write(tmp_path, text)
    with integrations() as done:
        line = refused(capsys, "solve", str(path))
    assert done == []
    assert len(line) < 300 and "larger than the limit of 1 MiB" in line


def test_problem_error_keys_in_python_name_arguments() -> None:
    with pytest.raises(mi.ProblemError) as info:
        mi.Problem.create(
            platform="car", q0=[0, 0, 0], urdf=RTR, x0=X0, harmonics=[0, 0], lambda0=[1, 1], target=[0, 0, 1]
        )
    assert info.value.key == "q0"
    with pytest.raises(mi.ProblemError) as info:
        mi.Problem.create(
            platform="car",
            q0=[0, 0, 0, 0],
            urdf=RTR,
            x0=X0,
            harmonics=[0, 0],
            lambda0=[1, 1],
            target=[0, 0, 1],
            map_options={"joints": [0, 9]},
        )
    assert info.value.key == "map_options.joints"
    assert files.file_key(info.value.key) == "map.joints"


# -- result files -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    problem, solver = mi.load_problem(EXAMPLES / "paper_fig2.toml")
    result = mi.verify(mi.solve(problem, solver))
    return json.loads(result.to_json())


def _edit(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    out = json.loads(json.dumps(data))
    *parents, last = path.split(".")
    node = out
    for part in parents:
        node = node[part]
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return out


_DELETE = object()

RESULT_EDITS = [
    ("iterations", 1e400),
    ("iterations", -1),
    ("iterations", 2.5),
    ("problem.arm.mount", [0, 0]),
    ("problem.controls.harmonics", 5),
    ("problem.controls.harmonics", [1, 1]),
    ("lambda", [1.0]),
    ("lambda", [None, None]),
    ("x", [1.0, 2.0]),
    ("x", "abc"),
    ("solver", {}),
    ("solver", {"gamma": 0.4}),
    ("problem.platform", 5),
    ("problem.arm.urdf", None),
    ("problem.task", _DELETE),
    ("problem.urdf_text", "<robot"),
    ("problem.urdf_text", None),
    ("iterates", []),
    ("iterates", [[1.0]]),
    ("error_history", [1.0]),
    ("status", "great"),
    ("problem.controls.horizon", 1e9),
    ("problem.controls.horizon", None),
    ("q_final", [0.0]),
    ("events", [1, 2]),
    ("message", None),
    ("format", "mobile_ik.result/9"),
]


@pytest.mark.parametrize(
    ("path", "value"),
    RESULT_EDITS,
    ids=[f"{p}=deleted" if v is _DELETE else f"{p}={v!r}"[:40] for p, v in RESULT_EDITS],
)
@pytest.mark.parametrize("command", ["verify", "plot", "view"])
def test_malformed_result_files_are_refused_in_one_line(
    tmp_path: Path, capsys: Any, saved: dict, path: str, value: Any, command: str
) -> None:
    if command == "plot":
        pytest.importorskip("matplotlib")
    file = write(tmp_path, json.dumps(_edit(saved, path, value)), "r.json")
    out = tmp_path / ("fig.png" if command == "plot" else "page.html")
    extra = {"verify": [], "plot": ["-o", str(out)], "view": ["--html", str(out)]}[command]
    with integrations() as done:
        line = refused(capsys, command, str(file), *extra)
    assert done == []  # refused as it was read, before any re-integration
    assert str(file) in line
    assert not out.exists()


def test_deeply_nested_result_file(tmp_path: Path, capsys: Any) -> None:
    file = write(tmp_path, "[" * 100_000 + "]" * 100_000, "r.json")
    assert "r.json" in refused(capsys, "verify", str(file))


def test_a_version_1_result_still_loads(saved: dict) -> None:
    old = json.loads(json.dumps(saved))
    old["format"] = "mobile_ik.result/1"
    del old["iterate_index"]
    old["problem"]["map"] = {"name": "hyperbolic", "joints": [0, 1]}
    back = mi.Result.from_dict(old)
    assert back.iterations == saved["iterations"]
    np.testing.assert_array_equal(back.z, saved["lambda"] + saved["x"])
    assert back.problem.map_spec == {"name": "hyperbolic", "joints": [0, 1]}


def test_a_map_object_round_trips_through_its_spec(tmp_path: Path) -> None:
    from mobile_ik_plugins.hyperbolic import HyperbolicMap

    problem, _ = mi.load_problem(EXAMPLES / "paper_fig2.toml")
    as_object = mi.Problem.create(
        platform="car",
        q0=problem.q0,
        urdf=problem.arm,
        x0=problem.x0,
        harmonics=problem.basis.harmonics,
        lambda0=problem.lambda0,
        target=problem.target,
        map=HyperbolicMap(problem.layout, joints=["x2", "x1"]),
    )
    result = mi.solve(as_object, max_iterations=3)
    result.save(tmp_path / "r.json")
    back = mi.Result.load(tmp_path / "r.json")
    assert back.problem.map_spec == {"name": "hyperbolic", "joints": ["x2", "x1"]}
    assert back.problem == as_object
    assert back.to_json() == result.to_json()


@pytest.mark.slow
def test_a_long_solve_keeps_a_bounded_history(fig3: tuple[mi.Problem, mi.SolverSettings]) -> None:
    from mobile_ik.algorithms import KEPT_ITERATES

    # the projected scheme settles at the solution and keeps iterating there (tolerance out of reach)
    settings = mi.SolverSettings(algorithm="discrete", gamma=0.05, projection="orthogonal", tolerance=1e-30)
    result = mi.solve(fig3[0], settings, max_iterations=3 * KEPT_ITERATES)
    assert result.iterations == 3 * KEPT_ITERATES
    assert result.error_history.size == result.iterations + 1
    assert KEPT_ITERATES // 2 <= result.iterates.shape[0] <= KEPT_ITERATES + 1
    numbers = result.iterate_numbers
    assert numbers[0] == 0 and numbers[-1] == result.iterations and np.all(np.diff(numbers) > 0)
    np.testing.assert_array_equal(result.iterates[-1], result.z)
    # the kept rows are the iterates of those iterations: re-running the first ones agrees
    short = mi.solve(fig3[0], settings, max_iterations=int(numbers[3]))
    np.testing.assert_array_equal(short.iterates[numbers[:4]], result.iterates[:4])
    back = mi.Result.from_dict(json.loads(result.to_json()))
    np.testing.assert_array_equal(back.iterate_numbers, numbers)


def test_continuous_work_is_bounded_by_max_iterations(fig3: tuple[mi.Problem, mi.SolverSettings]) -> None:
    result = mi.solve(fig3[0], algorithm="continuous", max_iterations=7, gamma=0.05)
    assert result.iterations <= 7
    assert result.error_history.size == result.iterations + 1


# -- property tests -----------------------------------------------------------------------

_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)
_KEYS = [(t, k) for t, table in paper_tables().items() for k in table] + [
    ("controls", "horizon"),
    ("arm", "mount"),
    ("platform", "length"),
    ("map", "eps"),
    ("solver", "rtol"),
    ("extra", "x"),
]


def _toml_value(value: Any) -> str:
    if isinstance(value, dict):
        items = ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items() if v is not None)
        return "{" + items + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value if v is not None) + "]"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


@pytest.mark.slow
@settings(
    max_examples=120,
    deadline=5000,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(edits=st.lists(st.tuples(st.sampled_from(_KEYS), _VALUES), min_size=1, max_size=3))
def test_any_mutated_problem_file_loads_or_is_refused_in_one_line(tmp_path: Path, edits: list) -> None:
    tables = paper_tables()
    for (table, key), value in edits:
        tables.setdefault(table, {})
        if value is None:
            tables[table].pop(key, None)
        else:
            tables[table][key] = value
    lines = []
    for name, table in tables.items():
        lines.append(f"[{name}]")
        lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in table.items() if v is not None]
    path = tmp_path / "p.toml"
    path.write_text("\n".join(lines) + "\n")
    with integrations() as done:
        _load_and_reload(path)
    assert done == []  # reading a problem integrates nothing


def _load_and_reload(path: Path) -> None:
    try:
        problem, solver = mi.load_problem(path)
    except mi.ProblemError as exc:
        message = str(exc)
        assert "\n" not in message and len(message) < 600, message
        assert str(path) in message
    else:
        assert mi.load_problem(path)[0] == problem
        tables = files.problem_tables(problem)
        assert files.problem_from_tables(tables, base=None, source="again")[0] == problem
        assert solver == mi.load_problem(path)[1]


@settings(
    max_examples=120,
    deadline=10_000,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    field=st.sampled_from(
        [
            "iterations",
            "error",
            "lambda",
            "x",
            "q_final",
            "iterates",
            "error_history",
            "status",
            "message",
            "events",
            "iterate_index",
            "problem.arm.mount",
            "problem.arm.x0",
            "problem.arm.tip",
            "problem.controls.harmonics",
            "problem.controls.horizon",
            "problem.platform.q0",
            "problem.platform.length",
            "problem.task.target",
            "problem.map",
            "solver.gamma",
            "solver.max_iterations",
        ]
    ),
    value=_VALUES,
)
def test_any_mutated_result_loads_or_is_refused_and_verifies_in_bounded_time(
    saved: dict, field: str, value: Any
) -> None:
    """Found by this test once: ``lambda = [1e12, 4e8]`` re-integrated for a minute (now bounded)."""
    data = _edit(saved, field, value)
    with integrations() as done:
        try:
            result = mi.Result.from_dict(data, source="mutated.json")
        except mi.ResultFileError as exc:
            message = str(exc)
            assert "\n" not in message and len(message) < 600, message
            assert message.startswith("mutated.json")
        else:
            assert mi.Result.from_dict(json.loads(result.to_json())).to_json() == result.to_json()
            checked = mi.verify(result)
            assert checked.verified_error is not None
    # bounded: each re-integration at most its step bound (12 evaluations a step)
    assert all(n <= 12 * kinematics.SIMULATE_MAX_STEPS + 2 for n in done), done


_PROBLEMS = st.builds(
    dict,
    platform=st.sampled_from(["car", "unicycle"]),
    harmonics=st.lists(st.integers(0, 2), min_size=2, max_size=2),
    seed=st.integers(0, 2**32 - 1),
    horizon=st.floats(0.5, 3.0),
    joints=st.sampled_from([None, [0, 1], ["x2", "x1"], [2, 0]]),
    map=st.sampled_from(["hyperbolic", "hyperbolic-eps"]),
)


def _problem(spec: dict) -> mi.Problem:
    rng = np.random.default_rng(spec["seed"])
    n = 4 if spec["platform"] == "car" else 3
    s = sum(1 + 2 * h for h in spec["harmonics"])
    options: dict[str, Any] = {} if spec["joints"] is None else {"joints": spec["joints"]}
    if spec["map"] == "hyperbolic-eps":
        options["eps"] = float(rng.uniform(0.05, 1.0))
    return mi.Problem.create(
        platform=spec["platform"],
        q0=rng.uniform(-5, 5, n),
        urdf=RTR,
        x0=rng.uniform(0.3, 2.0, 3) * rng.choice([-1, 1], 3),
        harmonics=spec["harmonics"],
        horizon=spec["horizon"],
        lambda0=rng.uniform(-1, 1, s),
        target=rng.uniform(-3, 3, 3),
        mount=rng.uniform(-0.2, 0.2, 3),
        map=spec["map"],
        map_options=options,
        platform_options={"length": float(rng.uniform(0.5, 2))} if spec["platform"] == "car" else None,
    )


@settings(max_examples=40, deadline=10_000, derandomize=True)
@given(spec=_PROBLEMS)
def test_any_problem_dumps_and_reloads_equal(spec: dict) -> None:
    problem = _problem(spec)
    tables = files.problem_tables(problem)
    back, _ = files.problem_from_tables(tables, base=None, source="dumped")
    assert back == problem
    assert files.problem_tables(back) == tables


@pytest.mark.slow
@settings(max_examples=25, deadline=20_000, derandomize=True)
@given(spec=_PROBLEMS, iterations=st.integers(1, 6), algorithm=st.sampled_from(["discrete", "reduced"]))
def test_any_result_reloads_equal(spec: dict, iterations: int, algorithm: str) -> None:
    result = mi.verify(mi.solve(_problem(spec), max_iterations=iterations, algorithm=algorithm))
    text = result.to_json()
    back = mi.Result.from_dict(json.loads(text))
    assert back.to_json() == text
    assert back.problem == result.problem
    assert back.settings == result.settings
    assert back.status is result.status and back.iterations == result.iterations


def test_a_path_table_in_a_result_is_refused_by_name(tmp_path: Path, capsys: Any, saved: dict) -> None:
    data = json.loads(json.dumps(saved))
    data["problem"]["path"] = {"kind": "circle", "radius": 0.1}
    file = write(tmp_path, json.dumps(data), "r.json")
    assert "key 'problem.path'" in refused(capsys, "verify", str(file))


@pytest.mark.slow
def test_a_result_with_wild_controls_verifies_as_failed_quickly(
    tmp_path: Path, capsys: Any, saved: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the re-integration gives up after its bound of steps (20,000, about 5 s; 2,000 here)
    monkeypatch.setattr(kinematics, "SIMULATE_MAX_STEPS", 2_000)
    file = write(tmp_path, json.dumps(_edit(saved, "lambda", [1e12, 415342389.0])), "r.json")
    code = main(["verify", str(file)])
    captured = capsys.readouterr()
    assert code == 1
    assert "verified error: nan" in captured.out
    assert "verification: FAILED" in captured.out + captured.err
