"""Platform plugins: vector fields, A = ∂(G u)/∂q against finite differences, registry."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi


@pytest.mark.parametrize("name", ["car", "unicycle"])
def test_drift_jacobian_matches_central_differences(name: str) -> None:
    plat = mi.make_platform(name)
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(20):
        q, u = rng.uniform(-3, 3, plat.n), rng.uniform(-3, 3, plat.m)
        A_fd = np.column_stack(
            [(plat.G(q + h * e) @ u - plat.G(q - h * e) @ u) / (2 * h) for e in np.eye(plat.n)]
        )
        np.testing.assert_allclose(plat.A(q, u), A_fd, atol=1e-8)
        P_fd = np.column_stack(
            [(plat.mount_pose(q + h * e) - plat.mount_pose(q - h * e)) / (2 * h) for e in np.eye(plat.n)]
        )
        np.testing.assert_allclose(plat.mount_pose_jacobian(q), P_fd, atol=1e-8)


def test_car_fields_are_eq18_with_length() -> None:
    car = mi.make_platform("car", length=2.0)
    q = np.array([0.1, 0.2, 0.3, 0.4])
    expected = np.array(
        [
            [np.cos(0.3) * np.cos(0.4), 0],
            [np.sin(0.3) * np.cos(0.4), 0],
            [np.sin(0.4) / 2.0, 0],
            [0, 1],
        ]
    )
    np.testing.assert_allclose(car.G(q), expected, atol=1e-15)


def test_shipped_platforms_come_through_the_entry_point_group() -> None:
    from importlib.metadata import entry_points

    eps = {ep.name: ep for ep in entry_points(group="mobile_ik.platforms")}
    assert {"car", "unicycle"} <= set(eps)
    assert mi.PLATFORMS.get("car") is eps["car"].load()
    assert mi.PLATFORMS.get("car").__module__ == "mobile_ik_plugins.car"


def test_unknown_platform_and_parameter() -> None:
    with pytest.raises(mi.UnknownNameError, match=r"available: .*car.*unicycle"):
        mi.make_platform("tank")
    with pytest.raises(mi.ProblemError, match="parameters: length"):
        mi.make_platform("car", width=1.0)
