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
