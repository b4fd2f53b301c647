"""The runnable examples of the README run and report what the README says."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from .conftest import EXAMPLES


def run(name: str) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / name)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.mark.slow
def test_custom_platform_example() -> None:
    out = run("custom_platform.py")
    match = re.search(r"converged: (\d+) iterations, error (\S+), verified (\S+)", out)
    assert match, out
    assert float(match.group(3)) < 1e-9


@pytest.mark.slow
def test_custom_map_example_object_and_name_agree() -> None:
    out = run("custom_map.py")
    lines = [line for line in out.splitlines() if "converged" in line]
    assert len(lines) == 2, out
    assert lines[0].split(":", 1)[1] == lines[1].split(":", 1)[1]
    assert float(re.search(r"verified error (\S+),", lines[0]).group(1)) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", ["solve_fig2.py"])
def test_python_api_example(name: str) -> None:
    out = run(name)
    status, _iterations, error, verified = out.splitlines()[0].split()
    assert status == "converged" and float(error) < 1e-10 and float(verified) < 1e-9
