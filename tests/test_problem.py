"""mobile_ik.problem: what Problem.create builds and refuses (keyed by argument), the state bounds,
the penalty's rows, replace, equality and the size limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.obstacles import MARGIN
from mobile_ik.problem import BOUND_MARGIN, MAX_MAGNITUDE, SIZE_CAPS

from .conftest import RTR, car_problem


def test_an_unknown_platform_is_the_argument_platform() -> None:
    with pytest.raises(mi.UnknownNameError) as raised:
        mi.Problem.create(
            platform="boat",
            q0=[0.0] * 3,
            urdf=RTR,
            x0=[0.0] * 3,
            harmonics=(0,),
            lambda0=[0.0],
            target=[0, 0, 1],
        )
    assert raised.value.key == "platform" and raised.value.value == "boat"


def refusal(**changes: object) -> mi.ProblemError:
    with pytest.raises(mi.ProblemError) as raised:
        car_problem(**changes)
    return raised.value


def test_arrays_are_read_only_and_z0_is_lambda_then_x() -> None:
    problem = car_problem(harmonics=(1, 0))
    np.testing.assert_array_equal(problem.z0, [*np.linspace(0.7, -0.2, 4), math.pi / 2, 0.5, math.pi / 2])
    for array in (problem.q0, problem.x0, problem.lambda0, problem.target, problem.mount, problem.mount_rpy):
        assert not array.flags.writeable
    assert problem.layout.dim == 4 + 3 and problem.task.r == 3 and problem.source == "<python>"


def test_state_bounds_are_the_tighter_of_the_platform_and_the_problem() -> None:
    problem = car_problem(
        platform_options={"max_steering": 0.6, "bounds": {"phi": [-0.3, 0.9], "x": [-20.0, 5.0]}}
    )
    assert problem.state_bounds() == {"phi": (-0.3, 0.6), "x": (-20.0, 5.0)}
    assert problem.bounds == (("phi", -0.3, 0.9), ("x", -20.0, 5.0))
    assert car_problem(platform_options={"max_steering": 0.6}).state_bounds() == {"phi": (-0.6, 0.6)}


def test_the_penalty_rows_narrow_the_bounds_and_inflate_the_obstacles() -> None:
    problem = car_problem(
        platform_options={"max_steering": 0.5, "bounds": {"x": [-20.0, 5.0]}, "radius": 0.25},
        obstacles=[{"kind": "disc", "center": [3.0, -4.0], "radius": 0.5}],
    )
    shapes, rows = problem.penalty(bounded=True)
    np.testing.assert_array_equal(shapes, [[0.0, 3.0, -4.0, 0.5, 0.0, 0.25 + MARGIN]])
    np.testing.assert_allclose(
        rows,
        [
            [3.0, -0.5 + BOUND_MARGIN * 1.0, 0.5 - BOUND_MARGIN * 1.0],  # phi is state 3, width 1
            [0.0, -20.0 + BOUND_MARGIN * 25.0, 5.0 - BOUND_MARGIN * 25.0],  # x is state 0, width 25
        ],
        rtol=0,
        atol=1e-15,
    )
    shapes, rows = problem.penalty(bounded=False)
    assert shapes.shape == (1, 6) and rows.shape == (0, 3)
    assert car_problem().penalty(bounded=False) is None
    assert problem.footprint == 0.25 and problem.radius == 0.25


def test_kinematics_carries_the_tolerances_and_the_penalty_where_asked() -> None:
    problem = car_problem(obstacles=[{"kind": "box", "min": [3.0, 3.0], "max": [4.0, 5.0]}])
    plain = problem.kinematics(rtol=1e-9, atol=1e-11)
    assert (plain.rtol, plain.atol, plain.penalty) == (1e-9, 1e-11, None)
    shapes, rows = problem.kinematics(avoid=True).penalty
    np.testing.assert_array_equal(shapes[0, :5], [1.0, 3.0, 3.0, 4.0, 5.0])
    assert shapes[0, 5] == problem.footprint + MARGIN and rows.shape == (0, 3)


def test_replace_validates_and_shares_what_is_built_once() -> None:
    problem = car_problem()
    manipulator = problem.manipulator
    moved = problem.replace(target=[1.0, 2.0, 0.5])
    np.testing.assert_array_equal(moved.target, [1.0, 2.0, 0.5])
    assert moved.manipulator is manipulator and moved.structure() == problem.structure()
    assert moved != problem and problem.replace(target=problem.target) == problem
    assert hash(problem.replace(q0=problem.q0)) == hash(problem)
    with pytest.raises(mi.ProblemError) as raised:
        problem.replace(q0=[0.0, 0.0, 0.0])
    assert (raised.value.key, raised.value.reason) == (
        "q0",
        "needs 4 entries (states x, y, theta, phi), got 3",
    )
    with pytest.raises(TypeError, match="not harmonics"):
        problem.replace(harmonics=(1, 1))


@pytest.mark.parametrize(
    ("changes", "key", "reason"),
    [
        ({"platform_options": {"length": 0.0}}, "platform_options.length", "the car's length must be > 0"),
        (
            {"platform_options": {"wheels": 4}},
            "platform_options.wheels",
            "unknown key of platform 'car'",
        ),
        ({"harmonics": (1, 51)}, "harmonics[1]", f"must be a whole number in 0..{SIZE_CAPS['harmonics']}"),
        ({"harmonics": (1, 1, 1)}, "harmonics", "platform 'car' has 2 controls"),
        ({"harmonics": (50, 50, 50, 50)}, "harmonics", "404 control coefficients; at most 400"),
        ({"q0": (2e9, 0.0, 0.0, 0.0)}, "q0[0]", f"must be within ±{MAX_MAGNITUDE:g}"),
        ({"horizon": SIZE_CAPS["horizon"] + 1.0}, "horizon", f"must be ≤ {SIZE_CAPS['horizon']:g}"),
        ({"map": "no-such-map"}, "map", "unknown map"),
        ({"map_options": {"joints": [0, 7]}}, "map_options.joints", "a joint index must be in 0..2"),
        ({"limits": "sometimes"}, "limits", "must be one of"),
    ],
)
def test_errors_name_the_argument(changes: dict, key: str, reason: str) -> None:
    error = refusal(**changes)
    assert error.key == key and error.reason.startswith(reason), (error.key, error.reason)
    assert error.source == ""
