"""The ``mobile-ik batch`` and ``mobile-ik reach`` commands as a user runs them: whole processes.

Run as ``python benchmarks/bench_cli_batch.py [--count N] [--batches level,fig2]
[--algorithms auto,pseudoinverse] [--workers 1,default] [--verify yes,no] [--reach] [--check K]``
(defaults: 4,000 targets, both batches, both algorithms, 1 worker and the default count, verified
and ``--no-verify``, the reach map, 200 targets checked one by one).

The problem is ``examples/paper_fig2.toml`` (car, RTR arm, constant controls, start
``(−9, 0, 0, 0)``) with its ``[solver]`` table replaced by the named algorithm at its defaults
(tolerance 1e-10, 1,000 iterations).  Two batches of targets (seed 2026), one start:

- ``level``: uniform within ±1 m of ``(−8.7, 0.2, 1.2)`` in x, y and z, near the start, where the
  start's level holds a repeatable solution for every target: before timing, ``--check`` of
  them are solved one by one (``mi.solve``, continuation off) and the count that is repeatable
  is printed (200 of 200 when this was written);
- ``fig2``: uniform over a 4 m square about the paper's target, ``x, y`` in ``[−2, 2]`` m at
  ``z = 1`` m, 7–11 m from the start, where the level holds a solution the search finds for
  about half of the targets (121 of the first 256 one by one, 2026-12-24) and none for the
  paper's own target.

Each run is a fresh ``mobile-ik batch FILE --targets T.csv --out R.jsonl --quiet [--workers 1]
[--no-verify]`` process, timed from its start to its exit, so process start-up, the workers' start
and their loading of the compiled kernels are in the figure.  Printed per run: the wall time,
solves per second (targets / wall), the converged and repeatable counts, the records found by
continuation, and the median, p90, p99 and max of the records' own solve times; and the 1-minute
load average before and after (the machine may be shared: compare runs of one table only).

The reach map (unless ``--no-reach``): ``mobile-ik reach`` of ``examples/paper_fig3.toml`` with
``auto`` on a 21 × 21 grid (441 points, ±0.3 m about its target at z = 1 m), with continuation
(the default) and with ``--no-continuation`` (441 independent solves), the default worker count,
each a whole process: the solves' wall time (the map's ``seconds``), the process's, their ratios
and the repeatable counts.  Nothing is asserted on times.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import mobile_ik as mi

ROOT = Path(__file__).resolve().parents[1]
FIG2 = ROOT / "examples" / "paper_fig2.toml"
SOLVER = re.compile(r"^\[solver\]\n(?:[^\[\n].*\n)*", re.MULTILINE)
#: The centre of the ``level`` batch (m), and its half-width.
LEVEL_CENTRE, LEVEL_RADIUS = np.array([-8.7, 0.2, 1.2]), 1.0
#: The reach map's problem and grid: Fig. 3's, 21 × 21 points over ±0.3 m about its target, where
#: Newton from z0 often stalls and the search finds the level's solution.
FIG3 = ROOT / "examples" / "paper_fig3.toml"
REACH_GRID = "-0.3:0.3:21, -0.3:0.3:21, 1"


def problem_file(folder: Path, algorithm: str, source: Path = FIG2) -> Path:
    """Fig. 2's problem file (or ``source``) with ``algorithm`` at its defaults, its URDF path
    made absolute."""
    text = source.read_text()
    text = text.replace('urdf = "../urdf/rtr.urdf"', f'urdf = "{ROOT / "urdf" / "rtr.urdf"}"')
    solver = f'[solver]\nalgorithm = "{algorithm}"\ntolerance = 1e-10\nmax_iterations = 1000\n'
    text, count = SOLVER.subn(solver, text)
    if count != 1:
        raise SystemExit(f"{source}: expected one [solver] table, found {count}")
    path = folder / f"{source.stem}_{algorithm}.toml"
    path.write_text(text)
    return path


def batch_targets(kind: str, count: int, seed: int) -> np.ndarray:
    """The targets of the ``level`` or ``fig2`` batch (module docstring)."""
    rng = np.random.default_rng(seed)
    if kind == "level":
        return LEVEL_CENTRE + rng.uniform(-LEVEL_RADIUS, LEVEL_RADIUS, (count, 3))
    return np.column_stack([rng.uniform(-2.0, 2.0, (count, 2)), np.ones(count)])


def write_targets(folder: Path, kind: str, rows: np.ndarray) -> Path:
    path = folder / f"{kind}.csv"
    np.savetxt(path, rows, delimiter=",", header="x,y,z", comments="", fmt="%.17g")
    return path


def check_level(problem: Path, rows: np.ndarray) -> int:
    """How many of ``rows`` solved one by one (``auto``) are repeatable."""
    loaded, settings = mi.load_problem(problem)
    results = mi.solve_many(loaded, rows, settings=settings, workers=1, continuation=False)
    return sum(r.converged and r.repeatable for r in results)


def load() -> float:
    return os.getloadavg()[0]


def run(problem: Path, targets: Path, out: Path, workers: str, verify: bool) -> dict[str, Any]:
    """One ``mobile-ik batch`` process: its wall time and the records' figures."""
    command = [sys.executable, "-m", "mobile_ik", "batch", str(problem), "--targets", str(targets)]
    command += ["--out", str(out), "--quiet"]
    if workers != "default":
        command += ["--workers", workers]
    if not verify:
        command.append("--no-verify")
    before = load()
    began = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - began
    if proc.returncode not in (0, 1):  # 1: some targets not reached, still a whole batch
        raise SystemExit(f"{' '.join(command)}: exit {proc.returncode}\n{proc.stderr}")
    records = [json.loads(line) for line in out.read_text().splitlines()][1:]  # the header first
    seconds = np.array([r["seconds"] for r in records]) * 1e3
    return {
        "wall": wall,
        "rate": len(records) / wall,
        "converged": sum(r["status"] == "converged" for r in records),
        "repeatable": sum(r["status"] == "converged" and r["repeatable"] for r in records),
        "continued": sum(r["found_by"].startswith("continuation") for r in records),
        "verified": sum(r["verified_error"] is not None and r["verified_error"] <= 1e-9 for r in records),
        "times": [float(np.percentile(seconds, q)) for q in (50, 90, 99, 100)],
        "load": (before, load()),
    }


def reach(problem: Path, out: Path, continuation: bool) -> tuple[float, float, int, int]:
    """One ``mobile-ik reach`` process: its wall time, the solves', the points and the repeatable ones."""
    command = [sys.executable, "-m", "mobile_ik", "reach", str(problem), "--grid", REACH_GRID]
    command += ["--out", str(out), "--quiet"] + ([] if continuation else ["--no-continuation"])
    began = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - began
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)}: exit {proc.returncode}\n{proc.stderr}")
    data = json.loads(out.read_text())
    return wall, data["seconds"], data["points"], data["repeatable_count"]


def warm_reach(problem: Path, runs: int = 3) -> list[tuple[float, float]]:
    """The reach map solved in this process after a warm-up, with and without continuation in
    turn: the CPU seconds of each pair (``time.process_time``: the machine may be shared)."""
    loaded, settings = mi.load_problem(problem)
    mi.solve(loaded, settings)  # loads the compiled code
    pairs = []
    for _ in range(runs):
        times = []
        for continuation in (True, False):
            began = time.process_time()
            mi.reachability(loaded, REACH_GRID, settings, workers=1, continuation=continuation)
            times.append(time.process_time() - began)
        pairs.append((times[0], times[1]))
    return pairs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--batches", default="level,fig2")
    parser.add_argument("--algorithms", default="auto,pseudoinverse")
    parser.add_argument("--workers", default="1,default")
    parser.add_argument("--verify", default="yes,no")
    parser.add_argument("--check", type=int, default=200, help="level targets solved one by one first")
    parser.add_argument("--no-reach", dest="reach", action="store_false")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, 1-minute load {load():.2f} at the start")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        auto = problem_file(folder, "auto")
        if "level" in args.batches.split(",") and args.check:
            rows = batch_targets("level", args.count, args.seed)[: args.check]
            found = check_level(auto, rows)
            print(f"level batch: {found} of {len(rows)} targets repeatable, solved one by one")
        print(
            f"\nmobile-ik batch, {args.count} targets (level: ±1 m about {LEVEL_CENTRE.tolist()}; "
            "fig2: 7–11 m from the Fig. 2 start)\n"
            "| batch | algorithm | workers | verified | wall s | solves/s | converged | repeatable | "
            "continued | verified ≤ 1e-9 | median ms | p90 ms | p99 ms | max ms | load before/after |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        )
        for kind in args.batches.split(","):
            targets = write_targets(folder, kind, batch_targets(kind, args.count, args.seed))
            for algorithm in args.algorithms.split(","):
                problem = problem_file(folder, algorithm)
                for workers in args.workers.split(","):
                    for verify in (v == "yes" for v in args.verify.split(",")):
                        f = run(problem, targets, folder / "r.jsonl", workers, verify)
                        p50, p90, p99, most = f["times"]
                        print(
                            f"| {kind} | {algorithm} | {workers} | {'yes' if verify else 'no'} | "
                            f"{f['wall']:.1f} | {f['rate']:.0f} | {f['converged']} | {f['repeatable']} | "
                            f"{f['continued']} | {f['verified'] if verify else '–'} | {p50:.3g} | "
                            f"{p90:.3g} | {p99:.3g} | {most:.3g} | {f['load'][0]:.1f}/{f['load'][1]:.1f} |",
                            flush=True,
                        )
        if args.reach:
            out, fig3 = folder / "map.json", problem_file(folder, "auto", FIG3)
            wall_c, solves_c, points, rep_c = reach(fig3, out, True)
            wall_i, solves_i, _, rep_i = reach(fig3, out, False)
            print(
                f"\nmobile-ik reach, Fig. 3, {points} points ({REACH_GRID}), auto, the default workers:\n"
                f"continuation: solves {solves_c:.2f} s, process {wall_c:.2f} s, {rep_c} repeatable\n"
                f"independent solves: solves {solves_i:.2f} s, process {wall_i:.2f} s, {rep_i} repeatable\n"
                f"ratio: solves {solves_i / solves_c:.1f}x, process {wall_i / wall_c:.1f}x; "
                f"load {load():.2f} at the end"
            )
            warm = warm_reach(fig3)
            print(
                "in this process, warm (the first solve's loading of compiled code left out), "
                "serial, CPU seconds, the same map interleaved three times: continuation "
                f"{', '.join(f'{c:.2f}' for c, _ in warm)}; independent "
                f"{', '.join(f'{i:.2f}' for _, i in warm)}; ratio median "
                f"{float(np.median([i / c for c, i in warm])):.1f}x"
            )


if __name__ == "__main__":
    main()
