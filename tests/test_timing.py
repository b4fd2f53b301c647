"""Time laws and limits (mobile_ik.timing, mobile_ik.motion): every sample on the solution's path
(an independent solve_ivp at s(t)), rates against central differences, rest to rest exactly,
the least duration tight within 2 %, the wheel formulas, bad input refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mobile_ik as mi
from mobile_ik.motion import motion_at
from mobile_ik.timing import TIME_LAWS, least_duration, limits, timing

from .conftest import EXAMPLES, RTR, car_problem


@pytest.fixture(scope="module")
def limited() -> mi.Result:
    """The unicycle example with its limits and wheels (examples/unicycle_rtr.toml)."""
    result = mi.solve(*mi.load_problem(EXAMPLES / "unicycle_rtr.toml"))
    assert result.converged and result.problem.platform.drive["max_speed"] == 1.5
    return result


def _unicycle(lam: np.ndarray, basis: mi.FourierBasis):
    """The unicycle's vector field in plain Python under u = P(σ) λ (independent of the package)."""

    def rhs(sigma: float, q: np.ndarray) -> list[float]:
        v, omega = basis.matrix(sigma) @ lam
        return [v * math.cos(q[2]), v * math.sin(q[2]), omega]

    return rhs


@pytest.mark.parametrize("law", list(TIME_LAWS))
def test_a_law_goes_from_0_to_T_and_its_rates_are_its_derivatives(law: str) -> None:
    horizon, seconds, n = 1.3, 4.1, 20_001
    timed = timing(law, n, horizon, seconds)
    assert timed.s[0] == 0.0 and timed.s[-1] == horizon and (np.diff(timed.s) >= 0).all()
    assert timed.t[-1] == seconds
    h = timed.t[1] - timed.t[0]
    rate = (timed.s[2:] - timed.s[:-2]) / (2 * h)
    np.testing.assert_allclose(timed.rate[1:-1], rate, rtol=0, atol=1e-7 * horizon / seconds)
    acceleration = (timed.rate[2:] - timed.rate[:-2]) / (2 * h)
    np.testing.assert_allclose(timed.acceleration[1:-1], acceleration, rtol=0, atol=1e-6)
    if law == "rest":
        assert timed.rate[0] == timed.rate[-1] == timed.acceleration[0] == timed.acceleration[-1] == 0.0
        assert timed.rate.max() == pytest.approx(15 / 8 * horizon / seconds, rel=1e-8)
    else:
        assert (timed.rate == horizon / seconds).all() and (timed.acceleration == 0).all()
    own = timing(law, 11, horizon, horizon)
    if law == "linear":  # the path's own timing, bit for bit
        assert np.array_equal(own.t, np.linspace(0, horizon, 11)) and np.array_equal(own.s, own.t)


@pytest.mark.parametrize(("law", "seconds"), [("rest", 7.3), ("linear", 2.5), ("rest", 0.4)])
def test_every_sample_lies_on_the_path(limited: mi.Result, law: str, seconds: float) -> None:
    problem = limited.problem
    found = limited.motion(57, time_law=law, duration=seconds)
    assert found.duration == seconds and found.horizon == problem.basis.horizon
    ivp = solve_ivp(
        _unicycle(limited.lam, problem.basis),
        (0.0, problem.basis.horizon),
        problem.q0,
        method="DOP853",
        t_eval=found.s,
        rtol=1e-12,
        atol=1e-12,
    )
    np.testing.assert_allclose(found.q, ivp.y.T, rtol=0, atol=1e-8)
    # the controls are the path's scaled by ṡ, the joints linear in path time
    rate = timing(law, 57, problem.basis.horizon, seconds).rate
    for k in (0, 13, 28, 56):
        np.testing.assert_allclose(
            found.u[k], problem.basis.matrix(found.s[k]) @ limited.lam * rate[k], atol=1e-13
        )
        x = problem.x0 + found.s[k] / problem.basis.horizon * (limited.x - problem.x0)
        np.testing.assert_allclose(found.x[k], x, atol=1e-14)
    np.testing.assert_allclose(found.position[-1], problem.target, atol=1e-9)


def _agrees(values: np.ndarray, rates: np.ndarray, h: float) -> None:
    """``rates`` are the derivatives of ``values`` (central differences, 1e-4 of each column's peak)."""
    differences = (values[2:] - values[:-2]) / (2 * h)
    scale = np.maximum(np.max(np.abs(rates), axis=0), 1e-300)
    assert np.max(np.abs(differences - rates[1:-1]) / scale) < 1e-4


@pytest.mark.parametrize("law", list(TIME_LAWS))
def test_rates_agree_with_central_differences(limited: mi.Result, fig2_result: mi.Result, law: str) -> None:
    for result in (limited, fig2_result):
        found = result.motion(4001, time_law=law, duration=3.7)
        h = found.t[1] - found.t[0]

        _agrees(found.q, found.state_rates, h)
        _agrees(found.x, found.joint_rates, h)
        _agrees(found.joint_rates, found.joint_accelerations, h)
        pose = np.array([result.problem.platform.mount_pose(q) for q in found.q])
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        d = (pose[2:] - pose[:-2]) / (2 * h)
        body = np.column_stack(
            [c[1:-1] * d[:, 0] + s[1:-1] * d[:, 1], -s[1:-1] * d[:, 0] + c[1:-1] * d[:, 1], d[:, 2]]
        )
        scale = np.max(np.abs(found.twist), axis=0)
        assert np.max(np.abs(body - found.twist[1:-1])[:, [0, 2]] / scale[[0, 2]]) < 1e-4
        np.testing.assert_allclose(found.twist[:, 1], 0.0, atol=1e-12)  # no slip sideways
        if law == "linear":
            assert (found.joint_accelerations == 0).all()


def test_rest_to_rest_is_exactly_at_rest_at_both_ends(limited: mi.Result, fig2_result: mi.Result) -> None:
    for result in (limited, fig2_result):
        found = result.motion(31, time_law="rest", duration=5.0)
        speeds = [k for k, name in enumerate(found.wheel_names) if name != "steering"]  # an angle
        arrays = {name: getattr(found, name) for name in ("u", "state_rates", "joint_rates", "twist")}
        arrays["joint_accelerations"] = found.joint_accelerations
        arrays["wheels"] = found.wheels[:, speeds]
        for name, array in arrays.items():
            assert array.shape[1] and (array[[0, -1]] == 0.0).all(), name
            assert not np.signbit(array[[0, -1]]).any(), name  # 0.0, not -0.0
            assert (array[1:-1] != 0.0).any(), name


def test_the_default_is_the_paths_own_timing(limited: mi.Result) -> None:
    own = limited.motion(21)
    assert own.time_law == "linear" and own.duration == own.horizon == 1.0
    assert np.array_equal(own.table(), limited.motion(21, duration=1.0, time_law="linear").table())
    slow = limited.motion(21, duration=4.0)
    assert np.array_equal(slow.q, own.q) and np.array_equal(slow.x, own.x)
    np.testing.assert_allclose(slow.u, own.u / 4.0, rtol=1e-15, atol=0)
    np.testing.assert_allclose(slow.t, own.t * 4.0, rtol=1e-15, atol=0)


def _peaks(found: mi.Motion, problem: mi.Problem) -> list[tuple[str, float, float]]:
    return [
        (limit.key, float(np.max(np.abs(getattr(found, limit.group)[:, limit.column]))), limit.value)
        for limit in limits(problem)
    ]


@pytest.mark.parametrize("law", list(TIME_LAWS))
def test_the_fitted_duration_keeps_every_limit_and_is_tight(limited: mi.Result, law: str) -> None:
    problem = limited.problem
    fitted = limited.motion(101, time_law=law, fit_limits=True)
    keys = [key for key, _, _ in _peaks(fitted, problem)]
    assert "platform.max_speed" in keys and "arm.max_acceleration.x2" in keys
    assert all(peak <= bound for _, peak, bound in _peaks(fitted, problem))
    assert fitted.fitted.startswith("platform.max_speed")  # 1.5 m/s binds on this example
    speed = np.max(np.abs(fitted.u[:, 0]))  # met between the samples, on the fitting's finer grid
    assert speed <= 1.5 and speed == pytest.approx(1.5, rel=1e-3)
    exact = limited.motion(2001, time_law=law, fit_limits=True)  # its grid is the fitting's
    assert (
        np.max(np.abs(exact.u[:, 0])) == pytest.approx(1.5, rel=1e-11) and exact.duration == fitted.duration
    )
    shorter = limited.motion(101, time_law=law, duration=fitted.duration / 1.02)
    assert any(peak > bound for _, peak, bound in _peaks(shorter, problem))
    between = limited.motion(4001, time_law=law, duration=fitted.duration)  # between the samples too
    assert all(peak <= bound * (1 + 1e-4) for _, peak, bound in _peaks(between, problem))


def test_a_coarse_export_keeps_its_limits_between_its_samples(limited: mi.Result) -> None:
    coarse = limited.motion(5, time_law="rest", fit_limits=True)
    fine = limited.motion(2001, time_law="rest", fit_limits=True)
    assert coarse.duration == fine.duration  # fitted on the same fine grid, which holds the 5 samples
    assert np.max(np.abs(coarse.u[:, 0])) < 1.5 * 0.8  # the 5 samples miss the peak ...
    between = limited.motion(2001, time_law="rest", duration=coarse.duration)
    assert np.max(np.abs(between.u[:, 0])) == pytest.approx(1.5, rel=1e-11)  # ... which is kept


def test_an_acceleration_bound_scales_as_the_square(limited: mi.Result) -> None:
    problem = mi.Problem.create(
        platform="unicycle",
        q0=limited.problem.q0,
        urdf=RTR,
        x0=limited.problem.x0,
        harmonics=[1, 1],
        lambda0=limited.problem.lambda0,
        target=limited.problem.target,
        map_options={"joints": ["x2", "x1"]},
        max_acceleration={"x1": 1e-3},
    )
    fitted = motion_at(problem, limited.z, 2001, time_law="rest", fit_limits=True)
    assert fitted.fitted.startswith("arm.max_acceleration.x1")
    peak = np.max(np.abs(fitted.joint_accelerations[:, 0]))
    assert peak == pytest.approx(1e-3, rel=1e-11)
    shorter = motion_at(problem, limited.z, 2001, time_law="rest", duration=fitted.duration / 1.02)
    assert np.max(np.abs(shorter.joint_accelerations[:, 0])) == pytest.approx(1e-3 * 1.02**2, rel=1e-9)


def test_the_cars_limits_and_wheels(fig2_result: mi.Result) -> None:
    base = fig2_result.problem
    problem = mi.Problem.create(
        platform="car",
        platform_options={"max_turn_rate": 0.01, "max_steering_rate": 0.5, "wheel_radius": 0.3},
        q0=base.q0,
        urdf=RTR,
        x0=base.x0,
        harmonics=list(base.basis.harmonics),
        lambda0=base.lambda0,
        target=base.target,
    )
    assert [limit.group for limit in limits(problem)][:2] == ["state_rates", "u"]
    fitted = motion_at(problem, fig2_result.z, 201, time_law="rest", fit_limits=True)
    turn = np.max(np.abs(fitted.state_rates[:, 2]))
    steer = np.max(np.abs(fitted.u[:, 1]))
    assert fitted.fitted == "platform.max_turn_rate = 0.01" and turn == pytest.approx(0.01, rel=1e-11)
    assert turn <= 0.01 and steer <= 0.5
    wheels = dict(zip(fitted.wheel_names, fitted.wheels.T))
    assert fitted.wheel_names == ("rear_speed", "steering", "steering_rate", "rear")
    np.testing.assert_allclose(
        wheels["rear_speed"], fitted.u[:, 0] * np.cos(fitted.q[:, 3]), rtol=1e-15, atol=0
    )
    assert np.array_equal(wheels["steering"], fitted.q[:, 3]) and np.array_equal(
        wheels["steering_rate"], fitted.u[:, 1]
    )
    np.testing.assert_allclose(wheels["rear"], wheels["rear_speed"] / 0.3, rtol=1e-15, atol=0)
    # the twist of the rear axle: forward = v cos φ, yaw rate = θ̇
    np.testing.assert_allclose(fitted.twist[:, 0], wheels["rear_speed"], rtol=0, atol=1e-13)
    np.testing.assert_allclose(fitted.twist[:, 2], fitted.state_rates[:, 2], rtol=0, atol=1e-13)


def test_the_differential_drives_wheel_speeds(limited: mi.Result) -> None:
    found = limited.motion(51, time_law="rest", duration=20.0)
    assert found.wheel_names == ("left", "right")
    v, omega = found.u[:, 0], found.u[:, 1]
    np.testing.assert_allclose(found.wheels[:, 0], (v - omega * 0.5 / 2) / 0.1, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(found.wheels[:, 1], (v + omega * 0.5 / 2) / 0.1, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(found.twist[:, 0], v, atol=1e-14)
    np.testing.assert_allclose(found.twist[:, 2], omega, atol=1e-14)


def test_least_duration_is_the_maximum_over_the_limits() -> None:
    from mobile_ik.timing import FIT_MARGIN, Limit

    speed, accel = Limit("a", "u", 0, 2.0, 1), Limit("b", "joint_accelerations", 0, 0.5, 2)
    seconds, binding = least_duration([(speed, 10.0), (accel, 8.0)], 1.0)
    assert binding is speed and seconds == pytest.approx(5.0 * (1 + FIT_MARGIN), rel=1e-15)
    seconds, binding = least_duration([(speed, 1.0), (accel, 50.0)], 2.0)
    assert binding is accel and seconds == pytest.approx(2.0 * 10.0 * (1 + FIT_MARGIN), rel=1e-15)


@pytest.mark.parametrize(
    ("options", "key", "words"),
    [
        ({"duration": 0.0}, "duration", "must be > 0"),
        ({"duration": -2.0}, "duration", "must be > 0"),
        ({"duration": math.nan}, "duration", "finite"),
        ({"duration": math.inf}, "duration", "finite"),
        ({"duration": "3"}, "duration", "must be a number"),
        ({"time_law": "fast"}, "time_law", "linear, rest"),
        ({"duration": 2.0, "fit_limits": True}, "duration", "not both"),
    ],
)
def test_bad_timing_options_are_refused(limited: mi.Result, options: dict, key: str, words: str) -> None:
    with pytest.raises(mi.ProblemError, match=words) as caught:
        limited.motion(11, **options)
    assert caught.value.key == key


def test_fitting_without_a_limit_is_refused(fig2_result: mi.Result) -> None:
    text = RTR.read_text().replace('velocity="10"', 'velocity="0"')  # 0: no limit stated
    base = fig2_result.problem
    arm = mi.Arm(RTR, "tool", text=text)
    assert not np.isfinite(arm.velocity_limits).any()
    problem = car_problem(harmonics=base.basis.harmonics, lam=base.lambda0, urdf=arm)
    with pytest.raises(mi.ProblemError, match="no limit to fit") as caught:
        motion_at(problem, fig2_result.z, 11, fit_limits=True)
    assert caught.value.key == "fit_limits"


@pytest.mark.parametrize(
    ("platform", "options", "key", "words"),
    [
        ("unicycle", {"max_speed": 0.0}, "platform_options.max_speed", "must be > 0"),
        ("unicycle", {"max_turn_rate": -1.0}, "platform_options.max_turn_rate", "must be > 0"),
        ("unicycle", {"max_speed": math.inf}, "platform_options.max_speed", "finite"),
        ("unicycle", {"wheel_radius": 0.1}, "platform_options.wheel_radius", "'track' is missing"),
        ("car", {"track": 0.5}, "platform_options.track", "wheels: wheel_radius"),
        (
            "unicycle",
            {"max_steering_rate": 1.0},
            "platform_options.max_steering_rate",
            "rate limits: max_speed",
        ),
    ],
)
def test_bad_limit_and_wheel_keys_are_refused(platform: str, options: dict, key: str, words: str) -> None:
    with pytest.raises(mi.ProblemError, match=words) as caught:
        mi.Problem.create(
            platform=platform,
            platform_options=options,
            q0=[0.0] * (3 if platform == "unicycle" else 4),
            urdf=RTR,
            x0=[1.0, 0.5, 1.0],
            harmonics=[1, 1],
            lambda0=[1.0] * 6,
            target=[0.0, 0.0, 1.0],
        )
    assert caught.value.key == key


def test_a_platform_without_wheels_takes_no_wheel_keys() -> None:
    class Sled(mi.Platform):
        state = ("x",)
        controls = ("v",)

    with pytest.raises(mi.ProblemError, match="wheels: none") as caught:
        Sled(wheel_radius=0.1)
    assert caught.value.key == "wheel_radius"
    assert Sled().wheels(np.zeros((2, 1)), np.zeros((2, 1))) == {}


def test_a_rate_limit_must_name_a_control_or_a_state() -> None:
    class Skid(mi.Platform):
        state = ("x",)
        controls = ("v",)
        rate_limits = {"max_speed": ("controls", "speed")}

    with pytest.raises(TypeError, match="names no control or state rate"):
        Skid()
