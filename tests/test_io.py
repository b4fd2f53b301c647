"""Hostile files: special files read or written, sizes, numbers and messages (issue 16).

Every refused input ends with one line naming the file (and the key and value), exit 2, no
traceback and nothing written; nothing but a regular file is ever read or replaced.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import subprocess
import sys
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import _io, files
from mobile_ik.cli import main
from mobile_ik.files import rows

from .conftest import EXAMPLES, paper_tables, toml_text
from .test_files import refused, write

FIG2 = EXAMPLES / "paper_fig2.toml"


@pytest.fixture
def problem_file(tmp_path: Path) -> Path:
    return write(tmp_path, toml_text(**paper_tables()))


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    return json.loads(mi.verify(mi.solve(*mi.load_problem(FIG2))).to_json())


# -- writes never replace what is not a regular file -----------------------------------------


def _specials(tmp_path: Path) -> dict[str, Path]:
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    target = tmp_path / "kept.json"
    target.write_text("kept")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to(tmp_path / "nowhere.json")
    return {"FIFO": fifo, "symbolic link": link, "dangling link": dangling}


def _unchanged(tmp_path: Path) -> None:
    assert stat.S_ISFIFO(os.lstat(tmp_path / "fifo.json").st_mode)
    assert (tmp_path / "link.json").is_symlink() and (tmp_path / "dangling.json").is_symlink()
    assert (tmp_path / "kept.json").read_text() == "kept"
    assert not (tmp_path / "nowhere.json").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_the_writer_refuses_fifos_links_and_sockets(tmp_path: Path) -> None:
    paths = _specials(tmp_path)
    sock_path = tmp_path / "s.sock"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(sock_path))
        paths["socket"] = sock_path
        for kind, path in paths.items():
            with pytest.raises(OSError, match="not a regular file; not replaced") as info:
                with _io.atomic_writer(path) as fh:
                    fh.write(b"data")
            assert info.value.filename == str(path), kind
        assert stat.S_ISSOCK(os.lstat(sock_path).st_mode)
    _unchanged(tmp_path)


@pytest.mark.parametrize("command", ["solve", "batch"])
@pytest.mark.parametrize("kind", ["FIFO", "symbolic link", "dangling link"])
def test_out_onto_a_special_file_is_refused_before_solving(
    tmp_path: Path, capsys: Any, monkeypatch: pytest.MonkeyPatch, command: str, kind: str
) -> None:
    out = _specials(tmp_path)[kind]
    monkeypatch.setattr(mi, "solve", _never)
    monkeypatch.setattr(mi, "solve_many", _never)
    targets = tmp_path / "t.csv"
    targets.write_text("0,0,1\n")
    extra = ["--targets", str(targets), "--workers", "1"] if command == "batch" else []
    line = refused(capsys, command, str(FIG2), "--out", str(out), *extra)
    assert str(out) in line and "not a regular file; not replaced" in line
    _unchanged(tmp_path)


def _never(*_args: object, **_kwargs: object) -> None:
    raise AssertionError("solved before the output was checked")


def test_result_save_onto_a_link_leaves_the_link(tmp_path: Path, saved: dict) -> None:
    result = mi.Result.from_dict(saved)
    paths = _specials(tmp_path)
    with pytest.raises(OSError, match="symbolic link"):
        result.save(paths["symbolic link"])
    _unchanged(tmp_path)


# -- inputs: regular files only, within a size bound -----------------------------------------


def _unblocked_later(*fifos: Path) -> threading.Timer:
    """After 20 s, open each FIFO for writing without blocking: a reader stuck on one (the bug
    this guards against) is then released and its test fails instead of hanging."""

    def release() -> None:
        for fifo in fifos:
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:  # no reader waits on it: nothing to release
                pass

    timer = threading.Timer(20.0, release)
    timer.daemon = True
    timer.start()
    return timer


def test_a_fifo_as_an_input_is_refused_not_waited_on(tmp_path: Path, capsys: Any) -> None:
    fifo = tmp_path / "in.fifo"
    os.mkfifo(fifo)
    csv_fifo = tmp_path / "t.csv"
    os.mkfifo(csv_fifo)
    timer = _unblocked_later(fifo, csv_fifo)
    try:
        for args in (
            ["solve", str(fifo)],
            ["verify", str(fifo)],
            ["follow", str(fifo)],
            ["batch", str(FIG2), "--targets", str(csv_fifo), "--workers", "1"],
        ):
            line = refused(capsys, *args)  # before: blocked until the timeout
            assert "FIFO" in line and "not a regular file" in line, line
    finally:
        timer.cancel()


def test_a_folder_and_a_device_as_inputs(tmp_path: Path, capsys: Any) -> None:
    assert "is a folder, not a regular file" in refused(capsys, "solve", str(tmp_path))
    assert "a character device" in refused(capsys, "verify", "/dev/zero")  # before: read 64 MiB of zeros


def _sparse(path: Path, size: int) -> Path:
    with path.open("wb") as fh:
        fh.truncate(size)
    return path


@pytest.mark.parametrize(
    ("name", "limit", "args"),
    [
        ("p.toml", files.FILE_CAPS["problem_bytes"], ["solve"]),
        ("r.json", files.FILE_CAPS["result_bytes"], ["verify"]),
        ("r.json", files.FILE_CAPS["result_bytes"], ["view", "--html", "page.html"]),
        ("t.csv", (128 << 20), ["batch", str(FIG2), "--targets"]),
        ("t.npy", (128 << 20), ["batch", str(FIG2), "--targets"]),
    ],
)
def test_a_file_over_its_size_limit_is_refused_before_it_is_read(
    tmp_path: Path, capsys: Any, name: str, limit: int, args: list[str]
) -> None:
    big = _sparse(tmp_path / name, limit + 1)
    command = [*args, str(big)] if args[0] == "batch" else [args[0], str(big), *args[1:]]
    line = refused(capsys, *command)
    assert str(big) in line and "larger than the limit of" in line
    assert f"{limit >> 20} MiB" in line


def test_the_result_limit_bounds_a_padded_result(tmp_path: Path, capsys: Any, saved: dict) -> None:
    """A result with an unknown padding key: refused by the key (the 250 MB one by its size too)."""
    padded = dict(saved, padding="x" * 1000)
    line = refused(capsys, "verify", str(write(tmp_path, json.dumps(padded), "r.json")))
    assert "key 'padding'" in line and "unknown key" in line
    typo = dict(saved)
    typo["iteration"] = typo.pop("iterations")
    line = refused(capsys, "verify", str(write(tmp_path, json.dumps(typo), "r.json")))
    assert "key 'iteration'" in line and "did you mean 'iterations'" in line
    assert files.FILE_CAPS["result_bytes"] <= 64 << 20


def test_a_result_larger_than_a_result_file_may_be_is_not_written(
    tmp_path: Path, saved: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(files.FILE_CAPS, "result_bytes", 1000)
    out = tmp_path / "r.json"
    with pytest.raises(mi.ResultFileError, match="larger than a result file may be"):
        mi.Result.from_dict(saved).save(out)
    assert not list(tmp_path.iterdir())


def test_a_csv_is_refused_at_its_row_limit_while_it_is_parsed(
    tmp_path: Path, capsys: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(rows, "MAX_ROWS", 10)
    many = tmp_path / "t.csv"
    many.write_text("x,y,z\n" + "0,0,1\n" * 11 + "a,b\n")  # the bad last row is never reached
    line = refused(capsys, "batch", str(FIG2), "--targets", str(many), "--workers", "1")
    assert f"{many}: has more than 10 rows; at most 10 are accepted" in line


# -- numbers -----------------------------------------------------------------------------------


def test_a_result_with_a_5000_digit_number(tmp_path: Path, capsys: Any, saved: dict) -> None:
    text = json.dumps(saved).replace('"iterations": ', '"iterations": ' + "9" * 5000 + ', "x_": ', 1)
    line = refused(capsys, "verify", str(write(tmp_path, text, "r.json")))
    assert "r.json" in line and "thousands of digits" in line and len(line) < 300


def test_a_problem_with_a_5000_digit_number(tmp_path: Path, capsys: Any) -> None:
    text = toml_text(**paper_tables()).replace("horizon = 1.0", "horizon = " + "9" * 5000)
    line = refused(capsys, "solve", str(write(tmp_path, text)))
    assert "thousands of digits" in line and len(line) < 300


@pytest.fixture
def no_warnings() -> Iterator[None]:
    """Any warning fails the test (pytest would otherwise record it quietly)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("dtype", [complex, object, bool, "U3", [("x", float), ("y", float), ("z", float)]])
def test_a_npy_of_anything_but_real_numbers_is_refused(
    tmp_path: Path, capsys: Any, no_warnings: None, dtype: Any
) -> None:
    path = tmp_path / "t.npy"
    np.save(path, np.zeros(2 if isinstance(dtype, list) else (2, 3), dtype=dtype), allow_pickle=True)
    line = refused(capsys, "batch", str(FIG2), "--targets", str(path), "--workers", "1")
    assert str(path) in line


@pytest.mark.parametrize("value", ["1e308", "-1e300", "1e10"])
def test_absurd_targets_are_refused_without_warnings(
    tmp_path: Path, capsys: Any, no_warnings: None, value: str
) -> None:
    t = tmp_path / "t.csv"
    t.write_text(f"0,0,1\n{value},0,1\n")
    line = refused(capsys, "batch", str(FIG2), "--targets", str(t), "--workers", "1")
    assert f"{t}, key 'targets[1][0]'" in line and "must be within ±1e+09" in line
    text = toml_text(**paper_tables(task={"target": [float(value), 0.0, 1.0]}))
    line = refused(capsys, "solve", str(write(tmp_path, text)))
    assert "key 'task.target[0]'" in line and "must be within" in line


# -- messages ----------------------------------------------------------------------------------


def test_an_empty_problem_file_names_the_tables(tmp_path: Path, capsys: Any) -> None:
    line = refused(capsys, "solve", str(write(tmp_path, "")))
    assert "platform.name.name" not in line
    assert "no tables; a problem file needs [platform], [arm], [controls], [task]" in line


def test_a_table_given_as_a_value(tmp_path: Path, capsys: Any) -> None:
    text = "platform = 5\n" + toml_text(**paper_tables(platform=None))
    line = refused(capsys, "solve", str(write(tmp_path, text)))
    assert "key 'platform', value 5: must be a table ([platform])" in line


def test_a_typo_names_the_unknown_key_and_the_missing_one(tmp_path: Path, capsys: Any) -> None:
    tables = paper_tables()
    tables["controls"]["harmonic"] = tables["controls"].pop("harmonics")
    line = refused(capsys, "solve", str(write(tmp_path, toml_text(**tables))))
    assert "key 'controls.harmonic'" in line
    assert "did you mean 'harmonics'? 'controls.harmonics' is missing" in line
    line = refused(capsys, "solve", str(write(tmp_path, "[platfrom]\nname = 'car'\n")))
    assert "did you mean [platform]?" in line


def test_a_path_key_inside_another_table(tmp_path: Path, capsys: Any) -> None:
    text = toml_text(**paper_tables()) + "path = 5\n"  # below [solver]: solver.path
    line = refused(capsys, "follow", str(write(tmp_path, text)))
    assert "key 'solver.path', value 5: must be a table [path], not a key of [solver]" in line
    text = "path = 5\n" + toml_text(**paper_tables())
    line = refused(capsys, "follow", str(write(tmp_path, text)))
    assert "key 'path', value 5: must be a table [path] with a kind" in line


def test_a_csv_with_a_byte_order_mark_and_no_header(tmp_path: Path) -> None:
    t = tmp_path / "t.csv"
    t.write_bytes(b"\xef\xbb\xbf0,0,1\n0.1,0,1\n")
    np.testing.assert_array_equal(rows.read_rows(t, ("x", "y", "z")), [[0, 0, 1], [0.1, 0, 1]])
    t.write_bytes(b"\xef\xbb\xbfx,y,z\n0,0,1\n")
    np.testing.assert_array_equal(rows.read_rows(t, ("x", "y", "z")), [[0, 0, 1]])


def test_an_unterminated_quote_in_a_csv_is_refused(tmp_path: Path, capsys: Any) -> None:
    t = tmp_path / "t.csv"
    t.write_text('0,0,1\n0,"0,1\n')
    line = refused(capsys, "batch", str(FIG2), "--targets", str(t), "--workers", "1")
    assert f"{t}: cannot read it as CSV: unexpected end of data" in line


def test_a_typo_in_the_solver_table_names_the_closest_key(tmp_path: Path, capsys: Any) -> None:
    tables = paper_tables()
    tables["solver"]["tolerence"] = tables["solver"].pop("tolerance")
    line = refused(capsys, "solve", str(write(tmp_path, toml_text(**tables))))
    assert "key 'solver.tolerence'" in line and "did you mean 'tolerance'?" in line


def test_a_result_with_runaway_controls_verifies_as_failed_without_warnings(
    tmp_path: Path, capsys: Any, saved: dict, no_warnings: None
) -> None:
    """Before: overflow warnings, then (with any warning an error) ``ValueError: math domain error``."""
    path = write(tmp_path, json.dumps(dict(saved, **{"lambda": [1e308, 1e308]})), "r.json")
    assert main(["verify", str(path)]) == 1
    captured = capsys.readouterr()
    assert "verification: FAILED" in captured.out and "re-integrated nan" in captured.out
    assert captured.err == ""


def test_a_writer_killed_mid_write_leaves_no_temporary_after_the_next_write(tmp_path: Path) -> None:
    """``kill -9`` while a large file is written: its partial temporary is the killed writer's;
    the next write to the same name removes it, and leaves the file whole."""
    target = tmp_path / "result.json"
    script = f"""
import sys, time
from mobile_ik import _io
with _io.atomic_writer({str(target)!r}) as fh:
    fh.write(b"x" * (8 << 20))
    fh.flush()
    print("writing", flush=True)
    for _ in range(6000):  # a large file, written slowly (at most a minute)
        fh.write(b"x" * (64 << 10))
        time.sleep(0.01)
"""
    writer = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert writer.stdout is not None and writer.stdout.readline() == "writing\n"
    finally:
        writer.kill()  # SIGKILL
        writer.wait(timeout=60)
    (left,) = [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]  # what the kill left
    assert left.name.startswith(".result.json.") and left.stat().st_size >= 8 << 20
    assert not target.exists()
    with _io.atomic_writer(target) as fh:
        fh.write(b"whole")
    assert target.read_bytes() == b"whole"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def test_a_live_writer_s_temporary_is_left_alone(tmp_path: Path) -> None:
    target = tmp_path / "result.json"
    ours = tmp_path / f".result.json.{os.getpid()}.abc.tmp"  # this process's: alive
    ours.write_bytes(b"partial")
    other = tmp_path / ".other.json.1.abc.tmp"  # another name's: not looked at
    other.write_bytes(b"partial")
    with _io.atomic_writer(target) as fh:
        fh.write(b"whole")
    assert ours.exists() and other.exists() and target.read_bytes() == b"whole"


# -- an output that names the command's own input is refused, the input untouched ----------------


@pytest.fixture
def inputs(tmp_path: Path, saved: dict[str, Any]) -> dict[str, Path]:
    urdf = f'"{EXAMPLES.parent / "urdf"}/'
    problem = tmp_path / "p.toml"
    problem.write_text(FIG2.read_text().replace('"../urdf/', urdf))
    path_problem = tmp_path / "path.toml"
    path_problem.write_text((EXAMPLES / "circle_follow.toml").read_text().replace('"../urdf/', urdf))
    result = tmp_path / "r.json"
    result.write_text(json.dumps(saved))
    targets = tmp_path / "t.csv"
    targets.write_text("1.2,0.5,1\n")
    (tmp_path / "alias.toml").symlink_to(problem)  # the input by another name
    return {"P": problem, "F": path_problem, "R": result, "T": targets}


OWN_INPUT = {
    "solve --out": (["solve", "{P}", "--out", "{P}"], "P"),
    "solve --out, another spelling": (["solve", "{P}", "--out", "{dir}/./p.toml"], "P"),
    "solve --html": (["solve", "{P}", "--html", "{P}"], "P"),
    "solve --out through a link": (["solve", "{dir}/alias.toml", "--out", "{P}"], "P"),
    "follow --out": (["follow", "{F}", "--out", "{F}"], "F"),
    "export --out": (["export", "{R}", "--out", "{R}"], "R"),
    "view --html": (["view", "{R}", "--html", "{R}"], "R"),
    "plot -o": (["plot", "{R}", "-o", "{R}"], "R"),
    "batch --out the targets": (["batch", "{P}", "--targets", "{T}", "--out", "{T}", "--workers", "1"], "T"),
    "batch --out the problem": (["batch", "{P}", "--targets", "{T}", "--out", "{P}", "--workers", "1"], "P"),
}


@pytest.mark.parametrize("case", OWN_INPUT)
def test_an_output_naming_the_command_s_input_is_refused(
    tmp_path: Path, inputs: dict[str, Path], case: str, capsys: pytest.CaptureFixture[str]
) -> None:
    command, _kept = OWN_INPUT[case]
    before = {name: path.read_bytes() for name, path in inputs.items()}
    argv = [part.format(dir=tmp_path, **inputs) for part in command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert "it is the command's input" in err or "not an .html file" in err, err
    assert {name: path.read_bytes() for name, path in inputs.items()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("command", ["solve", "view"])
def test_a_page_must_be_an_html_file(tmp_path: Path, inputs: dict[str, Path], command: str, capsys) -> None:
    source = inputs["P" if command == "solve" else "R"]
    page = tmp_path / "page.json"
    assert main([command, str(source), "--html", str(page)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and f"--html: '{page}' is not an .html file" in err, err
    assert not page.exists()
