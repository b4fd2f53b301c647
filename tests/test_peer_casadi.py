"""benchmarks/peer_casadi.py: its CasADi transcription is the project's K, and IPOPT solves by it.

Skipped without CasADi (``pip install ".[peer]"``); CI installs ``.[test]`` only.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from .conftest import load_benchmark

ca = pytest.importorskip("casadi")

SEED = 2026
COUNT = 10  # cases 0-9 of the benchmark's default set: every platform and arm, harmonics 0 to 2
#: K by RK4 with 300 steps against the project's adaptive integration (rtol = atol = 1e-12):
#: RK4's global error is O(h⁴), h = T/300 ≈ 3.3e-3, h⁴ ≈ 1.2e-10, times the trajectory's
#: higher derivatives (speeds up to 12 m/s): at most 3e-10 m measured on these cases, and 1e-13
#: with 3000 steps (the h⁴ law); 1e-8 leaves a margin of 30.
RK4_TOLERANCE = 1e-8
#: The arm and its placement involve no integration: rounding only.
FK_TOLERANCE = 1e-12


pc = load_benchmark("peer_casadi.py", "peer_casadi_benchmark")


@pytest.fixture(scope="module")
def cases():  # type: ignore[no-untyped-def]
    return pc.rb.random_problems(COUNT, SEED)


def _function(expression, symbols):  # type: ignore[no-untyped-def]
    return ca.Function("f", symbols, [expression])


def test_arm_and_placement_match_pinocchio_and_the_manipulator(cases) -> None:  # type: ignore[no-untyped-def]
    """p_arm(x) against Pinocchio, and the tool on a mount (offset and rotation) against
    MobileManipulator.tool_positions, at random q and x."""
    rng = np.random.default_rng(1)
    seen = set()
    for case in cases:
        problem = case.problem
        key = (problem.arm.path.name, type(problem.platform).__name__)
        if key in seen:
            continue
        seen.add(key)
        mounted = dataclasses.replace(
            problem, mount=np.array([0.3, -0.2, 0.5]), mount_rpy=np.array([0.1, -0.4, 0.7])
        )
        n, p = problem.platform.n, problem.arm.p
        x = ca.SX.sym("x", p)
        q = ca.SX.sym("q", n)
        arm = _function(pc.arm_position(problem.arm, x), [x])
        for variant in (problem, mounted):
            tool = _function(pc.tool_position(variant, q, x), [q, x])
            for _ in range(5):
                xs = rng.uniform(-3.0, 3.0, p)
                qs = rng.uniform(-5.0, 5.0, n)
                np.testing.assert_allclose(
                    np.asarray(arm(xs)).ravel(), problem.arm.position(xs), rtol=0, atol=FK_TOLERANCE
                )
                expected = variant.manipulator.tool_positions(qs[None], xs)[0]
                np.testing.assert_allclose(
                    np.asarray(tool(qs, xs)).ravel(), expected, rtol=0, atol=FK_TOLERANCE
                )
    assert len(seen) == 4  # car and unicycle, RTR and RRR


@pytest.mark.parametrize("index", [1, 2, 5])  # car/RRR/(1, 0), unicycle/RTR/(2, 1), car/RRR/(2, 2)
def test_transcription_is_the_projects_kinematics(cases, index: int) -> None:  # type: ignore[no-untyped-def]
    """K by single shooting (RK4-300) equals Kinematics.evaluate(z).y at z0, z* and a random z."""
    case = cases[index]
    problem = case.problem
    K = pc.kinematics_function(problem)
    kinematics = problem.kinematics()
    rng = np.random.default_rng(index)
    random = problem.z0 + rng.uniform(-0.5, 0.5, problem.z0.size)
    for z in (problem.z0, case.z_star, random):
        np.testing.assert_allclose(
            np.asarray(K(z)).ravel(), kinematics.evaluate(z).y, rtol=0, atol=RK4_TOLERANCE
        )


def test_a_small_problem_solves_and_verifies(cases) -> None:  # type: ignore[no-untyped-def]
    case = cases[9]
    assert case.label == "car/RTR/(0, 0)"
    outcome = pc.solve_ipopt(case)
    assert outcome.converged, outcome.status
    assert outcome.verified_error <= pc.SUCCESS_ERROR
    assert outcome.success and outcome.failure is None
    assert outcome.seconds > 0 and outcome.build_seconds > 0
    # the verification is the project's: a known-bad z is far off, z* is on the target
    assert pc.verified_error(case.problem, case.z_star) <= 1e-10
    assert pc.verified_error(case.problem, case.problem.z0) > 1e-3
    assert np.isnan(pc.verified_error(case.problem, np.full(case.problem.z0.size, np.nan)))


def test_the_table_counts_add_up() -> None:
    outcomes = [
        pc.Outcome("a", "Solve_Succeeded", True, 1e-12, 0.01, 5),
        pc.Outcome("b", "Solve_Succeeded", True, 1e-8, 0.02, 5, model_error=1e-13),
        pc.Outcome("c", "Maximum_Iterations_Exceeded", False, float("nan"), 0.03, 1000),
        pc.Outcome("d", "Solve_Succeeded", True, 2.2, 0.04, 19, model_error=2.2),
    ]
    r = pc.row("x", outcomes)
    assert r["successes"] == 1
    assert r["failures"] == {"off by the RK4 error": 1, "Maximum_Iterations_Exceeded": 1, "local minimum": 1}
    assert r["median_ms"] == pytest.approx(25.0)
    assert "1/4 (25 %)" in pc.table([r])
