"""What a new user trips on (issue 30, item 7): the messages of a target out of reach and of a
blocked motion, ``verify`` of a result that is no solution, the README's lines as written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik.cli import main

from .conftest import EXAMPLES, ROOT


def _far_panda(tmp_path: Path, algorithm: str = "pseudoinverse") -> Path:
    """The Panda on a unicycle asked for a tool 3 m up: its mount is at 0.4 m and the arm
    reaches about 1.1 m, so the target is some 1.5 m out of reach."""
    text = (EXAMPLES / "panda_unicycle.toml").read_text()
    text = re.sub(r"(?m)^target = .*$", "target = [0.0, 0.0, 3.0]", text)
    text = text.replace('urdf = "../urdf/', f'urdf = "{ROOT / "urdf"}/')
    path = tmp_path / "far.toml"
    path.write_text(text + f'\n[solver]\nalgorithm = "{algorithm}"\n')
    return path


def test_a_target_out_of_reach_says_so_how_far_and_what_to_change(tmp_path: Path, capsys: Any) -> None:
    """Before: ``stalled (… (near a singular configuration: J Jᵀ has eigenvalues …))`` and no more."""
    assert main(["solve", str(_far_panda(tmp_path)), "--out", str(tmp_path / "r.json")]) == 1
    status = capsys.readouterr().out.splitlines()[0]
    result = mi.Result.load(tmp_path / "r.json")
    assert result.status is mi.Status.STALLED
    assert "the target looks out of reach from this start" in status
    assert f"the tool stopping at task error {result.error:.3g};" in status  # the summary's error
    assert 1.0 < result.error < 2.0  # about the 1.5 m beyond the arm's reach
    assert "move the target nearer the arm's reach, or start the platform or the arm nearer it" in status


@pytest.fixture(scope="module")
def blocked_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """examples/obstacles.toml under constant controls: no clear motion, ``blocked``."""
    folder = tmp_path_factory.mktemp("blocked")
    text = (EXAMPLES / "obstacles.toml").read_text().replace('urdf = "../urdf/', f'urdf = "{ROOT / "urdf"}/')
    text = text.replace("harmonics = [1, 1]", "harmonics = [0, 0]")
    text = re.sub(r"(?m)^lambda0 = .*$", "lambda0 = [1.0, -0.1]", text)
    (folder / "blocked.toml").write_text(text)
    assert main(["solve", str(folder / "blocked.toml"), "--out", str(folder / "r.json"), "--quiet"]) == 1
    return folder / "r.json"


def test_a_blocked_message_quotes_the_error_of_the_summary(blocked_file: Path) -> None:
    """Before: ``blocked (… pseudo-inverse stalled (no damped step decreases the error 0.395 …))``
    beside ``error: 0.0172634``: the quoted error was task and penalty together, unsaid."""
    result = mi.Result.load(blocked_file)
    assert result.status is mi.Status.BLOCKED
    quoted = re.findall(r"task error ([0-9.e+-]+)\)", result.message)
    assert quoted and quoted[-1] == f"{result.error:.3g}"
    assert "(task and penalty together; task error" in result.message
    assert "looks out of reach" not in result.message  # an obstacle may be what stops it


def test_verify_of_a_blocked_result_is_no_ok(blocked_file: Path, capsys: Any) -> None:
    """Before: ``verification: OK (…)`` and exit 0 for a blocked result.  Now it says what it
    re-checked, that the result is no solution, and exits 1 (docs/cli.md: not converged)."""
    assert main(["verify", str(blocked_file)]) == 1
    last = capsys.readouterr().out.splitlines()[-1]
    result = mi.Result.load(blocked_file)
    assert last == (
        "verification: not a solution: the result is blocked, and re-checks as such "
        f"(reported error {result.error:.6g}, re-integrated {result.error:.6g}, "
        "clearance re-checked at 2001 instants)"
    )
    assert main(["verify", str(blocked_file), "--json"]) == 1
    assert capsys.readouterr().err.startswith("verification: not a solution: the result is blocked")


def _readme() -> str:
    return (ROOT / "README.md").read_text()


@pytest.mark.slow
def test_the_readme_python_snippet_runs_and_passes_the_file_settings(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    """Before: the snippet solved paper_fig3.toml with ``auto`` while its ``[solver]`` says
    ``discrete``; now it passes the loaded settings (and shows ``auto`` beside, said so)."""
    text = _readme()
    snippet = text[text.index("```python\n") + 10 :]
    snippet = snippet[: snippet.index("```")]
    assert "mi.solve(problem, settings)" in snippet
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(EXAMPLES)
    exec(compile(snippet, "README.md", "exec"), {})  # the README's own code
    out = capsys.readouterr().out.splitlines()
    problem, settings = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    assert settings.algorithm == "discrete"
    direct = mi.solve(problem, settings)
    assert out[0].split()[:2] == [str(direct.status), str(direct.iterations)]
    assert mi.Result.load(tmp_path / "fig3.json").settings.algorithm == "discrete"


@pytest.mark.slow
def test_the_readme_obstacle_line_works_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Before: "``mobile-ik solve examples/obstacles.toml``, then ``mobile-ik plot``": the solve
    wrote no result file and ``plot`` needs one (and ``-o``)."""
    text = " ".join(_readme().split())
    found = re.search(
        r"`(mobile-ik solve examples/obstacles\.toml[^`]*)`, then `(mobile-ik plot[^`]*)`", text
    )
    assert found, "the README's obstacle line"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(EXAMPLES)
    for command in found.groups():
        assert main(command.split()[1:]) == 0, command
    assert (tmp_path / "obstacles.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
