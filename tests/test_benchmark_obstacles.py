"""benchmarks/obstacles.py: its problems are reachable, placed as stated and seeded; its reference
integrates the platforms as mobile_ik.simulate does."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.obstacles import signed_distances

from .conftest import load_benchmark

SEED = 5
COUNT = 3  # per family

ob = load_benchmark("obstacles.py", "obstacles_benchmark")


@pytest.fixture(scope="module")
def cases():  # type: ignore[no-untyped-def]
    return ob.random_problems(COUNT, SEED)


def test_targets_are_the_tool_positions_of_the_hidden_configurations(cases) -> None:  # type: ignore[no-untyped-def]
    assert [c.family for c in cases] == ["one harmonic"] * COUNT + ["constant"] * COUNT
    for case in cases:
        problem = case.problem
        _, _, ys = mi.simulate(problem, case.z_star, np.array([0.0, problem.basis.horizon]))
        np.testing.assert_allclose(problem.target, ys[-1], rtol=0.0, atol=1e-9, err_msg=case.label)
        distance = np.hypot(*(problem.target[:2] - problem.q0[:2]))
        assert 6.0 <= distance <= 9.0, case.label


def test_obstacles_lie_across_the_route_clear_of_both_ends(cases) -> None:  # type: ignore[no-untyped-def]
    for case in cases:
        problem, free = case.problem, case.free
        harmonics = ob.FAMILIES[case.family]
        assert problem.basis.harmonics == (harmonics, harmonics) and problem.arm.p == 3
        assert problem.footprint == 0.4 and not free.obstacles
        assert free.target.tolist() == problem.target.tolist() and free.z0.tolist() == problem.z0.tolist()
        assert 1 <= len(problem.obstacles) <= 3
        start, target = problem.q0[:2], problem.target[:2]
        ends = signed_distances(problem.obstacles, np.array([start, target]))
        assert np.all(ends[0] >= 0.4 + ob.START_GAP) and np.all(ends[1] >= ob.TARGET_GAP)
        route = (target - start) / np.hypot(*(target - start))
        for shape in problem.obstacles:
            centre = (
                np.array(shape.center)
                if isinstance(shape, mi.Disc)
                else (np.array(shape.min) + np.array(shape.max)) / 2
            )
            offset = centre - start
            along = offset @ route
            assert 0.0 <= along <= np.hypot(*(target - start))
            assert abs(offset[0] * route[1] - offset[1] * route[0]) <= ob.OFFSET + 1e-12
            size = shape.radius if isinstance(shape, mi.Disc) else (shape.max[0] - shape.min[0]) / 2
            assert 0.35 <= size <= 1.0


def test_the_generator_is_deterministic(cases) -> None:  # type: ignore[no-untyped-def]
    again = ob.random_problems(COUNT, SEED)
    for case, other in zip(cases, again, strict=True):
        assert case.problem == other.problem and case.label == other.label
        np.testing.assert_array_equal(case.z_star, other.z_star)


def test_the_reference_motion_agrees_with_simulate(cases) -> None:  # type: ignore[no-untyped-def]
    for case in cases:
        residual = ob._Residual(case.problem)
        s = case.problem.basis.size
        _, qs, ys = mi.simulate(case.problem, case.z_star, residual.grid)
        np.testing.assert_allclose(residual.motion(case.z_star[:s]), qs, rtol=0.0, atol=1e-7)
        np.testing.assert_allclose(
            residual(case.z_star)[:3], ys[-1] - case.problem.target, rtol=0.0, atol=1e-7
        )
