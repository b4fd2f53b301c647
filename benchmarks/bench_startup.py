"""Start-up: a second ``mobile-ik solve examples/paper_fig2.toml`` against Python's own imports.

Run as ``python benchmarks/bench_startup.py [--runs N]`` (default 11).

Timed, as wall time of a fresh process (``subprocess.run`` from start to exit):

* ``python -c "import numpy, pinocchio"``: the floor every command shares;
* ``mobile-ik solve examples/paper_fig2.toml``, after one untimed run that fills the caches
  (compiled kernels, generated platform code, validated URDF texts, and Python's bytecode of
  the package, written by that run even where ``PYTHONDONTWRITEBYTECODE`` is set, as it would
  be for an installed package): load, solve, verify and print, as a user's second run does;
* ``mobile-ik --version``;
* the first solve's cost in a fresh process (``--first``): ``solve`` and ``verify`` of
  ``examples/paper_fig3.toml`` twice in one process on a warm cache, the first one's time less
  the second's (wall and CPU time): what loading the compiled code costs, the target being at
  most 30 ms (issue 26).

The runs of the three are interleaved (one of each per round), so that a change in the
machine's load falls on all of them alike, and the medians are printed with the
difference and the target (the solve within 0.5 s of the floor); nothing is asserted on times.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIG2 = ROOT / "examples" / "paper_fig2.toml"

#: The solve's start-up target: at most this much above ``import numpy, pinocchio``.
TARGET_SECONDS = 0.5
#: The first solve's target: at most this much above a second one in the same process.
FIRST_TARGET_SECONDS = 0.030

#: Two solves in one process: their wall and CPU times, as JSON on the last line.
FIRST_SOLVE = """
import json, sys, time
import mobile_ik as mi
problem, settings = mi.load_problem(sys.argv[1])
times = []
for _ in range(2):
    wall, cpu = time.perf_counter(), time.process_time()
    assert mi.verify(mi.solve(problem, settings)).verified_error is not None
    times.append((time.perf_counter() - wall, time.process_time() - cpu))
print(json.dumps(times))
"""


def program() -> list[str]:
    """The ``mobile-ik`` console script next to this Python, else ``python -m mobile_ik``."""
    script = Path(sys.executable).parent / "mobile-ik"
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    found = shutil.which("mobile-ik")
    return [found] if found else [sys.executable, "-m", "mobile_ik"]


def wall(command: list[str], env: dict[str, str] | None = None) -> float:
    """Seconds from start to exit of ``command`` (its output discarded; it must succeed)."""
    began = time.perf_counter()
    subprocess.run(
        command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT, env=env
    )
    return time.perf_counter() - began


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=11, help="timed runs of each command (default 11)")
    parser.add_argument("--first", action="store_true", help="time the first solve against a second one")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs: must be at least 1, got {args.runs}")
    if args.first:
        return first_solve(args.runs)
    commands = {
        'python -c "import numpy, pinocchio"': [sys.executable, "-c", "import numpy, pinocchio"],
        "mobile-ik solve examples/paper_fig2.toml": [*program(), "solve", str(FIG2)],
        "mobile-ik --version": [*program(), "--version"],
    }
    writing = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    for command in commands.values():  # the first runs fill the caches and are not timed
        wall(command, writing)
    times: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(args.runs):
        for name, command in commands.items():
            times[name].append(wall(command))
    medians = {name: statistics.median(values) for name, values in times.items()}
    print(
        f"start-up, median of {args.runs} runs (wall time of a fresh process; min, p90 and max in brackets)"
    )
    for name, values in times.items():
        p90 = float(np.percentile(values, 90))
        print(
            f"  {name:42s} {medians[name]:6.3f} s  "
            f"(min {min(values):.3f}, p90 {p90:.3f}, max {max(values):.3f} s)"
        )
    floor, solve = (
        medians['python -c "import numpy, pinocchio"'],
        medians["mobile-ik solve examples/paper_fig2.toml"],
    )
    difference = solve - floor
    verdict = "met" if difference <= TARGET_SECONDS else "not met"
    label = "solve − import numpy, pinocchio"
    print(f"  {label:42s} {difference:6.3f} s  (target ≤ {TARGET_SECONDS} s: {verdict})")
    return 0


def first_solve(runs: int) -> int:
    """The first solve's time less a second one's, in ``runs`` fresh processes (warm caches)."""
    import json

    fig3 = ROOT / "examples" / "paper_fig3.toml"
    command = [sys.executable, "-c", FIRST_SOLVE, str(fig3)]
    subprocess.run(command, check=True, capture_output=True, cwd=ROOT)  # fills the caches
    extra: dict[str, list[float]] = {"wall": [], "cpu": []}
    for _ in range(runs):
        out = subprocess.run(command, check=True, capture_output=True, text=True, cwd=ROOT).stdout
        (first_wall, first_cpu), (warm_wall, warm_cpu) = json.loads(out.splitlines()[-1])
        extra["wall"].append(first_wall - warm_wall)
        extra["cpu"].append(first_cpu - warm_cpu)
    print(f"first solve of {fig3.name} less a second one, {runs} fresh processes (warm caches):")
    for name, values in extra.items():
        ms = np.array(values) * 1e3
        print(
            f"  {name:4s} time: median {np.median(ms):6.1f} ms, p90 {np.percentile(ms, 90):6.1f} ms, "
            f"max {ms.max():6.1f} ms  (target ≤ {FIRST_TARGET_SECONDS * 1e3:.0f} ms)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
