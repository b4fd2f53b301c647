"""The RTR arm from URDF: Pinocchio's kinematics on the car equals eq. (18)."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi

from .conftest import RTR, car_problem


def eq18(q: np.ndarray, x: np.ndarray, l2: float = 0.5, l3: float = 1.0) -> np.ndarray:
    reach = l2 + l3 * np.cos(x[2])
    return np.array(
        [
            q[0] + reach * np.cos(q[2] + x[0]),
            q[1] + reach * np.sin(q[2] + x[0]),
            x[1] + l3 * np.sin(x[2]),
        ]
    )


def test_rtr_on_car_equals_eq18_at_random_configurations() -> None:
    kin = car_problem().kinematics()
    rng = np.random.default_rng(18)
    for _ in range(200):
        q = rng.uniform(-5, 5, 4)
        x = rng.uniform(-4, 4, 3)
        y, _, _ = kin.tool(q, x)
        np.testing.assert_allclose(y, eq18(q, x), rtol=0, atol=1e-12)


def test_tool_jacobians_match_central_differences() -> None:
    kin = car_problem().kinematics()
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(20):
        q, x = rng.uniform(-3, 3, 4), rng.uniform(-3, 3, 3)
        _, C, D = kin.tool(q, x)
        C_fd = np.column_stack([(eq18(q + h * e, x) - eq18(q - h * e, x)) / (2 * h) for e in np.eye(4)])
        D_fd = np.column_stack([(eq18(q, x + h * e) - eq18(q, x - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(C, C_fd, atol=1e-8)
        np.testing.assert_allclose(D, D_fd, atol=1e-8)


def test_mount_offset_moves_the_arm_in_the_platform_frame() -> None:
    kin = car_problem(mount=(0.3, -0.2, 0.1)).kinematics()
    q, x = np.array([1.0, 2.0, 0.7, 0.0]), np.array([0.2, 0.4, 0.3])
    y, _, _ = kin.tool(q, x)
    c, s = np.cos(0.7), np.sin(0.7)
    shifted = q.copy()
    shifted[0] += c * 0.3 + s * 0.2
    shifted[1] += s * 0.3 - c * 0.2
    np.testing.assert_allclose(y, eq18(shifted, x) + [0, 0, 0.1], atol=1e-12)


def test_arm_lists_joints_and_frames(rtr: mi.Arm) -> None:
    assert rtr.joint_names == ["x1", "x2", "x3"]
    assert rtr.p == 3
    assert "tool" in rtr.frame_names


def test_missing_tip_frame_lists_the_frames() -> None:
    with pytest.raises(mi.URDFError, match=r"frames: .*tool") as info:
        mi.Arm(RTR, "gripper")
    assert info.value.key == "arm.tip"
    assert info.value.value == "gripper"


def test_missing_and_invalid_urdf(tmp_path) -> None:
    with pytest.raises(mi.URDFError, match="not found"):
        mi.Arm(tmp_path / "nope.urdf", "tool")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(mi.URDFError, match=r"valid URDF|Pinocchio"):
        mi.Arm(bad, "a")
