"""The figures the guides quote, against what the commands print now (issue 30, item 7: the test
count, the clearances and the iterations had drifted from the commands' output)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik.cli import main

from .conftest import EXAMPLES, ROOT

GUIDE = ROOT / "docs" / "guide"


def _quoted(path: Path, pattern: str) -> re.Match[str]:
    """The one match of ``pattern`` in the text of ``path`` (lines joined, as Markdown reads)."""
    text = " ".join(path.read_text().split())
    found = list(re.finditer(pattern, text))
    assert len(found) == 1, (path.name, pattern, len(found))
    return found[0]


@pytest.mark.slow
def test_the_test_count_the_readme_and_the_install_guide_give() -> None:
    collected = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-n", "0"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    ).stdout
    count = int(re.search(r"(\d+) tests? collected", collected).group(1))  # type: ignore[union-attr]
    for path in (ROOT / "README.md", GUIDE / "installation.md"):
        stated = int(_quoted(path, r"whole test suite \(about ([\d,]+) tests").group(1).replace(",", ""))
        assert abs(stated - count) <= 0.1 * count, (path.name, stated, count)


@pytest.mark.parametrize(
    ("example", "pattern"),
    [
        (
            "panda_unicycle",
            r"which `auto` solves \((\d+) iterations, verified ([\d.e-]+), not repeatable: drift ([\d.]+);",
        ),
        (
            "ur5_car_pose",
            r"`examples/ur5_car_pose.toml` \(full pose on the car: repeatable, (\d+) iterations\)",
        ),
        ("panda_unicycle_pose", r"limits enforced: (\d+) iterations, drift ([\d.]+), no solution"),
    ],
)
def test_the_arms_guide_quotes_the_iterations_the_solves_take(example: str, pattern: str) -> None:
    match = _quoted(GUIDE / "arms.md", pattern)
    result = mi.verify(mi.solve(*mi.load_problem(EXAMPLES / f"{example}.toml")))
    assert result.converged
    assert int(match.group(1)) == result.iterations, example
    if example == "panda_unicycle":
        assert float(match.group(2)) == float(f"{result.verified_error:.1g}")
        assert float(match.group(3)) == float(f"{result.final_drift:.2g}")
        assert not result.repeatable
    elif example == "panda_unicycle_pose":
        assert float(match.group(2)) == float(f"{result.final_drift:.2g}")
    else:
        assert result.repeatable


def test_the_obstacles_guide_shows_the_lines_the_command_prints(capsys: Any) -> None:
    guide = (GUIDE / "obstacles.md").read_text()
    block = guide[guide.index("```\nobstacles:") + 4 :]
    shown = block[: block.index("```")].splitlines()
    assert main(["solve", str(EXAMPLES / "obstacles.toml")]) == 0
    printed = [
        line
        for line in capsys.readouterr().out.splitlines()
        if line.split(":")[0] in {"obstacles", "clearance", "verified"}
    ]
    assert shown == printed
    passes = re.search(r"The motion passes the first disc by ([\d.]+) m", guide)
    assert passes and passes.group(1) in shown[1]
