"""algorithms/_accuracy.py: the integration tolerance follows the task error (inexact Newton), and
every reported number, every converged status, is the solve's own tolerance's."""

from __future__ import annotations

import hashlib
import inspect
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.algorithms import ALGORITHM_REGISTRY, _accuracy
from mobile_ik.algorithms._accuracy import Accuracy, LooseEvaluation, looseness_of
from mobile_ik.algorithms._run import Run

from .conftest import load_benchmark

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
rb = load_benchmark("robustness.py", "robustness_benchmark")

#: The robustness benchmark's first problems (seed 2026), and how many each algorithm solves.
COUNT = 30
PAPER_COUNT = {"discrete": 30, "reduced": 30, "continuous": 8}
AGREEMENT = 1e-11


@pytest.fixture(scope="module")
def cases():  # type: ignore[no-untyped-def]
    return rb.random_problems(COUNT, rb.DEFAULT_SEED)


@pytest.fixture(scope="module")
def fig3() -> tuple[mi.Problem, mi.SolverSettings]:
    return mi.load_problem(EXAMPLES / "paper_fig3.toml")


def _accuracy_for(rtol: float = 1e-12, atol: float = 1e-12, guarded: bool = True) -> Accuracy:
    problem, _ = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    return Accuracy(problem.kinematics(rtol=rtol, atol=atol), 1e-10, guarded=guarded)


def test_the_tolerance_follows_the_forcing_term_on_its_grid() -> None:
    """T = min(0.1, ‖e‖)·‖e‖ (Dembo–Steihaug) rounded down to 1e-12 · 1000^k ≤ 1e-6; the solve's
    own at and below 100 × the solve's tolerance."""
    accuracy = _accuracy_for()
    assert accuracy.loosest == 2
    expected = {5.0: 2, 1e-2: 2, 1.01e-3: 2, 9.9e-4: 1, 3.2e-5: 1, 3.1e-5: 0, 1e-6: 0, 1e-8: 0, 1e-12: 0}
    for error, looseness in expected.items():
        assert accuracy.looseness_for(error, []) == looseness, error
    assert accuracy.looseness_for(math.nan, []) == 0
    assert accuracy.looseness_for(math.inf, []) == 2


def test_an_unguarded_scheme_loosens_only_while_it_contracts() -> None:
    """η = 0.1 (the scheme converges linearly at best), after five decreasing steps in a row."""
    accuracy = _accuracy_for(guarded=False)
    rising = [1.0, 2.0, 1.9, 1.8, 1.7]
    falling = [2.0, 1.9, 1.8, 1.7, 1.6]
    assert accuracy.looseness_for(1.5, rising) == 0
    assert accuracy.looseness_for(1.5, falling) == 2
    assert accuracy.looseness_for(1.7, falling) == 0  # this step did not decrease the error
    assert accuracy.looseness_for(1e-6, [2e-6, 1.9e-6, 1.8e-6, 1.7e-6, 1.6e-6]) == 1  # 1e-7 → 1e-9
    assert accuracy.looseness_for(5e-9, [1e-8, 9e-9, 8e-9, 7e-9, 6e-9]) == 0  # the last iterates


def test_a_looser_solve_tolerance_is_kept() -> None:
    for rtol, atol, loosest in ((1e-5, 1e-5, 0), (1e-6, 1e-6, 0), (1e-9, 1e-9, 1), (1e-12, 1e-9, 1)):
        assert _accuracy_for(rtol, atol).loosest == loosest, (rtol, atol)
    accuracy = _accuracy_for(1e-12, 1e-9)
    kin = accuracy.kinematics(1)
    assert (kin.rtol, kin.atol) == pytest.approx((1e-9, 1e-6), rel=1e-12)


@pytest.mark.parametrize("example", ["paper_fig3", "obstacles"])
def test_a_loose_kinematics_evaluates_as_the_problems_own_bit_for_bit(example: str) -> None:
    """The shallow copy :class:`Accuracy` makes equals ``problem.kinematics(rtol, atol)``, the
    penalty integral of obstacles included (``avoid=True``)."""
    problem, _ = mi.load_problem(EXAMPLES / f"{example}.toml")
    avoid = bool(problem.obstacles)
    accuracy = Accuracy(problem.kinematics(avoid=avoid), 1e-10)
    rng = np.random.default_rng(7)
    for looseness in (1, 2):
        tol = 1e-12 * 1000.0**looseness
        own = problem.kinematics(rtol=tol, atol=tol, avoid=avoid)
        for _ in range(3):
            z = problem.z0 + 0.1 * rng.standard_normal(problem.z0.size)
            loose = accuracy.evaluate(z, looseness)
            assert isinstance(loose, LooseEvaluation) and looseness_of(loose) == looseness
            expected = own.evaluate(z)
            for name, value in expected._asdict().items():
                if isinstance(value, np.ndarray):
                    np.testing.assert_array_equal(getattr(loose, name), value, err_msg=name)
                else:
                    assert getattr(loose, name) == value, name
    assert looseness_of(accuracy.evaluate(problem.z0, 0)) == 0


class _Watch:
    """Records, for every accepted iterate of every solve, its task error and the looseness of
    its evaluation (after :meth:`Run.accept`), and counts evaluations by looseness."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.accepted: list[tuple[float, int]] = []
        self.made = [0, 0, 0]
        accept, evaluate = Run.accept, Accuracy.evaluate
        watch = self

        def accepted(run: Run, *args: Any, **kwargs: Any) -> float:
            error = accept(run, *args, **kwargs)
            assert run.evaluation is not None
            watch.accepted.append((error, looseness_of(run.evaluation)))
            return error

        def made(accuracy: Accuracy, z: Any, looseness: int) -> Any:
            watch.made[looseness] += 1
            return evaluate(accuracy, z, looseness)

        monkeypatch.setattr(Run, "accept", accepted)
        monkeypatch.setattr(Accuracy, "evaluate", made)


def _exact_error(result: mi.Result) -> float:
    """``‖e‖`` of the result's iterate by the problem's kinematics at the solve's own tolerance."""
    settings = result.settings
    constrained = ALGORITHM_REGISTRY.get(settings.algorithm).avoids
    limits = result.limits_mode == "enforce"
    kin = result.problem.kinematics(rtol=settings.rtol, atol=settings.atol, avoid=constrained, bounded=limits)
    e = kin.evaluate(np.concatenate([result.lam, result.x])).e
    return math.sqrt(float(e @ e))


def _solved(problem: mi.Problem, **settings: Any) -> mi.Result:
    return mi.solve(problem, **settings)


@pytest.mark.slow
def test_reported_errors_are_the_solves_own_and_agree_with_verify(cases, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """On the robustness benchmark's problems, for every algorithm the tolerance follows: the
    reported error is that of an evaluation at the solve's own tolerance (to the bit, converged or
    not); a converged one agrees with ``verify`` to 1e-11; every accepted iterate within 100 × the
    tolerance was evaluated at the solve's own tolerance (so a converged status never rests on a
    looser one); and loose evaluations were made.  (The discrete scheme at its default γ = 0.4 is
    chaotic; on 200 problems a few of its wild solutions, 2,000-odd integrator steps, disagree by
    up to 3e-10 at the solve's 1e-12 whether or not the tolerance follows the error — none of
    these 30: docs/design.md §4.5.)"""
    watch = _Watch(monkeypatch)
    runs = [(name, COUNT) for name in ("auto", "newton", "pseudoinverse")] + list(PAPER_COUNT.items())
    converged = dict.fromkeys(dict(runs), 0)
    for name, count in runs:
        for case in cases[:count]:
            result = _solved(case.problem, algorithm=name)
            assert result.error == _exact_error(result), (name, case.label)
            if result.converged:
                converged[name] += 1
                verified = mi.verify(result)
                assert abs(verified.verified_error - result.error) < AGREEMENT, (name, case.label)
    assert converged["auto"] == COUNT and converged["pseudoinverse"] >= COUNT - 1
    assert converged["newton"] >= 3 and converged["discrete"] >= 10 and converged["reduced"] >= 1
    near = [looseness for error, looseness in watch.accepted if error <= 100 * mi.SolverSettings().tolerance]
    assert near and not any(near)
    assert watch.made[1] > 0 and watch.made[2] > 0


@pytest.mark.slow
def test_solves_repeat_bit_for_bit(cases) -> None:  # type: ignore[no-untyped-def]
    for name in ("auto", "newton", "pseudoinverse", "discrete"):
        for case in cases[:8]:
            first, second = (_solved(case.problem, algorithm=name) for _ in range(2))
            assert _digest(first) == _digest(second), (name, case.label)


def _digest(result: mi.Result) -> str:
    arrays = (result.lam, result.x, result.q_final, result.error_history, result.drift_history)
    text = repr((str(result.status), result.iterations, result.message, result.events))
    data = b"".join(np.ascontiguousarray(a).tobytes() for a in arrays) + text.encode()
    return hashlib.sha256(data).hexdigest()


_IN_A_FRESH_PROCESS = f"""
import hashlib
import numpy as np
import mobile_ik as mi
{inspect.getsource(_digest)}
problem, settings = mi.load_problem({str(EXAMPLES / "paper_fig3.toml")!r})
print(_digest(mi.solve(problem, settings)))
print(_digest(mi.solve(problem, algorithm="pseudoinverse")))
"""


@pytest.mark.slow
def test_fig3_repeats_bit_for_bit_in_a_fresh_process(fig3) -> None:  # type: ignore[no-untyped-def]
    problem, settings = fig3
    here = [_digest(mi.solve(problem, settings)), _digest(mi.solve(problem, algorithm="pseudoinverse"))]
    command = [sys.executable, "-c", _IN_A_FRESH_PROCESS]
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    assert out.stdout.split() == here


def test_fig3_converges_as_before_with_looser_evaluations(fig3, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The paper's discrete scheme on Fig. 3 (γ = 0.05): converged in the 490 iterations of the
    solve whose every evaluation is at 1e-12, the reported error agreeing with the re-check to
    1e-11, and more than half its evaluations made at a looser tolerance."""
    problem, settings = fig3
    watch = _Watch(monkeypatch)
    result = mi.verify(mi.solve(problem, settings))
    assert result.status is mi.Status.CONVERGED and result.iterations == 490
    assert abs(result.verified_error - result.error) < AGREEMENT
    assert result.error == _exact_error(result)
    assert watch.made[1] + watch.made[2] > result.iterations / 2
    monkeypatch.setattr(_accuracy, "LOOSEST", 1e-12)  # every evaluation at the solve's tolerance
    exact = mi.solve(problem, settings)
    assert exact.status is mi.Status.CONVERGED and exact.iterations == result.iterations


def test_a_stopped_solve_reports_its_last_iterate_at_the_solves_tolerance(fig3) -> None:  # type: ignore[no-untyped-def]
    """A solve that ends short (here out of iterations, far from the target, its evaluations
    loose) re-evaluates its last iterate at the solve's own tolerance."""
    problem, settings = fig3
    result = mi.solve(problem, settings, max_iterations=40)
    assert result.status is mi.Status.MAX_ITERATIONS and result.error > 1e-3
    assert result.error == result.error_history[-1] == _exact_error(result)
