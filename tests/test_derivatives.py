"""Every exact derivative against central differences, over every registered platform and map and
both kinds of task (mink's ``test_jacobians`` idiom): a platform's ``A = ∂(G u)/∂q`` and mount-pose
Jacobian, a map's ``DH``, and the Jacobian ``J`` of the task error of a position and a pose task."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.controls import FourierBasis
from mobile_ik.maps import Layout

from .conftest import car_problem
from .test_tasks import panda_unicycle, ur5_car

H = 1e-6


def central(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """The central-difference Jacobian of ``f`` at ``x`` (step :data:`H`)."""
    return np.column_stack([(f(x + H * e) - f(x - H * e)) / (2 * H) for e in np.eye(x.size)])


@pytest.mark.parametrize("name", mi.PLATFORMS.names())
def test_platform_derivatives(name: str) -> None:
    plat = mi.make_platform(name)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, u = rng.uniform(-3, 3, plat.n), rng.uniform(-3, 3, plat.m)
        np.testing.assert_allclose(plat.A(q, u), central(lambda q_, u=u: plat.G(q_) @ u, q), atol=1e-8)
        np.testing.assert_allclose(plat.mount_pose_jacobian(q), central(plat.mount_pose, q), atol=1e-8)


@pytest.mark.parametrize("name", mi.MAPS.names())
@pytest.mark.parametrize(("harmonics", "joints"), [((0, 0), 3), ((1, 1), 3), ((2, 0), 3), ((1, 2), 5)])
def test_map_derivative(name: str, harmonics: tuple[int, int], joints: int) -> None:
    """``DH`` of each map, also with held joints (``p > r``)."""
    layout = Layout(FourierBasis(harmonics), tuple(f"j{k}" for k in range(joints)))
    hmap = mi.make_map(name, layout)
    rng = np.random.default_rng(11)
    for _ in range(5):
        z = np.concatenate([rng.uniform(-1, 1, layout.s), rng.uniform(0.3, 1.5, joints)])  # x away from 0
        np.testing.assert_allclose(hmap.jacobian(z), central(hmap.value, z), atol=1e-8)


@pytest.mark.parametrize(
    "build",
    [lambda: car_problem(harmonics=(1, 2)), ur5_car, panda_unicycle],
    ids=["position-task", "pose-task-ur5-car", "pose-task-panda-unicycle"],
)
def test_task_jacobian(build: Callable[[], mi.Problem]) -> None:
    """``J`` of the task error ``e(z)`` (position: r = 3, pose: r = 6, ``log6``/``Jlog6``)."""
    problem = build()
    kin = problem.kinematics()
    z = problem.z0 + 0.05 * np.random.default_rng(3).standard_normal(problem.z0.size)
    ev = kin.evaluate(z)
    assert ev.e.shape == (problem.task.r,) and ev.J.shape == (problem.task.r, z.size)
    numeric = central(lambda z_: kin.evaluate(z_).e, z)
    # central differences: O(h²) truncation and O(ε/h) rounding, both below 1e-8 here
    np.testing.assert_allclose(ev.J, numeric, rtol=0, atol=2e-8 * max(1.0, float(np.abs(ev.J).max())))
