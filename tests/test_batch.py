"""Batches: serial, local workers and Dask give the same bits; a lost worker; the ``batch`` command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import batch
from mobile_ik.cli import main
from mobile_ik.files import rows as row_files

from .conftest import EXAMPLES, forbid, without_module

FIG2 = EXAMPLES / "paper_fig2.toml"
MARKER = "MOBILE_IK_TEST_KILL_MARKER"
KILLED_INPUT = 4


def targets(count: int, seed: int = 0) -> np.ndarray:
    """Targets near the paper's (0, 0, 1), reachable from its start."""
    rng = np.random.default_rng(seed)
    return np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.05, 0.05, size=(count, 3))


def kill_once(inputs: list[int]) -> None:
    """Chunk hook (runs in a worker): the first chunk holding KILLED_INPUT kills its process."""
    marker = os.environ.get(MARKER, "")
    if KILLED_INPUT in inputs and marker and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(3)


def kill_always(inputs: list[int]) -> None:
    """Chunk hook: every chunk holding KILLED_INPUT kills its process."""
    if KILLED_INPUT in inputs:
        os._exit(3)


def assert_same_bits(results: list[mi.Result], serial: list[mi.Result]) -> None:
    assert len(results) == len(serial)
    for got, want in zip(results, serial):
        assert got.status is want.status and got.iterations == want.iterations
        assert np.array_equal(got.z, want.z)
        assert np.array_equal(got.iterates, want.iterates)
        assert np.array_equal(got.error_history, want.error_history)
        assert got.problem == want.problem


@pytest.fixture(scope="module")
def fig2_auto() -> mi.Problem:
    problem, _ = mi.load_problem(FIG2)
    return problem


@pytest.fixture(scope="module")
def serial12(fig2_auto: mi.Problem) -> list[mi.Result]:
    return mi.solve_many(fig2_auto, targets(12), workers=1)


def test_serial_batch_is_solve_in_input_order(fig2_auto: mi.Problem, serial12: list[mi.Result]) -> None:
    for row, result in zip(targets(12), serial12):
        alone = mi.solve(fig2_auto.replace(target=row))
        assert np.array_equal(result.problem.target, row)
        assert result.iterations == alone.iterations and np.array_equal(result.z, alone.z)


@pytest.mark.slow
def test_two_local_workers_give_the_serial_bits(fig2_auto: mi.Problem, serial12: list[mi.Result]) -> None:
    done: list[tuple[int, int]] = []
    results = mi.solve_many(fig2_auto, targets(12), workers=2, progress=lambda d, t: done.append((d, t)))
    assert_same_bits(results, serial12)
    assert done[-1] == (12, 12) and [d for d, _ in done] == sorted(d for d, _ in done)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_bits(fig2_auto: mi.Problem, serial12: list[mi.Result]) -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, processes=False, dashboard_address=None, host="127.0.0.1", protocol="tcp"
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        # batches one after another on one client: each scatters its bases under a key of its
        # own (equal bases under one key had the release of one cancel the next one's tasks)
        for _ in range(4):
            assert_same_bits(mi.solve_many(fig2_auto, targets(12), scheduler=client), serial12)
        address = cluster.scheduler_address
        assert address.startswith(("tcp://127.0.0.1:", "inproc://"))
        if address.startswith("tcp://"):  # by address too: the batch opens and closes its own client
            assert_same_bits(mi.solve_many(fig2_auto, targets(12)[:3], scheduler=address), serial12[:3])


def test_starts_and_a_list_of_problems(fig2_auto: mi.Problem) -> None:
    starts = np.array([[-9.0, 0.0, 0.0, 0.0], [-8.5, 0.2, 0.1, 0.0], [-9.2, -0.1, -0.1, 0.0]])
    results = mi.solve_many(fig2_auto, [0.0, 0.0, 1.0], starts, workers=1)
    for row, result in zip(starts, results):
        assert np.array_equal(result.problem.q0, row)
        assert np.array_equal(result.z, mi.solve(fig2_auto.replace(q0=row)).z)
    problems = [fig2_auto.replace(q0=row) for row in starts]
    listed = mi.solve_many(problems, workers=2)
    assert_same_bits(listed, results)


PIDS = "MOBILE_IK_TEST_PID_FOLDER"


def record_pid(inputs: list[int]) -> None:
    """Chunk hook: note the worker's process id in the folder named by the environment."""
    Path(os.environ[PIDS], str(os.getpid())).touch()


@pytest.mark.slow
def test_the_workers_stay_up_for_the_next_call_and_shut_down_on_request(
    fig2_auto: mi.Problem, serial12: list[mi.Result], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    batch.shutdown_workers()
    monkeypatch.setenv(PIDS, str(tmp_path))
    monkeypatch.setattr(batch.local, "_chunk_hook", record_pid)
    assert_same_bits(mi.solve_many(fig2_auto, targets(12), workers=2), serial12)
    kept = batch.local._kept
    assert kept is not None
    # another problem (another base) on the same processes: its own bits, not the last batch's
    unicycle, _ = mi.load_problem(EXAMPLES / "unicycle_rtr.toml")
    rows = unicycle.target + np.random.default_rng(4).uniform(-0.05, 0.05, size=(6, 3))
    assert_same_bits(mi.solve_many(unicycle, rows, workers=2), mi.solve_many(unicycle, rows, workers=1))
    assert batch.local._kept is kept
    pids = {int(p.name) for p in tmp_path.iterdir()}
    assert 1 <= len(pids) <= 2  # no process was started for the second call
    batch.shutdown_workers()
    assert batch.local._kept is None
    for pid in pids:  # the processes have exited
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.slow
def test_a_killed_worker_is_reported_and_its_chunk_retried(
    fig2_auto: mi.Problem, serial12: list[mi.Result], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(MARKER, str(tmp_path / "killed"))
    batch.shutdown_workers()  # workers started from now on see the marker's variable
    monkeypatch.setattr(batch.local, "_chunk_hook", kill_once)
    with pytest.warns(batch.WorkerLostWarning, match=rf"died while solving inputs .*{KILLED_INPUT}"):
        results = mi.solve_many(fig2_auto, targets(6), workers=2, continuation=False)
    assert (tmp_path / "killed").exists()  # the worker did die
    assert_same_bits(results, serial12[:6])


@pytest.mark.slow
def test_a_chunk_that_kills_twice_names_its_inputs_and_keeps_the_rest(
    fig2_auto: mi.Problem, serial12: list[mi.Result], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(batch.local, "_chunk_hook", kill_always)
    with pytest.warns(batch.WorkerLostWarning), pytest.raises(batch.WorkerLostError) as caught:
        mi.solve_many(fig2_auto, targets(6), workers=2, continuation=False)
    error = caught.value
    assert KILLED_INPUT in error.inputs and f"inputs {KILLED_INPUT}" in str(error).replace("–", " ")
    kept = [i for i in range(6) if i not in error.inputs]
    assert kept and all(error.results[i] is None for i in error.inputs)
    assert_same_bits([error.results[i] for i in kept], [serial12[i] for i in kept])  # type: ignore[misc]


def test_bad_arguments_name_the_row_and_the_argument(fig2_auto: mi.Problem) -> None:
    with pytest.raises(mi.ProblemError, match=r"key 'targets\[1\]\[2\]', value nan"):
        mi.solve_many(fig2_auto, [[0, 0, 1], [0, 0, np.nan]], workers=1)
    with pytest.raises(mi.ProblemError, match=r"key 'targets', value \[2, 2\]: must have shape \(k, 3\)"):
        mi.solve_many(fig2_auto, [[0, 0], [0, 1]], workers=1)
    with pytest.raises(mi.ProblemError, match="2 starts for 3 targets"):
        mi.solve_many(fig2_auto, targets(3), np.zeros((2, 4)), workers=1)
    for workers in (0, -1, 1.5, True):
        with pytest.raises(mi.ProblemError, match="key 'workers'"):
            mi.solve_many(fig2_auto, targets(2), workers=workers)  # type: ignore[arg-type]


@pytest.mark.slow
def test_the_local_path_does_not_import_dask() -> None:
    code = (
        "import sys, mobile_ik as mi\n"
        f"p, s = mi.load_problem({str(FIG2)!r})\n"
        "mi.solve_many(p, [[0, 0, 1], [0.01, 0, 1]], workers=1)\n"
        "assert 'dask' not in sys.modules and 'distributed' not in sys.modules, 'dask imported'\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


# -- the command line ---------------------------------------------------------------------


def write_csv(path: Path, rows: list[list[object]], header: str = "x,y,z") -> Path:
    lines = [header] if header else []
    path.write_text("\n".join([*lines, *(",".join(str(v) for v in row) for row in rows)]) + "\n")
    return path


def lean(text: str) -> list[dict[str, Any]]:
    """The records of a lean batch file's text, its header checked."""
    lines = [json.loads(line) for line in text.splitlines()]
    assert lines[0]["format"] == "mobile_ik.batch/1" and lines[0]["inputs"] == len(lines) - 1
    return lines[1:]


def test_cli_batch_full_writes_solve_json_objects_in_input_order(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = targets(3).tolist()
    csv = write_csv(tmp_path / "t.csv", rows)
    out = tmp_path / "results.jsonl"
    code = main(["batch", str(FIG2), "--targets", str(csv), "--out", str(out), "--workers", "1", "--full"])
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = out.read_text().splitlines()
    assert len(lines) == 3
    problem, settings = mi.load_problem(FIG2)
    expected = []
    for row, line in zip(rows, lines):
        data = json.loads(line)
        assert data["problem"]["task"]["target"] == row  # input order
        solo = json.loads(mi.verify(mi.solve(problem.replace(target=row), settings)).to_json())
        assert set(data) == set(solo)
        checked = ("verified_error", "verified_position_error", "verified_orientation_error")
        assert {k: v for k, v in data.items() if k != "seconds" and k not in checked} == {
            k: v for k, v in solo.items() if k != "seconds" and k not in checked
        }
        for key in checked:  # the batch's verify_many agrees with verify to 1e-12
            assert (data[key] is None) == (solo[key] is None)
            assert data[key] is None or abs(data[key] - solo[key]) <= 1e-12
        expected.append(data["status"])
    assert code == (0 if expected == ["converged"] * 3 else 1)
    converged = expected.count("converged")
    assert f"batch: {converged} of 3 inputs converged" in captured.err
    assert "median solve time" in captured.err and "\r" not in captured.err  # no bar off a terminal


@pytest.mark.slow
def test_cli_batch_exit_status_and_stdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = write_csv(tmp_path / "good.csv", [[0.0, 0.0, 1.0], [0.01, 0.0, 1.0]], header="")
    assert main(["batch", str(FIG2), "--targets", str(good), "--workers", "1", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert [r["status"] for r in lean(captured.out)] == ["converged"] * 2
    assert "failures by status" not in captured.err
    far = tmp_path / "far.npy"
    # 5 m away in one period of constant controls: the discrete scheme's controls run away
    np.save(far, np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 1.0]]))
    assert main(["batch", str(FIG2), "--targets", str(far), "--workers", "1"]) == 1
    captured = capsys.readouterr()
    assert [r["status"] for r in lean(captured.out)] == ["converged", "diverged"]
    assert "failures by status: diverged 1" in captured.err


def test_cli_batch_verifies_every_record_unless_told_not_to(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = write_csv(tmp_path / "good.csv", [[0.0, 0.0, 1.0], [0.01, 0.0, 1.0]], header="")
    assert main(["batch", str(FIG2), "--targets", str(good), "--workers", "1", "--quiet"]) == 0
    captured = capsys.readouterr()
    checked = lean(captured.out)
    assert all(r["verified_error"] is not None and r["verified_error"] <= 1e-9 for r in checked)
    assert "every result re-checked by an independent integration" in captured.err
    args = ["batch", str(FIG2), "--targets", str(good), "--workers", "1", "--quiet", "--no-verify"]
    assert main(args) == 0
    captured = capsys.readouterr()
    unchecked = lean(captured.out)
    assert [r["verified_error"] for r in unchecked] == [None, None]
    assert [r["lambda"] for r in unchecked] == [r["lambda"] for r in checked]  # the same solves
    assert "results not re-checked (--no-verify)" in captured.err


def test_cli_batch_starts_broadcast_a_single_target(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    one = write_csv(tmp_path / "one.csv", [[0.0, 0.0, 1.0]])
    starts = write_csv(tmp_path / "s.csv", [[-9.0, 0, 0, 0], [-9.0, 0.01, 0, 0]], header="x,y,theta,phi")
    main(["batch", str(FIG2), "--targets", str(one), "--starts", str(starts), "--workers", "1"])
    assert [r["q0"] for r in lean(capsys.readouterr().out)] == [
        [-9.0, 0.0, 0.0, 0.0],
        [-9.0, 0.01, 0.0, 0.0],
    ]


def bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], *args: str) -> str:
    out = tmp_path / "results.jsonl"
    code = main(["batch", str(FIG2), "--workers", "1", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mobile-ik: error: "), err
    return lines[0]


def test_cli_batch_bad_targets_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t = tmp_path / "t.csv"
    write_csv(t, [[0, 0, 1], [0, 1]])
    assert f"{t}, key 'row 2', value '0,1': has 2 columns; needs 3 (x, y, z)" in bad_input(
        tmp_path, capsys, "--targets", str(t)
    )
    write_csv(t, [[0, 0, 1], [0, "inf", 1]])
    assert f"{t}, key 'row 2, column y', value inf: must be a finite number" in bad_input(
        tmp_path, capsys, "--targets", str(t)
    )
    write_csv(t, [[0, 0, 1], [0, "abc", 1]])
    assert f"{t}, key 'row 2, column y', value 'abc': must be a number" in bad_input(
        tmp_path, capsys, "--targets", str(t)
    )
    t.write_text("")
    assert f"{t}: has no rows" in bad_input(tmp_path, capsys, "--targets", str(t))
    t.write_bytes(b"0,0,1\n\xff\xfe,1,2\n")
    assert f"{t}: cannot read it as CSV: not UTF-8 text" in bad_input(tmp_path, capsys, "--targets", str(t))
    npy = tmp_path / "t.npy"
    np.save(npy, np.zeros((4, 2)))
    assert f"{npy}: has shape 4×2; needs k rows of 3 columns" in bad_input(
        tmp_path, capsys, "--targets", str(npy)
    )
    npy.write_bytes(b"not an array")
    assert f"{npy}: not a .npy array" in bad_input(tmp_path, capsys, "--targets", str(npy))
    missing = tmp_path / "missing.csv"
    assert f"{missing}: file not found" in bad_input(tmp_path, capsys, "--targets", str(missing))


def test_cli_batch_bad_starts_and_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t = write_csv(tmp_path / "t.csv", targets(3).tolist())
    s = write_csv(tmp_path / "s.csv", [[-9, 0, 0], [-9, 0, 0]], header="")
    assert f"{s}, key 'row 1', value '-9,0,0': has 3 columns; needs 4 (x, y, theta, phi)" in bad_input(
        tmp_path, capsys, "--targets", str(t), "--starts", str(s)
    )
    write_csv(s, [[-9, 0, 0, 0], [-9, 0, 0, 0]], header="")
    assert f"{s}: 2 start rows for 3 target rows in {t}" in bad_input(
        tmp_path, capsys, "--targets", str(t), "--starts", str(s)
    )
    for workers in ("0", "-2"):
        assert f"--workers: must be a whole number ≥ 1, got {workers}" in bad_input(
            tmp_path, capsys, "--targets", str(t), "--workers", workers
        )


@pytest.mark.slow
def test_cli_batch_parquet_is_the_json_lines_as_a_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    rows = [*targets(2).tolist(), [5.0, 0.0, 1.0]]  # the discrete scheme fails on the last
    t = write_csv(tmp_path / "t.csv", rows)
    jsonl, parquet = tmp_path / "r.jsonl", tmp_path / "r.parquet"
    for out in (jsonl, parquet):
        args = ["batch", str(FIG2), "--targets", str(t), "--out", str(out), "--workers", "1", "--full"]
        assert main(args) == 1
    capsys.readouterr()
    records = [row_files.flat_record(json.loads(line)) for line in jsonl.read_text().splitlines()]
    table = pq.read_table(parquet)
    assert table.num_rows == 3
    assert table.column_names == list(records[0])  # every key, in the order of the JSON record
    assert {"status", "iterations", "error", "final_drift", "repeatable", "solver.algorithm"} <= set(
        table.column_names
    )
    assert "problem.task.target" in table.column_names and "problem.platform.q0" in table.column_names
    assert table.column("clearance").to_pylist() == [None, None, None]  # no obstacles
    assert not any(name.startswith("clearance.") for name in table.column_names)
    schema = table.schema
    assert schema.field("status").type == pa.string() and schema.field("iterations").type == pa.int64()
    assert schema.field("repeatable").type == pa.bool_() and schema.field("error").type == pa.float64()
    assert schema.field("lambda").type == pa.list_(pa.float64())
    assert schema.field("iterates").type == pa.list_(pa.list_(pa.float64()))
    assert schema.field("events").type == pa.list_(pa.string())
    for got, want in zip(table.to_pylist(), records):
        assert {k: v for k, v in got.items() if k != "seconds"} == {
            k: v for k, v in want.items() if k != "seconds"
        }
    assert table.column("status").to_pylist()[-1] != "converged"
    assert table.column("problem.task.target").to_pylist() == rows
    lean_table = tmp_path / "lean.parquet"  # lean: the header in the metadata, a row per input
    assert main(["batch", str(FIG2), "--targets", str(t), "--out", str(lean_table), "--workers", "1"]) == 1
    capsys.readouterr()
    table = pq.read_table(lean_table)
    header = json.loads(table.schema.metadata[b"mobile_ik.batch"])
    assert header["format"] == "mobile_ik.batch/1" and header["inputs"] == 3
    assert table.column("target").to_pylist() == rows and table.column("input").to_pylist() == [0, 1, 2]
    assert "problem.task.target" not in table.column_names and "iterates" not in table.column_names


def test_parquet_is_written_whole_or_not_at_all(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "r.parquet"
    row_files.write_parquet([{"a": 1, "b": {"c": [1.0, None]}}, {"a": "one"}], out)
    table = pq.read_table(out)
    assert table.to_pylist() == [{"a": "1", "b.c": [1.0, None]}, {"a": '"one"', "b.c": None}]  # mixed: JSON

    def fail(*_args: object, **_kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pq, "write_table", fail)
    with pytest.raises(OSError):
        row_files.write_parquet([{"a": 2}], out)
    assert [p.name for p in tmp_path.iterdir()] == ["r.parquet"]  # the old file, no temporary one
    assert pq.read_table(out).num_rows == 2


def test_cli_batch_parquet_without_pyarrow_names_the_extra(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    without_module(monkeypatch, "pyarrow")
    forbid(monkeypatch, "mobile_ik.solve_many", "solved before saying the extra is missing")
    t = write_csv(tmp_path / "t.csv", targets(2).tolist())
    out = tmp_path / "r.parquet"
    assert main(["batch", str(FIG2), "--targets", str(t), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'this command needs the "parquet" extra' in err
    assert 'pip install "mobile-ik[parquet]"' in err
    assert not out.exists()


@pytest.mark.slow
def test_cli_batch_unreachable_scheduler_fails_fast(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The command gives up after the connection timeout (5 s; 1 s here) in one line."""
    pytest.importorskip("distributed")
    assert batch.cluster.CONNECT_TIMEOUT == 5.0
    monkeypatch.setattr(batch.cluster, "CONNECT_TIMEOUT", 1.0)
    t = write_csv(tmp_path / "t.csv", targets(2).tolist())
    began = time.monotonic()
    line = bad_input(tmp_path, capsys, "--targets", str(t), "--scheduler", "tcp://127.0.0.1:9")
    assert time.monotonic() - began < 6
    assert "Dask scheduler 'tcp://127.0.0.1:9': cannot connect within 1 s" in line


@pytest.fixture
def peers() -> Iterator[dict[str, int]]:
    """Ports on 127.0.0.1 that accept TCP but are no Dask scheduler: an HTTP server, a socket
    that never says a word, one that trickles a byte every 0.2 s; closed at the end."""
    import http.server
    import socket
    import threading

    stop = threading.Event()
    listeners: list[socket.socket] = []

    def peer(talk: bool) -> int:
        server = socket.create_server(("127.0.0.1", 0))
        server.settimeout(0.1)
        listeners.append(server)

        def serve() -> None:
            while not stop.is_set():
                try:
                    conn, _ = server.accept()
                except (TimeoutError, OSError):
                    continue
                listeners.append(conn)
                while talk and not stop.wait(0.2):
                    try:
                        conn.sendall(b"\x07")
                    except OSError:
                        break

        threading.Thread(target=serve, daemon=True).start()
        return int(server.getsockname()[1])

    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args: object) -> None:  # the test's server prints nothing
            pass

    web = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=web.serve_forever, daemon=True).start()
    try:
        yield {"http": int(web.server_port), "silent": peer(False), "trickling": peer(True)}
    finally:
        stop.set()
        web.shutdown()
        web.server_close()
        for sock in listeners:
            sock.close()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("address", "said"),
    [
        ("tcp://127.0.0.1:{http}", "no Dask scheduler answered within 1 s"),
        ("tcp://127.0.0.1:{silent}", "no Dask scheduler answered within 1 s"),
        ("127.0.0.1:{silent}", "no Dask scheduler answered within 1 s"),  # no scheme: TCP, as Dask's
        ("tcp://127.0.0.1:{trickling}", "no Dask scheduler answered within 1 s"),
    ],
)
def test_cli_batch_a_peer_that_is_no_scheduler_ends_in_bounded_time(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    peers: dict[str, int],
    address: str,
    said: str,
) -> None:
    """Before: the HTTP server, the silent socket and the address without a scheme hung for
    good; the trickling peer ended as an internal error (``error: unpack_from requires…``)."""
    pytest.importorskip("distributed")
    monkeypatch.setattr(batch.cluster, "CONNECT_TIMEOUT", 1.0)
    t = write_csv(tmp_path / "t.csv", targets(2).tolist())
    address = address.format(**peers)
    shown = address if "://" in address else f"tcp://{address}"
    line = bad_input(tmp_path, capsys, "--targets", str(t), "--scheduler", address)
    assert line == f"mobile-ik: error: Dask scheduler '{shown}': {said} (is it another kind of server?)"


@pytest.mark.parametrize(
    ("address", "said"),
    [
        ("ucx://127.0.0.1:8786", "only tcp://HOST:PORT addresses are spoken here, not 'ucx://'"),
        ("tls://127.0.0.1:8786", "only tcp://HOST:PORT addresses are spoken here, not 'tls://'"),
        ("ws://127.0.0.1:8786", "only tcp://HOST:PORT addresses are spoken here, not 'ws://'"),
        ("http://127.0.0.1:8786", "only tcp://HOST:PORT addresses are spoken here, not 'http://'"),
        ("tcp://127.0.0.1:abc", "the port 'abc' is not a number"),
        ("tcp://127.0.0.1:99999", "the port 99999 is not in 1..65535"),
        ("tcp://127.0.0.1", "needs the form tcp://HOST:PORT"),
        ("tcp://:8786", "needs the form tcp://HOST:PORT"),
    ],
)
def test_cli_batch_a_scheduler_address_of_another_kind_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], address: str, said: str
) -> None:
    """Before: ``ucx://`` and ``tls://`` were internal errors (TypeError), ``tcp://…:abc`` said
    "cannot connect within 5 s"."""
    pytest.importorskip("distributed")
    t = write_csv(tmp_path / "t.csv", targets(2).tolist())
    line = bad_input(tmp_path, capsys, "--targets", str(t), "--scheduler", address)
    assert line.startswith(f"mobile-ik: error: Dask scheduler '{address}': {said}"), line


@pytest.mark.slow
def test_a_scheduler_with_no_workers_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(batch.cluster, "CONNECT_TIMEOUT", 1.0)
    t = write_csv(tmp_path / "t.csv", targets(2).tolist())
    with distributed.LocalCluster(
        n_workers=0, processes=False, protocol="tcp://", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        line = bad_input(tmp_path, capsys, "--targets", str(t), "--scheduler", address)
    assert line == (
        f"mobile-ik: error: Dask scheduler '{address}' has no workers (none joined within 1 s): "
        f"start some with `dask worker {address}`"
    )


@pytest.mark.parametrize("name", ["paper_fig2.toml", "ur5_car_pose.toml", "panda_unicycle.toml"])
def test_problems_and_results_pickle_and_solve_the_same_bits(name: str) -> None:
    """For a user's own processes or cluster: a solved problem pickles (no per-thread Pinocchio
    data, no generated modules) and the copy solves bit for bit as the original."""
    import pickle

    problem, settings = mi.load_problem(EXAMPLES / name)
    result = mi.solve(problem, settings)  # the platform has loaded its kernels, the arm its Data
    copy = pickle.loads(pickle.dumps(problem))
    assert copy == problem and copy.arm.lock == problem.arm.lock
    again = mi.solve(copy, settings)
    assert again.iterations == result.iterations and np.array_equal(again.iterates, result.iterates)
    back = pickle.loads(pickle.dumps(result))
    assert back.problem == problem and np.array_equal(back.z, result.z) and back.limits == result.limits


# -- a real Dask cluster: ``dask scheduler`` and ``dask worker`` processes ------------------------


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture(scope="module")
def dask_cluster() -> Iterator[str]:
    """The address of a scheduler and one worker (one thread) started as the ``dask`` command
    starts them on a cluster, on 127.0.0.1; both stopped at the end, whatever happened.  The
    worker runs without a nanny: it stops at once (a nanny's worker takes 8 s to stop)."""
    distributed = pytest.importorskip("distributed")
    dask = Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip("no dask command next to this Python")
    address = f"tcp://127.0.0.1:{_free_port()}"
    processes: list[subprocess.Popen[bytes]] = []
    try:
        common = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        processes.append(
            subprocess.Popen(
                [
                    str(dask),
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    address.rsplit(":", 1)[1],
                    "--no-dashboard",
                    "--no-show",
                ],
                **common,
            )
        )
        processes.append(
            subprocess.Popen(
                [
                    str(dask),
                    "worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                    "--no-nanny",
                ],
                **common,
            )
        )
        deadline = time.monotonic() + 90
        while True:  # until the scheduler answers and the worker has joined it
            try:
                with distributed.Client(address, timeout=5, set_as_default=False) as client:
                    client.wait_for_workers(1, timeout=60)
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline or any(p.poll() is not None for p in processes):
                    pytest.fail("the dask scheduler or worker did not start")
                time.sleep(0.5)
        yield address
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in reversed(processes):
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


@pytest.mark.slow
def test_cli_batch_on_a_real_dask_cluster_by_address(
    dask_cluster: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], fig2_auto: mi.Problem
) -> None:
    """Before: exit 3, ``ValueError: No clients found`` (as_completed looked for a default client)."""
    rows = targets(5)
    t = write_csv(tmp_path / "t.csv", rows.tolist())
    out = tmp_path / "r.jsonl"
    code = main(["batch", str(FIG2), "--targets", str(t), "--scheduler", dask_cluster, "--out", str(out)])
    err = capsys.readouterr().err
    assert code in (0, 1), err
    assert "internal error" not in err and "batch: " in err
    records = lean(out.read_text())
    serial = mi.solve_many(mi.load_problem(FIG2)[0], rows, settings=mi.load_problem(FIG2)[1], workers=1)
    assert [r["iterations"] for r in records] == [r.iterations for r in serial]
    assert [r["lambda"] for r in records] == [r.lam.tolist() for r in serial]
    # the API by address, twice (each call opens and closes its own client)
    for _ in range(2):
        assert_same_bits(
            mi.solve_many(fig2_auto, rows[:3], scheduler=dask_cluster), serial_of(fig2_auto, rows[:3])
        )


def serial_of(problem: mi.Problem, rows: np.ndarray) -> list[mi.Result]:
    return mi.solve_many(problem, rows, workers=1)


@pytest.mark.parametrize(
    ("cores", "load", "inputs", "workers"),
    [
        (2, 0.1, 4000, 2),  # idle: a worker a core
        (2, 1.0, 4000, 1),  # one core busy: the pool would share it
        (2, 13.0, 4000, 1),  # this machine while the measurement ran: serial
        (8, 2.6, 4000, 5),
        (8, 0.0, 100, 1),  # a small batch: the workers' start would not pay
        (1, 0.0, 4000, 1),
    ],
)
def test_the_default_worker_count_is_the_idle_cores(
    monkeypatch: pytest.MonkeyPatch, cores: int, load: float, inputs: int, workers: int
) -> None:
    """Before: ``os.cpu_count()`` whatever the machine's load; 2 workers on this loaded 2-core
    machine were slower than 1 (107–112 against 135–142 solves/s in the audit)."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda _pid: set(range(cores)), raising=False)
    monkeypatch.setattr(os, "getloadavg", lambda: (load, load, load))
    assert batch.default_workers(inputs) == workers


@pytest.mark.parametrize(("inputs", "workers"), [(1000, 1), (4000, 1), (6143, 1), (6144, 2), (9000, 2)])
def test_a_continued_batch_is_parallel_only_where_the_workers_pay(
    monkeypatch: pytest.MonkeyPatch, inputs: int, workers: int
) -> None:
    """A continued input costs about a millisecond: a worker's start pays beyond about 5,500."""
    monkeypatch.setattr(os, "sched_getaffinity", lambda _pid: {0, 1}, raising=False)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert batch.default_workers(inputs, continued=True) == workers
    assert batch.default_workers(inputs) == 2


def test_a_small_batch_by_default_starts_no_worker(
    monkeypatch: pytest.MonkeyPatch, fig2_auto: mi.Problem
) -> None:
    forbid(monkeypatch, "mobile_ik.batch.api._run_local", "a pool was started")
    results = mi.solve_many(fig2_auto, targets(3))
    assert [r.status for r in results] == [mi.solve(fig2_auto.replace(target=t)).status for t in targets(3)]
