"""K and J from one integration: closed forms, an independent integration, finite differences."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mobile_ik as mi

from .conftest import ROOT, RTR, X0, car_problem


def test_straight_drive_and_constant_turn_closed_forms() -> None:
    # constant speed v, steering fixed at φ0: a circle of radius L/sin φ0 (φ0 = 0: a line)
    for phi0 in (0.0, 0.3):
        kin = car_problem(harmonics=(0, 0), lam=[2.0, 0.0], q0=(1.0, -1.0, 0.5, phi0)).kinematics()
        q_T, _, _ = kin.integrate(np.array([2.0, 0.0]))
        omega = 2.0 * np.sin(phi0)
        theta = 0.5 + omega
        if phi0 == 0.0:
            expected = [1.0 + 2.0 * np.cos(0.5), -1.0 + 2.0 * np.sin(0.5), 0.5, 0.0]
        else:
            R = np.cos(phi0) / np.sin(phi0)
            expected = [
                1.0 + R * (np.sin(theta) - np.sin(0.5)),
                -1.0 - R * (np.cos(theta) - np.cos(0.5)),
                theta,
                phi0,
            ]
        np.testing.assert_allclose(q_T, expected, atol=1e-12)


@pytest.mark.parametrize("platform", ["car", "unicycle"])
def test_final_state_matches_independent_integration(platform: str) -> None:
    q0 = (-9.0, 3.0, 0.0, 0.0) if platform == "car" else (-9.0, 3.0, 0.0)
    lam = np.array([1.0, 2.0, -1.5, -0.1, 0.8, 0.3])
    problem = mi.Problem.create(
        platform=platform, q0=q0, urdf=RTR, x0=X0, harmonics=(1, 1), lambda0=lam, target=[0, 0, 1]
    )
    kin = problem.kinematics()
    q_T, _, _ = kin.integrate(lam)
    plat, basis = problem.platform, problem.basis
    sol = solve_ivp(
        lambda t, q: plat.G(q) @ basis.matrix(t) @ lam, (0, 1), q0, method="DOP853", rtol=1e-13, atol=1e-13
    )
    np.testing.assert_allclose(q_T, sol.y[:, -1], atol=1e-11)


@pytest.mark.parametrize("harmonics", [(0, 0), (1, 1), (2, 1)])
def test_jacobian_matches_central_differences(harmonics: tuple[int, int]) -> None:
    s = sum(1 + 2 * h for h in harmonics)
    rng = np.random.default_rng(s)
    problem = car_problem(harmonics=harmonics, lam=rng.uniform(-1, 1, s))
    kin = problem.kinematics(rtol=1e-13, atol=1e-13)
    z = problem.z0
    ev = kin.evaluate(z)
    h = 1e-5
    J_fd = np.column_stack([(kin(z + h * e) - kin(z - h * e)) / (2 * h) for e in np.eye(z.size)])
    scale = np.abs(ev.J).max()
    np.testing.assert_allclose(ev.J, J_fd, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("orientation", [None, [0.2, -0.4, 1.1]])
def test_one_compiled_evaluation_equals_its_steps(orientation: list[float] | None) -> None:
    """``Kinematics.evaluate`` (one compiled call) against the same evaluation in steps: the
    integration, ``MobileManipulator.tool_frame`` at ``q(T)``, ``Task.error`` and ``[C S, D]``."""
    arm = (
        {"urdf": RTR}
        if orientation is None
        else {"urdf": RTR.with_name("ur5.urdf"), "x0": [0.3, -1.2, 1.0, -0.8, 1.1, 0.4]}
    )
    lam = [1.0, 2.0, -1.5, -0.1, 0.8, 0.3]
    problem = car_problem(
        lam=lam, mount=[0.1, -0.05, 0.2], mount_rpy=[0.3, -0.2, 0.9], rpy=orientation, **arm
    )
    kin = problem.kinematics()
    rng = np.random.default_rng(5)
    s = kin.s
    for z in (problem.z0, problem.z0 + 0.2 * rng.standard_normal(problem.z0.size)):
        ev = kin.evaluate(z)
        q, S, steps, extremes = kin.integrate_tracked(z[:s])
        R, y, C6, D6 = problem.manipulator.tool_frame(q, z[s:])
        e, C, D = problem.task.error(R, y, C6, D6)
        np.testing.assert_array_equal(ev.q_final, q)
        np.testing.assert_array_equal(ev.S, S)
        np.testing.assert_array_equal(ev.extremes, extremes)
        assert ev.steps == steps
        np.testing.assert_allclose(ev.rotation, R, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ev.y, y, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ev.e, e, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ev.C, C, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ev.D, D, rtol=0, atol=1e-14)
        J = np.hstack([C @ S, D])
        np.testing.assert_allclose(ev.J, J, rtol=0, atol=1e-13 * np.abs(J).max())


@pytest.mark.parametrize("orientation", [None, [0.2, -0.4, 1.1]])
@pytest.mark.parametrize("harmonics", [(0, 0), (2, 1)])
def test_the_residual_is_the_evaluations_task_error(orientation: list[float] | None, harmonics) -> None:
    """``Kinematics.residual``: ``q`` integrated alone gives the task error, the tool and ``q(T)``
    of a full evaluation to the integrator's tolerance, the same bit for bit every time."""
    arm = (
        {"urdf": RTR}
        if orientation is None
        else {"urdf": RTR.with_name("ur5.urdf"), "x0": [0.3, -1.2, 1.0, -0.8, 1.1, 0.4]}
    )
    problem = car_problem(
        harmonics=harmonics, mount=[0.1, -0.05, 0.2], mount_rpy=[0.3, -0.2, 0.9], rpy=orientation, **arm
    )
    kin = problem.kinematics(rtol=1e-12, atol=1e-12)
    rng = np.random.default_rng(4)
    for _ in range(4):
        z = np.concatenate([rng.normal(size=kin.s), problem.x0 + rng.normal(scale=0.2, size=kin.p)])
        ev, res = kin.evaluate(z), kin.residual(z)
        assert res.e.shape == (kin.r,)
        np.testing.assert_allclose(res.q_final, ev.q_final, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res.y, ev.y, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res.e, ev.e, rtol=0, atol=1e-9)
        again = kin.residual(z)
        assert again.e.tobytes() == res.e.tobytes() and again.steps == res.steps
    with pytest.raises(mi.IntegrationError):
        kin.residual(np.concatenate([np.full(kin.s, 1e300), problem.x0]))


@pytest.mark.parametrize("orientation", [None, [0.2, -0.4, 1.1]])
@pytest.mark.parametrize("harmonics", [(0, 0), (2, 1)])
def test_residuals_of_many_points_are_each_rows_residual(orientation: list[float] | None, harmonics) -> None:
    """``Kinematics.residuals``: one compiled integration of many rows gives each row's
    :meth:`residual` bit for bit (task error, tool, ``q(T)``, steps), and None for a row whose
    integration blows up, the other rows unchanged."""
    arm = (
        {"urdf": RTR}
        if orientation is None
        else {"urdf": RTR.with_name("ur5.urdf"), "x0": [0.3, -1.2, 1.0, -0.8, 1.1, 0.4]}
    )
    problem = car_problem(
        harmonics=harmonics, mount=[0.1, -0.05, 0.2], mount_rpy=[0.3, -0.2, 0.9], rpy=orientation, **arm
    )
    kin = problem.kinematics(rtol=1e-6, atol=1e-6)
    rng = np.random.default_rng(5)
    zs = np.column_stack([rng.normal(scale=2.0, size=(12, kin.s)), problem.x0 + rng.normal(size=(12, kin.p))])
    zs[5, 0] = 1e300  # this row's platform cannot be integrated
    many = kin.residuals(zs)
    assert len(many) == 12 and many[5] is None
    for z, res in zip(np.delete(zs, 5, axis=0), many[:5] + many[6:]):
        one = kin.residual(z)
        assert res is not None and res.steps == one.steps
        for field in ("z", "y", "e", "q_final"):
            assert getattr(res, field).tobytes() == getattr(one, field).tobytes(), field


#: In a fresh process: optionally an unrelated ``cfunc`` compiled first, then the screening of
#: 12 rows against each row's own residual; prints whether they agree and a digest of the bits.
_SCREENING = """
import hashlib, sys
import numba
import numpy as np
from mobile_ik import _kernel
if sys.argv[1] == "cfunc":
    @numba.cfunc(_kernel.RHS_SIGNATURE)
    def unrelated(t, y, prm, dy, work):
        dy[0] = -prm[0] * y[0]
from tests.conftest import RTR, car_problem
problem = car_problem(harmonics=(2, 1), mount=[0.1, -0.05, 0.2], mount_rpy=[0.3, -0.2, 0.9], urdf=RTR)
kin = problem.kinematics(rtol=1e-6, atol=1e-6)
rng = np.random.default_rng(5)
zs = np.column_stack([rng.normal(scale=2.0, size=(12, kin.s)), problem.x0 + rng.normal(size=(12, kin.p))])
many, ones = kin.residuals(zs), [kin.residual(z) for z in zs]
bits = [b"".join(r.y.tobytes() + r.q_final.tobytes() + r.e.tobytes() for r in rs) for rs in (many, ones)]
print(bits[0] == bits[1], hashlib.sha256(bits[1]).hexdigest())
"""


def test_the_screening_repeats_bit_for_bit_whatever_was_compiled_before() -> None:
    """``residuals`` equals ``residual`` row by row, and both give the same bits, in a process
    whose kernels may be compiled afresh or loaded from numba's cache, and in one that compiled
    an unrelated ``cfunc`` first: the kernel's arithmetic is IEEE (no fastmath), so its rounding
    does not depend on where it was compiled into (docs/design.md §4.1)."""
    answers = []
    for first in ("nothing", "cfunc", "cfunc"):
        done = subprocess.run(
            [sys.executable, "-c", _SCREENING, first], cwd=ROOT, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr[-2000:]
        answers.append(done.stdout.split())
    assert [agree for agree, _ in answers] == ["True"] * 3, answers
    assert len({digest for _, digest in answers}) == 1, answers


def test_evaluation_is_read_only() -> None:
    ev = car_problem().kinematics().evaluate(car_problem().z0)
    with pytest.raises(ValueError):
        ev.J[0, 0] = 1.0


def test_blow_up_is_reported_not_nan() -> None:
    kin = car_problem(harmonics=(0, 0), lam=[1.0, 0.0]).kinematics()
    with pytest.raises(mi.IntegrationError):
        kin.integrate(np.array([1e300, 1e300]))


def test_a_turned_mount_places_the_arm_and_its_jacobian_matches_differences() -> None:
    import pinocchio as pin

    rpy = [0.3, -0.2, 0.9]
    lam = np.array([1.0, 2.0, -1.5, -0.1, 0.8, 0.3])
    turned = car_problem(lam=lam, mount=[0.1, -0.05, 0.2], mount_rpy=rpy)
    plain = car_problem(lam=lam, mount=[0.1, -0.05, 0.2])
    z = turned.z0
    ev = turned.kinematics().evaluate(z)
    # the arm's tip in its base frame, turned by R_m, then placed like the unturned arm's base
    q_T = ev.q_final
    base = plain.manipulator.base_transform(q_T)
    tip = turned.arm.position(turned.x0)
    expected = base[:3, :3] @ (pin.rpy.rpyToMatrix(np.array(rpy)) @ tip) + base[:3, 3]
    np.testing.assert_allclose(ev.y, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        turned.manipulator.base_transform(q_T)[:3, :3],
        base[:3, :3] @ pin.rpy.rpyToMatrix(np.array(rpy)),
        atol=1e-15,
    )
    # J against central differences of K
    h = 1e-6
    kin = turned.kinematics()
    fd = np.column_stack([(kin(z + h * e) - kin(z - h * e)) / (2 * h) for e in np.eye(z.size)])
    np.testing.assert_allclose(ev.J, fd, rtol=0, atol=1e-7)
    # the independent simulation places the tool the same way
    _, _, y = mi.simulate(turned, z, np.array([0.0, 1.0]))
    np.testing.assert_allclose(y[-1], ev.y, rtol=0, atol=1e-9)
    from mobile_ik import files

    assert files.problem_tables(turned)["arm"]["mount_rpy"] == rpy
    assert files.problem_from_tables(files.problem_tables(turned), base=None, source="t")[0] == turned
    assert "mount_rpy" not in files.problem_tables(plain)["arm"]
    # what batch workers share: the mount rotation is part of it, the start and target are not
    assert turned.structure() != plain.structure()
    assert turned.replace(target=[1.0, 2.0, 0.5], x0=turned.x0 + 0.1).structure() == turned.structure()
