"""Seeded obstacle benchmark (issue 19, item 8): random reachable problems with obstacles across the route.

Run as ``python benchmarks/obstacles.py [--problems N] [--seed S] [--repeat K]
[--reference-starts R] [--json OUT.json]`` (defaults: 20 problems per family, seed 2026, 3 runs
of every solve, a reference of 40 starts).

The problems (:func:`random_problems`), two families of ``N`` each: one harmonic per control,
and constant controls (harmonics 0).  A car (``length`` = 1) or a unicycle carrying the RTR arm
(``urdf/rtr.urdf``), footprint radius 0.4 m, a random start pose (x, y in [−10, 10] m, heading
in [−π, π], steering 0), joints away from 0 and random ``λ0`` drawn as
``benchmarks/robustness.py`` draws them.  The target is the tool position ``K(z*)`` of a hidden
random configuration ``z*`` (the constant term of v* in ±[4, 12] m/s over T = 1 s), redrawn
until the target's (x, y) lies 6–9 m from the start's: every problem is reachable without
obstacles.  Then 1–3 obstacles are put across the straight route from the start's (x, y) to the
target's: each a disc of radius 0.4–1 m or (one in three) an axis-aligned box of half-sides
0.35–0.9 m, centred on the segment at a random fraction of its length and at most 0.25 m off it.
An obstacle is redrawn where it would come within 0.2 m of the start's footprint or within
1.9 m of the target's (x, y) (the arm's horizontal reach, 1.5 m, plus the footprint: every
platform pose from which the arm reaches the target is clear).

Each problem is solved by ``auto`` at its defaults, with its obstacles and without them (the same
problem minus its obstacles), each solve run ``--repeat`` times (timed by the least
``result.seconds``; the iterates must agree bit for bit), and verified by :func:`mobile_ik.verify`.
A problem is *solved clear* when the status is converged, the verified error ≤ 1e-9 and the
verified clearance (2,001 instants of the independent integration) ≥ 0; *refuted* when the solve
said converged but the verification did not confirm it (it must never happen).  The
obstacle-free answer's motion is checked against the obstacles at 1,001 instants
(:func:`mobile_ik.simulate`): a negative clearance is a *crossing*, what an answer without
obstacle handling would have done.

Where ``auto`` does not end clear, the reference (:func:`reference`) says whether a clear
solution exists: a crude multi-start least squares (:func:`scipy.optimize.least_squares`) on the
tool error at T and the footprint's penetration of the obstacles (and, for the car, the steering
angle's excess over its bound) at 300 instants of its own integration (cumulative Simpson
quadrature of the platform's equations, :class:`_Residual`), from ``z*``, ``z0`` and seeded
random starts; a start succeeds when the re-check by :func:`mobile_ik.simulate` (1,001 instants)
gives a tool error < 1e-6, a clearance ≥ 0 and the car's steering within its bound.
A reference that finds none proves nothing; it says "no clear solution found in R starts".
Nothing is asserted on wall-clock times.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform as host
import re
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

import mobile_ik as mi
from mobile_ik.obstacles import centres, clearance, signed_distances

sys.path.insert(0, str(Path(__file__).resolve().parent))
import robustness as rb  # the joints and coefficients are drawn as there

ROOT = Path(__file__).resolve().parent.parent
RTR = ROOT / "urdf" / "rtr.urdf"
PLATFORMS = ("car", "unicycle")
STATES = {"car": 4, "unicycle": 3}
CAR_LENGTH = 1.0
#: The two families: harmonics per control.
FAMILIES = {"one harmonic": 1, "constant": 0}

DEFAULT_PROBLEMS = 20
DEFAULT_SEED = 2026
#: Runs of every solve; its time is the least (the results must be identical, bit for bit).
DEFAULT_REPEAT = 3
#: Starts of the reference least squares (:func:`reference`), z* and z0 among them.
REFERENCE_STARTS = 40
#: A converged solve succeeds when its independently verified error is at most this.
SUCCESS_ERROR = 1e-9
#: A reference start succeeds when its re-checked tool error is below this (metres).
REFERENCE_ERROR = 1e-6
#: Draws of one case, or of one obstacle, before the generator gives up.
MAX_DRAWS = 200

#: The start and hidden-configuration distributions (see the module docstring).
POSITION_RANGE = 10.0  # m, start x and y
START_SPEED = (1.0, 3.0)  # m/s, |constant term of v| in λ0
TARGET_SPEED = (4.0, 12.0)  # m/s, |constant term of v| in λ*
TARGET_V_HARMONIC = 2.0  # m/s, bound on v's harmonic terms in λ*
DISTANCE = (6.0, 9.0)  # m, from the start's (x, y) to the target's

#: The obstacles (see the module docstring).
FOOTPRINT = 0.4  # m, the platform's footprint radius
OBSTACLES = (1, 3)  # how many per problem
DISC_RADIUS = (0.4, 1.0)  # m
BOX_HALF_SIDE = (0.35, 0.9)  # m
BOX_SHARE = 1.0 / 3.0  # of the obstacles, boxes
OFFSET = 0.25  # m, largest distance of an obstacle's centre from the straight route
START_GAP = 0.2  # m, least distance from the start's footprint to an obstacle
ARM_REACH = 1.5  # m, the RTR arm's horizontal reach (l2 + l3)
TARGET_GAP = ARM_REACH + FOOTPRINT  # m, least distance from the target's (x, y) to an obstacle

#: The reference's penalty: the footprint kept this much farther than it must (so a zero
#: residual is clear by a margin), the penetration's weight, its samples, its integration.
REFERENCE_MARGIN = 0.01
REFERENCE_WEIGHT = 100.0
REFERENCE_SAMPLES = 300
REFERENCE_GRID = 1 + 7 * REFERENCE_SAMPLES
#: Evaluations of the residual by one least-squares run (those of its finite-difference Jacobian not counted).
REFERENCE_EVALUATIONS = 100
#: Instants of the re-checks of the obstacle-free answers and of the reference's solutions.
CHECK_SAMPLES = 1001

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Case:
    """One random reachable problem with obstacles, the same without, and the hidden configuration.

    Attributes:
        label: ``family/platform/obstacles``, e.g. ``"one harmonic/car/2 (1 box)"``.
        family: a key of :data:`FAMILIES`.
        problem: the problem with its obstacles (target ``K(z*)``).
        free: the same problem without obstacles.
        z_star: the hidden configuration ``(λ*, x*)``.
    """

    label: str
    family: str
    problem: mi.Problem
    free: mi.Problem
    z_star: FloatArray


# -- the problems -------------------------------------------------------------------------


def _signed(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    """A random sign times a magnitude uniform in ``bounds``."""
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(*bounds))


def _obstacle(rng: np.random.Generator, start: FloatArray, target: FloatArray) -> mi.Disc | mi.Box:
    """One obstacle across the segment from ``start`` to ``target`` (x, y), clear of both ends
    (:data:`START_GAP` from the start's footprint, :data:`TARGET_GAP` from the target).

    Raises:
        RuntimeError: :data:`MAX_DRAWS` draws in a row came too near an end.
    """
    route = target - start
    length = float(np.hypot(*route))
    along = route / length
    normal = np.array([-along[1], along[0]])
    box = bool(rng.random() < BOX_SHARE)
    for _ in range(MAX_DRAWS):
        centre = start + rng.uniform(0.0, 1.0) * route + rng.uniform(-OFFSET, OFFSET) * normal
        shape: mi.Disc | mi.Box
        if box:
            half = rng.uniform(*BOX_HALF_SIDE, size=2)
            shape = mi.Box(tuple(centre - half), tuple(centre + half))
        else:
            shape = mi.Disc(tuple(centre), float(rng.uniform(*DISC_RADIUS)))
        d_start, d_target = signed_distances([shape], np.array([start, target]))[:, 0]
        if d_start >= FOOTPRINT + START_GAP and d_target >= TARGET_GAP:
            return shape
    raise RuntimeError(f"no obstacle clear of both ends of a {length:.3g} m route in {MAX_DRAWS} draws")


def _draw(rng: np.random.Generator, arm: mi.Arm, harmonics: int) -> tuple[dict[str, Any], FloatArray]:
    """One problem's arguments to :meth:`mobile_ik.Problem.create` (target ``K(z*)``, 6–9 m
    from the start, no obstacles yet) and ``z*``.

    Raises:
        ProblemError, IntegrationError: a start to be redrawn.
        RuntimeError: no hidden configuration put the target 6–9 m away.
    """
    name = PLATFORMS[int(rng.integers(len(PLATFORMS)))]
    basis = mi.FourierBasis((harmonics, harmonics), 1.0)
    q0 = np.zeros(STATES[name])
    q0[:2] = rng.uniform(-POSITION_RANGE, POSITION_RANGE, size=2)
    q0[2] = rng.uniform(-math.pi, math.pi)  # the car's steering angle q0[3] stays 0
    options: dict[str, Any] = {"radius": FOOTPRINT}
    if name == "car":
        options["length"] = CAR_LENGTH
    arguments: dict[str, Any] = {
        "platform": name,
        "platform_options": options,
        "q0": q0,
        "urdf": arm,
        "x0": rb._joints(rng, arm.p),
        "harmonics": basis.harmonics,
        "lambda0": rb._coefficients(rng, basis, _signed(rng, START_SPEED), rb.COEFFICIENT_RANGE),
    }
    draft = mi.Problem.create(**arguments, target=np.zeros(3))
    kin = draft.kinematics()
    kin.evaluate(draft.z0)  # a start the solver could not integrate is redrawn
    for _ in range(MAX_DRAWS):
        lam = rb._coefficients(rng, basis, _signed(rng, TARGET_SPEED), TARGET_V_HARMONIC)
        z_star = np.concatenate([lam, rb._joints(rng, arm.p)])
        target = kin.evaluate(z_star).y
        if DISTANCE[0] <= np.hypot(*(target[:2] - q0[:2])) <= DISTANCE[1]:
            return {**arguments, "target": target}, z_star
    raise RuntimeError(f"no hidden configuration put the target {DISTANCE} m away in {MAX_DRAWS} draws")


def _case(rng: np.random.Generator, arm: mi.Arm, family: str) -> Case:
    """One case of ``family``; raises ProblemError, IntegrationError or RuntimeError for a redraw."""
    arguments, z_star = _draw(rng, arm, FAMILIES[family])
    start, target = np.asarray(arguments["q0"][:2]), np.asarray(arguments["target"][:2])
    count = int(rng.integers(OBSTACLES[0], OBSTACLES[1] + 1))
    shapes = [_obstacle(rng, start, target) for _ in range(count)]
    problem = mi.Problem.create(**arguments, obstacles=shapes)
    free = mi.Problem.create(**arguments)
    boxes = sum(isinstance(s, mi.Box) for s in shapes)
    label = f"{family}/{arguments['platform']}/{count}" + (f" ({boxes} box)" if boxes else "")
    return Case(label, family, problem, free, z_star)


def random_problems(count: int, seed: int) -> list[Case]:
    """``count`` random reachable obstacle problems per family (:data:`FAMILIES`, one family after
    the other), the same for the same ``seed``.

    A draw that :meth:`mobile_ik.Problem.create` refuses, whose start cannot be integrated, or
    whose target or obstacles cannot be placed as stated, is redrawn from the same generator.

    Raises:
        RuntimeError: :data:`MAX_DRAWS` draws in a row were refused.
    """
    rng = np.random.default_rng(seed)
    arm = mi.Arm(RTR, "tool")
    cases: list[Case] = []
    for family in FAMILIES:
        for _ in range(count):
            for _attempt in range(MAX_DRAWS):
                try:
                    cases.append(_case(rng, arm, family))
                    break
                except (mi.ProblemError, mi.IntegrationError, RuntimeError):
                    continue
            else:
                raise RuntimeError(
                    f"{MAX_DRAWS} draws in a row were refused (seed {seed}, case {len(cases)})"
                )
    return cases


# -- the runs -----------------------------------------------------------------------------

_NAMED = re.compile(r"obstacle \d+ \((disc|box) ")


@dataclass(frozen=True)
class Outcome:
    """One problem solved by ``auto`` with and without its obstacles.

    Attributes:
        label: the case's label.
        family: the case's family.
        status: the verified result's status, or ``"refused: <error>"`` when solve raised.
        solved_status: the status the solve returned (before verification).
        verified_error: ``result.verified_error`` (NaN where it could not be verified).
        verified_clearance: ``result.verified_clearance.distance`` (NaN where none).
        seconds: the least ``result.seconds`` of the runs (NaN when solve raised).
        repeatable: ``result.repeatable``.
        message: the result's message, or the error's.
        free_status: the status of the verified obstacle-free solve.
        free_seconds: its least ``result.seconds``.
        free_repeatable: its ``result.repeatable``.
        free_clearance: the obstacle-free answer's clearance of the obstacles (1,001 instants of
            :func:`mobile_ik.simulate`; NaN where it could not be integrated).
    """

    label: str
    family: str
    status: str
    solved_status: str
    verified_error: float
    verified_clearance: float
    seconds: float
    repeatable: bool
    message: str
    free_status: str
    free_seconds: float
    free_repeatable: bool
    free_clearance: float

    @property
    def clear(self) -> bool:
        """Converged, verified to :data:`SUCCESS_ERROR`, and clear by the independent check."""
        return (
            self.status == mi.Status.CONVERGED
            and self.verified_error <= SUCCESS_ERROR
            and self.verified_clearance >= 0.0
        )

    @property
    def blocked(self) -> bool:
        return self.status == mi.Status.BLOCKED

    @property
    def named(self) -> bool:
        """Blocked, and the message names the obstacle (its index and shape)."""
        return self.blocked and _NAMED.search(self.message) is not None

    @property
    def refuted(self) -> bool:
        """The solve said converged; the independent check found an error > 1e-9 or a crossing."""
        return self.solved_status == mi.Status.CONVERGED and not self.clear

    @property
    def crossing(self) -> bool:
        """The solve said converged, and the independent check finds the footprint inside an
        obstacle (``verify`` then says blocked; it must never happen)."""
        return self.solved_status == mi.Status.CONVERGED and self.verified_clearance < 0.0

    @property
    def free_crossing(self) -> bool:
        """The obstacle-free answer converged and its motion enters an obstacle."""
        return self.free_status == mi.Status.CONVERGED and self.free_clearance < 0.0


def _solve(problem: mi.Problem, repeat: int) -> tuple[mi.Result, float, str]:
    """``auto`` on ``problem`` ``repeat`` times: the verified result, the least time, the status
    the solve returned.

    Raises:
        RuntimeError: a repeat gave other iterates than the first.
    """
    result = mi.solve(problem)
    seconds = result.seconds
    for _ in range(repeat - 1):
        again = mi.solve(problem)
        if not (again.iterations == result.iterations and np.array_equal(again.iterates, result.iterates)):
            raise RuntimeError("a repeated solve gave other iterates")
        seconds = min(seconds, again.seconds)
    return mi.verify(result), float(seconds), result.status.value


def motion_clearance(problem: mi.Problem, z: FloatArray, samples: int = CHECK_SAMPLES) -> float:
    """The footprint's least distance to ``problem``'s obstacles over the motion at ``z``
    (:func:`mobile_ik.simulate` at ``samples`` instants; NaN where it cannot be integrated)."""
    try:
        t, qs, _ = mi.simulate(problem, z, samples)
    except mi.IntegrationError:
        return math.nan
    return clearance(problem.obstacles, problem.footprint, t, centres(problem.platform, qs)).distance


def solve_case(case: Case, repeat: int = 1) -> Outcome:
    """Solve one case with and without its obstacles (see the module docstring)."""
    nan = math.nan
    try:
        result, seconds, solved = _solve(case.problem, repeat)
    except mi.MobileIKError as exc:
        status = f"refused: {type(exc).__name__}"
        result, seconds, solved = None, nan, status
        message = str(exc)
    free, free_seconds, _ = _solve(case.free, repeat)
    gap = result.verified_clearance if result is not None else None
    return Outcome(
        label=case.label,
        family=case.family,
        status=solved if result is None else result.status.value,
        solved_status=solved,
        verified_error=nan if result is None or result.verified_error is None else result.verified_error,
        verified_clearance=nan if gap is None else gap.distance,
        seconds=seconds,
        repeatable=bool(result is not None and result.repeatable),
        message=message if result is None else result.message,
        free_status=free.status.value,
        free_seconds=free_seconds,
        free_repeatable=bool(free.converged and free.repeatable),
        free_clearance=motion_clearance(case.problem, free.z),
    )


# -- the reference ------------------------------------------------------------------------


class _Residual:
    """The reference's residual at ``z``: the tool error at T (3), and ``√(w/N)`` times the
    footprint's penetration ``max(0, ρ − d_k(p(t_i)))`` of every obstacle and, for the car, the
    steering angle's excess ``max(0, |φ| − φ_max + margin)``, at ``N`` instants.

    ``ρ`` is the radius plus :data:`REFERENCE_MARGIN`.  The motion is its own: the platform's
    equations (the car's ``φ̇ = u₂``, ``θ̇ = v sin φ / length``, ``ẋ = v cos θ cos φ``,
    ``ẏ = v sin θ cos φ``; the unicycle's ``θ̇ = ω``, ``ẋ = v cos θ``, ``ẏ = v sin θ``) integrated
    one after the other by cumulative Simpson quadrature on :data:`REFERENCE_GRID` instants, no
    part of mobile_ik's integrators; the footprint's centre is the platform's (x, y) (the
    problems' mount is at the reference point).
    """

    def __init__(self, problem: mi.Problem) -> None:
        self.problem = problem
        basis = problem.basis
        self.car = problem.platform.name == "car"
        self.grid = np.linspace(0.0, basis.horizon, REFERENCE_GRID)
        self.step = float(self.grid[1])
        rows = np.array([basis.row(float(t)) for t in self.grid])
        self.blocks = [(rows[:, basis.block(i)], basis.block(i)) for i in range(basis.m)]
        stride = (REFERENCE_GRID - 1) // REFERENCE_SAMPLES
        self.picks = np.arange(0, REFERENCE_GRID, stride)
        self.reach = problem.footprint + REFERENCE_MARGIN
        self.steering = problem.state_bounds()["phi"][1] - REFERENCE_MARGIN if self.car else math.inf
        self.scale = math.sqrt(REFERENCE_WEIGHT / self.picks.size)

    def _integral(self, rate: FloatArray, start: float) -> FloatArray:
        """``start + ∫₀ᵗ rate``: on each step the integral of the parabola through it and its
        neighbour (Simpson's rule split in two, ``h/12 (5 f₀ + 8 f₁ − f₂)``; error O(h⁴) a step)."""
        steps = np.empty(rate.size - 1)
        steps[:-1] = 5.0 * rate[:-2] + 8.0 * rate[1:-1] - rate[2:]
        steps[-1] = -rate[-3] + 8.0 * rate[-2] + 5.0 * rate[-1]
        out = np.empty(rate.size)
        out[0] = start
        np.cumsum(steps * (self.step / 12.0), out=out[1:])
        out[1:] += start
        return out

    def motion(self, lam: FloatArray) -> FloatArray:
        """The platform states at :attr:`grid`, shape (len(grid), n)."""
        v, u = (rows @ lam[block] for rows, block in self.blocks)
        q0 = self.problem.q0
        if self.car:
            length = float(self.problem.platform.values["length"])
            phi = self._integral(u, float(q0[3]))
            theta = self._integral(v * np.sin(phi) / length, float(q0[2]))
            speed = v * np.cos(phi)
        else:
            theta, speed = self._integral(u, float(q0[2])), v
        x = self._integral(speed * np.cos(theta), float(q0[0]))
        y = self._integral(speed * np.sin(theta), float(q0[1]))
        return np.column_stack([x, y, theta] + ([phi] if self.car else []))

    def __call__(self, z: FloatArray) -> FloatArray:
        problem = self.problem
        s = problem.basis.size
        with np.errstate(all="ignore"):
            qs = self.motion(z[:s])
            tool = problem.manipulator.tool_positions(qs[-1:], z[s:])[0]
            sampled = qs[self.picks]
            depth = self.reach - signed_distances(problem.obstacles, sampled[:, :2])
            parts = [tool - problem.target, self.scale * np.maximum(depth, 0.0).ravel()]
            if self.car:
                parts.append(self.scale * np.maximum(np.abs(sampled[:, 3]) - self.steering, 0.0))
            out = np.concatenate(parts)
        return out if np.isfinite(out).all() else np.full(out.size, 1e6)


@dataclass(frozen=True)
class Reference:
    """What the reference found on one case.

    Attributes:
        found: a start ended clear (tool error < :data:`REFERENCE_ERROR`, clearance ≥ 0).
        starts: the starts tried (it stops at the first success).
        error: the re-checked tool error of the success, or of the start with the least
            penetration-and-error residual.
        clearance: its re-checked clearance (metres).
        seconds: wall time of the search.
    """

    found: bool
    starts: int
    error: float
    clearance: float
    seconds: float


def _starts(case: Case, rng: np.random.Generator, count: int) -> list[FloatArray]:
    """``z*``, ``z0``, then random ``(λ, x)``: v's constant term in ±12 m/s, every other
    coefficient in ±3, joints in ±2."""
    basis = case.problem.basis
    out = [case.z_star, case.problem.z0]
    while len(out) < count:
        lam = rng.uniform(-3.0, 3.0, size=basis.size)
        lam[0] = rng.uniform(-12.0, 12.0)
        out.append(np.concatenate([lam, rng.uniform(-2.0, 2.0, size=case.problem.arm.p)]))
    return out[:count]


def recheck(problem: mi.Problem, z: FloatArray) -> tuple[float, float]:
    """The tool error at T and the clearance of the motion at ``z`` by :func:`mobile_ik.simulate`
    at :data:`CHECK_SAMPLES` instants; the clearance is −∞ where a platform state leaves its
    bound (the car's steering) and NaN where the motion cannot be integrated."""
    try:
        t, qs, ys = mi.simulate(problem, z, CHECK_SAMPLES)
    except mi.IntegrationError:
        return math.nan, math.nan
    error = float(np.linalg.norm(ys[-1] - problem.target))
    gap = clearance(problem.obstacles, problem.footprint, t, centres(problem.platform, qs)).distance
    if problem.platform.name == "car" and np.abs(qs[:, 3]).max() > problem.state_bounds()["phi"][1]:
        gap = -math.inf
    return error, gap


def reference(case: Case, starts: int, seed: int) -> Reference:
    """A crude multi-start least squares for a clear solution of ``case`` (module docstring)."""
    began = time.perf_counter()
    residual = _Residual(case.problem)
    rng = np.random.default_rng(seed)
    best = (math.inf, math.nan, math.nan)
    tried = 0
    for z in _starts(case, rng, starts):
        tried += 1
        fit = least_squares(residual, z, max_nfev=REFERENCE_EVALUATIONS, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        error, gap = recheck(case.problem, fit.x)
        if error < REFERENCE_ERROR and gap >= 0.0:
            return Reference(True, tried, error, gap, time.perf_counter() - began)
        if fit.cost < best[0]:
            best = (float(fit.cost), error, gap)
    return Reference(False, tried, best[1], best[2], time.perf_counter() - began)


# -- the report ---------------------------------------------------------------------------


def row(family: str, outcomes: Sequence[Outcome], references: dict[int, Reference]) -> dict[str, Any]:
    """The figures of one family (times in ms); ``references``: by the outcome's index in
    ``outcomes``, the reference of each problem ``auto`` did not solve clear."""
    ms = [o.seconds * 1e3 for o in outcomes]
    free_ms = [o.free_seconds * 1e3 for o in outcomes]
    others = Counter(o.status for o in outcomes if not (o.clear or o.blocked))
    median, free_median = rb._median(ms), rb._median(free_ms)
    return {
        "family": family,
        "problems": len(outcomes),
        "clear": sum(o.clear for o in outcomes),
        "blocked": sum(o.blocked for o in outcomes),
        "blocked_named": sum(o.named for o in outcomes),
        "others": dict(others.most_common()),
        "repeatable": sum(o.clear and o.repeatable for o in outcomes),
        "refuted": sum(o.refuted for o in outcomes),
        "crossings": sum(o.crossing for o in outcomes),
        "median_ms": median,
        "p90_ms": rb._p90(ms),
        "max_ms": max((m for m in ms if math.isfinite(m)), default=math.nan),
        "free_converged": sum(o.free_status == mi.Status.CONVERGED for o in outcomes),
        "free_repeatable": sum(o.free_status == mi.Status.CONVERGED and o.free_repeatable for o in outcomes),
        "free_median_ms": free_median,
        "ratio": median / free_median if free_median > 0 else math.nan,
        "free_crossings": sum(o.free_crossing for o in outcomes),
        "not_clear": len(references),
        "reference_found": sum(r.found for r in references.values()),
    }


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The Markdown table, one row per family."""
    lines = [
        "| controls | problems | solved clear | blocked (obstacle named) | other statuses | repeatable "
        "| refuted | median ms | p90 ms | max ms | without obstacles: converged (repeatable) "
        "| median ms without obstacles | ratio | answers without obstacles that cross one "
        "| reference: clear solution found where auto is not clear |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        n = r["problems"]
        others = ", ".join(f"{k} {v}" for k, v in r["others"].items()) or "none"
        lines.append(
            f"| {r['family']} | {n} | {r['clear']}/{n} ({100 * r['clear'] / n:.0f} %) "
            f"| {r['blocked']} ({r['blocked_named']}) | {others} | {r['repeatable']} | {r['refuted']} "
            f"| {rb._number(r['median_ms'])} | {rb._number(r['p90_ms'])} | {rb._number(r['max_ms'])} "
            f"| {r['free_converged']} ({r['free_repeatable']}) "
            f"| {rb._number(r['free_median_ms'])} | {rb._number(r['ratio'], 2)}× "
            f"| {r['free_crossings']}/{r['free_converged']} | {r['reference_found']}/{r['not_clear']} |"
        )
    return "\n".join(lines)


def details(outcomes: Sequence[Outcome], references: dict[int, Reference]) -> str:
    """One line per problem ``auto`` did not solve clear: status, message, the reference's verdict."""
    lines = []
    for i, o in enumerate(outcomes):
        if o.clear:
            continue
        ref = references.get(i)
        if ref is None:
            verdict = "reference not run"
        elif ref.found:
            verdict = (
                f"reference: clear solution found at start {ref.starts} (clearance {ref.clearance:.3g} m)"
            )
        else:
            verdict = (
                f"reference: no clear solution found in {ref.starts} starts of an independent least squares "
                f"(best: error {rb._number(ref.error)} m, clearance {rb._number(ref.clearance)} m)"
            )
        lines.append(f"- problem {i} ({o.label}): {o.status} — {o.message} — {verdict}")
    return "\n".join(lines)


def summary(rows: Sequence[dict[str, Any]], starts: int) -> str:
    """The figures against the issue's targets, one line each."""
    harmonic, constant = rows
    others = ", ".join(f"{v} {k}" for k, v in constant["others"].items()) or "none other"
    lines = [
        f"- With one harmonic per control: {harmonic['clear']}/{harmonic['problems']} solved clear "
        f"({100 * harmonic['clear'] / harmonic['problems']:.0f} %; target ≥ 95 %).",
        f"- With constant controls: {constant['clear']} clear, {constant['blocked']} blocked "
        f"({constant['blocked_named']} naming the obstacle), {others}; "
        f"{constant['crossings']} converged answers crossing an obstacle (target 0).",
        f"- Refuted (converged, but the dense independent check disagrees): "
        f"{sum(r['refuted'] for r in rows)} (target 0).",
    ]
    for r in rows:
        lines.append(
            f"- {r['family']}: median {rb._number(r['median_ms'])} ms with obstacles, "
            f"{rb._number(r['free_median_ms'])} ms without ({rb._number(r['ratio'], 2)}×; target ≤ 10×); "
            f"{r['free_crossings']} of the {r['free_converged']} obstacle-free answers cross an obstacle."
        )
        if starts:
            lines.append(
                f"- {r['family']}: the reference found a clear solution on {r['reference_found']} of the "
                f"{r['not_clear']} problems auto did not solve clear (auto's misses); on the other "
                f"{r['not_clear'] - r['reference_found']}, no clear solution found in {starts} starts of "
                "an independent least squares."
            )
    return "\n".join(lines)


def description(count: int, seed: int, wall: float, repeat: int, starts: int) -> str:
    """One line: the machine and the problem set."""
    return (
        f"{count} problems per family, seed {seed} (car/unicycle × RTR arm, start 6–9 m from the target, "
        f"1–3 obstacles across the route, footprint {FOOTPRINT} m; auto at its defaults, each solve timed "
        f"as the least of {repeat} identical runs; reference {starts} starts); {host.machine()} "
        f"{host.processor() or host.system()}, {os.cpu_count()} CPUs, Python {host.python_version()}, "
        f"NumPy {np.__version__}, mobile_ik {mi.__version__} ({revision()}); wall {wall:.1f} s"
    )


def revision() -> str:
    """``git describe --always --dirty`` of the source tree (``unknown`` outside a checkout)."""
    try:
        done = subprocess.run(
            ["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return done.stdout.strip() or "unknown"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--problems", type=int, default=DEFAULT_PROBLEMS, help="problems per family (default 20)"
    )
    parser.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help="seed of the problem set (default 2026)"
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=DEFAULT_REPEAT,
        help=f"run every solve this many times, timed by the least (default {DEFAULT_REPEAT})",
    )
    parser.add_argument(
        "--reference-starts",
        type=int,
        default=REFERENCE_STARTS,
        help=f"starts of the reference least squares (default {REFERENCE_STARTS}; 0: none)",
    )
    parser.add_argument("--json", type=Path, help="also write the figures and every solve to this JSON file")
    args = parser.parse_args(argv)
    if args.problems < 1:
        parser.error(f"--problems: must be at least 1, got {args.problems}")
    if args.repeat < 1:
        parser.error(f"--repeat: must be at least 1, got {args.repeat}")
    if args.reference_starts < 0:
        parser.error(f"--reference-starts: must be at least 0, got {args.reference_starts}")
    start = time.perf_counter()
    cases = random_problems(args.problems, args.seed)
    outcomes = [solve_case(case, args.repeat) for case in cases]
    print(f"auto: {2 * len(cases)} problems solved in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    began = time.perf_counter()
    references: dict[int, Reference] = {}
    if args.reference_starts:
        for i, (case, o) in enumerate(zip(cases, outcomes)):
            if not o.clear:
                references[i] = reference(case, args.reference_starts, args.seed + i)
    print(f"reference: {len(references)} searches in {time.perf_counter() - began:.1f} s", file=sys.stderr)
    wall = time.perf_counter() - start
    rows = []
    for family in FAMILIES:
        picks = [i for i, o in enumerate(outcomes) if o.family == family]
        rows.append(
            row(
                family,
                [outcomes[i] for i in picks],
                {k: references[i] for k, i in enumerate(picks) if i in references},
            )
        )
    print(table(rows))
    print()
    print(summary(rows, args.reference_starts))
    print()
    print(description(args.problems, args.seed, wall, args.repeat, args.reference_starts))
    failed = details(outcomes, references)
    if failed:
        print()
        print("Problems not solved clear:")
        print()
        print(failed)
    if args.json is not None:
        data = {
            "problems": args.problems,
            "seed": args.seed,
            "families": rows,
            "solves": [
                {**o.__dict__, "clear": o.clear, "refuted": o.refuted, "free_crossing": o.free_crossing}
                | ({"reference": references[i].__dict__} if i in references else {})
                for i, o in enumerate(outcomes)
            ],
        }
        args.json.write_text(json.dumps(rb._json_safe(data), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
