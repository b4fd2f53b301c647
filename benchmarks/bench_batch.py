"""Batch throughput: solves per second of :func:`mobile_ik.solve_many` on Fig. 2-size problems.

Run as ``python benchmarks/bench_batch.py [--count N] [--seed S] [--no-dask]`` (defaults:
400 targets, seed 2026).

The problem is ``examples/paper_fig2.toml`` (car, RTR arm, constant controls) solved with
the default algorithm ``auto``.  Each target is the tool position ``K(z')`` of a random
perturbation ``z' = z* + δ`` of the solved configuration ``z*`` of the paper's target
(``δ`` uniform in ±0.05 per entry), so every target is reachable and near the paper's.

Timed: the local path with 1 worker (serial, in this process) and with 2 worker processes,
"cold" (the call starts them: process start-up and the kernels' loading are in the figure)
and "warm" (a second call, on the processes the first one kept), and the Dask path on a
``LocalCluster(n_workers=2, processes=True)`` (started outside the timing; "cold" is its
first batch) against the warm 2-worker local path.  Results of every path are
checked equal, bit for bit, to the serial ones.  The issue's targets are printed next to
the figures; nothing is asserted on times.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

import mobile_ik as mi

ROOT = Path(__file__).resolve().parents[1]
FIG2 = ROOT / "examples" / "paper_fig2.toml"


def random_targets(problem: mi.Problem, count: int, seed: int) -> np.ndarray:
    """Tool positions of random perturbations of the solved Fig. 2 configuration."""
    solved = mi.solve(problem)
    rng = np.random.default_rng(seed)
    horizon = problem.basis.horizon
    out = np.empty((count, 3))
    for k in range(count):
        z = solved.z + rng.uniform(-0.05, 0.05, size=solved.z.size)
        _, _, ys = mi.simulate(problem, z, np.array([0.0, horizon]))
        out[k] = ys[-1]
    return out


def timed(problem: mi.Problem, targets: np.ndarray, **kw: object) -> tuple[float, list[mi.Result]]:
    began = time.perf_counter()
    results = mi.solve_many(problem, targets, **kw)  # type: ignore[arg-type]
    return time.perf_counter() - began, results


def same_bits(a: list[mi.Result], b: list[mi.Result]) -> bool:
    return all(
        x.iterations == y.iterations and np.array_equal(x.z, y.z) and np.array_equal(x.iterates, y.iterates)
        for x, y in zip(a, b)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=400)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask path")
    args = parser.parse_args()

    problem, _ = mi.load_problem(FIG2)  # solved with the default settings (algorithm auto)
    targets = random_targets(problem, args.count, args.seed)
    n = len(targets)
    rows: list[tuple[str, float, str, str]] = []

    serial_s, serial = timed(problem, targets, workers=1)
    converged = sum(r.converged for r in serial)
    median_ms = 1e3 * statistics.median(r.seconds for r in serial)
    rate1 = n / serial_s
    rows.append(("local, 1 worker (serial)", serial_s, f"{rate1:.0f}", "≥ 1,500 solves/s"))
    mi.batch.shutdown_workers()  # the first call below starts its workers
    first_s, first = timed(problem, targets, workers=2)
    rows.append(("local, 2 workers, cold", first_s, f"{n / first_s:.0f}", ""))
    two_s, two = timed(problem, targets, workers=2)  # on the processes the first call kept
    rate2 = n / two_s
    rows.append(("local, 2 workers, warm", two_s, f"{rate2:.0f}", "≥ 1,500 solves/s"))
    rows.append(("  ratio 2 workers (warm) / 1", float("nan"), f"{rate2 / rate1:.2f}×", "≥ 1.8×"))
    mi.batch.shutdown_workers()
    checks = {"2 workers": same_bits(first, serial) and same_bits(two, serial)}

    if not args.no_dask:
        from distributed import Client, LocalCluster

        with (
            LocalCluster(
                n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None, host="127.0.0.1"
            ) as cluster,
            Client(cluster) as client,
        ):
            cold_s, cold = timed(problem, targets, scheduler=client)
            warm_s, warm = timed(problem, targets, scheduler=client)
        checks["Dask"] = same_bits(cold, serial) and same_bits(warm, serial)
        rows.append(("Dask LocalCluster(2), cold", cold_s, f"{n / cold_s:.0f}", ""))
        rows.append(("Dask LocalCluster(2), warm", warm_s, f"{n / warm_s:.0f}", ""))
        gap = (n / warm_s) / rate2 - 1
        rows.append(
            ("  Dask warm vs local 2 workers warm", float("nan"), f"{100 * gap:+.1f} %", "within 15 %")
        )

    print(
        f"{n} Fig. 2-size targets (seed {args.seed}), algorithm auto: {converged} converged, "
        f"median solve {median_ms:.2f} ms; {os.cpu_count()} cores"
    )
    print()
    print("| path | wall s | solves/s | issue's target |")
    print("| --- | --- | --- | --- |")
    for name, seconds, rate, goal in rows:
        wall = "" if seconds != seconds else f"{seconds:.2f}"
        print(f"| {name} | {wall} | {rate} | {goal} |")
    print()
    same = ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in checks.items())
    print(f"bit for bit equal to serial: {same}")


if __name__ == "__main__":
    main()
