"""mobile_ik.results: the Result's derived fields, verify and its trajectory, the rule of
`mobile-ik verify` (verification_agrees), and the statuses of bounds and obstacles."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.limits import Violation
from mobile_ik.obstacles import Clearance
from mobile_ik.results import obstructed, outside_bounds, trajectory, verification_agrees
from mobile_ik.settings import REPEATABLE_DRIFT, Status

from .conftest import car_problem


def test_derived_fields_of_a_result(fig2_result: mi.Result) -> None:
    r = fig2_result
    np.testing.assert_array_equal(r.z, np.concatenate([r.lam, r.x]))
    assert r.final_drift == r.drift_history[-1] and r.repeatable is (r.final_drift <= REPEATABLE_DRIFT)
    assert r.converged is (r.status is Status.CONVERGED)
    assert r.iterate_index is None
    np.testing.assert_array_equal(r.iterate_numbers, np.arange(r.iterates.shape[0]))
    kept = dataclasses.replace(r, iterate_index=np.array([0, 5, 9]))
    np.testing.assert_array_equal(kept.iterate_numbers, [0, 5, 9])
    drifted = dataclasses.replace(r, drift_history=np.array([0.0, 2 * REPEATABLE_DRIFT]))
    assert drifted.final_drift == 2 * REPEATABLE_DRIFT and not drifted.repeatable


def test_verify_re_checks_the_error_by_an_independent_integration(fig2_result: mi.Result) -> None:
    r = fig2_result
    assert r.converged and r.verified_error is not None
    assert r.verified_error == pytest.approx(r.error, abs=1e-8)
    assert r.verified_error < 10 * r.settings.tolerance
    assert r.verified_position_error == pytest.approx(r.verified_error, abs=1e-15)  # a position task
    assert r.verified_orientation_error is None
    t, q, y = trajectory(r, 11)
    assert t.shape == (11,) and q.shape == (11, r.problem.platform.n) and y.shape == (11, 3)
    np.testing.assert_allclose(t, np.linspace(0.0, r.problem.basis.horizon, 11), rtol=0, atol=1e-15)
    np.testing.assert_allclose(q[0], r.problem.q0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(q[-1], r.q_final, rtol=0, atol=1e-8)
    assert np.linalg.norm(y[-1] - r.problem.target) == pytest.approx(r.verified_error, abs=1e-9)


def test_verify_of_a_non_finite_configuration_is_nan_without_warnings(fig2_result: mi.Result) -> None:
    broken = dataclasses.replace(fig2_result, lam=np.full_like(fig2_result.lam, np.nan), verified_error=None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        checked = mi.verify(broken)
    assert math.isnan(checked.verified_error) and math.isnan(checked.verified_position_error)
    assert not verification_agrees(checked)


def test_the_rule_of_mobile_ik_verify(fig2_result: mi.Result) -> None:
    tol = fig2_result.settings.tolerance
    converged = dataclasses.replace(fig2_result, verified_error=10 * tol)
    assert verification_agrees(converged)
    assert not verification_agrees(dataclasses.replace(converged, verified_error=10 * tol * (1 + 1e-9)))
    assert not verification_agrees(dataclasses.replace(converged, verified_error=None))
    stalled = dataclasses.replace(fig2_result, status=Status.STALLED, error=0.25)
    assert verification_agrees(dataclasses.replace(stalled, verified_error=0.25 + 0.25e-6))
    assert not verification_agrees(dataclasses.replace(stalled, verified_error=0.25 + 0.3e-6))
    small = dataclasses.replace(stalled, error=1e-6)  # the floor 1e-9 applies below 1e-3
    assert verification_agrees(dataclasses.replace(small, verified_error=1e-6 + 0.9e-9))
    assert not verification_agrees(dataclasses.replace(small, verified_error=1e-6 + 1.1e-9))
    blocked = dataclasses.replace(fig2_result, status=Status.BLOCKED, error=1e-12, verified_error=1e-12)
    assert verification_agrees(blocked) and not verification_agrees(blocked, claimed=Status.CONVERGED)
    for bad in (None, 0.0, True, "1e-10"):
        settings = dataclasses.replace(fig2_result.settings)
        object.__setattr__(settings, "tolerance", bad)
        with pytest.raises(mi.ResultFileError, match="no valid tolerance"):
            verification_agrees(dataclasses.replace(converged, settings=settings))


STATE = Violation("state", "phi", 0.7, -0.5, 0.5, time=1.25)
JOINT = Violation("joint", "q1", 2.0, -1.0, 1.0)


@pytest.mark.parametrize(
    ("status", "mode", "found", "avoided", "expected"),
    [
        (Status.CONVERGED, "enforce", [STATE], False, Status.STATE_BOUND),
        (Status.CONVERGED, "check", [STATE], False, Status.CONVERGED),
        (Status.CONVERGED, "enforce", [JOINT], False, Status.CONVERGED),
        (Status.STALLED, "enforce", [STATE], True, Status.STATE_BOUND),
        (Status.STALLED, "enforce", [STATE], False, Status.STALLED),
        (Status.DIVERGED, "enforce", [STATE], True, Status.DIVERGED),
    ],
)
def test_outside_bounds(status: Status, mode: str, found: list, avoided: bool, expected: Status) -> None:
    got, message = outside_bounds(status, "how it ended", mode, found, avoided=avoided)
    assert got is expected
    if expected is not status:
        assert str(STATE) in message
    else:
        assert message == "how it ended"


def test_obstructed() -> None:
    problem = car_problem(obstacles=[{"kind": "disc", "center": [3.0, 3.0], "radius": 0.5}])
    inside = Clearance(-0.125, 0, 1.5, (3.0, 2.6), 301)
    clear = Clearance(0.75, 0, 1.5, (3.0, 1.5), 301)
    status, message = obstructed(Status.CONVERGED, "ok", inside, problem, avoided=False)
    assert status is Status.BLOCKED and message.startswith("the target was reached, but")
    status, message = obstructed(Status.STALLED, "ok", inside, problem, avoided=True)
    assert status is Status.BLOCKED and message.startswith("no motion clear of it was found:")
    assert obstructed(Status.STALLED, "ok", inside, problem, avoided=False) == (Status.STALLED, "ok")
    assert obstructed(Status.CONVERGED, "ok", clear, problem, avoided=True) == (Status.CONVERGED, "ok")
    assert obstructed(Status.CONVERGED, "ok", None, problem, avoided=True) == (Status.CONVERGED, "ok")


def test_a_result_is_a_value(fig2_result: mi.Result, tmp_path) -> None:
    """A result compares by value (``==`` raised on its arrays), its arrays are read-only like a
    problem's, and saving and loading it gives an equal result."""
    copy = dataclasses.replace(fig2_result)
    assert copy == fig2_result and copy is not fig2_result
    assert not fig2_result != copy
    assert np.isnan(dataclasses.replace(fig2_result, position_error=math.nan).position_error)
    assert dataclasses.replace(fig2_result, position_error=math.nan) == dataclasses.replace(
        fig2_result, position_error=math.nan
    )  # NaN equal to NaN: a result equals itself whatever its undefined numbers
    moved = dataclasses.replace(fig2_result, x=fig2_result.x + np.r_[1e-15, 0.0, 0.0])
    assert moved != fig2_result
    assert dataclasses.replace(fig2_result, iterations=fig2_result.iterations + 1) != fig2_result
    assert fig2_result != "a result" and fig2_result != fig2_result.to_dict()
    with pytest.raises(TypeError):
        hash(fig2_result)
    for name in ("error_history", "lam", "x", "q_final", "drift_history", "iterates"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(fig2_result, name)[0] = 0.0
    fig2_result.save(tmp_path / "r.json")
    assert mi.Result.load(tmp_path / "r.json") == fig2_result


def test_a_motion_and_a_path_result_are_values(fig2_result: mi.Result) -> None:
    motion = fig2_result.motion(11)
    assert motion == fig2_result.motion(11)
    assert motion != fig2_result.motion(12)
    assert dataclasses.replace(motion, error=motion.error + 1.0) != motion
    problem = car_problem(harmonics=(0, 0), lam=[0.7, -0.2])
    targets = problem.target + np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.1, 0.0, 0.0]])
    path = mi.follow(problem, targets, algorithm="newton")
    same = dataclasses.replace(path)
    assert same == path and dataclasses.replace(path, seconds=path.seconds + 1.0) != path
    assert dataclasses.replace(path, results=path.results[:2] + (path.results[0],)) != path
    with pytest.raises(ValueError, match="read-only"):
        path.configurations[0, 0] = 0.0


@pytest.mark.parametrize(
    ("given", "stored"),
    [
        ({"max_iterations": np.int64(40)}, {"max_iterations": 40}),
        ({"tolerance": np.float32(1e-9), "rtol": np.float64(1e-11)}, {"tolerance": float(np.float32(1e-9))}),
        ({"algorithm": np.str_("level-search"), "search_starts": np.int32(3)}, {"search_starts": 3}),
        ({"algorithm": "discrete", "gamma": np.float64(0.3), "projection": np.str_("none")}, {"gamma": 0.3}),
    ],
)
def test_settings_store_plain_python_values(given: dict, stored: dict, tmp_path) -> None:
    """Whatever it was given, a SolverSettings holds plain ``int``, ``float`` and ``str`` (a NumPy
    integer survived and then ``Result.save`` failed: JSON cannot write it)."""
    settings = mi.SolverSettings(**given)
    for name, value in settings.to_dict().items():
        assert type(value) in (int, float, str), (name, type(value))
    for name, value in stored.items():
        assert getattr(settings, name) == value and type(getattr(settings, name)) is type(value)
    problem = car_problem(harmonics=(0, 0), lam=[0.7, -0.2])
    result = mi.solve(problem, settings.with_changes(max_iterations=np.int64(3)))
    result.save(tmp_path / "r.json")
    assert mi.Result.load(tmp_path / "r.json").settings == result.settings
