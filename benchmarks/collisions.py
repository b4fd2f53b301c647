"""Seeded whole-body collision benchmark (issue 28): tables, shelves and walls around random
reachable targets, each scene built around a known clear motion.

Run as ``python benchmarks/collisions.py [--scenes N] [--seed S ...] [--json OUT.json]``
(defaults: 20 scenes, seeds 2026, 7 and 11).

A scene: a unicycle or a car (``length`` = 1) carrying the RTR arm with collision geometry equal
to its visuals (``urdf/rtr_collision.urdf``) on a 0.6 × 0.4 × 0.3 m body (the arm mounted on top),
footprint radius 0.35 m; a random start (x, y in ±3 m, heading in ±π) and joints and ``λ0`` drawn as
``benchmarks/robustness.py`` draws them.  The target is the tool position ``K(z*)`` of a hidden
configuration ``z*`` (the constant term of v* in ±[1.5, 4] m/s over T = 1 s) whose motion — the
platform under ``λ*``, the joints linear in time from ``x0`` to ``x*`` — keeps the arm clear of
itself and the platform's body (≥ 0.05 m), the target 0.5–1.6 m up.  Around it: a table (a top
0.04 m thick whose upper face lies 0.08–0.3 m under the target, 0.6–1.2 × 0.5–1.0 m, the target
over it, and four legs), and up to two floor-standing boxes (a wall or a shelf, 0.1–1 m a side,
0.5–1.8 m tall) within 2.5 m of the target; each obstacle kept only where the known motion keeps
≥ 0.05 m from it (its links, its body and its footprint), so a clear solution exists.

Each scene is solved by ``auto`` at its defaults three ways: with whole-body collisions (the
default), footprint only (``collisions = False``: what the library did before), and without
obstacles; each answer verified (:func:`mobile_ik.verify`).  *Solved clear*: converged, verified
error ≤ 1e-9 and the verified clearance (2,001 instants, every body) ≥ 0.  *Refuted*: converged by
the solve, not by the re-check (must be 0).  The footprint-only answers are re-checked against the
whole body: a negative clearance is a *touch*.  Times are CPU seconds of the solve alone
(``time.process_time``), with the verification apart.  The UR5 and Panda URDFs of ``urdf/`` carry
no collision geometry: they are not part of it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import mobile_ik as mi
from mobile_ik.collisions import joints_along

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robustness as rb  # the joints and coefficients are drawn as there

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "urdf" / "rtr_collision.urdf"
PLATFORMS = {"car": 4, "unicycle": 3}
SEEDS = (2026, 7, 11)
SCENES = 20
MAX_DRAWS = 200
BODY = (0.6, 0.4, 0.3)
FOOTPRINT = 0.35
GAP = 0.05  # m, the known motion's least distance to every obstacle and to itself
CHECK_SAMPLES = 401
SUCCESS_ERROR = 1e-9


def _known_motion(rng: np.random.Generator, arm: mi.Arm) -> tuple[dict[str, Any], np.ndarray]:
    """A start and a hidden configuration whose motion is clear of itself: the arguments of
    :meth:`mobile_ik.Problem.create` (target ``K(z*)``) and ``z*``; raises for a redraw."""
    name = tuple(PLATFORMS)[int(rng.integers(len(PLATFORMS)))]
    q0 = np.zeros(PLATFORMS[name])
    q0[:2], q0[2] = rng.uniform(-3.0, 3.0, size=2), rng.uniform(-math.pi, math.pi)
    options: dict[str, Any] = {
        "radius": FOOTPRINT,
        "body": list(BODY),
        **({"length": 1.0} if name == "car" else {}),
    }
    basis = mi.FourierBasis((1, 1), 1.0)
    arguments: dict[str, Any] = {
        "platform": name,
        "platform_options": options,
        "q0": q0,
        "urdf": arm,
        "x0": rb._joints(rng, arm.p),
        "harmonics": basis.harmonics,
        "lambda0": rb._coefficients(rng, basis, float(rng.choice([-1, 1]) * rng.uniform(1.0, 3.0)), 1.0),
        "mount": [0.0, 0.0, BODY[2]],
        "collisions": True,
    }
    draft = mi.Problem.create(**arguments, target=np.zeros(3))
    lam = rb._coefficients(rng, basis, float(rng.choice([-1, 1]) * rng.uniform(1.5, 4.0)), 1.0)
    z_star = np.concatenate([lam, rb._joints(rng, arm.p)])
    target = draft.kinematics().evaluate(z_star).y
    if not 0.5 <= target[2] <= 1.6:
        raise ValueError("target height")
    problem = mi.Problem.create(**arguments, target=target)
    found = _clearance(problem, z_star)
    if found is None or found.distance < GAP:
        raise ValueError("the hidden motion collides with itself")
    return {**arguments, "target": target}, z_star


def _clearance(problem: mi.Problem, z: np.ndarray) -> mi.Clearance | None:
    """The clearance of the motion at ``z`` (the independent integration, every body)."""
    times = np.linspace(0.0, problem.basis.horizon, CHECK_SAMPLES)
    _, qs = mi.simulate(problem, z, times)[:2]
    return problem.clearance_of(times, qs, joints_along(problem.x0, z[problem.basis.size :], times))


def _table(rng: np.random.Generator, target: np.ndarray) -> list[mi.obstacles.ObstacleKind]:
    """A table top under the target (0.08–0.3 m below it) and its four legs."""
    top = float(target[2] - rng.uniform(0.08, 0.3))
    size = rng.uniform((0.6, 0.5), (1.2, 1.0))
    lo = target[:2] - rng.uniform(0.1, 0.9, size=2) * size
    hi = lo + size
    legs = [(x, y) for x in (lo[0] + 0.05, hi[0] - 0.05) for y in (lo[1] + 0.05, hi[1] - 0.05)]
    return [
        mi.Box((*lo, top - 0.04), (*hi, top)),
        *(mi.Cylinder(leg, 0.03, top - 0.04) for leg in legs),
    ]


def _standing_box(rng: np.random.Generator, target: np.ndarray) -> mi.Box:
    """A wall or a shelf standing on the floor within 2.5 m of the target."""
    angle, distance = rng.uniform(-math.pi, math.pi), rng.uniform(0.6, 2.5)
    centre = target[:2] + distance * np.array([math.cos(angle), math.sin(angle)])
    half = rng.uniform((0.05, 0.05), (0.5, 0.5))
    return mi.Box((*(centre - half), 0.0), (*(centre + half), float(rng.uniform(0.5, 1.8))))


def _accepts(arguments: dict[str, Any], z_star: np.ndarray, shapes: list[Any]) -> bool:
    """Whether the known motion keeps ≥ :data:`GAP` from ``shapes`` (and the start is clear)."""
    try:
        problem = mi.Problem.create(**arguments, obstacles=shapes)
    except mi.ProblemError:
        return False
    found = _clearance(problem, z_star)
    return found is not None and found.distance >= GAP


def scene(rng: np.random.Generator, arm: mi.Arm) -> tuple[mi.Problem, dict[str, Any]]:
    """One scene (see the module): its problem and its arguments (for the variants)."""
    for _ in range(MAX_DRAWS):
        try:
            arguments, z_star = _known_motion(rng, arm)
        except (ValueError, mi.ProblemError, mi.IntegrationError):
            continue
        table = _table(rng, arguments["target"])
        if not _accepts(arguments, z_star, table):
            continue
        shapes = list(table)
        for _box in range(int(rng.integers(0, 3))):
            candidate = _standing_box(rng, arguments["target"])
            if _accepts(arguments, z_star, [*shapes, candidate]):
                shapes.append(candidate)
        return mi.Problem.create(**arguments, obstacles=shapes), arguments
    raise RuntimeError(f"no scene in {MAX_DRAWS} draws")


def _solve(problem: mi.Problem) -> tuple[mi.Result, float]:
    """The verified answer of ``auto`` and the CPU seconds of the solve alone."""
    start = time.process_time()
    result = mi.solve(problem)
    seconds = time.process_time() - start
    return mi.verify(result), seconds


def run(seed: int, count: int) -> dict[str, Any]:
    """The figures of ``count`` scenes of ``seed``."""
    rng = np.random.default_rng(seed)
    arm = mi.Arm(URDF, "tool")
    rows = []
    for k in range(count):
        problem, arguments = scene(rng, arm)
        whole, whole_s = _solve(problem)
        footprint, footprint_s = _solve(
            mi.Problem.create(**{**arguments, "collisions": False}, obstacles=problem.obstacles)
        )
        free, free_s = _solve(mi.Problem.create(**{**arguments, "collisions": False}))
        touch = _clearance(problem, footprint.z) if footprint.converged else None
        checked = whole.verified_clearance
        rows.append(
            {
                "scene": k,
                "obstacles": len(problem.obstacles),
                "status": whole.status.value,
                "clear": bool(
                    whole.converged
                    and (whole.verified_error or math.inf) <= SUCCESS_ERROR
                    and checked is not None
                    and checked.clear
                ),
                "refuted": bool(whole.converged and checked is not None and not checked.clear),
                "clearance": None if checked is None else checked.distance,
                "body": None if checked is None else checked.body,
                "seconds": whole_s,
                "footprint_status": footprint.status.value,
                "footprint_touches": bool(touch is not None and touch.distance < 0),
                "footprint_seconds": footprint_s,
                "free_status": free.status.value,
                "free_seconds": free_s,
            }
        )
    return {"seed": seed, "scenes": rows}


def _spread(values: Sequence[float]) -> str:
    a = np.asarray(values) * 1e3
    return f"median {np.median(a):.1f} ms, p90 {np.percentile(a, 90):.1f}, max {a.max():.1f}"


def report(run_: dict[str, Any]) -> list[str]:
    rows = run_["scenes"]
    clear = [r for r in rows if r["clear"]]
    statuses = Counter(r["status"] for r in rows)
    lines = [
        f"seed {run_['seed']}: {len(rows)} scenes, {sum(r['obstacles'] for r in rows)} obstacles",
        f"  whole body (default): {len(clear)}/{len(rows)} solved clear; statuses {dict(statuses)}; "
        f"refuted {sum(r['refuted'] for r in rows)}",
        f"    time {_spread([r['seconds'] for r in rows])}",
    ]
    if clear:
        gaps = [r["clearance"] for r in clear]
        lines.append(
            f"    clearance of the clear answers: median {np.median(gaps):.3f} m, min {min(gaps):.3f} m"
        )
    converged = [r for r in rows if r["footprint_status"] == "converged"]
    lines += [
        f"  footprint only: {len(converged)} converged, {sum(r['footprint_touches'] for r in rows)} of them "
        f"touch with the arm or the body; time {_spread([r['footprint_seconds'] for r in rows])}",
        f"  no obstacles: {sum(r['free_status'] == 'converged' for r in rows)} converged; "
        f"time {_spread([r['free_seconds'] for r in rows])}",
        f"  median time ratio, whole body / no obstacles: "
        f"{np.median([r['seconds'] for r in rows]) / np.median([r['free_seconds'] for r in rows]):.2f}",
    ]
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=SCENES)
    parser.add_argument("--seed", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    runs = [run(seed, args.scenes) for seed in args.seed]
    for run_ in runs:
        print("\n".join(report(run_)))
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
