"""Seeded benchmark on the shipped real arms with full-pose targets: how often ``auto`` is repeatable.

Run as ``python benchmarks/real_arms.py [--count N] [--seed S | --seeds 2026,7,11]
[--algorithms a,b] [--repeat K] [--cpu] [--reference-starts R] [--full-starts F]
[--refresh-reference] [--json OUT.json]``
(defaults: 45 problems, seed 2026, ``auto`` and ``pseudoinverse``, a reference of 2,048 starts of
the search and 2,048 of Newton on the full system, cached in ``benchmarks/reference/`` as
``robustness.py`` does; recompute it with ``--refresh-reference``).

The problems (:func:`random_problems`), in turn: the UR5 on a car (``length`` = 1, mount
``(0.2, 0, 0.5)``), the Panda on a unicycle (mount ``(0.1, 0, 0.4)``, fingers locked at 0.02) and
the Gen3-class arm on a car (mount ``(0.1, 0, 0.45)``), as in ``examples/``; harmonics 0 or 1 per
control, the default hyperbolic map (the first two joints coupled, the last uncoupled joints
held), joint limits enforced (the default).  A random start pose (x, y in [−3, 3] m, heading in
[−π, π]), joints uniform within their limits cut to [−π, π] with the coupled ones at least 0.3
from 0, λ0 as in ``robustness.py`` (the constant term of v in ±[1, 3]).  The target is the tool
*pose* (position and orientation, r = 6) of a hidden random configuration ``z* = (λ*, x*)``
(joints like the start's, the constant term of v* in [−3, 3] m/s), so every problem is
reachable within the limits by construction.

The table is ``robustness.py``'s: success (converged, verified error ≤ 1e-9), repeatable, and
repeatable among the problems where a repeatable solution is known to exist (a long search of the
start's level found one, or an algorithm returned one), with median, p90, p99 and max solve time.
Nothing is asserted on wall-clock times.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import mobile_ik as mi

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robustness as rb

ROOT = Path(__file__).resolve().parent.parent

#: name: (URDF, platform, platform options, mount, lock)
ARMS: dict[str, tuple[Path, str, dict[str, float], tuple[float, float, float], dict[str, float]]] = {
    "UR5": (ROOT / "urdf" / "ur5.urdf", "car", {"length": 1.0}, (0.2, 0.0, 0.5), {}),
    "Panda": (
        ROOT / "urdf" / "panda.urdf",
        "unicycle",
        {},
        (0.1, 0.0, 0.4),
        {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
    ),
    "Gen3": (ROOT / "urdf" / "gen3.urdf", "car", {"length": 1.0}, (0.1, 0.0, 0.45), {}),
}
STATES = {"car": 4, "unicycle": 3}
DEFAULT_COUNT = 45
DEFAULT_SEED = 2026
DEFAULT_ALGORITHMS = ("auto", "pseudoinverse")
#: Starts of the reference search of each start's level (then Newton on the full system from
#: as many on-level starts where it finds none: ``robustness.reference``).
REFERENCE_STARTS = 2048
POSITION_RANGE = 3.0  # m, start x and y
POLE_MARGIN = 0.3  # rad, least |x_j| of a coupled joint
TARGET_SPEED = 3.0  # m/s, bound on the constant term of v in λ*


def _joints(rng: np.random.Generator, arm: mi.Arm, coupled: Sequence[int]) -> np.ndarray:
    """Joints uniform within the limits cut to [−π, π], the coupled ones at least
    :data:`POLE_MARGIN` from 0 (redrawn until they are)."""
    lower, upper = np.maximum(arm.lower, -math.pi), np.minimum(arm.upper, math.pi)
    while True:
        x = rng.uniform(lower, upper)
        if all(abs(x[j]) >= POLE_MARGIN for j in coupled):
            return x


def random_problems(count: int, seed: int) -> list[rb.Case]:
    """``count`` random reachable pose problems, cycling through :data:`ARMS`, the same for the
    same ``seed`` (a draw whose start or hidden configuration cannot be integrated is redrawn)."""
    rng = np.random.default_rng(seed)
    arms = {name: mi.Arm(urdf, "tool", lock=lock) for name, (urdf, _, _, _, lock) in ARMS.items()}
    names = tuple(ARMS)
    cases: list[rb.Case] = []
    while len(cases) < count:
        name = names[len(cases) % len(names)]
        _, platform, options, mount, _ = ARMS[name]
        arm = arms[name]
        for _attempt in range(rb.MAX_DRAWS):
            harmonics = tuple(int(h) for h in rng.integers(0, 2, size=2))
            basis = mi.FourierBasis(harmonics, 1.0)
            q0 = np.zeros(STATES[platform])
            q0[:2] = rng.uniform(-POSITION_RANGE, POSITION_RANGE, size=2)
            q0[2] = rng.uniform(-math.pi, math.pi)
            coupled = (0, 1)
            x0 = _joints(rng, arm, coupled)
            lambda0 = rb._coefficients(
                rng, basis, rng.choice([-1.0, 1.0]) * rng.uniform(*rb.START_SPEED), 1.0
            )
            lam_star = rb._coefficients(rng, basis, rng.uniform(-TARGET_SPEED, TARGET_SPEED), 1.0)
            z_star = np.concatenate([lam_star, _joints(rng, arm, coupled)])
            arguments = {
                "platform": platform,
                "platform_options": options,
                "q0": q0,
                "urdf": arm,
                "x0": x0,
                "harmonics": harmonics,
                "lambda0": lambda0,
                "mount": mount,
            }
            try:  # the target pose is K(z*) by the problem's own kinematics (a placeholder first)
                draft = mi.Problem.create(**arguments, target=np.zeros(3), quaternion=(0.0, 0.0, 0.0, 1.0))
                kin = draft.kinematics()
                kin.evaluate(draft.z0)
                goal = kin.evaluate(z_star)
            except (mi.ProblemError, mi.IntegrationError):
                continue
            problem = mi.Problem.create(**arguments, target=goal.y, rotation=goal.rotation)
            cases.append(rb.Case(f"{platform}/{name}/{harmonics}", problem, z_star))
            break
        else:
            raise RuntimeError(f"{rb.MAX_DRAWS} draws in a row were refused (seed {seed}, case {len(cases)})")
    return cases


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--count", type=int, default=DEFAULT_COUNT, help=f"problems (default {DEFAULT_COUNT})"
    )
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"seed (default {DEFAULT_SEED})")
    parser.add_argument(
        "--seeds", type=rb.seeds_argument, help="comma-separated seeds, one problem set each (e.g. 2026,7,11)"
    )
    parser.add_argument("--algorithms", help=f"comma-separated (default {','.join(DEFAULT_ALGORITHMS)})")
    parser.add_argument(
        "--repeat", type=int, default=1, help="runs of every solve, timed by the least (default 1)"
    )
    rb.reference_arguments(parser, REFERENCE_STARTS)
    parser.add_argument("--json", type=Path, help="also write the figures and every solve to this JSON file")
    args = parser.parse_args(argv)
    if args.count < 1 or args.repeat < 1 or args.reference_starts < 0 or (args.full_starts or 0) < 0:
        parser.error(
            "--count and --repeat must be at least 1, --reference-starts and --full-starts at least 0"
        )
    names = rb.chosen_algorithms(parser, args.algorithms, DEFAULT_ALGORITHMS)
    everything = [_one_seed(args, names, seed) for seed in args.seeds or [args.seed]]
    rb.write_seeds(args.json, everything)
    return 0


def _one_seed(args: argparse.Namespace, names: Sequence[str], seed: int) -> dict[str, object]:
    """The benchmark on one seed's problems: the table printed; what ``rb.to_json`` gives."""
    start = time.perf_counter()
    cases = random_problems(args.count, seed)
    summaries: dict[str, rb.Summary] = {}
    if args.cpu:  # interleaved, CPU time
        began = time.perf_counter()
        summaries = rb.run(cases, names, repeat=args.repeat, cpu=True)
        print(
            f"{', '.join(names)}: {len(cases)} problems in {time.perf_counter() - began:.1f} s",
            file=sys.stderr,
        )
    for name in [] if args.cpu else names:
        began = time.perf_counter()
        summaries.update(rb.run(cases, [name], repeat=args.repeat))
        print(f"{name}: {len(cases)} solves in {time.perf_counter() - began:.1f} s", file=sys.stderr)
    found = []
    full = rb.full_starts_for("real_arms", seed, len(cases), args.reference_starts, args.full_starts)
    if args.reference_starts:
        cache = rb.reference_cache("real_arms", seed, len(cases), args.reference_starts, full)
        if args.refresh_reference and cache.is_file():
            cache.unlink()
        found = rb.reference(cases, args.reference_starts, full, cache)
    known = rb.known_repeatable(summaries, found)
    print(f"## seed {seed}")
    print()
    print(rb.table(summaries, known))
    print()
    if rb.ratios(summaries):
        print(rb.ratios(summaries))
        print()
    print(
        f"{len(cases)} random reachable pose problems, seed {seed} (UR5 + car, Panda + unicycle, "
        f"Gen3 + car; harmonics 0–1, limits enforced); a repeatable solution is known to exist on "
        f"{sum(known)} (the reference — {args.reference_starts} starts of the search, then "
        f"{full} of Newton on the full system — found one on {sum(found)}); "
        f"wall {time.perf_counter() - start:.1f} s"
    )
    print()
    return rb.to_json(cases, summaries, seed, found)


if __name__ == "__main__":
    sys.exit(main())
