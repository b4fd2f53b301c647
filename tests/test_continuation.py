"""Continuation on the shared level (:mod:`mobile_ik.batch._continuation`): continued answers lie
on the level and verify, the same bits for any worker count and on Dask, a failed neighbour never
skips a target, and the repeatable count is at least that of solving one by one."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.algorithms import _continue, _descent
from mobile_ik.batch import _continuation
from mobile_ik.batch.record import BatchRecord
from mobile_ik.cli import main
from mobile_ik.files import batch_records

from .conftest import EXAMPLES, without_module

FIG2 = EXAMPLES / "paper_fig2.toml"
#: Targets near Fig. 2's start, where its level holds a solution for every one (a target 9 m
#: away, Fig. 2's own, has none the search finds).
CENTRE = np.array([-8.7, 0.2, 1.2])


def near(count: int, seed: int = 1, radius: float = 1.0) -> np.ndarray:
    return CENTRE + np.random.default_rng(seed).uniform(-radius, radius, size=(count, 3))


@pytest.fixture(scope="module")
def fig2() -> mi.Problem:
    problem, _ = mi.load_problem(FIG2)
    return problem.replace(target=CENTRE)


@pytest.fixture(scope="module")
def continued(fig2: mi.Problem) -> list[mi.Result]:
    return mi.solve_many(fig2, near(40), workers=1, check=True)


def level_drift(problem: mi.Problem, result: mi.Result) -> float:
    """``‖H(z) − H(z0)‖∞`` evaluated here, by the map itself."""
    hmap = problem.map
    assert hmap is not None
    return float(np.abs(hmap.value(result.z) - hmap.value(problem.z0)).max())


def test_continued_answers_lie_on_the_level_and_verify(fig2: mi.Problem, continued: list[mi.Result]) -> None:
    targets = near(40)
    by_continuation = [
        i for i, r in enumerate(continued) if r.search is not None and r.search.origin is not None
    ]
    assert len(by_continuation) >= 25  # most targets: a neighbour's solution is a near start
    tolerance = mi.SolverSettings().tolerance
    for i in by_continuation:
        r = continued[i]
        origin = r.search.origin  # type: ignore[union-attr]
        assert r.converged and r.repeatable
        assert level_drift(fig2, r) <= 1e-9
        assert r.verified_error is not None and r.verified_error <= 10 * tolerance
        assert np.array_equal(r.problem.target, targets[i]) and r.problem.z0.tolist() == fig2.z0.tolist()
        assert r.settings == mi.SolverSettings()  # the batch's settings, not the continuation's Newton
        assert f"continued from input {origin}'s solution" in r.message
        # the neighbour: solved before it in its block, on the level
        neighbour = continued[origin]  # type: ignore[index]
        assert neighbour.converged and neighbour.repeatable
        assert origin // _continuation.BLOCK == i // _continuation.BLOCK  # type: ignore[operator]
    for i, r in enumerate(continued):
        if i not in by_continuation:  # solved from z0: the one-by-one solve, bit for bit
            alone = mi.solve(fig2.replace(target=targets[i]))
            assert r.iterations == alone.iterations and np.array_equal(r.z, alone.z)


def test_the_repeatable_count_is_at_least_one_by_ones(fig2: mi.Problem, continued: list[mi.Result]) -> None:
    alone = mi.solve_many(fig2, near(40), workers=1, continuation=False)
    for r, solo in zip(alone, near(40)):  # continuation=False is the one-by-one solve
        assert np.array_equal(r.z, mi.solve(fig2.replace(target=solo)).z)
    counted = sum(r.converged and r.repeatable for r in continued)
    assert counted >= sum(r.converged and r.repeatable for r in alone)
    assert counted == 40


def test_a_target_whose_neighbour_failed_is_solved_on_its_own(fig2: mi.Problem) -> None:
    """Fig. 2's own target (0, 0, 1) has no solution on its level the search finds: the first
    input's answer is off the level, so the next one, beside it, has no neighbour to continue
    from; a target far from the rest gets its own solve where its continuation fails."""
    targets = np.array([[0.0, 0.0, 1.0], [0.01, 0.0, 1.0], *near(3, radius=0.2), [-8.7, 0.2, 4.5]])
    results = mi.solve_many(fig2, targets, workers=1)
    assert not results[0].repeatable and not results[1].repeatable
    for i in (0, 1):
        alone = mi.solve(fig2.replace(target=targets[i]))
        assert results[i].search is not None and results[i].search.origin is None  # type: ignore[union-attr]
        assert results[i].iterations == alone.iterations and np.array_equal(results[i].z, alone.z)
    origins = [r.search.origin for r in results[2:5]]  # type: ignore[union-attr]
    assert origins.count(None) == 1  # the first of them taken had nobody to continue from
    first = results[2 + origins.index(None)]
    alone = mi.solve(fig2.replace(target=targets[2 + origins.index(None)]))
    assert first.iterations == alone.iterations and np.array_equal(first.z, alone.z)
    last = results[5]  # 3.3 m above the others: beyond the arm, continued or not
    alone = mi.solve(fig2.replace(target=targets[5]))
    assert last.status is alone.status
    if last.search is None or last.search.origin is None:
        assert last.iterations == alone.iterations and np.array_equal(last.z, alone.z)


@pytest.mark.slow
def test_the_same_bits_for_one_and_two_workers_and_on_dask(fig2: mi.Problem) -> None:
    """Two blocks (128 + 12 inputs): two chunks on two workers."""
    targets = near(140, seed=2)
    serial = mi.solve_many(fig2, targets, workers=1)
    assert sum(r.search is not None and r.search.origin is not None for r in serial) > 100
    assert any(r.search.origin >= 128 for r in serial[128:] if r.search and r.search.origin is not None)
    pooled = mi.solve_many(fig2, targets, workers=2)
    streamed: list[int] = []
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, processes=False, dashboard_address=None, host="127.0.0.1", protocol="tcp"
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = mi.solve_many(fig2, targets, scheduler=client, each=lambda i, _r: streamed.append(i))
    assert streamed == list(range(140))  # handed out in input order
    for got in (pooled, on_dask):
        for a, b in zip(got, serial):
            assert a == dataclasses.replace(b, seconds=a.seconds)  # every field but the time


def test_continuation_settings_are_checked(fig2: mi.Problem) -> None:
    with pytest.raises(mi.ProblemError, match="key 'continuation', value 'yes': must be true or false"):
        mi.solve_many(fig2, near(2), workers=1, continuation="yes")  # type: ignore[arg-type]
    with pytest.raises(mi.ProblemError, match=r"key 'continuation'.*does not search the start's level"):
        mi.solve_many(
            fig2, near(2), settings=mi.SolverSettings(algorithm="pseudoinverse"), workers=1, continuation=True
        )
    with pytest.raises(mi.ProblemError, match=r"key 'continuation'.*a list of problems"):
        mi.solve_many([fig2, fig2], workers=1, continuation=True)
    starts = np.array([[-9.0, 0.0, 0.0, 0.0], [-9.0, 0.1, 0.0, 0.0]])
    with pytest.raises(mi.ProblemError, match=r"key 'continuation'.*do not share their start"):
        mi.solve_many(fig2, near(2), starts, workers=1, continuation=True)
    pseudo = mi.solve_many(fig2, near(2), settings=mi.SolverSettings(algorithm="pseudoinverse"), workers=1)
    assert all(r.search is None for r in pseudo)  # not applied where it does not apply


def test_spanning_order_takes_the_nearest_next() -> None:
    points = np.array([[0.0, 0, 0], [3.0, 0, 0], [1.0, 0, 0], [2.5, 0, 0], [1.0, 0.1, 0]])
    assert _continuation.spanning_order(points) == [0, 2, 4, 3, 1]


# -- lean records ---------------------------------------------------------------------------


def test_lean_records_round_trip_and_full_files_load(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = near(6, seed=3)
    t = tmp_path / "t.csv"
    t.write_text("x,y,z\n" + "\n".join(",".join(repr(v) for v in row) for row in rows.tolist()) + "\n")
    lean, full = tmp_path / "lean.jsonl", tmp_path / "full.jsonl"
    problem = FIG2.read_text().replace('algorithm = "discrete"\ngamma = 0.4', 'algorithm = "auto"')
    (tmp_path / "p.toml").write_text(problem.replace("../urdf", str(EXAMPLES.parent / "urdf")))
    for out, extra in ((lean, []), (full, ["--full"])):
        args = ["batch", str(tmp_path / "p.toml"), "--targets", str(t), "--out", str(out), "--workers", "1"]
        assert main([*args, "--quiet", *extra]) == 0
    err = capsys.readouterr().err
    assert "repeatable: 6; found by continuation from a neighbour on the start's level: " in err
    lines = lean.read_text().splitlines()
    header = json.loads(lines[0])
    assert header["format"] == "mobile_ik.batch/1" and header["inputs"] == 6
    assert header["problem"]["task"]["target"] == rows[0].tolist()
    records = [json.loads(line) for line in lines[1:]]
    assert set(records[0]) == set(batch_records.RECORD_KEYS)
    assert "iterates" not in records[0] and "problem" not in records[0]
    longest = max(len(line) for line in lines[1:])  # the problem and iterates are in the header only
    # (a continued whole result keeps two iterates, its start and its root)
    assert 3 * longest < min(len(line) for line in full.read_text().splitlines())
    # a file written before lean records and continuation: whole results, no search origin
    older = [json.loads(line) for line in full.read_text().splitlines()]
    for record in older:
        if record["search"] is not None:
            del record["search"]["origin"]
    full.write_text("".join(json.dumps(record) + "\n" for record in older))
    loaded, old = batch_records.load_batch(lean), batch_records.load_batch(full)
    assert len(loaded) == len(old) == 6
    for i, (a, b) in enumerate(zip(loaded, old)):
        assert a.input == b.input == i
        assert np.array_equal(a.problem.target, rows[i]) and np.array_equal(a.z, b.z)
        want = batch_records.record_to_dict(b)
        if a.search is not None and a.search.origin is not None:  # the old file lost it
            want["search"]["origin"], want["found_by"] = a.search.origin, a.found_by
        assert batch_records.record_to_dict(a) == {**want, "seconds": a.seconds}
        assert a.verified_error is not None and a.verified_error <= 1e-9
        again = batch_records.record_from_dict(batch_records.record_to_dict(a), a.problem, a.settings)
        assert again == a  # the exact inverse
    found = [r for r in loaded if r.search is not None and r.search.origin is not None]
    assert found and all(r.found_by == f"continuation from input {r.search.origin}" for r in found)  # type: ignore[union-attr]
    alone = tmp_path / "alone.jsonl"
    args = ["batch", str(tmp_path / "p.toml"), "--targets", str(t), "--out", str(alone), "--workers", "1"]
    assert main([*args, "--quiet", "--no-verify", "--no-continuation"]) == 0
    capsys.readouterr()
    solo = batch_records.load_batch(alone)
    assert [r.found_by for r in solo] == ["solve from z0"] * 6
    problem_, settings = mi.load_problem(tmp_path / "p.toml")
    for r, row in zip(solo, rows):  # each the one-by-one solve
        assert np.array_equal(r.z, mi.solve(problem_.replace(target=row), settings).z)


def test_a_bad_lean_file_is_one_line(tmp_path: Path, fig2: mi.Problem) -> None:
    results = mi.solve_many(fig2, near(2), workers=1, continuation=False)
    path = tmp_path / "b.jsonl"
    header = batch_records.batch_header(results[0].problem, results[0].settings, 2)
    record = batch_records.record_to_dict(BatchRecord.of(results[1], 1))
    path.write_text(json.dumps(header) + "\n" + json.dumps({**record, "lambda": [1.0]}) + "\n")
    with pytest.raises(mi.ResultFileError, match=r"b.jsonl, line 2: key 'lambda'"):
        batch_records.load_batch(path)
    path.write_text(json.dumps(header) + "\n" + json.dumps(record) + "\n")
    with pytest.raises(mi.ResultFileError, match="the header says 2 inputs; the file holds 1 records"):
        batch_records.load_batch(path)
    path.write_text(json.dumps(header) + "\n{not json\n")
    with pytest.raises(mi.ResultFileError, match="line 2 is not JSON"):
        batch_records.load_batch(path)


def same_but_time(a: BatchRecord, b: BatchRecord) -> bool:
    """Equal field by field (NaN equal to NaN, :class:`BatchRecord`'s own equality) but the solve time."""
    return dataclasses.replace(a, seconds=0.0) == dataclasses.replace(b, seconds=0.0)


@pytest.fixture(scope="module")
def parquet_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One batch of Fig. 2 (two targets near its start, one it fails on; its discrete scheme
    fails the second too) as lean and full JSON Lines and Parquet, each written by the CLI."""
    pytest.importorskip("pyarrow")
    folder = tmp_path_factory.mktemp("parquet")
    rows = [*near(2, seed=5).tolist(), [5.0, 0.0, 1.0]]
    t = folder / "t.csv"
    t.write_text("".join(",".join(repr(v) for v in row) + "\n" for row in rows))
    for name, extra in (("lean", []), ("full", ["--full"])):
        for suffix in (".jsonl", ".parquet"):
            out = folder / f"{name}{suffix}"
            args = ["batch", str(FIG2), "--targets", str(t), "--out", str(out), "--workers", "1", "--quiet"]
            assert main([*args, *extra]) == 1  # the last target fails
    return folder


def test_a_parquet_batch_loads_as_its_json_lines(parquet_batch: Path) -> None:
    lean = batch_records.load_batch(parquet_batch / "lean.jsonl")
    assert lean[0].converged and not lean[2].converged  # a failed record's fields read back too
    for name in ("lean.parquet", "full.parquet", "full.jsonl"):
        loaded = batch_records.load_batch(parquet_batch / name)
        assert len(loaded) == 3
        for a, b in zip(loaded, lean):
            assert same_but_time(a, b), (name, a.input)
            assert np.array_equal(a.problem.target, b.problem.target) and a.settings == b.settings
    assert not same_but_time(lean[0], lean[1])  # the comparison can fail


def test_a_bad_parquet_batch_is_one_line(parquet_batch: Path, tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(parquet_batch / "lean.parquet")
    path = tmp_path / "b.parquet"

    def fails(bad: pa.Table | bytes) -> str:
        if isinstance(bad, bytes):
            path.write_bytes(bad)
        else:
            pq.write_table(bad, path)
        with pytest.raises(mi.ResultFileError) as caught:
            batch_records.load_batch(path)
        message = str(caught.value)
        assert "\n" not in message and message.startswith(str(path))
        return message

    no_header = fails(table.replace_schema_metadata({}))
    assert "key 'mobile_ik.batch': missing from the table's metadata" in no_header
    assert "is not a Parquet table" in fails(b"input,target\n0,1\n")
    assert "row 1: key 'lambda'" in fails(table.drop_columns(["lambda"]))
    iterations = pa.array([-1, *table.column("iterations").to_pylist()[1:]])
    index = table.schema.get_field_index("iterations")
    assert "row 1: key 'iterations', value -1" in fails(table.set_column(index, "iterations", iterations))
    header = json.loads(table.schema.metadata[batch_records.HEADER_KEY])
    short = table.replace_schema_metadata({batch_records.HEADER_KEY: json.dumps({**header, "inputs": 4})})
    assert "the header says 4 inputs; the table holds 3 rows" in fails(short)


def test_a_parquet_batch_without_pyarrow_names_the_extra(
    parquet_batch: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    without_module(monkeypatch, "pyarrow")
    with pytest.raises(ModuleNotFoundError, match=r'needs the "parquet" extra') as caught:
        batch_records.load_batch(parquet_batch / "lean.parquet")
    assert caught.value.name == "pyarrow"  # the CLI names the extra from it
    assert len(batch_records.load_batch(parquet_batch / "lean.jsonl")) == 3  # JSON Lines need no pyarrow


# -- the compiled step ----------------------------------------------------------------------


def _block(problem: mi.Problem, targets: np.ndarray, compiled: bool) -> list[mi.Result]:
    problems = [problem.replace(target=t) for t in targets]
    return _continuation.solve_block(problems, range(len(problems)), mi.SolverSettings(), compiled=compiled)


def test_the_compiled_step_finds_the_newton_continuations_roots(fig2: mi.Problem) -> None:
    """The compiled step (the level search's descent on the level) against the continuation by
    ``newton`` on ``F`` from Python it replaces: where both continued a target from the same
    neighbour, the same root to 1e-9; every compiled answer on the level and verified."""
    targets = near(40, seed=4)
    compiled, newton = _block(fig2, targets, True), _block(fig2, targets, False)
    both = [
        i
        for i, (a, b) in enumerate(zip(compiled, newton))
        if a.search is not None and b.search is not None and a.search.origin is not None
        and a.search.origin == b.search.origin
    ]  # fmt: skip
    assert len(both) >= 30
    for i in both:
        a, b = compiled[i], newton[i]
        assert "one compiled descent" in a.message and "newton" in b.message
        assert np.abs(a.z - b.z).max() <= 1e-9
    tolerance = mi.SolverSettings().tolerance
    checked = mi.verify_many(compiled)
    for r, v in zip(compiled, checked):
        assert r.converged and r.repeatable and level_drift(fig2, r) <= 1e-9
        assert v.verified_error is not None and v.verified_error <= 10 * tolerance
        assert abs(v.verified_error - r.error) <= 1e-12 and v.status is r.status


def test_a_continued_answer_is_the_solves_evaluation_at_its_accuracy(fig2: mi.Problem) -> None:
    """What a continued record reports is what the solve's kinematics (Pinocchio's placement, the
    solve's integration tolerances) evaluate at its answer and at its start, the neighbour's."""
    targets = near(12, seed=5)
    results = _block(fig2, targets, True)
    settings = mi.SolverSettings()
    continued = [r for r in results if r.search is not None and r.search.origin is not None]
    assert len(continued) >= 8
    for r in continued:
        kin = r.problem.kinematics(rtol=settings.rtol, atol=settings.atol)
        at, start = kin.evaluate(r.z), kin.evaluate(r.iterates[0])
        neighbour = results[r.search.origin]  # type: ignore[union-attr,index]
        assert np.array_equal(r.iterates[0], neighbour.z) and r.iterations == 1
        assert r.error < settings.tolerance
        assert abs(r.error - float(np.linalg.norm(at.e))) <= 1e-13
        assert abs(r.error_history[0] - float(np.linalg.norm(start.e))) <= 1e-12
        assert np.abs(r.q_final - at.q_final).max() <= 1e-13
        assert abs(r.position_error - float(np.linalg.norm(at.y - r.problem.target))) <= 1e-13
        assert r.drift_history.tolist() == [level_drift(fig2, neighbour), level_drift(fig2, r)]
        assert r.limits == () and r.limits_mode == "enforce"


def test_the_compiled_step_keeps_out_of_enforced_state_bounds_margins(fig2: mi.Problem) -> None:
    """With a bound on the platform's x that some targets' motions cross, the compiled step
    accepts exactly the answers whose penalty integral the solve's penalised kinematics finds
    zero (the rule of auto, §1.13)."""
    bounded = mi.Problem.create(
        platform="car",
        platform_options={"bounds": {"x": [-9.6, -8.75]}},
        urdf=fig2.arm.path,
        tip=fig2.arm.tip,
        harmonics=fig2.basis.harmonics,
        horizon=fig2.basis.horizon,
        q0=fig2.q0,
        x0=fig2.x0,
        lambda0=fig2.lambda0,
        target=CENTRE,
        map=fig2.map,
    )
    settings = mi.SolverSettings()
    targets = near(30, seed=6, radius=0.6)
    results = _block(bounded, targets, True)
    margins = bounded.kinematics(rtol=settings.rtol, atol=settings.atol, avoid=True, bounded=True)
    continuation = _continue.Continuation.of(bounded, settings, np.asarray(bounded.map.value(bounded.z0)))  # type: ignore[union-attr]
    assert continuation is not None
    penalised = clear = 0
    for i, r in enumerate(results):
        if r.search is not None and r.search.origin is not None:
            assert margins.evaluate(r.z).penalty == 0.0
        for j, neighbour in enumerate(results[:i]):  # every earlier answer on the level as a start
            if not (neighbour.converged and neighbour.repeatable):
                continue
            descent = continuation.descent._replace(target=r.problem.target.copy())
            found = _continue.step(
                descent, neighbour.z, neighbour.q_final, continuation._limits, continuation._final
            )
            if found.status != _descent.ROOT:
                continue
            assert (found.penalty > 0.0) == (margins.evaluate(found.z).penalty > 0.0)
            penalised += found.penalty > 0.0
            clear += found.penalty == 0.0
            if found.penalty > 0.0:
                assert continuation.step(r.problem, neighbour, j) is None
    assert penalised >= 5 and clear >= 100


def test_a_problem_the_compiled_descent_does_not_serve_is_continued_by_newton(
    fig2: mi.Problem, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where the compiled descent does not serve the problem (:func:`descent_of` gives None: a map
    without a polynomial weight, an arm that is not a chain), the continuation is Newton's from
    Python, the same records as asked for by ``compiled=False``."""
    targets = near(12, seed=7)
    newton = _block(fig2, targets, False)
    monkeypatch.setattr(_continue, "descent_of", lambda *args: None)
    fallen = _block(fig2, targets, True)
    continued = [r for r in fallen if r.search is not None and r.search.origin is not None]
    assert len(continued) >= 6 and all(": newton converged" in r.message for r in continued)
    for a, b in zip(fallen, newton):
        assert a == dataclasses.replace(b, seconds=a.seconds)
