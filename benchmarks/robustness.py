"""Seeded robustness benchmark: every algorithm on random reachable problems.

Run as ``python benchmarks/robustness.py [--count N] [--seed S | --seeds 2026,7,11] [--algorithms a,b]
[--repeat K] [--cpu] [--reference-starts R] [--full-starts F] [--refresh-reference] [--json OUT.json]``
(defaults: 200 problems, seed 2026, every algorithm in :data:`mobile_ik.ALGORITHMS`, 3 runs of
every solve, a reference of 2,048 starts of the search and 2,048 of Newton on the full system).
``--seeds`` gives one table per seed (issue 26 reports three: 2026 and 7, used while tuning, and
11, never looked at while tuning).

The reference (:func:`reference`) is cached in ``benchmarks/reference/`` per problem set (seed,
count, starts; the problems' fingerprint checked): a run reads it where it is there and writes it
where not.  Recompute it with ``python benchmarks/robustness.py --seeds 2026,7,11 --algorithms
pseudoinverse --repeat 1 --refresh-reference`` (about 10 CPU minutes a seed; the cached files for
seeds 7 and 11 were made with ``--full-starts 512``, the machine being shared; without
``--full-starts`` a run reads the cached reference of the most full-system starts).

The problems (:func:`random_problems`): a car (``length`` = 1) or a unicycle carrying the RTR
or the RRR arm (``urdf/``), 0 to 2 harmonics per control, a random start pose (x, y in
[−10, 10] m, heading in [−π, π], steering 0), joints away from 0 (|x_j| in [0.3, 2.0] rad or m,
random sign), random λ0 (uniform in [−1, 1], the constant term of v in ±[1, 3] so the platform
moves) and the default hyperbolic map.  The target is the tool position ``K(z*)`` of a hidden
random configuration ``z* = (λ*, x*)`` (the constant term of v* in [−12, 12] m/s over T = 1 s,
x* like x0), so every problem is reachable by construction.

Each algorithm runs with its defaults (``mi.solve(problem, algorithm=name)``); every converged
result is re-checked by :func:`mobile_ik.verify` (every result with ``--verify-all``).  A solve
succeeds when it converged and its verified error is at most 1e-9; a *false convergence* is a
converged status whose verified error is larger (it should never happen).  The table gives,
per algorithm, the success rate, the successes that are repeatable (final drift
``‖H(z) − H(z0)‖∞`` ≤ 1e-9), the repeatable successes among the problems where a repeatable
solution is known to exist (:func:`reference`: a long search of the start's level — 2,048 starts
of the reduced descent, then Newton on the full system from as many random on-level starts —
found one inside the enforced bounds, or an algorithm returned one), false convergences,
median, p90, p99 and max solve time (``result.seconds``, the least of the runs: they must agree bit
for bit, the spread is the machine's) and iterations over all solves, the median final drift
over the successes, and the failures by status.  A second table gives the successes, the
repeatable ones, the median time and the median final drift on the "Fig. 2-size" subset (car,
RTR arm, harmonics (0, 0)).
Nothing is asserted on wall-clock times.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import multiprocessing
import os
import platform as host
import re
import statistics
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import mobile_ik as mi
from mobile_ik.algorithms._design import design_ranges
from mobile_ik.algorithms.level_search import LARGEST_CONTROL

ROOT = Path(__file__).resolve().parent.parent
ARMS = {"RTR": ROOT / "urdf" / "rtr.urdf", "RRR": ROOT / "urdf" / "rrr.urdf"}
PLATFORMS = ("car", "unicycle")
STATES = {"car": 4, "unicycle": 3}
CAR_LENGTH = 1.0
MAX_HARMONICS = 2

DEFAULT_COUNT = 200
DEFAULT_SEED = 2026
#: Runs of every solve; its time is the least (the results must be identical, bit for bit).
DEFAULT_REPEAT = 3
#: A converged solve succeeds when its independently verified error is at most this.
SUCCESS_ERROR = 1e-9
#: Draws of one case before the generator gives up (a refused start is redrawn).
MAX_DRAWS = 100
#: Starts of the reference search (:func:`reference`); the default search tries 32.
REFERENCE_STARTS = 2048
#: On-level starts of the reference's Newton on the full system, where the search finds none,
#: its steps from each, and its generator's seed (:func:`full_newton`).
FULL_STARTS, FULL_ITERATIONS, FULL_SEED = 2048, 12, 26
#: The full-system Newton gives a start up where its controls exceed this (the default search's
#: starts have at most ``LARGEST_CONTROL``) or an integration needs more steps than this: a
#: runaway iterate, which would cost seconds.
FULL_CONTROL, FULL_MAX_STEPS = 200.0, 2000
#: Where the references are cached (:func:`reference`; ``--refresh-reference`` recomputes them).
REFERENCE_DIR = Path(__file__).resolve().parent / "reference"

#: The start and target distributions (see the module docstring).
POSITION_RANGE = 10.0  # m, start x and y
JOINT_RANGE = (0.3, 2.0)  # rad or m, |x_j| of x0 and x*
START_SPEED = (1.0, 3.0)  # m/s, |constant term of v| in λ0
TARGET_SPEED = 12.0  # m/s, bound on the constant term of v in λ*
TARGET_V_HARMONIC = 2.0  # m/s, bound on v's harmonic terms in λ*
COEFFICIENT_RANGE = 1.0  # every other coefficient of λ0 and λ*

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Case:
    """One random reachable problem and the hidden configuration that reaches its target.

    Attributes:
        label: ``platform/arm/harmonics``, e.g. ``"car/RTR/(0, 1)"``.
        problem: the problem (target ``K(z*)``).
        z_star: the hidden configuration ``(λ*, x*)``.
    """

    label: str
    problem: mi.Problem
    z_star: FloatArray

    @property
    def fig2_size(self) -> bool:
        """Car, RTR arm, constant controls: the size of the paper's Fig. 2 problem."""
        return self.label == "car/RTR/(0, 0)"


# -- the problems -------------------------------------------------------------------------


def _joints(rng: np.random.Generator, p: int) -> FloatArray:
    """``p`` joint values with |x_j| in :data:`JOINT_RANGE` and a random sign."""
    return rng.choice([-1.0, 1.0], size=p) * rng.uniform(*JOINT_RANGE, size=p)


def _coefficients(
    rng: np.random.Generator, basis: mi.FourierBasis, speed: float, harmonic: float
) -> FloatArray:
    """λ uniform in ±:data:`COEFFICIENT_RANGE`; v's constant term ``speed``, its harmonics ±``harmonic``."""
    lam = rng.uniform(-COEFFICIENT_RANGE, COEFFICIENT_RANGE, size=basis.size)
    v_size = 1 + 2 * basis.harmonics[0]  # control 0 is v on both platforms
    lam[1:v_size] = rng.uniform(-harmonic, harmonic, size=v_size - 1)
    lam[0] = speed
    return lam


def _draw(rng: np.random.Generator, arms: dict[str, mi.Arm]) -> Case:
    """One case; raises ProblemError or IntegrationError for a start to be redrawn."""
    name = PLATFORMS[int(rng.integers(len(PLATFORMS)))]
    arm_name = tuple(ARMS)[int(rng.integers(len(ARMS)))]
    arm = arms[arm_name]
    harmonics = tuple(int(h) for h in rng.integers(0, MAX_HARMONICS + 1, size=2))
    basis = mi.FourierBasis(harmonics, 1.0)
    q0 = np.zeros(STATES[name])
    q0[:2] = rng.uniform(-POSITION_RANGE, POSITION_RANGE, size=2)
    q0[2] = rng.uniform(-math.pi, math.pi)  # the car's steering angle q0[3] stays 0
    x0 = _joints(rng, arm.p)
    start_speed = rng.choice([-1.0, 1.0]) * rng.uniform(*START_SPEED)
    lambda0 = _coefficients(rng, basis, start_speed, COEFFICIENT_RANGE)
    z_star = np.concatenate(
        [
            _coefficients(rng, basis, rng.uniform(-TARGET_SPEED, TARGET_SPEED), TARGET_V_HARMONIC),
            _joints(rng, arm.p),
        ]
    )
    options = {"length": CAR_LENGTH} if name == "car" else {}
    # The target is K(z*) by the problem's own kinematics: a first build (placeholder
    # target 0) gives them, and also refuses a start outside the map's domain.
    draft = mi.Problem.create(
        platform=name,
        platform_options=options,
        q0=q0,
        urdf=arm,
        x0=x0,
        harmonics=harmonics,
        lambda0=lambda0,
        target=np.zeros(3),
    )
    kin = draft.kinematics()
    kin.evaluate(draft.z0)  # a start the solver could not integrate is redrawn
    target = kin.evaluate(z_star).y
    problem = draft.replace(target=target)
    return Case(f"{name}/{arm_name}/{harmonics}", problem, z_star)


def random_problems(count: int, seed: int) -> list[Case]:
    """``count`` random reachable problems, the same for the same ``seed``.

    A draw that :meth:`mobile_ik.Problem.create` refuses, or whose start or hidden
    configuration cannot be integrated, is redrawn from the same generator.

    Raises:
        RuntimeError: :data:`MAX_DRAWS` draws in a row were refused.
    """
    rng = np.random.default_rng(seed)
    arms = {name: mi.Arm(path, "tool") for name, path in ARMS.items()}
    cases: list[Case] = []
    for _ in range(count):
        for _attempt in range(MAX_DRAWS):
            try:
                cases.append(_draw(rng, arms))
                break
            except (mi.ProblemError, mi.IntegrationError):
                continue
        else:
            raise RuntimeError(f"{MAX_DRAWS} draws in a row were refused (seed {seed}, case {len(cases)})")
    return cases


# -- the runs -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """One solve of one case.

    Attributes:
        label: the case's label.
        status: the result's status, or ``"refused: <error>"`` when solve raised.
        result: the verified result (None when solve raised).
        verified_error: ``result.verified_error`` (NaN when it was not verified).
        seconds: ``result.seconds`` (NaN when solve raised).
        iterations: ``result.iterations`` (0 when solve raised).
        final_drift: ``‖H(z) − H(z0)‖∞`` at the returned iterate.
        repeatable: ``result.repeatable`` (the final drift is at most 1e-9; False when solve raised).
        message: the result's message, or the error's.
    """

    label: str
    status: str
    result: mi.Result | None
    verified_error: float
    seconds: float
    iterations: int
    final_drift: float
    repeatable: bool
    message: str

    @property
    def success(self) -> bool:
        """Converged and verified to :data:`SUCCESS_ERROR`."""
        return self.status == mi.Status.CONVERGED and self.verified_error <= SUCCESS_ERROR

    @property
    def false_converged(self) -> bool:
        """Converged by the solver's integrator, but not by the independent check."""
        return self.status == mi.Status.CONVERGED and not self.verified_error <= SUCCESS_ERROR


@dataclass
class Summary:
    """The outcomes of one algorithm over all cases, in case order."""

    algorithm: str
    outcomes: list[Outcome] = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.outcomes)

    @property
    def successes(self) -> int:
        return sum(o.success for o in self.outcomes)

    @property
    def repeatables(self) -> int:
        """Successes whose returned iterate lies on the initial invariant manifold."""
        return sum(o.success and o.repeatable for o in self.outcomes)

    @property
    def false_convergences(self) -> int:
        return sum(o.false_converged for o in self.outcomes)

    @property
    def counts(self) -> dict[str, int]:
        """Solves by status (sums to :attr:`count`)."""
        return dict(Counter(o.status for o in self.outcomes))

    @property
    def failures(self) -> dict[str, int]:
        """Unsuccessful solves by status, most frequent first (false convergences as such)."""
        failed = Counter(
            "false converged" if o.false_converged else o.status for o in self.outcomes if not o.success
        )
        return dict(failed.most_common())


def final_drift(result: mi.Result) -> float:
    """``result.final_drift`` where the Result has it, else the last entry of its drift history."""
    drift = getattr(result, "final_drift", None)
    if drift is None:
        drift = result.drift_history[-1] if len(result.drift_history) else math.nan
    return float(drift)


def solve_case(
    case: Case, algorithm: str, *, verify_all: bool = False, repeat: int = 1, cpu: bool = False
) -> Outcome:
    """Solve one case with the algorithm's defaults and verify the result.

    The solve is run ``repeat`` times and timed by the least ``result.seconds`` (the machine's
    noise only adds time), or with ``cpu`` by the least CPU time of the ``mi.solve`` call
    (``time.process_time``: what other processes on a shared machine take is not counted);
    every repeat must give the first one's iterates bit for bit.
    Only a converged result is verified unless ``verify_all``: the verified error of any
    other enters no count, and re-integrating a diverged iterate (λ of 1e4 to 1e5) at the
    verification accuracy takes seconds to tens of seconds.

    Raises:
        RuntimeError: a repeat of the solve gave other iterates than the first.
    """
    try:
        began = time.process_time()
        result = mi.solve(case.problem, algorithm=algorithm)
        spent = time.process_time() - began
    except mi.MobileIKError as exc:
        nan = math.nan
        return Outcome(case.label, f"refused: {type(exc).__name__}", None, nan, nan, 0, nan, False, str(exc))
    seconds = spent if cpu else result.seconds
    for _ in range(repeat - 1):
        began = time.process_time()
        again = mi.solve(case.problem, algorithm=algorithm)
        spent = time.process_time() - began
        if not (again.iterations == result.iterations and np.array_equal(again.iterates, result.iterates)):
            raise RuntimeError(f"{algorithm} on {case.label}: a repeated solve gave other iterates")
        seconds = min(seconds, spent if cpu else again.seconds)
    if verify_all or result.converged:
        result = mi.verify(result)
    verified = math.nan if result.verified_error is None else float(result.verified_error)
    return Outcome(
        case.label,
        result.status.value,
        result,
        verified,
        float(seconds),
        int(result.iterations),
        final_drift(result),
        bool(result.repeatable),
        result.message,
    )


#: The cases a forked worker solves (set before the pool starts, inherited by the fork).
_WORK: list[Case] = []


def _solve_detached(job: tuple[int, str, bool, int]) -> Outcome:
    """:func:`solve_case` in a worker process; the Result (Pinocchio objects) stays there."""
    index, algorithm, verify_all, repeat = job
    return replace(solve_case(_WORK[index], algorithm, verify_all=verify_all, repeat=repeat), result=None)


def run(
    cases: Sequence[Case],
    algorithms: Sequence[str] | None = None,
    *,
    verify_all: bool = False,
    jobs: int = 1,
    repeat: int = 1,
    cpu: bool = False,
) -> dict[str, Summary]:
    """Every algorithm (default: :data:`mobile_ik.ALGORITHMS`, read now) on every case, each
    solve run ``repeat`` times (:func:`solve_case`).

    With ``jobs`` > 1 the solves are spread over that many forked processes (shorter wall
    time, each solve still timed alone by ``result.seconds``, but the outcomes carry no
    Result).  With ``cpu`` (one process) the algorithms take turns problem by problem and
    each solve is timed by its CPU time, so that a change of the machine's load falls on all
    of them alike and their ratios compare within the run.
    """
    names = tuple(mi.ALGORITHMS) if algorithms is None else tuple(algorithms)
    unknown = [a for a in names if a not in mi.ALGORITHMS]
    if unknown:
        raise ValueError(f"unknown algorithm(s) {', '.join(unknown)}; available: {', '.join(mi.ALGORITHMS)}")
    if cpu:  # each algorithm's compiled code loaded first, outside the timed solves
        for name in names:
            mi.solve(cases[0].problem, algorithm=name)
        interleaved = [
            [solve_case(c, n, verify_all=verify_all, repeat=repeat, cpu=True) for n in names] for c in cases
        ]
        return {name: Summary(name, [row[k] for row in interleaved]) for k, name in enumerate(names)}
    if jobs <= 1:
        return {
            name: Summary(
                name, [solve_case(case, name, verify_all=verify_all, repeat=repeat) for case in cases]
            )
            for name in names
        }
    _WORK[:] = cases
    work = [(i, name, verify_all, repeat) for name in names for i in range(len(cases))]
    try:
        with multiprocessing.get_context("fork").Pool(jobs) as pool:
            outcomes = pool.map(_solve_detached, work, chunksize=1)
    finally:
        _WORK.clear()
    n = len(cases)
    return {name: Summary(name, outcomes[k * n : (k + 1) * n]) for k, name in enumerate(names)}


def reference(
    cases: Sequence[Case],
    starts: int = REFERENCE_STARTS,
    full_starts: int = FULL_STARTS,
    cache: Path | None = None,
) -> list[bool]:
    """Whether a long search of the start's level finds a verified solution there inside the
    enforced bounds, per case: an estimate from below of where a repeatable solution exists (a
    search that finds none proves nothing).  Both descents (docs/benchmarks.md): ``level-search``
    with ``starts`` starts (the reduced trust-region Newton, no practical bound on evaluations),
    and where it finds none, Newton on the full ``F(z) = (H(z) − c, K(z) − y_d)`` from
    ``full_starts`` random joints put on the level (:func:`full_newton`).

    ``cache``: a JSON file of an earlier reference of the same problems and starts (its problems'
    fingerprint must match), read instead of searching; written where it is missing or stale.
    """
    stamp = {"fingerprint": fingerprint(cases), "starts": starts, "full_starts": full_starts}
    if cache is not None and cache.is_file():
        stored = json.loads(cache.read_text())
        if {key: stored.get(key) for key in stamp} == stamp:
            return [bool(k) for k in stored["known"]]
    how: list[str | None] = []
    for index, case in enumerate(cases):
        result = mi.solve(
            case.problem, algorithm="level-search", search_starts=starts, max_iterations=100_000
        )
        if result.converged and mi.verify(result).verified_error <= SUCCESS_ERROR:
            how.append("reduced")
        elif full_starts and full_newton(case, full_starts, index) is not None:
            how.append("full")
        else:
            how.append(None)
    known = [h is not None for h in how]
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        data = {**stamp, "count": len(cases), "known": known, "found_by": how}
        temporary = cache.with_suffix(".tmp")
        temporary.write_text(json.dumps(data) + "\n")
        temporary.replace(cache)  # whole or not at all
    return known


def fingerprint(cases: Sequence[Case]) -> str:
    """A digest of the problems (each start and target, to the bit): a cached reference is of
    these problems only."""
    digest = hashlib.sha256()
    for case in cases:
        problem = case.problem
        digest.update(case.label.encode())
        for array in (problem.z0, problem.q0, problem.task.position):
            digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
        if problem.task.rotation is not None:
            digest.update(np.ascontiguousarray(problem.task.rotation, dtype=float).tobytes())
    return digest.hexdigest()[:16]


def full_newton(case: Case, starts: int, index: int = 0) -> FloatArray | None:
    """Newton on the full ``F(z) = (H(z) − c, K(z) − y_d)``, ``c = H(z0)``, from up to ``starts``
    random joints put on the level (``λ = on_manifold(c, x)``; the coupled joints over
    ``COUPLED_REACH`` times their range, beyond ``[−π, π]``, the held ones at ``x0``; the
    generator seeded by the case's ``index``): the first root found that lies on the level to
    1e-9, whose re-solve from it converges at once and verifies to :data:`SUCCESS_ERROR` inside
    the enforced bounds (the solve's status says so), or None.  The basins of this descent differ
    from the reduced one's (issue 26: it found solutions the search missed)."""
    problem = case.problem
    hmap = problem.map
    assert hmap is not None
    c = hmap.value(problem.z0)
    coupled = [j for j in hmap.joints if j in hmap.free_joints]
    lower, upper = design_ranges(problem, None, coupled)
    rng = np.random.default_rng([FULL_SEED, index])
    kin = problem.kinematics()
    kin.max_steps = FULL_MAX_STEPS
    s = problem.basis.size
    for _ in range(starts):
        x = rng.uniform(lower, upper)
        x[list(hmap.held)] = problem.x0[list(hmap.held)]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = hmap.on_manifold(c, x)
        if not (np.isfinite(lam).all() and np.abs(lam).max() <= LARGEST_CONTROL):
            continue
        root = _newton_on_f(problem, kin, np.concatenate([lam, x]), c)
        if root is None:
            continue
        again = mi.solve(problem.replace(lambda0=root[:s], x0=root[s:]), algorithm="newton", level=c)
        if again.converged and np.abs(hmap.value(again.z) - c).max() <= 1e-9:
            if mi.verify(again).verified_error <= SUCCESS_ERROR:
                return np.asarray(again.z)
    return None


def _newton_on_f(problem: mi.Problem, kin: mi.Kinematics, z: FloatArray, c: FloatArray) -> FloatArray | None:
    """Plain Newton steps ``J̄ d = −(H − c, e)`` (the map's structured solve), each cut to the
    joint limits, from ``z``: the iterate where ``‖e‖ < 1e-10`` and ``‖H − c‖ < 1e-12``, or None
    (:data:`FULL_ITERATIONS` steps, an integration that fails or needs more than
    :data:`FULL_MAX_STEPS` steps, controls beyond :data:`FULL_CONTROL`, a pole reached, a
    singular step)."""
    hmap = problem.map
    assert hmap is not None
    s = problem.basis.size
    lower = np.concatenate([np.full(s, -np.inf), problem.arm.lower])
    upper = np.concatenate([np.full(s, np.inf), problem.arm.upper])
    for _ in range(FULL_ITERATIONS):
        if not np.isfinite(z).all() or hmap.domain_error(z) or np.abs(z[:s]).max() > FULL_CONTROL:
            return None
        try:
            ev = kin.evaluate(z)
        except mi.IntegrationError:
            return None
        h = hmap.value(z) - c
        if float(np.abs(ev.e).max()) < 1e-10 and float(np.abs(h).max()) < 1e-12:
            return z
        try:
            d = hmap.structured_solve(ev, -h, -ev.e)
        except mi.MobileIKError:
            return None
        z = np.clip(z + d, lower, upper)
    return None


def known_repeatable(summaries: dict[str, Summary], reference_found: Sequence[bool]) -> list[bool]:
    """Per case: the reference search found a level-set solution, or some algorithm returned a
    repeatable success."""
    known = list(reference_found) or [False] * len(next(iter(summaries.values())).outcomes)
    for summary in summaries.values():
        known = [k or (o.success and o.repeatable) for k, o in zip(known, summary.outcomes)]
    return known


# -- the report ---------------------------------------------------------------------------


def _median(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def _percentile(values: Sequence[float], q: float) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.percentile(finite, q)) if finite else math.nan


def _p90(values: Sequence[float]) -> float:
    return _percentile(values, 90)


def _p99(values: Sequence[float]) -> float:
    return _percentile(values, 99)


def _number(value: float, digits: int = 3) -> str:
    return "–" if not math.isfinite(value) else f"{value:.{digits}g}"


def row(summary: Summary, known: Sequence[bool] | None = None) -> dict[str, Any]:
    """The figures of one algorithm (times in ms); ``known``: per case, whether a repeatable
    solution is known to exist (:func:`known_repeatable`)."""
    outcomes = summary.outcomes
    ms = [o.seconds * 1e3 for o in outcomes]
    known = [False] * len(outcomes) if known is None else list(known)
    where = [o for o, k in zip(outcomes, known) if k]
    iterations = [float(o.iterations) for o in outcomes if not o.status.startswith("refused")]
    return {
        "algorithm": summary.algorithm,
        "problems": summary.count,
        "successes": summary.successes,
        "success_rate": summary.successes / summary.count if summary.count else math.nan,
        "repeatable": summary.repeatables,
        "known_repeatable": len(where),
        "repeatable_where_known": sum(o.success and o.repeatable for o in where),
        "false_converged": summary.false_convergences,
        "median_ms": _median(ms),
        "p90_ms": _p90(ms),
        "p99_ms": _p99(ms),
        "max_ms": max((m for m in ms if math.isfinite(m)), default=math.nan),
        "median_iterations": _median(iterations),
        "p90_iterations": _p90(iterations),
        "median_final_drift": _median([o.final_drift for o in outcomes if o.success]),
        "failures": summary.failures,
        "counts": summary.counts,
    }


def table(summaries: dict[str, Summary], known: Sequence[bool] | None = None) -> str:
    """The Markdown table, one row per algorithm (``known``: see :func:`row`)."""
    lines = [
        "| algorithm | success | repeatable | repeatable where one is known | false converged | median ms "
        "| p90 ms | p99 ms | max ms | median iterations | p90 iterations | median final drift "
        "| failures by status |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for summary in summaries.values():
        r = row(summary, known)
        failures = ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "none"
        share = r["repeatable_where_known"] / r["known_repeatable"] if r["known_repeatable"] else math.nan
        lines.append(
            f"| {r['algorithm']} | {r['successes']}/{r['problems']} ({100 * r['success_rate']:.1f} %) "
            f"| {r['repeatable']} | {r['repeatable_where_known']}/{r['known_repeatable']} "
            f"({_number(100 * share)} %) | {r['false_converged']} | {_number(r['median_ms'])} "
            f"| {_number(r['p90_ms'])} | {_number(r['p99_ms'])} | {_number(r['max_ms'])} "
            f"| {_number(r['median_iterations'])} | {_number(r['p90_iterations'])} "
            f"| {_number(r['median_final_drift'])} | {failures} |"
        )
    return "\n".join(lines)


def ratios(summaries: dict[str, Summary], over: str = "pseudoinverse") -> str:
    """Each algorithm's median and p99 time over ``over``'s median, one line (empty where
    ``over`` did not run): issue 26's targets are ``auto``'s at most 3× and 10×."""
    if over not in summaries:
        return ""
    base = row(summaries[over])["median_ms"]
    parts = [
        f"{name} {r['median_ms'] / base:.2f}× (p99 {r['p99_ms'] / base:.1f}×)"
        for name, r in ((name, row(summary)) for name, summary in summaries.items())
        if name != over
    ]
    return f"Median (and p99) time over {over}'s median: " + ", ".join(parts) + "." if parts else ""


def fig2_rows(cases: Sequence[Case], summaries: dict[str, Summary]) -> list[dict[str, Any]]:
    """Successes, repeatable ones, median solve time and median final drift of each algorithm on
    the Fig. 2-size subset (car, RTR, harmonics (0, 0))."""
    picks = [i for i, case in enumerate(cases) if case.fig2_size]
    rows = []
    for name, summary in summaries.items():
        outcomes = [summary.outcomes[i] for i in picks]
        rows.append(
            {
                "algorithm": name,
                "problems": len(outcomes),
                "successes": sum(o.success for o in outcomes),
                "repeatable": sum(o.success and o.repeatable for o in outcomes),
                "median_ms": _median([o.seconds * 1e3 for o in outcomes]),
                "median_ms_successes": _median([o.seconds * 1e3 for o in outcomes if o.success]),
                "median_final_drift": _median([o.final_drift for o in outcomes if o.success]),
            }
        )
    return rows


def fig2_table(rows: list[dict[str, Any]]) -> str:
    """The Fig. 2-size figure as Markdown."""
    lines = [
        "| algorithm | problems | success | repeatable | median ms (all) | median ms (successes) "
        "| median final drift |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['algorithm']} | {r['problems']} | {r['successes']} | {r['repeatable']} "
            f"| {_number(r['median_ms'])} | {_number(r['median_ms_successes'])} "
            f"| {_number(r['median_final_drift'])} |"
        )
    return "\n".join(lines)


def description(count: int, seed: int, wall: float, jobs: int = 1, repeat: int = 1) -> str:
    """One line: the machine and the problem set."""
    timing = (
        f"each solve timed as the least of {repeat} identical runs" if repeat > 1 else "each solve run once"
    )
    return (
        f"{count} random reachable problems, seed {seed} (car/unicycle × RTR/RRR, harmonics 0–2, "
        f"default settings, success = converged and verified error ≤ {SUCCESS_ERROR:g}; {timing}); "
        f"{host.machine()} {host.processor() or host.system()}, {os.cpu_count()} CPUs, Python "
        f"{host.python_version()}, NumPy {np.__version__}, mobile_ik {mi.__version__}; "
        f"wall {wall:.1f} s with {jobs} process(es)"
    )


def to_json(
    cases: Sequence[Case], summaries: dict[str, Summary], seed: int, reference_found: Sequence[bool] = ()
) -> dict[str, Any]:
    """Everything the tables are made of, per algorithm and per solve."""
    known = known_repeatable(summaries, reference_found)
    return {
        "count": len(cases),
        "seed": seed,
        "success_error": SUCCESS_ERROR,
        "reference_found": list(reference_found),
        "known_repeatable": known,
        "algorithms": [row(s, known) for s in summaries.values()],
        "fig2_size": fig2_rows(cases, summaries),
        "solves": {
            name: [
                {
                    "case": i,
                    "label": o.label,
                    "status": o.status,
                    "success": o.success,
                    "verified_error": o.verified_error,
                    "seconds": o.seconds,
                    "iterations": o.iterations,
                    "final_drift": o.final_drift,
                    "repeatable": o.repeatable,
                    "message": o.message,
                }
                for i, o in enumerate(s.outcomes)
            ]
            for name, s in summaries.items()
        },
    }


def chosen_algorithms(
    parser: argparse.ArgumentParser, text: str | None, default: tuple[str, ...]
) -> tuple[str, ...]:
    """``--algorithms``: the comma-separated names, or ``default``; an unknown one is the parser's error."""
    names = default if text is None else tuple(a.strip() for a in text.split(",") if a.strip())
    unknown = [a for a in names if a not in mi.ALGORITHMS]
    if unknown:
        parser.error(f"--algorithms: unknown {', '.join(unknown)}; available: {', '.join(mi.ALGORITHMS)}")
    return names


def write_seeds(path: Path | None, everything: list[Any]) -> None:
    """``--json``: one seed's figures as they are, several under ``seeds``."""
    if path is not None:
        data = everything[0] if len(everything) == 1 else {"seeds": everything}
        path.write_text(json.dumps(_json_safe(data), indent=1) + "\n")


def _json_safe(value: Any) -> Any:
    """NaN and infinities as null (strict JSON)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def seeds_argument(text: str) -> list[int]:
    """``--seeds``: comma-separated integers (argparse reports a bad one and exits 2)."""
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated integers, got {text!r}") from None
    if not seeds:
        raise argparse.ArgumentTypeError("names no seed")
    return seeds


def reference_cache(kind: str, seed: int, count: int, starts: int, full_starts: int) -> Path:
    """The cached reference of one problem set (:func:`reference`)."""
    return REFERENCE_DIR / f"{kind}_seed{seed}_n{count}_s{starts}_f{full_starts}.json"


def full_starts_for(kind: str, seed: int, count: int, starts: int, given: int | None) -> int:
    """The reference's full-system starts: ``given`` (``--full-starts``), else the most of any
    reference cached for this problem set (seeds 7 and 11 hold 512), else :data:`FULL_STARTS`."""
    if given is not None:
        return given
    cached = REFERENCE_DIR.glob(f"{kind}_seed{seed}_n{count}_s{starts}_f*.json")
    made = [int(m.group(1)) for path in cached if (m := re.fullmatch(r".*_f(\d+)\.json", path.name))]
    return max(made, default=FULL_STARTS)


def reference_arguments(parser: argparse.ArgumentParser, starts: int) -> None:
    """The reference's options and ``--cpu``, shared with ``real_arms.py``."""
    parser.add_argument(
        "--cpu",
        action="store_true",
        help="the algorithms in turn problem by problem, each solve timed by its CPU time (a shared machine)",
    )
    parser.add_argument(
        "--reference-starts",
        type=int,
        default=starts,
        help=f"starts of the reference search of each start's level (default {starts}; 0: none)",
    )
    parser.add_argument(
        "--full-starts",
        type=int,
        default=None,
        help=f"on-level starts of the reference's full-system Newton (default: the most of a cached "
        f"reference of the problem set, else {FULL_STARTS}; 0: none)",
    )
    parser.add_argument(
        "--refresh-reference",
        action="store_true",
        help=f"recompute the reference even where {REFERENCE_DIR.name}/ holds it for these problems",
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=DEFAULT_COUNT, help="number of problems (default 200)")
    parser.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help="seed of the problem set (default 2026)"
    )
    parser.add_argument(
        "--seeds", type=seeds_argument, help="comma-separated seeds, one problem set each (e.g. 2026,7,11)"
    )
    parser.add_argument(
        "--algorithms", help="comma-separated algorithms (default: all of mobile_ik.ALGORITHMS)"
    )
    parser.add_argument("--json", type=Path, help="also write the figures and every solve to this JSON file")
    parser.add_argument(
        "--verify-all", action="store_true", help="verify every result, not only the converged ones (slow)"
    )
    parser.add_argument(
        "--jobs", type=int, default=1, help="solve in this many processes (default 1: timings undisturbed)"
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=DEFAULT_REPEAT,
        help=f"run every solve this many times, timed by the least (default {DEFAULT_REPEAT})",
    )
    reference_arguments(parser, REFERENCE_STARTS)
    args = parser.parse_args(argv)
    if args.reference_starts < 0 or (args.full_starts or 0) < 0:
        parser.error("--reference-starts and --full-starts must be at least 0")
    if args.cpu and args.jobs > 1:
        parser.error("--cpu times the solves in one process: it takes no --jobs")
    if args.repeat < 1:
        parser.error(f"--repeat: must be at least 1, got {args.repeat}")
    names = chosen_algorithms(parser, args.algorithms, tuple(mi.ALGORITHMS))
    everything = [_one_seed(args, names, seed) for seed in args.seeds or [args.seed]]
    write_seeds(args.json, everything)
    return 0


def _one_seed(args: argparse.Namespace, names: Sequence[str], seed: int) -> dict[str, Any]:
    """The benchmark on one seed's problems: the tables printed; what :func:`to_json` gives."""
    start = time.perf_counter()
    cases = random_problems(args.count, seed)
    summaries: dict[str, Summary] = {}
    if args.cpu:  # interleaved, CPU time
        began = time.perf_counter()
        summaries = run(cases, names, verify_all=args.verify_all, repeat=args.repeat, cpu=True)
        print(
            f"{', '.join(names)}: {len(cases)} problems in {time.perf_counter() - began:.1f} s",
            file=sys.stderr,
        )
    for name in [] if args.cpu else names:  # one at a time, each one's wall time on stderr
        began = time.perf_counter()
        summaries.update(run(cases, [name], verify_all=args.verify_all, jobs=args.jobs, repeat=args.repeat))
        print(f"{name}: {len(cases)} solves in {time.perf_counter() - began:.1f} s", file=sys.stderr)
    found = []
    full = full_starts_for("robustness", seed, len(cases), args.reference_starts, args.full_starts)
    if args.reference_starts:
        cache = reference_cache("robustness", seed, len(cases), args.reference_starts, full)
        if args.refresh_reference and cache.is_file():
            cache.unlink()
        began = time.perf_counter()
        found = reference(cases, args.reference_starts, full, cache)
        print(f"reference: {len(cases)} problems in {time.perf_counter() - began:.1f} s", file=sys.stderr)
    wall = time.perf_counter() - start
    known = known_repeatable(summaries, found)
    print(f"## seed {seed}")
    print()
    print(table(summaries, known))
    print()
    if ratios(summaries):
        print(ratios(summaries))
        print()
    print(
        f"A repeatable solution is known to exist on {sum(known)} of {len(cases)} problems (the "
        f"reference — {args.reference_starts} starts of the search, then {full} of "
        f"Newton on the full system — found one on {sum(found)})."
    )
    print()
    print(description(len(cases), seed, wall, args.jobs, args.repeat))
    print()
    print("Fig. 2-size subset (car, RTR arm, harmonics (0, 0)):")
    print()
    print(fig2_table(fig2_rows(cases, summaries)))
    print()
    return to_json(cases, summaries, seed, found)


if __name__ == "__main__":
    sys.exit(main())
