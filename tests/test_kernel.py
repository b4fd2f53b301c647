"""The compiled DOP853 (mobile_ik._kernel): closed forms, SciPy's steps, evaluations per step."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numba
import numpy as np
import pytest
from scipy.integrate import DOP853, solve_ivp

import mobile_ik as mi
from mobile_ik import _kernel

from .conftest import EXAMPLES


@numba.cfunc(_kernel.RHS_SIGNATURE)
def _oscillator(t, y, prm, dy, work):
    """y0' = y1, y1' = -w² y0 (w = prm[0]); work[0] counts the evaluations."""
    dy[0] = y[1]
    dy[1] = -prm[0] * prm[0] * y[0]
    work[0] += 1.0


@numba.cfunc(_kernel.RHS_SIGNATURE)
def _chirp(t, y, prm, dy, work):
    """y' = cos(prm[0] t²): a frequency that grows, so that some steps are rejected."""
    dy[0] = math.cos(prm[0] * t * t)
    work[0] += 1.0


def _oscillator_numpy(t: float, y: np.ndarray, w: float) -> np.ndarray:
    return np.array([y[1], -w * w * y[0]])


def _integrate(rhs, y0, t_end, prm, rtol=1e-12, atol=1e-12, max_steps=100_000):
    """``_kernel.integrate`` of a test cfunc: ``(y, status, steps, evaluations)``."""
    y0, prm, work = np.array(y0, dtype=float), np.array(prm, dtype=float), np.zeros(1)
    y, status, steps = _kernel.integrate(rhs.address, y0, t_end, prm, work, rtol, atol, max_steps)
    return y, status, steps, int(work[0])


@pytest.mark.parametrize("w", [1.0, 2 * math.pi, 7.5])
def test_oscillator_matches_its_closed_form(w: float) -> None:
    y, status, steps, _ = _integrate(_oscillator, [1.0, 0.0], 3.0, [w])
    assert status == _kernel.OK and steps > 5
    np.testing.assert_allclose(y, [math.cos(3 * w), -w * math.sin(3 * w)], rtol=0, atol=1e-11 * w)


@pytest.mark.parametrize(
    ("rhs", "numpy_rhs", "y0", "t_end", "prm"),
    [
        (_oscillator, _oscillator_numpy, [1.0, 0.0], 3.0, 7.5),
        (_chirp, lambda t, y, a: np.array([math.cos(a * t * t)]), [0.0], 4.0, 6.0),
    ],
)
def test_steps_are_scipys_and_a_rejected_step_skips_its_last_evaluation(
    rhs, numpy_rhs, y0, t_end, prm
) -> None:
    """SciPy's DOP853 evaluates 2 + 12 per attempted step; ours skips the derivative at the end
    of a rejected step (the error estimate does not use it): 2 + 11 per attempt + 1 per acceptance."""
    solver = DOP853(lambda t, y: numpy_rhs(t, y, prm), 0.0, y0, t_end, rtol=1e-10, atol=1e-10)
    accepted = 0
    while solver.status == "running":
        solver.step()
        accepted += 1
    attempts = (solver.nfev - 2) // 12
    y, status, steps, evaluations = _integrate(rhs, y0, t_end, [prm], rtol=1e-10, atol=1e-10)
    assert status == _kernel.OK
    assert steps == attempts
    assert evaluations == 2 + 11 * attempts + accepted
    np.testing.assert_allclose(y, solver.y, rtol=0, atol=1e-13)
    if rhs is _chirp:
        assert attempts > accepted  # the case the test is about: some steps were rejected


@pytest.mark.parametrize("harmonics", [(0, 0), (1, 1), (2, 1)])
def test_car_variational_system_matches_solve_ivp(harmonics: tuple[int, int]) -> None:
    """q(T) and S(T) against solve_ivp's DOP853 on the plain-NumPy eq. (4) at the same
    tolerances: the same steps, so agreement far below the tolerance."""
    car, basis = mi.make_platform("car"), mi.FourierBasis(harmonics)
    n, s = car.n, basis.size
    lam = np.linspace(1.2, -0.4, s)
    q0 = np.array([-9.0, 3.0, 0.0, 0.0])

    def variational(t: float, y: np.ndarray) -> np.ndarray:
        q, S = y[:n], y[n:].reshape(n, s)
        P = basis.matrix(t)
        u = P @ lam
        G = car.G(q)
        return np.concatenate([G @ u, (car.A(q, u) @ S + G @ P).ravel()])

    y0 = np.concatenate([q0, np.zeros(n * s)])
    sol = solve_ivp(variational, (0.0, basis.horizon), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    prm = np.concatenate([[basis.omega, s, *harmonics], car.parameter_vector, lam])
    work = np.empty(s + car.m + n * car.m + n * n)
    for rhs in (car.rhs, car.rhs_for(harmonics)):
        y, status, steps = _kernel.integrate(rhs.address, y0, basis.horizon, prm, work, 1e-12, 1e-12, 10_000)
        assert status == _kernel.OK
        assert steps == (sol.nfev - 2) // 12
        np.testing.assert_allclose(y, sol.y[:, -1], rtol=0, atol=2e-14)


def test_failures_are_statuses_not_nans() -> None:
    _, status, steps, _ = _integrate(_oscillator, [1.0, 0.0], 100.0, [50.0], max_steps=5)
    assert status == _kernel.TOO_MANY_STEPS and steps == 6
    car = mi.make_platform("car")
    prm = np.concatenate([[2 * math.pi, 4.0, 1.0, 0.0], car.parameter_vector, [1.0, 0.5, 0.5, 0.2]])
    work = np.empty(32)
    wrong = car.rhs_for((0, 1))  # the parameters say (1, 0): the unrolled rhs answers NaN
    _, status, _ = _kernel.integrate(wrong.address, np.zeros(20), 1.0, prm, work, 1e-12, 1e-12, 1000)
    assert status == _kernel.NOT_FINITE


def test_tracked_extremes_are_points_of_the_solution_at_its_step_ends() -> None:
    """cos(w t) on [0, 3] with w = 2: its least value -1 at t = π/2, greatest 1 at t = 0 (and π)."""
    w = 2.0
    y0, prm, work = np.array([1.0, 0.0]), np.array([w]), np.zeros(1)
    extremes = np.empty((4, 1))
    y, status, steps = _kernel.integrate_tracked(
        _oscillator.address,
        y0,
        3.0,
        prm,
        work,
        1e-12,
        1e-12,
        100_000,
        extremes,
        np.empty(0),
        np.empty((0, 0)),
    )
    assert status == _kernel.OK
    low, t_low, high, t_high = extremes[:, 0]
    # each recorded value is the solution at its recorded time (step ends lie on the trajectory)
    assert low == pytest.approx(math.cos(w * t_low), abs=1e-11)
    assert high == pytest.approx(math.cos(w * t_high), abs=1e-11)
    # and a step end is near each extreme: about 20 steps per period, cos is flat there
    assert -1.0 <= low < -0.95 and abs(t_low - math.pi / 2) < 0.2
    assert high == 1.0 and t_high == 0.0
    # tracking changes nothing else
    again, status_again, steps_again = _kernel.integrate(
        _oscillator.address, y0, 3.0, prm, work, 1e-12, 1e-12, 100_000
    )
    assert status_again == status and steps_again == steps and np.array_equal(again, y)


def test_the_stages_are_the_generators_output_of_scipys_tableau() -> None:
    """``mobile_ik/_dop853.py`` is :func:`mobile_ik._codegen.dop853_source` of SciPy's DOP853
    tableau, to the byte (regenerate with ``_codegen.write_dop853()``), and the generator
    writes a stage per row of A with exactly the tableau's non-zero entries."""
    from mobile_ik import _codegen, _dop853
    from mobile_ik._scipy import dop853_coefficients as dop

    n = dop.N_STAGES
    text = _codegen.dop853_source(dop.A[:n, :n], dop.B, dop.C[:n], dop.E5, dop.E3)
    assert Path(_dop853.__file__).read_text(encoding="utf-8") == text
    nonzero = {(s, j) for s in range(1, n) for j in range(s) if dop.A[s, j] != 0.0}
    assert {(s, j) for s, j, _ in _dop853.A_ENTRIES} == nonzero and len(nonzero) == 50
    for s, j, value in _dop853.A_ENTRIES:
        assert value == dop.A[s, j]
    assert [j for j, _ in _dop853.B_ENTRIES] == [0, 5, 6, 7, 8, 9, 10, 11]
    with pytest.raises(ValueError, match="new point's derivative"):
        _codegen.dop853_source(dop.A[:n, :n], dop.B, dop.C[:n], np.ones_like(dop.E5), dop.E3)


#: Evaluations pinned bit for bit: per example and start (z0, then z0 + 0.05 N(0, 1) twice,
#: seed 1), the steps, the first 16 hex digits of the SHA-256 of every array of the evaluation,
#: and the first task error entry.  The generated stages first gave the hand-unrolled
#: integrator's numbers (under fastmath); re-pinned when the kernel dropped fastmath (IEEE
#: arithmetic, docs/design.md §4.1): the same steps, the entries moved by rounding (≤ 9e-15).
HAND_UNROLLED = {
    "paper_fig2.toml": [
        (6, "394198333fba4506", "-0x1.fe8647cf93223p+2"),
        (6, "afcff66eceb3780e", "-0x1.fdaa6eead9dbap+2"),
        (5, "a155026ad80e0a84", "-0x1.fd8565ee1d1b9p+2"),
    ],
    "paper_fig3.toml": [
        (24, "5dddc3d8b8062d31", "-0x1.fe8647cf93228p+2"),
        (24, "760b3da6b0d39934", "-0x1.fe15fc70fe647p+2"),
        (24, "27b81eace86cf7bb", "-0x1.fcd1f47853084p+2"),
    ],
    "obstacles.toml": [
        (25, "01b63d2df066ee05", "-0x1.7ce97529b10acp+2"),
        (25, "961b6f260460f299", "-0x1.7bbbbf2967d67p+2"),
        (25, "6584bf1c96badca7", "-0x1.7a91163ff27b3p+2"),
    ],
    "ur5_car_pose.toml": [
        (19, "4a9d4424b3b5c7b7", "0x1.cd83837ce904ep-1"),
        (19, "576b95ec05491208", "0x1.bd8ed0b6d9892p-1"),
        (19, "d0e82f67fbeec0cf", "0x1.e813365e4807cp-1"),
    ],
}


@pytest.mark.parametrize("name", sorted(HAND_UNROLLED))
def test_the_generated_stages_give_the_hand_unrolled_numbers(name: str) -> None:
    """Bit for bit: every array of an evaluation (``K``, ``J``, ``q(T)``, the penalty of the
    obstacles example...) and the steps, at three points of four examples."""
    problem, _ = mi.load_problem(EXAMPLES / name)
    kin = problem.kinematics(rtol=1e-12, atol=1e-12, avoid=True, bounded=True)
    rng = np.random.default_rng(1)
    for k, (steps, digest, first) in enumerate(HAND_UNROLLED[name]):
        z = problem.z0 + (0 if k == 0 else 0.05) * rng.standard_normal(problem.z0.size)
        evaluation = kin.evaluate(z)
        arrays = b"".join(np.asarray(v).tobytes() for v in evaluation if isinstance(v, np.ndarray))
        assert (evaluation.steps, hashlib.sha256(arrays).hexdigest()[:16]) == (steps, digest), k
        assert float(evaluation.e[0]).hex() == first
