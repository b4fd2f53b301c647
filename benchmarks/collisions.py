"""Seeded whole-body collision benchmark (issue 28): tables, shelves and walls around random
reachable targets, each scene built around a known clear motion.

Run as ``python benchmarks/collisions.py [--scenes N] [--seed S ...] [--arms A ...] [--json
OUT.json]`` (defaults: 20 scenes, seeds 2026, 7 and 11, the RTR arm; ``--arms RTR UR5 Panda`` takes
them in turn, with the SRDFs of ``urdf/``; for the UR5 and the Panda, whose reach is short, the
table's edges are drawn 0.05–0.25 m from the target on the side where the known motion ends).

A scene: a unicycle or a car (``length`` = 1) carrying an arm with collision geometry equal to its
visuals — in turn the RTR arm (``urdf/rtr_collision.urdf``), the UR5 (``ur5_collision.urdf``) and
the Panda (``panda_collision.urdf``, fingers locked at 0.02 m) — on a 0.6 × 0.4 × 0.3 m body (the
arm mounted on top), footprint radius 0.35 m; a random start (x, y in ±3 m, heading in ±π) and
``λ0`` drawn as ``benchmarks/robustness.py`` draws them, the joints as there for the RTR arm and
within ±0.9 rad of a home pose for the others (the pan in ±π; the Panda's home is Franka's "ready").
The target is the tool position ``K(z*)`` of a hidden configuration ``z*`` (the constant term of v*
in ±[1.5, 4] m/s over T = 1 s) whose motion — the platform under ``λ*``, the joints linear in time
from ``x0`` to ``x*`` — keeps the arm clear of the platform's body (≥ 0.05 m) and itself (≥ 0.01 m:
the UR5's and the Panda's housings are closer than 0.05 m by construction), the target 0.5–1.6 m up
(UR5 0.4–1.2 m, Panda 0.5–1.2 m). Around it: a table (a top 0.04 m thick whose upper face lies
0.08–0.3 m under the target, 0.6–1.2 × 0.5–1.0 m, the target over it, and four legs), and up to two
floor-standing boxes (a wall or a shelf, 0.1–1 m a side, 0.5–1.8 m tall) within 2.5 m of the target;
each obstacle kept only where the known motion keeps ≥ 0.05 m from it (its links, its body and its
footprint), so a clear solution exists.

A known motion is drawn up to :data:`MAX_DRAWS` times for the RTR arm (200, the first bound,
ran out on seed 7's 16th scene of ``--arms RTR UR5 Panda``; the scenes before it are unchanged).

Each scene is solved by ``auto`` at its defaults three ways: with whole-body collisions (the
default), footprint only (``collisions = False``: what the library did before), and without
obstacles; each answer verified (:func:`mobile_ik.verify`). *Solved clear*: converged, verified
error ≤ 1e-9 and the verified clearance (2,001 instants, every body) ≥ 0. *Refuted*: converged by
the solve, not by the re-check (must be 0). The footprint-only answers are re-checked against the
whole body: a negative clearance is a *touch*. Times are CPU seconds of the solve alone
(``time.process_time``), with the verification apart.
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
#: name: (URDF, locked joints, the target's heights, SRDF, the joints' home (None: drawn as
#: :mod:`robustness` draws them))
ARMS: dict[str, tuple[Path, dict[str, float], tuple[float, float], Path | None, tuple[float, ...] | None]] = {
    "RTR": (URDF, {}, (0.5, 1.6), None, None),
    "UR5": (
        ROOT / "urdf" / "ur5_collision.urdf",
        {},
        (0.4, 1.2),
        ROOT / "urdf" / "ur5_collision.srdf",
        (0.0, -1.2, 1.6, -1.9, -1.57, 0.0),
    ),
    "Panda": (
        ROOT / "urdf" / "panda_collision.urdf",
        {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
        (0.5, 1.2),
        ROOT / "urdf" / "panda_collision.srdf",
        (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),  # Franka's "ready" pose
    ),
}
#: The real arms' joints: uniform within this of their home (rad), the first (the pan) in ±π.
SPREAD = 0.9
PLATFORMS = {"car": 4, "unicycle": 3}
SEEDS = (2026, 7, 11)
SCENES = 20
MAX_DRAWS = 2000  # draws of a known motion for the RTR arm (200 ran out on seed 7 scene 15)
#: The arms of a run by default.
DEFAULT_ARMS = ("RTR",)
#: Draws of a known motion of the UR5 or the Panda (most fold into the body or themselves), and
#: tables drawn for one of them.
ARM_DRAWS = 2000
TABLE_DRAWS = 10
BODY = (0.6, 0.4, 0.3)
FOOTPRINT = 0.35
GAP = 0.05  # m, the known motion's least distance to every obstacle and the platform's body
SELF_GAP = 0.01  # m, the known motion's least distance between the arm's own links
CHECK_SAMPLES = 401
SUCCESS_ERROR = 1e-9


def _arm_joints(rng: np.random.Generator, arm: mi.Arm, home: tuple[float, ...] | None) -> np.ndarray:
    """Joints as :mod:`robustness` draws them (no home) or within :data:`SPREAD` of the home
    (the pan in ±π), cut to the limits."""
    if home is None:
        return rb._joints(rng, arm.p)
    x = np.asarray(home) + rng.uniform(-SPREAD, SPREAD, size=arm.p)
    x[0] = rng.uniform(-math.pi, math.pi)
    return np.clip(x, arm.lower, arm.upper)


def _known_motion(
    rng: np.random.Generator,
    arm: mi.Arm,
    heights: tuple[float, float] = (0.5, 1.6),
    srdf: Path | None = None,
    home: tuple[float, ...] | None = None,
) -> tuple[dict[str, Any], np.ndarray]:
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
        "x0": _arm_joints(rng, arm, home),
        "harmonics": basis.harmonics,
        "lambda0": rb._coefficients(rng, basis, float(rng.choice([-1, 1]) * rng.uniform(1.0, 3.0)), 1.0),
        "mount": [0.0, 0.0, BODY[2]],
        "collisions": True,
        **({"srdf": srdf} if srdf is not None else {}),
    }
    draft = mi.Problem.create(**arguments, target=np.zeros(3))
    lam = rb._coefficients(rng, basis, float(rng.choice([-1, 1]) * rng.uniform(1.5, 4.0)), 1.0)
    z_star = np.concatenate([lam, _arm_joints(rng, arm, home)])
    target = draft.kinematics().evaluate(z_star).y
    if not heights[0] <= target[2] <= heights[1]:
        raise ValueError("target height")
    problem = mi.Problem.create(**arguments, target=target)
    found = _clearance(problem, z_star)
    if found is None or found.distance < (GAP if found.other == "platform" else SELF_GAP):
        raise ValueError("the hidden motion collides with itself")
    return {**arguments, "target": target}, z_star


def _clearance(problem: mi.Problem, z: np.ndarray) -> mi.Clearance | None:
    """The clearance of the motion at ``z`` (the independent integration, every body)."""
    times = np.linspace(0.0, problem.basis.horizon, CHECK_SAMPLES)
    _, qs = mi.simulate(problem, z, times)[:2]
    return problem.clearance_of(times, qs, joints_along(problem.x0, z[problem.basis.size :], times))


def _table(
    rng: np.random.Generator, target: np.ndarray, near: np.ndarray | None = None
) -> list[mi.obstacles.ObstacleKind]:
    """A table top under the target (0.08–0.3 m below it) and its four legs; ``near`` (the
    known motion's last mount position, for the short arms): the target 0.05–0.25 m inside the
    table's edges on that side."""
    top = float(target[2] - rng.uniform(0.08, 0.3))
    size = rng.uniform((0.6, 0.5), (1.2, 1.0))
    lo = target[:2] - rng.uniform(0.1, 0.9, size=2) * size
    if near is not None:
        inside = rng.uniform(0.05, 0.25, size=2)
        lo = np.where(near < target[:2], target[:2] - inside, target[:2] + inside - size)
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
    """Whether the known motion keeps ≥ :data:`GAP` from ``shapes`` (and the start is clear):
    the robot's own pairs left out (they were checked by :func:`_known_motion`)."""
    try:
        problem = mi.Problem.create(**arguments, obstacles=shapes)
        scene_ = problem.collision_scene
        names = sorted({body.name for body in scene_.bodies})
        alone = [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
        problem = mi.Problem.create(**arguments, obstacles=shapes, disable_collisions=alone)
    except mi.ProblemError:
        return False
    found = _clearance(problem, z_star)
    return found is not None and found.distance >= GAP


def scene(rng: np.random.Generator, arm: mi.Arm, name: str = "RTR") -> tuple[mi.Problem, dict[str, Any]]:
    """One scene (see the module) for the arm ``name`` of :data:`ARMS`: its problem and its
    arguments (for the variants)."""
    _, _, heights, srdf, home = ARMS[name]
    for _ in range(MAX_DRAWS if home is None else ARM_DRAWS):
        try:
            arguments, z_star = _known_motion(rng, arm, heights, srdf, home)
        except (ValueError, mi.ProblemError, mi.IntegrationError):
            continue
        near = None
        if home is not None:
            problem = mi.Problem.create(**arguments)
            q_end = mi.simulate(problem, z_star, np.array([0.0, problem.basis.horizon]))[1][-1]
            near = np.asarray(problem.platform.mount_pose(q_end)[:2])
        for _table_draw in range(1 if home is None else TABLE_DRAWS):
            table = _table(rng, arguments["target"], near)
            if _accepts(arguments, z_star, table):
                break
        else:
            continue
        shapes = list(table)
        for _box in range(int(rng.integers(0, 3))):
            candidate = _standing_box(rng, arguments["target"])
            if _accepts(arguments, z_star, [*shapes, candidate]):
                shapes.append(candidate)
        return mi.Problem.create(**arguments, obstacles=shapes), arguments
    raise RuntimeError("no scene in the draws allowed")


def _solve(problem: mi.Problem) -> tuple[mi.Result, float]:
    """The verified answer of ``auto`` and the CPU seconds of the solve alone."""
    start = time.process_time()
    result = mi.solve(problem)
    seconds = time.process_time() - start
    return mi.verify(result), seconds


def run(seed: int, count: int, arms: Sequence[str] = tuple(ARMS)) -> dict[str, Any]:
    """The figures of ``count`` scenes of ``seed``, the arms in turn."""
    rng = np.random.default_rng(seed)
    loaded = {name: mi.Arm(ARMS[name][0], "tool", lock=ARMS[name][1] or None) for name in arms}
    rows = []
    for k in range(count):
        name = arms[k % len(arms)]
        problem, arguments = scene(rng, loaded[name], name)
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
                "arm": name,
                "obstacles": len(problem.obstacles),
                "status": whole.status.value,
                "how": _how(whole),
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


def _how(result: mi.Result) -> str:
    """Which of ``auto``'s stages gave the answer (docs/design.md §1.11): the obstacle-free
    solve's, the footprint-only one's, or the whole-body avoiding search's."""
    for stage in ("obstacle-free", "footprint-only"):
        if f"the {stage} answer, clear by" in result.message:
            return stage
    return "avoided"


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
        f"  time, whole body / no obstacles: medians {_ratio(rows, 50):.2f}, p90s {_ratio(rows, 90):.2f}, "
        f"maxima {_ratio(rows, 100):.2f}; scene by scene median "
        f"{np.median([r['seconds'] / r['free_seconds'] for r in rows]):.2f}",
    ]
    hows = Counter(r.get("how", "avoided") for r in rows)
    lines.append(f"  answers: {dict(hows)} (the stage of auto that gave each)")
    for name in sorted({r["arm"] for r in rows}):
        mine = [r for r in rows if r["arm"] == name]
        lines.append(
            f"  {name}: {sum(r['clear'] for r in mine)}/{len(mine)} clear, refuted "
            f"{sum(r['refuted'] for r in mine)}; time {_spread([r['seconds'] for r in mine])}; "
            f"no obstacles {_spread([r['free_seconds'] for r in mine])}; ratio of the medians "
            f"{_ratio(mine, 50):.2f}"
        )
    return lines


def _ratio(rows: Sequence[dict[str, Any]], percentile: float) -> float:
    """The whole-body time's percentile over the obstacle-free time's."""
    whole = np.percentile([r["seconds"] for r in rows], percentile)
    return float(whole / np.percentile([r["free_seconds"] for r in rows], percentile))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=SCENES)
    parser.add_argument("--seed", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--arms", nargs="+", choices=tuple(ARMS), default=list(DEFAULT_ARMS))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    runs = [run(seed, args.scenes, args.arms) for seed in args.seed]
    for run_ in runs:
        print("\n".join(report(run_)))
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
