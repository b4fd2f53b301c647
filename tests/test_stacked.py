"""mobile_ik._stacked and kinematics.simulate_stacked: SciPy's DOP853 over a stack of problems,
checked problem by problem against ``scipy.integrate.solve_ivp`` and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mobile_ik as mi
from mobile_ik._stacked import integrate_stacked
from mobile_ik.kinematics import SIMULATE_MAX_STEPS, simulate_stacked, simulate_states

from .conftest import RTR

#: rtol = atol of these integrations (verify's)
TOLERANCE = 1e-13


def problems(
    platform: str, harmonics: tuple[int, int], count: int, seed: int
) -> tuple[list[mi.Problem], np.ndarray]:
    """``count`` problems of one platform and basis from random starts, and random λ."""
    rng = np.random.default_rng(seed)
    arm = mi.Arm(RTR, "tool")
    out = []
    n = 4 if platform == "car" else 3
    for _ in range(count):
        q0 = np.zeros(n)
        q0[:3] = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)
        out.append(
            mi.Problem.create(
                platform=platform,
                q0=q0,
                urdf=arm,
                x0=[0.5, 0.5, 0.5],
                harmonics=harmonics,
                lambda0=np.ones(sum(1 + 2 * h for h in harmonics)),
                target=[1.0, 0.0, 0.0],
            )
        )
    size = out[0].basis.size
    lams = rng.uniform(-1.5, 1.5, size=(count, size))
    lams[:, 0] = rng.uniform(-4, 4, size=count)  # v's constant term: the platform moves
    return out, lams


@pytest.mark.parametrize(("platform", "harmonics"), [("car", (1, 0)), ("unicycle", (2, 1)), ("car", (0, 2))])
def test_the_stacked_integration_is_solve_ivp_problem_by_problem(
    platform: str, harmonics: tuple[int, int]
) -> None:
    batch, lams = problems(platform, harmonics, 12, seed=len(harmonics) + sum(harmonics))
    times = np.linspace(0.0, 1.0, 101)
    states, last, ok = simulate_stacked(batch, lams, times, tolerance=TOLERANCE)
    assert ok.all() and states.shape == (12, 101, batch[0].platform.n)
    worst = 0.0
    for problem, lam, qs, end in zip(batch, lams, states, last):
        basis, G = problem.basis, problem.platform.G
        alone = solve_ivp(
            lambda t, q: G(q) @ basis.controls(lam, t),  # noqa: B023
            (0.0, 1.0),
            problem.q0,
            method="DOP853",
            rtol=TOLERANCE,
            atol=TOLERANCE,
            t_eval=times,
        )
        assert alone.success
        worst = max(worst, float(np.abs(qs - alone.y.T).max()))
        np.testing.assert_array_equal(end, qs[-1])
    assert worst <= 1e-12  # in fact ~1e-15: the same steps, a few sums in another order


def test_the_stacked_integration_is_simulate_states_and_the_closed_form() -> None:
    """A unicycle at constant (v, ω): x = x0 + v/ω (sin(θ0 + ωt) − sin θ0), y = y0 − v/ω (cos(θ0 +
    ωt) − cos θ0), θ = θ0 + ωt."""
    batch, lams = problems("unicycle", (0, 0), 6, seed=4)
    times = np.linspace(0.0, 1.0, 11)
    states, _, ok = simulate_stacked(batch, lams, times)
    assert ok.all()
    for problem, lam, qs in zip(batch, lams, states):
        x0, y0, th0 = problem.q0
        v, w = lam
        exact = np.column_stack(
            [
                x0 + v / w * (np.sin(th0 + w * times) - np.sin(th0)),
                y0 - v / w * (np.cos(th0 + w * times) - np.cos(th0)),
                th0 + w * times,
            ]
        )
        np.testing.assert_allclose(qs, exact, rtol=0, atol=1e-11)
        _, alone = simulate_states(problem, np.concatenate([lam, problem.x0]), times)
        np.testing.assert_allclose(qs, alone, rtol=0, atol=1e-14)


def test_problems_of_a_stack_are_independent_and_a_failure_is_isolated() -> None:
    """``y' = a y²`` from 1: ``y = 1 / (1 − a t)``, a blow-up at ``t = 1/a`` for ``a > 1``."""
    a = np.array([0.5, 3.0, -1.0, 0.9, 2.0])

    def field(t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return a[index] * y * y

    times = np.linspace(0.0, 1.0, 21)
    states, last, ok = integrate_stacked(
        field, np.ones((1, a.size)), 1.0, times, tolerance=TOLERANCE, max_steps=SIMULATE_MAX_STEPS
    )
    np.testing.assert_array_equal(ok, a < 1)
    assert np.isnan(states[~ok]).all() and np.isnan(last[~ok]).all()
    for k in np.flatnonzero(ok):
        np.testing.assert_allclose(states[k, :, 0], 1 / (1 - a[k] * times), rtol=1e-11, atol=0)
        # alone: the same steps, the same samples to rounding (the stack's sums run otherwise)
        single, _, _ = integrate_stacked(
            lambda t, y, i, k=k: a[k] * y * y, np.ones((1, 1)), 1.0, times, tolerance=TOLERANCE, max_steps=100
        )
        np.testing.assert_array_equal(states[k], single[0])


def test_a_problem_that_needs_too_many_steps_fails_alone() -> None:
    """``y' = cos(ω t)`` with ω = 1 and ω = 2,000: the fast one needs more than 50 steps."""
    omega = np.array([1.0, 2000.0])

    def field(t: np.ndarray, y: np.ndarray, index: np.ndarray) -> np.ndarray:
        return np.cos(omega[index] * t)[None, :] + 0 * y

    times = np.array([0.0, 0.5, 1.0])
    states, _, ok = integrate_stacked(field, np.zeros((1, 2)), 1.0, times, tolerance=TOLERANCE, max_steps=50)
    assert ok.tolist() == [True, False]
    np.testing.assert_allclose(states[0, :, 0], np.sin(times), rtol=0, atol=1e-13)
    assert np.isnan(states[1]).all()
