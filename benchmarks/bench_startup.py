"""Start-up: the commands a user runs, as whole fresh processes, against Python's own imports.

Run as ``python benchmarks/bench_startup.py [--runs N] [--batch COUNT]`` (default 11 runs).

Timed, as wall and CPU time (user + system, the operating system's accounting of the finished
child) of a fresh process from start to exit:

* ``python -c "import numpy, pinocchio"`` and ``… numba``: the floors every command shares;
* ``mobile-ik solve examples/paper_fig2.toml``: load, solve, verify and print, as a user's second
  run does;
* ``mobile-ik batch`` of one target (Fig. 2's problem with the default ``auto``, its start's
  level, ``--workers 1``): a batch's fixed cost — start-up, loading the compiled code, the first
  solve and its verification;
* ``python -c "import mobile_ik as mi; mi.solve(*mi.load_problem(fig2))"`` with ``auto``: the
  library's first solve;
* ``mobile-ik --version``;
* with ``--batch COUNT``, also ``mobile-ik batch`` of COUNT targets within ±1 m of
  ``(−8.7, 0.2, 1.2)`` (seed 2026; ``benchmarks/bench_cli_batch.py``'s ``level`` batch) with
  the default worker count (workers from 2,048 inputs);
* the first solve's cost in a fresh process (``--first``): ``solve`` and ``verify`` of
  ``examples/paper_fig3.toml`` twice in one process on a warm cache, the first one's time less
  the second's (wall and CPU time): what loading the compiled code costs, the target being at
  most 30 ms (issue 26).

Every command runs once untimed first, which fills the caches (compiled kernels, generated
platform code, validated URDF texts, and Python's bytecode of the package, written by that run
even where ``PYTHONDONTWRITEBYTECODE`` is set, as it would be for an installed package).  The
runs are interleaved (one of each per round), so that a change in the machine's load falls on
all of them alike; the median, p90 and max are printed, with the 1-minute load average before
and after (the machine may be shared: compare CPU times, and runs of one call); nothing is
asserted on times.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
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


def timed(command: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """Wall and CPU seconds (user + system) from start to exit of ``command`` (its output
    discarded; it must succeed or, a batch with a target not reached, exit 1)."""
    began = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - began
    if os.waitstatus_to_exitcode(status) not in (0, 1):
        raise SystemExit(f"{' '.join(command)}: exit status {os.waitstatus_to_exitcode(status)}")
    return wall, usage.ru_utime + usage.ru_stime


def wall(command: list[str], env: dict[str, str] | None = None) -> float:
    """Seconds from start to exit of ``command`` (:func:`timed`)."""
    return timed(command, env)[0]


#: Fig. 2's ``[solver]`` table, replaced by the default algorithm's.
SOLVER = re.compile(r"^\[solver\]\n(?:[^\[\n].*\n)*", re.MULTILINE)


def batch_files(folder: Path, count: int) -> tuple[Path, Path, Path]:
    """Fig. 2's problem with ``auto`` (its URDF path absolute), a file of its first target of the
    ``level`` batch, and one of ``count`` of them."""
    text = FIG2.read_text().replace('urdf = "../urdf/rtr.urdf"', f'urdf = "{ROOT / "urdf" / "rtr.urdf"}"')
    problem = folder / "fig2_auto.toml"
    problem.write_text(SOLVER.sub('[solver]\nalgorithm = "auto"\n', text))
    rows = np.array([-8.7, 0.2, 1.2]) + np.random.default_rng(2026).uniform(-1.0, 1.0, (max(count, 1), 3))
    paths = []
    for name, chosen in (("one", rows[:1]), ("many", rows)):
        path = folder / f"{name}.csv"
        np.savetxt(path, chosen, delimiter=",", header="x,y,z", comments="", fmt="%.17g")
        paths.append(path)
    return problem, paths[0], paths[1]


def commands(folder: Path, count: int) -> dict[str, list[str]]:
    """The timed commands by name (module docstring)."""
    problem, one, many = batch_files(folder, count)
    out = str(folder / "records.jsonl")
    batch = [*program(), "batch", str(problem), "--out", out, "--quiet"]
    first = f"import mobile_ik as mi; mi.solve(*mi.load_problem({str(problem)!r}))"
    named = {
        'python -c "import numpy, pinocchio"': [sys.executable, "-c", "import numpy, pinocchio"],
        'python -c "… numba"': [sys.executable, "-c", "import numpy, pinocchio, numba"],
        "mobile-ik solve examples/paper_fig2.toml": [*program(), "solve", str(FIG2)],
        "mobile-ik batch, 1 target, --workers 1": [*batch, "--targets", str(one), "--workers", "1"],
        "import mobile_ik; mi.solve (auto)": [sys.executable, "-c", first],
        "mobile-ik --version": [*program(), "--version"],
    }
    if count:
        named[f"mobile-ik batch, {count:,} targets"] = [*batch, "--targets", str(many)]
    return named


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=11, help="timed runs of each command (default 11)")
    parser.add_argument("--batch", type=int, default=0, help="also time a batch of this many targets")
    parser.add_argument("--first", action="store_true", help="time the first solve against a second one")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs: must be at least 1, got {args.runs}")
    if args.batch < 0:
        parser.error(f"--batch: must be at least 0, got {args.batch}")
    if args.first:
        return first_solve(args.runs)
    with tempfile.TemporaryDirectory() as folder:
        named = commands(Path(folder), args.batch)
        writing = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        for command in named.values():  # the first runs fill the caches and are not timed
            timed(command, writing)
        load = os.getloadavg()[0]
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in named}
        for _ in range(args.runs):
            for name, command in named.items():
                times[name].append(timed(command))
    print(
        f"start-up, {args.runs} fresh processes each, interleaved (1-minute load {load:.1f} before, "
        f"{os.getloadavg()[0]:.1f} after): median, p90 and max"
    )
    for name, values in times.items():
        wall_s, cpu_s = (np.array(column) for column in zip(*values, strict=True))
        print(
            f"  {name:44s} wall {np.median(wall_s):6.3f} s (p90 {np.percentile(wall_s, 90):.3f}, max "
            f"{wall_s.max():.3f})  cpu {np.median(cpu_s):6.3f} s (p90 {np.percentile(cpu_s, 90):.3f}, "
            f"max {cpu_s.max():.3f})"
        )
    floor = statistics.median(w for w, _ in times['python -c "import numpy, pinocchio"'])
    solve = statistics.median(w for w, _ in times["mobile-ik solve examples/paper_fig2.toml"])
    difference = solve - floor
    verdict = "met" if difference <= TARGET_SECONDS else "not met"
    label = "solve − import numpy, pinocchio (wall)"
    print(f"  {label:44s} {difference:6.3f} s  (target ≤ {TARGET_SECONDS} s: {verdict})")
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
