"""Verification cost per record: :func:`mobile_ik.verify` one by one against
:func:`mobile_ik.verify_many` on batches, and against the solves it checks.

Run as ``python benchmarks/bench_verify.py [--seeds 2026,7,11] [--cases 8] [--records 2000]
[--sizes 1,16,256,2000] [--single 200] [--auto 100] [--json OUT.json]``.

The records: per seed, ``--cases`` problems of the robustness benchmark's generator
(:func:`robustness.random_problems`: car or unicycle, RTR or RRR arm, 0–2 harmonics per control),
each with ``--records / --cases`` targets within ±0.3 m of its own (a batch of one start, as
``mobile_ik.solve_many`` solves), every one solved by the pseudo-inverse (the records verified)
and the first ``--auto`` by ``auto`` too (its median solve time is the yardstick beside the
pseudo-inverse's).  Times are CPU times (``time.process_time``; the machine may be shared, its
load is printed).  Per record:

* one by one: ``verify(r)`` of ``--single`` records, each timed;
* batched: the records cut into consecutive batches of each size of ``--sizes`` (for the size
  1 the first ``--single``), each ``verify_many`` timed; a batch's cost per record is its time
  over its size.  Two orders: *by start* (a problem's targets together, as ``solve_many``
  returns them: a batch of 256 holds one or two structures) and *interleaved* (round-robin over
  the problems: a batch of 16 holds eight structures, stacks of two).

Each row gives the median, p90 and max of the per-record cost, and the largest difference of
``verified_error`` between the two on the records verified both ways (they must agree to
1e-12).  Nothing is asserted on times.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import mobile_ik as mi

sys.path.insert(0, str(Path(__file__).resolve().parent))
from robustness import random_problems

#: Half-width of the box of targets about each case's own, metres.
SPREAD = 0.3


def records(seed: int, cases: int, count: int, auto: int) -> tuple[list[mi.Result], list[float], list[float]]:
    """The pseudo-inverse's results of ``count`` targets about ``cases`` problems, its solve
    times, and ``auto``'s solve times of the first ``auto`` of them (CPU seconds)."""
    rng = np.random.default_rng(seed)
    out: list[mi.Result] = []
    pinv: list[float] = []
    auto_times: list[float] = []
    per_case = -(-count // cases)
    for case in random_problems(cases, seed):
        for _ in range(min(per_case, count - len(out))):
            problem = case.problem.replace(target=case.problem.target + rng.uniform(-SPREAD, SPREAD, 3))
            start = time.process_time()
            out.append(mi.solve(problem, algorithm="pseudoinverse"))
            pinv.append(time.process_time() - start)
            if len(auto_times) < auto:
                start = time.process_time()
                mi.solve(problem, algorithm="auto")
                auto_times.append(time.process_time() - start)
    return out, pinv, auto_times


def one_by_one(results: Sequence[mi.Result]) -> tuple[list[float], list[mi.Result]]:
    """Each record's ``verify`` CPU time, and the verified records."""
    times, verified = [], []
    for result in results:
        start = time.process_time()
        verified.append(mi.verify(result))
        times.append(time.process_time() - start)
    return times, verified


def batched(results: Sequence[mi.Result], size: int) -> tuple[list[float], list[mi.Result]]:
    """The per-record cost of ``verify_many`` on consecutive batches of ``size``, and the records."""
    costs, verified = [], []
    for first in range(0, len(results) - size + 1, size):
        batch = results[first : first + size]
        start = time.process_time()
        verified += mi.verify_many(batch)
        costs.append((time.process_time() - start) / size)
    return costs, verified


def summary(values: Sequence[float]) -> dict[str, float]:
    """Median, p90 and max, milliseconds."""
    ordered = sorted(values)
    p90 = ordered[min(len(ordered) - 1, int(np.ceil(0.9 * len(ordered))) - 1)]
    return {"median": 1e3 * statistics.median(ordered), "p90": 1e3 * p90, "max": 1e3 * ordered[-1]}


def disagreement(a: Sequence[mi.Result], b: Sequence[mi.Result]) -> float:
    """The largest |Δ verified_error| and status mismatches (as inf) between two verifications."""
    worst = 0.0
    for x, y in zip(a, b):
        if x.status is not y.status:
            return float("inf")
        ex, ey = x.verified_error, y.verified_error
        assert ex is not None and ey is not None
        if np.isnan(ex) != np.isnan(ey):
            return float("inf")
        if not np.isnan(ex):
            worst = max(worst, abs(ex - ey))
    return worst


def one_seed(seed: int, args: argparse.Namespace) -> dict[str, Any]:
    """Every row of one seed's table."""
    results, pinv, auto = records(seed, args.cases, args.records, args.auto)
    single = results[: args.single]
    mi.verify_many(results[:32])  # the generated stacked fields loaded before any timing
    times, reference = one_by_one(single)
    rows: list[dict[str, Any]] = [{"how": "verify, one by one", "size": 1, **summary(times), "delta": 0.0}]
    order = sorted(range(len(results)), key=lambda i: (i % (len(results) // args.cases), i))
    interleaved = [results[i] for i in order]
    for size in args.sizes:
        for how, pool in (("verify_many, by start", results), ("verify_many, interleaved", interleaved)):
            if size == 1 and how.endswith("interleaved"):
                continue
            costs, verified = batched(single if size == 1 else pool, size)
            if not costs:
                continue
            check = {id(r.problem): v for r, v in zip(pool, verified)}
            mine = [check[id(r.problem)] for r in single if id(r.problem) in check]
            delta = disagreement(mine, [v for r, v in zip(single, reference) if id(r.problem) in check])
            rows.append({"how": how, "size": size, **summary(costs), "delta": delta})
    solves = {"auto": 1e3 * statistics.median(auto), "pseudoinverse": 1e3 * statistics.median(pinv)}
    return {"seed": seed, "records": len(results), "solve_median_ms": solves, "rows": rows}


def table(found: dict[str, Any]) -> str:
    """One seed's rows as Markdown, with the cost against the median solves."""
    auto, pinv = found["solve_median_ms"]["auto"], found["solve_median_ms"]["pseudoinverse"]
    lines = [
        f"seed {found['seed']}: {found['records']} records; median solve: auto {auto:.2f} ms, "
        f"pseudo-inverse {pinv:.2f} ms",
        "",
        "| verification | batch | median ms | p90 ms | max ms | / auto | / pinv | max Δ error |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in found["rows"]:
        lines.append(
            f"| {row['how']} | {row['size']} | {row['median']:.3f} | {row['p90']:.3f} | {row['max']:.3f} | "
            f"{100 * row['median'] / auto:.1f} % | {100 * row['median'] / pinv:.1f} % | {row['delta']:.1e} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="2026,7,11", help="comma-separated seeds")
    parser.add_argument("--cases", type=int, default=8, help="problems per seed")
    parser.add_argument("--records", type=int, default=2000, help="records per seed")
    parser.add_argument("--sizes", default="1,16,256,2000", help="batch sizes of verify_many")
    parser.add_argument("--single", type=int, default=200, help="records verified one by one")
    parser.add_argument("--auto", type=int, default=100, help="records also solved by auto")
    parser.add_argument("--json", type=Path, help="write the figures there")
    args = parser.parse_args(argv)
    args.sizes = [int(s) for s in args.sizes.split(",") if s]
    found = []
    print(f"load (uptime): {os.getloadavg()}")
    for seed in (int(s) for s in args.seeds.split(",") if s):
        found.append(one_seed(seed, args))
        print(table(found[-1]), end="\n\n", flush=True)
    print(f"load (uptime): {os.getloadavg()}")
    if args.json:
        args.json.write_text(json.dumps(found, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
