"""The command line: same numbers as Python, JSON keys, result files, and clear errors."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.cli import main

from .conftest import EXAMPLES, paper_tables, toml_text, without_module

JSON_KEYS = {"status", "iterations", "error", "lambda", "x", "q_final", "verified_error", "seconds"}


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``mobile-ik ARGS`` run in this process (``main(argv)``), its stdout and stderr captured
    (neither a terminal); the tests of the process itself use :func:`run_process`."""
    out, err = io.StringIO(), io.StringIO()
    with (
        contextlib.chdir(cwd or Path.cwd()),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        code = main(list(args))
    return subprocess.CompletedProcess(["mobile-ik", *args], code, out.getvalue(), err.getvalue())


def run_process(*args: str) -> subprocess.CompletedProcess[str]:
    """``python -m mobile_ik ARGS`` in a process of its own."""
    return subprocess.run(
        [sys.executable, "-m", "mobile_ik", *args],
        capture_output=True,
        text=True,
        env=dict(os.environ),
        timeout=300,
    )


def test_cli_json_matches_python(fig2_result: mi.Result) -> None:
    proc = run_cli("solve", str(EXAMPLES / "paper_fig2.toml"), "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert JSON_KEYS <= set(data)
    assert data["status"] == "converged"
    assert data["iterations"] == fig2_result.iterations
    assert data["error"] == fig2_result.error
    np.testing.assert_array_equal(data["lambda"], fig2_result.lam)
    np.testing.assert_array_equal(data["x"], fig2_result.x)
    np.testing.assert_array_equal(data["q_final"], fig2_result.q_final)
    assert data["verified_error"] == pytest.approx(fig2_result.verified_error, rel=1e-6)
    assert 0 < data["seconds"] < 60


def test_summary_out_and_verify(tmp_path: Path, fig3_result: mi.Result) -> None:
    out = tmp_path / "fig3.json"
    assert main(["solve", str(EXAMPLES / "paper_fig3.toml"), "--out", str(out), "--quiet"]) == 0
    saved = mi.Result.load(out)
    assert saved.iterations == fig3_result.iterations
    np.testing.assert_array_equal(saved.z, fig3_result.z)
    proc = run_cli("verify", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["verified_error"] < 1e-9
    proc = run_cli("solve", str(EXAMPLES / "paper_fig2.toml"))
    assert "status:         converged" in proc.stdout
    assert "verified error" in proc.stdout


def test_result_file_round_trips(tmp_path: Path, fig2_result: mi.Result) -> None:
    path = tmp_path / "r.json"
    fig2_result.save(path)
    back = mi.Result.load(path)
    assert back.status is fig2_result.status
    np.testing.assert_array_equal(back.iterates, fig2_result.iterates)
    np.testing.assert_array_equal(back.error_history, fig2_result.error_history)
    assert back.to_dict()["problem"] == json.loads(json.dumps(fig2_result.to_dict()["problem"]))
    # the result re-checks without its URDF file: it carries the URDF text
    data = json.loads(path.read_text())
    data["problem"]["arm"]["urdf"] = str(tmp_path / "moved.urdf")
    path.write_text(json.dumps(data))
    moved = mi.Result.load(path)
    assert mi.verify(moved).verified_error == pytest.approx(fig2_result.verified_error, rel=1e-6)


def test_result_file_is_written_whole_or_not_at_all(
    tmp_path: Path, fig2_result: mi.Result, monkeypatch
) -> None:
    path = tmp_path / "r.json"
    path.write_text("previous")

    def broken(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(OSError):
        fig2_result.save(path)
    assert path.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def _bad(tmp_path: Path, text: str) -> tuple[int, str, str]:
    path = tmp_path / "problem.toml"
    path.write_text(text)
    proc = run_process("solve", str(path))
    return proc.returncode, proc.stdout, proc.stderr


def _bad_inprocess(tmp_path: Path, text: str, capsys) -> tuple[int, str]:
    path = tmp_path / "problem.toml"
    path.write_text(text)
    code = main(["solve", str(path), "--quiet"])
    return code, capsys.readouterr().err


CASES = [
    # (changes to the Fig. 2 tables, words the one-line message must contain)
    ({"solver": {"gama": 0.4}}, ["solver.gama", "0.4", "unknown key"]),
    ({"task": None}, ["missing table [task]"]),
    ({"arm": {"x0": None}}, None),  # placeholder replaced below
    ({"platform": {"name": "tank"}}, ["platform.name", "'tank'", "car", "unicycle"]),
    ({"map": {"name": "elliptic"}}, ["map.name", "'elliptic'", "hyperbolic", "hyperbolic-eps"]),
    ({"arm": {"urdf": "/nonexistent/arm.urdf"}}, ["arm.urdf", "/nonexistent/arm.urdf", "not found"]),
    ({"arm": {"tip": "gripper"}}, ["arm.tip", "'gripper'", "frames:", "tool"]),
    ({"platform": {"q0": [-9.0, 0.0, 0.0]}}, ["platform.q0", "needs 4 entries"]),
    ({"arm": {"x0": [1.0, 0.5]}}, ["arm.x0", "needs 3 entries"]),
    ({"controls": {"lambda0": [1.0, 1.0, 1.0]}}, ["controls.lambda0", "needs 2 entries", "harmonics [0, 0]"]),
    ({"controls": {"harmonics": [0, 0, 0]}}, ["controls.harmonics", "2 controls"]),
    ({"arm": {"x0": [0.0, 0.5, 1.0]}}, ["arm.x0", "x1", "w(x) = 0"]),
    ({"arm": {"x0": [1.0, math.nan, 1.0]}}, ["arm.x0", "finite"]),
    ({"task": {"target": [0.0, math.inf, 1.0]}}, ["task.target", "finite"]),
    ({"solver": {"gamma": -1.0}}, ["solver.gamma", "-1.0", "> 0"]),
    (
        {"solver": {"algorithm": "gradient-descent"}},
        ["solver.algorithm", "'gradient-descent'", "newton", "discrete", "reduced"],
    ),
    ({"platform": {"width": 2.0}}, ["platform.width", "parameters: length"]),
    ({"map": {"joints": [0, 7]}}, ["map.joints", "7", "0..2"]),
    ({"map": {"joints": ["x1", "wrist"]}}, ["map.joints", "'wrist'", "x1, x2, x3"]),
]


@pytest.mark.parametrize(("changes", "words"), [c for c in CASES if c[1] is not None])
def test_bad_input_exits_2_with_one_clear_line(tmp_path: Path, capsys, changes, words) -> None:
    tables = paper_tables(**{k: v for k, v in changes.items() if v is not None})
    for table, value in changes.items():
        if value is None:
            tables.pop(table)
    code, err = _bad_inprocess(tmp_path, toml_text(**tables), capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "problem.toml" in lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_missing_key_and_invalid_files(tmp_path: Path, capsys) -> None:
    tables = paper_tables()
    del tables["arm"]["x0"]
    code, err = _bad_inprocess(tmp_path, toml_text(**tables), capsys)
    assert code == 2 and "arm.x0" in err and "missing key" in err
    code, err = _bad_inprocess(tmp_path, "[platform\nname = 1", capsys)
    assert code == 2 and "not valid TOML" in err
    bad_urdf = tmp_path / "bad.urdf"
    bad_urdf.write_text("<robot name='r'><link name='a'>")
    code, err = _bad_inprocess(tmp_path, toml_text(**paper_tables(arm={"urdf": str(bad_urdf)})), capsys)
    assert code == 2 and "arm.urdf" in err and "bad.urdf" in err
    assert main(["solve", str(tmp_path / "absent.toml")]) == 2
    assert "absent.toml" in capsys.readouterr().err


def _chain(tmp_path: Path, joints: int) -> Path:
    urdf = tmp_path / f"r{joints}.urdf"
    body = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0.3 0 0"/><axis xyz="0 {i % 2} {1 - i % 2}"/>'
        f'<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        for i in range(joints)
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(joints + 1))
    urdf.write_text(f'<?xml version="1.0"?><robot name="r{joints}">{links}{body}</robot>')
    return urdf


@pytest.mark.parametrize(
    ("joints", "map_table", "words"),
    [
        (2, {}, ["map.name", "p = 2", "r = 3", "[arm] urdf"]),
        (4, {"hold": ["j0"]}, ["map.hold", "'j0' is coupled", "[map] joints"]),
        (4, {"hold": ["j2", "j3"]}, ["map.hold", "p − r = 1", "uncoupled: j2, j3"]),
        (4, {"hold": ["j3", "j3"]}, ["map.hold", "twice"]),
        (4, {"hold": ["wrist"]}, ["map.hold", "'wrist'"]),
    ],
)
def test_a_map_that_cannot_serve_the_arm_says_what_to_set(
    tmp_path: Path, capsys, joints, map_table, words
) -> None:
    tables = paper_tables(
        arm={"urdf": str(_chain(tmp_path, joints)), "tip": f"l{joints}", "x0": [1.0] * joints},
        map={"name": "hyperbolic", **map_table},
    )
    code, err = _bad_inprocess(tmp_path, toml_text(**tables), capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    for word in words:
        assert word in err, (word, err)


def test_an_arm_with_more_joints_holds_the_last_uncoupled_ones(tmp_path: Path) -> None:
    tables = paper_tables(arm={"urdf": str(_chain(tmp_path, 4)), "tip": "l4", "x0": [1.0, 1.0, 1.0, 0.5]})
    path = tmp_path / "four.toml"
    path.write_text(toml_text(**tables))
    problem, _ = mi.load_problem(path)
    assert problem.map.held == (3,) and problem.map.free_joints == (0, 1, 2)
    assert problem.map.value(problem.z0)[-1] == 0.5


@pytest.mark.slow
def test_no_traceback_from_the_real_process(tmp_path: Path) -> None:
    code, out, err = _bad(tmp_path, toml_text(**paper_tables(platform={"name": "tank"})))
    assert code == 2
    assert "Traceback" not in err and out == ""
    proc = run_process("verify", str(EXAMPLES / "paper_fig2.toml"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "not a JSON result" in proc.stderr


def test_not_converged_exits_1_and_still_reports(tmp_path: Path) -> None:
    path = tmp_path / "short.toml"
    path.write_text(toml_text(**paper_tables(solver={"max_iterations": 3})))
    proc = run_cli("solve", str(path), "--json")
    assert proc.returncode == 1
    data = json.loads(proc.stdout)
    assert data["status"] == "max_iterations" and data["iterations"] == 3


def test_relative_urdf_path_resolves_against_the_problem_file(tmp_path: Path) -> None:
    text = (EXAMPLES / "paper_fig2.toml").read_text()
    proc = run_cli("solve", str(EXAMPLES / "paper_fig2.toml"), "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert 'urdf = "../urdf/rtr.urdf"' in text


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_only_on_a_terminal_and_only_after_a_second() -> None:
    from mobile_ik.cli import ProgressLine

    assert ProgressLine.for_stream(io.StringIO()) is None
    now = [0.0]
    stream = _Terminal()
    line = ProgressLine(stream, clock=lambda: now[0])
    line(1, 0.5)
    assert stream.getvalue() == ""  # a short solve shows nothing
    now[0] = 1.5
    line(40, 2.5e-3)
    assert "iteration     40  error 2.500e-03" in stream.getvalue()
    now[0] = 1.52
    line(41, 2.0e-3)
    assert "41" not in stream.getvalue()  # throttled
    line.close()
    assert stream.getvalue().endswith("\r")


def test_json_on_stdout_is_never_mixed_with_progress(tmp_path: Path) -> None:
    proc = run_cli("solve", str(EXAMPLES / "paper_fig3.toml"), "--json")
    assert proc.returncode == 0
    json.loads(proc.stdout)
    assert "iteration" not in proc.stderr  # stderr is a pipe here


@pytest.mark.slow
def test_plot_command_writes_the_figure_and_refuses_bad_input(tmp_path: Path, fig2_result: mi.Result) -> None:
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    png = tmp_path / "fig2.png"
    proc = run_cli("plot", str(result_file), "-o", str(png))
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for args, words in [
        (("plot", str(EXAMPLES / "paper_fig2.toml"), "-o", str(tmp_path / "x.png")), "not a JSON result"),
        (("plot", str(result_file), "-o", str(tmp_path / "x.bmp")), "unknown figure format"),
    ]:
        proc = run_cli(*args)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr and words in proc.stderr
    data = json.loads(result_file.read_text())
    data["problem"]["platform"]["name"] = "hovercraft"
    alien = tmp_path / "alien.json"
    alien.write_text(json.dumps(data))
    proc = run_cli("plot", str(alien), "-o", str(tmp_path / "alien.png"))
    assert proc.returncode == 2 and "hovercraft" in proc.stderr and "car" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "alien.png").exists()


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"map": {"foo": 1}}, ["map.foo", "no option 'foo'", "joints"]),
        ({"platform": {"length": 0.0}}, ["platform.length", "0.0", "> 0"]),
        ({"controls": {"lambda0": [1e300, 1e300]}}, ["controls.lambda0[0]", "must be within ±1e+09"]),
        ({"controls": {"lambda0": [1e9, 1e9]}}, ["controls.lambda0", "cannot be integrated"]),
    ],
)
def test_bad_options_and_unintegrable_starts(tmp_path: Path, capsys, changes, words) -> None:
    code, err = _bad_inprocess(tmp_path, toml_text(**paper_tables(**changes)), capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "problem.toml" in lines[0], err
    for word in words:
        assert word in lines[0], (word, lines[0])


# -- exit codes, internal errors, extras, pipes, output paths, verification (issues 9, 10) --


def test_version(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"mobile-ik {mi.__version__}\n"


def _boom(*_args, **_kwargs):
    raise RuntimeError("boom\nsecond \x1b[2J line")


def test_an_internal_error_is_one_line_and_exits_3(monkeypatch, capsys) -> None:
    monkeypatch.setattr(mi.Result, "load", _boom)
    assert main(["verify", "whatever.json"]) == 3
    captured = capsys.readouterr()
    assert captured.err == (
        "mobile-ik: internal error: RuntimeError: boom second \\x1b[2J line (please report it at the "
        "project's issue tracker with the command you ran; rerun with --debug for the traceback)\n"
    )
    for argv in (["--debug", "verify", "whatever.json"], ["verify", "whatever.json", "--debug"]):
        assert main(argv) == 3
        err = capsys.readouterr().err
        assert err.startswith("Traceback (most recent call last):") and "RuntimeError: boom" in err


def test_plot_without_matplotlib_names_the_extra(tmp_path: Path, fig2_result: mi.Result, monkeypatch, capsys):
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    without_module(monkeypatch, "matplotlib")
    assert main(["plot", str(result_file), "-o", str(tmp_path / "fig2.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "matplotlib" in err and 'pip install "mobile-ik[viz]"' in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig2.json"]


@pytest.mark.parametrize("where", ["missing folder", "a folder"])
def test_plot_to_an_unwritable_path_is_one_line(
    tmp_path: Path, fig2_result: mi.Result, capsys, where
) -> None:
    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    (tmp_path / "figs.png").mkdir()
    out = tmp_path / "nowhere" / "fig.png" if where == "missing folder" else tmp_path / "figs.png"
    assert main(["plot", str(result_file), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err and "cannot write the figure" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig2.json", "figs.png"]
    assert list((tmp_path / "figs.png").iterdir()) == []


def test_solve_refuses_an_unwritable_out_before_solving(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(mi, "solve", _boom)
    out = tmp_path / "missing" / "r.json"
    assert main(["solve", str(EXAMPLES / "paper_fig2.toml"), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err and "does not exist" in err, err


@pytest.mark.slow
@pytest.mark.parametrize("command", ["solve", "verify"])
def test_stdout_closed_early_ends_quietly(tmp_path: Path, fig3_result: mi.Result, command: str) -> None:
    if command == "solve":
        args = ["solve", str(EXAMPLES / "paper_fig3.toml")]
    else:
        result_file = tmp_path / "fig3.json"
        fig3_result.save(result_file)
        args = ["verify", str(result_file)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobile_ik", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `| head` does: the reader has gone before anything was written
    err = proc.stderr.read()
    assert proc.wait(timeout=300) == 0  # the status the command would have had
    assert err == "", err


def _tampered(tmp_path: Path, result: mi.Result, change: float) -> Path:
    data = json.loads(result.to_json())
    data["lambda"][0] += change
    path = tmp_path / "tampered.json"
    path.write_text(json.dumps(data))
    return path


def test_verify_says_failed_for_a_tampered_result(tmp_path: Path, fig2_result: mi.Result, capsys) -> None:
    assert main(["verify", str(_tampered(tmp_path, fig2_result, 0.0))]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("verification: OK (reported error ")
    assert main(["verify", str(_tampered(tmp_path, fig2_result, 1e-3))]) == 1
    line = capsys.readouterr().out.splitlines()[-1]
    assert line.startswith("verification: FAILED (reported error ") and ", re-integrated " in line, line
    tampered = _tampered(tmp_path, fig2_result, 1e-3)
    assert main(["verify", str(tampered), "--json"]) == 1
    captured = capsys.readouterr()
    record = json.loads(captured.out)
    assert captured.err.startswith("verification: FAILED")
    # the record is the tampered result re-checked: its reported numbers kept, its error the check's
    assert record["lambda"][0] == fig2_result.lam[0] + 1e-3 and record["error"] == fig2_result.error
    assert record["verified_error"] == mi.verify(mi.Result.load(tampered)).verified_error
    assert 5e-4 < record["verified_error"] < 2e-3  # a change of 1e-3 in v's constant term, T = 1 s


def test_the_verification_rule(fig2_result: mi.Result) -> None:
    from dataclasses import replace

    from mobile_ik.cli import verification_agrees

    settings = fig2_result.settings
    tol = float(settings["tolerance"] if isinstance(settings, dict) else settings.tolerance)
    assert verification_agrees(replace(fig2_result, verified_error=10 * tol))
    assert not verification_agrees(replace(fig2_result, verified_error=10.5 * tol))
    assert not verification_agrees(replace(fig2_result, verified_error=float("nan")))
    assert not verification_agrees(replace(fig2_result, verified_error=None))
    stopped = replace(fig2_result, status=mi.Status.MAX_ITERATIONS, error=0.25)
    assert verification_agrees(replace(stopped, verified_error=0.25 + 0.9e-6 * 0.25))
    assert not verification_agrees(replace(stopped, verified_error=0.25 + 1.1e-6 * 0.25))
    small = replace(stopped, error=1e-6)
    assert verification_agrees(replace(small, verified_error=1e-6 + 0.9e-9))
    assert not verification_agrees(replace(small, verified_error=1e-6 + 1.1e-9))


def test_the_summary_escapes_control_characters(tmp_path: Path, fig2_result: mi.Result, capsys) -> None:
    from dataclasses import replace

    evil = replace(fig2_result, message="done \x1b[2J\x07\u202e", events=("jump \x1b]0;pwned\x07",))
    path = tmp_path / "evil.json"
    evil.save(path)
    assert main(["verify", str(path)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out and "\u202e" not in out
    assert "done \\x1b[2J\\x07\\u202e" in out and "jump \\x1b]0;pwned\\x07" in out


def test_follow_progress_counts_samples_on_a_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``follow`` shows "sample k of K" on a terminal (after a second), never on a pipe."""
    from mobile_ik import cli

    now = [0.0]
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    made = []

    def for_stream(stream: object) -> cli.ProgressLine:
        line = cli.ProgressLine(terminal, clock=lambda: now[0])
        made.append(line)
        now[0] = 5.0  # every sample comes "late": shown, throttled by the interval only
        return line

    monkeypatch.setattr(cli.ProgressLine, "for_stream", staticmethod(for_stream))
    text = (EXAMPLES / "circle_follow.toml").read_text().replace("samples = 50", "samples = 4")
    file = tmp_path / "circle.toml"
    file.write_text(
        text.replace('urdf = "../urdf/rtr.urdf"', f'urdf = "{EXAMPLES.parent / "urdf" / "rtr.urdf"}"')
    )
    assert main(["follow", str(file), "--json"]) == 0
    assert made and "sample     1 of 13" in terminal.getvalue()
    assert terminal.getvalue().endswith("\r")  # erased at the end
    monkeypatch.undo()  # the real ProgressLine.for_stream and sys.stderr
    proc = run_cli("follow", str(file), "--json")
    assert proc.returncode == 0 and "sample" not in proc.stderr  # stderr is a pipe here
    assert json.loads(proc.stdout)["laps"] == 3


# -- signals (issue 16, item 4) ---------------------------------------------------------------


def _long_problem(tmp_path: Path) -> Path:
    """A problem that iterates for seconds (an unreachable target, small steps: with γ = 0.01 its
    controls ran away and the solve ended ``diverged`` after about 3,000 iterations, before the
    test's signals once the start-up got shorter)."""
    tables = paper_tables(
        task={"target": [3.0, 3.0, 1.0]},
        solver={"max_iterations": 100_000, "tolerance": 1e-14, "gamma": 0.001},
    )
    path = tmp_path / "long.toml"
    path.write_text(toml_text(**tables))
    return path


def _signalled(args: list[str], delay: float, signum: int, group: bool) -> subprocess.Popen[str]:
    """``mobile-ik ARGS`` in a session of its own, sent ``signum`` after ``delay`` seconds: to its
    whole process group, as a terminal's Ctrl-C is, or to the command alone (``kill``)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobile_ik", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        # SIGINT as a terminal gives it (a test run in the background inherits it ignored)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    timer = threading.Timer(delay, (os.killpg if group else os.kill), (proc.pid, signum))
    timer.start()
    proc.timer = timer  # type: ignore[attr-defined]
    return proc


@pytest.mark.slow
def test_ctrl_c_and_sigterm_end_with_one_line_and_128_plus_the_signal(tmp_path: Path) -> None:
    """Before: 12 of 30 Ctrl-Cs during a solve were exit 3 (a SystemError from numba), a Ctrl-C
    during a batch printed dozens of lines of worker tracebacks, SIGTERM warned of leaked
    semaphores.  Now each is one line and 130 (SIGINT) or 143 (SIGTERM), workers included."""
    problem = _long_problem(tmp_path)
    rows = tmp_path / "t.csv"
    rows.write_text("\n".join(f"{3 + 0.01 * i},3,1" for i in range(8)) + "\n")
    batch = ["batch", str(problem), "--targets", str(rows), "--workers", "2", "--quiet"]
    runs = [
        *((["solve", str(problem), "--quiet"], delay, signal.SIGINT, True) for delay in (2.5, 3.2, 3.9)),
        (batch, 2.0, signal.SIGINT, True),  # while the workers start (their imports)
        (batch, 4.5, signal.SIGINT, True),
        (batch, 5.0, signal.SIGTERM, False),
    ]
    started = [(_signalled(*run), run) for run in runs]  # side by side: about 10 s in all
    try:
        for proc, (args, delay, signum, _) in started:
            out, err = proc.communicate(timeout=120)
            word = "interrupted" if signum == signal.SIGINT else "terminated"
            assert (proc.returncode, err) == (128 + signum, f"mobile-ik: {word}\n"), (args[0], delay, err)
            assert out == ""
    finally:  # whatever failed, no process of the test is left running
        for proc, _ in started:
            proc.timer.cancel()  # type: ignore[attr-defined]
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def _ctrl_c_until_it_ends(proc: subprocess.Popen[str], every: float) -> tuple[str, str]:
    """Ctrl-C sent to ``proc``'s process group every ``every`` s from the line it prints on
    stderr until it ends, as a user pressing Ctrl-C again and again: its stdout and stderr."""
    line = proc.stderr.readline()  # type: ignore[union-attr]
    while proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        time.sleep(every)
    out, err = proc.communicate(timeout=60)
    return out, line + err


@pytest.mark.slow
@pytest.mark.parametrize("every", [0.002, 0.01, 0.05])
def test_ctrl_c_again_and_again_is_still_one_line_and_130(tmp_path: Path, every: float) -> None:
    """Before: a second Ctrl-C 10–200 ms after the first, arriving as the command returned,
    printed a KeyboardInterrupt traceback and the process died by SIGINT (5 of 12 tries).  Now
    the stop signals are ignored once the command has returned, however many come."""
    proc = _signalled(["solve", str(_long_problem(tmp_path)), "--quiet"], 2.5, signal.SIGINT, True)
    try:
        out, err = _ctrl_c_until_it_ends(proc, every)
    finally:
        proc.timer.cancel()  # type: ignore[attr-defined]
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert (proc.returncode, err, out) == (130, "mobile-ik: interrupted\n", "")
