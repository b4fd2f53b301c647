"""The shipped UR5 and Panda URDFs equal their published DH tables, computed here with NumPy alone."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mobile_ik as mi

ROOT = Path(__file__).resolve().parents[1]
UR5 = ROOT / "urdf" / "ur5.urdf"
PANDA = ROOT / "urdf" / "panda.urdf"
URDF = ROOT / "urdf"
EXAMPLES = ROOT / "examples"

#: Universal Robots' standard DH table of the UR5 (CB3 manual, "UR5 serie 3"): rows (a, d, α).
UR5_DH = np.array(
    [
        [0.0, 0.089159, math.pi / 2],
        [-0.425, 0.0, 0.0],
        [-0.39225, 0.0, 0.0],
        [0.0, 0.10915, math.pi / 2],
        [0.0, 0.09465, -math.pi / 2],
        [0.0, 0.0823, 0.0],
    ]
)
UR5_JOINTS = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]
UR5_LIMITS = np.full(6, 2 * math.pi)

#: Franka's modified (Craig) DH table of the Panda: rows (a_{i-1}, d_i, α_{i-1}), the flange last.
PANDA_MDH = np.array(
    [
        [0.0, 0.333, 0.0],
        [0.0, 0.0, -math.pi / 2],
        [0.0, 0.316, math.pi / 2],
        [0.0825, 0.0, math.pi / 2],
        [-0.0825, 0.384, -math.pi / 2],
        [0.0, 0.0, math.pi / 2],
        [0.088, 0.0, math.pi / 2],
        [0.0, 0.107, 0.0],
    ]
)
PANDA_HAND_YAW = -math.pi / 4
PANDA_TCP = 0.1034
PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1", "panda_finger_joint2"]
PANDA_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973, 0.0, 0.0])
PANDA_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973, 0.04, 0.04])

#: Kinova's classic DH table of the Gen3 7-DoF (user guide): rows (α_i, d_i, θ offset), after a
#: base frame turned by π about x; a_i = 0 throughout.
GEN3 = ROOT / "urdf" / "gen3.urdf"
GEN3_DH = np.array(
    [
        [math.pi / 2, -(0.1564 + 0.1284), 0.0],
        [math.pi / 2, -(0.0054 + 0.0064), math.pi],
        [math.pi / 2, -(0.2104 + 0.2104), math.pi],
        [math.pi / 2, -(0.0064 + 0.0064), math.pi],
        [math.pi / 2, -(0.2084 + 0.1059), math.pi],
        [math.pi / 2, 0.0, math.pi],
        [math.pi, -(0.1059 + 0.0615), math.pi],
    ]
)
GEN3_LIMITED = {1: 2.41, 3: 2.66, 5: 2.23}  # joints 2, 4, 6; the others are continuous


def rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def ur5_dh(x: np.ndarray) -> np.ndarray:
    """Tool pose (4 × 4) by standard DH: T_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)."""
    T = np.eye(4)
    for theta, (a, d, alpha) in zip(x, UR5_DH, strict=True):
        T = T @ rot_z(theta) @ trans(z=d) @ trans(x=a) @ rot_x(alpha)
    return T


def panda_mdh(x: np.ndarray) -> np.ndarray:
    """Tool pose (4 × 4) by modified DH: T_i = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i); then the hand."""
    T = np.eye(4)
    for theta, (a, d, alpha) in zip([*x[:7], 0.0], PANDA_MDH, strict=True):  # the flange: θ = 0
        T = T @ rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)
    return T @ rot_z(PANDA_HAND_YAW) @ trans(z=PANDA_TCP)  # the fingers do not move the tool


def gen3_dh(x: np.ndarray) -> np.ndarray:
    """Tool pose (4 × 4) by classic DH after the base turn: T_i = Rz(θ_i) Tz(d_i) Rx(α_i)."""
    T = rot_x(math.pi)
    for q, (alpha, d, offset) in zip(x, GEN3_DH, strict=True):
        T = T @ rot_z(q + offset) @ trans(z=d) @ rot_x(alpha)
    return T


@pytest.fixture(scope="module")
def gen3() -> mi.Arm:
    return mi.Arm(GEN3, "tool")


@pytest.fixture(scope="module")
def ur5() -> mi.Arm:
    return mi.Arm(UR5, "tool")


@pytest.fixture(scope="module")
def panda() -> mi.Arm:
    return mi.Arm(PANDA, "tool")


def _samples(lower: np.ndarray, upper: np.ndarray, seed: int, n: int = 50) -> np.ndarray:
    return np.random.default_rng(seed).uniform(lower, upper, (n, lower.size))


def _tool_pose(arm: mi.Arm, x: np.ndarray) -> pin.SE3:
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, x)
    return data.oMf[arm.frame_id]


def test_ur5_joints_and_limits_are_the_published_ones(ur5: mi.Arm) -> None:
    assert ur5.joint_names == UR5_JOINTS
    assert ur5.p == 6
    np.testing.assert_array_equal(ur5.model.lowerPositionLimit, -UR5_LIMITS)
    np.testing.assert_array_equal(ur5.model.upperPositionLimit, UR5_LIMITS)


def test_panda_joints_and_limits_are_the_published_ones(panda: mi.Arm) -> None:
    assert panda.joint_names == PANDA_JOINTS
    assert panda.p == 9
    np.testing.assert_array_equal(panda.model.lowerPositionLimit, PANDA_LOWER)
    np.testing.assert_array_equal(panda.model.upperPositionLimit, PANDA_UPPER)


def test_ur5_at_zero_is_the_closed_form_of_its_dh_table(ur5: mi.Arm) -> None:
    (_, d1, _), (a2, _, _), (a3, _, _), (_, d4, _), (_, d5, _), (_, d6, _) = UR5_DH
    expected = np.array([a2 + a3, -(d4 + d6), d1 - d5])  # (-0.81725, -0.19145, -0.005491)
    np.testing.assert_allclose(ur5.position(np.zeros(6)), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ur5_dh(np.zeros(6))[:3, 3], expected, rtol=0, atol=1e-12)


def test_panda_at_zero_is_the_closed_form_of_its_dh_table(panda: mi.Arm) -> None:
    # all joints at zero: the arm stands straight up, the flange turned down by joint 7's offset
    expected = np.array([0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107 - PANDA_TCP])
    np.testing.assert_allclose(panda.position(np.zeros(9)), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("name", "dh", "lower", "upper"),
    [
        ("ur5", ur5_dh, -UR5_LIMITS, UR5_LIMITS),
        ("panda", panda_mdh, PANDA_LOWER, PANDA_UPPER),
    ],
)
def test_tool_pose_equals_the_dh_table_within_the_limits(
    request: pytest.FixtureRequest,
    name: str,
    dh: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    arm: mi.Arm = request.getfixturevalue(name)
    for x in _samples(lower, upper, seed=len(name)):
        T = dh(x)
        np.testing.assert_allclose(arm.position(x), T[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(_tool_pose(arm, x).rotation, T[:3, :3], rtol=0, atol=1e-12)


def test_panda_fingers_do_not_move_the_tool(panda: mi.Arm) -> None:
    x = np.array([0.3, -0.5, 0.2, -2.0, 0.4, 1.8, 0.7, 0.0, 0.0])
    opened = x.copy()
    opened[7:] = [0.04, 0.013]
    np.testing.assert_allclose(panda.position(opened), panda.position(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(panda.forward(x)[1][:, 7:], 0.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("name", "lower", "upper"),
    [("ur5", -UR5_LIMITS, UR5_LIMITS), ("panda", PANDA_LOWER, PANDA_UPPER)],
)
def test_position_jacobian_matches_central_differences(
    request: pytest.FixtureRequest, name: str, lower: np.ndarray, upper: np.ndarray
) -> None:
    arm: mi.Arm = request.getfixturevalue(name)
    h = 1e-6
    for x in _samples(lower, upper, seed=7):
        y, J = arm.forward(x)
        np.testing.assert_allclose(y, arm.position(x), rtol=0, atol=1e-15)
        J_fd = np.column_stack(
            [(arm.position(x + h * e) - arm.position(x - h * e)) / (2 * h) for e in np.eye(arm.p)]
        )
        assert J.shape == (3, arm.p)
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-7)


# -- locked joints ------------------------------------------------------------------------

FINGERS = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.035}


def test_a_locked_arm_is_the_full_arm_at_the_locked_values() -> None:
    full = mi.Arm(URDF / "panda.urdf", "tool")
    locked = mi.Arm(URDF / "panda.urdf", "tool", lock=FINGERS)
    assert locked.p == 7 and locked.joint_names == full.joint_names[:7] and locked.lock == FINGERS
    rng = np.random.default_rng(8)
    for _ in range(20):
        x = rng.uniform(full.model.lowerPositionLimit[:7], full.model.upperPositionLimit[:7])
        x_full = np.r_[x, FINGERS["panda_finger_joint1"], FINGERS["panda_finger_joint2"]]
        np.testing.assert_allclose(locked.position(x), full.position(x_full), rtol=0, atol=1e-12)
        np.testing.assert_allclose(locked.forward(x)[1], full.forward(x_full)[1][:, :7], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("lock", "key", "words"),
    [
        ("{ wrist = 0.1 }", "arm.lock.wrist", "no joint 'wrist'"),
        (
            "{ panda_finger_joint1 = 0.5 }",
            "arm.lock.panda_finger_joint1",
            "outside the joint's limits [0, 0.04]",
        ),
        ('{ panda_finger_joint1 = "open" }', "arm.lock.panda_finger_joint1", "must be a number"),
        ("5", "arm.lock", "must be a table"),
    ],
)
def test_a_bad_lock_is_refused_naming_the_key(tmp_path: Path, lock: str, key: str, words: str) -> None:
    text = (
        (EXAMPLES / "panda_unicycle.toml")
        .read_text()
        .replace("lock = { panda_finger_joint1 = 0.02, panda_finger_joint2 = 0.02 }", f"lock = {lock}")
        .replace('"../urdf/panda.urdf"', json.dumps(str(URDF / "panda.urdf")))
    )
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(mi.ProblemError) as info:
        mi.load_problem(path)
    assert f"key '{key}'" in str(info.value) and words in str(info.value)


def test_the_panda_example_solves_with_the_default_algorithm_and_round_trips(tmp_path: Path) -> None:
    problem, settings = mi.load_problem(EXAMPLES / "panda_unicycle.toml")
    assert problem.arm.p == 7 and problem.map.held == (3, 4, 5, 6)
    result = mi.verify(mi.solve(problem, settings))
    assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9
    result.save(tmp_path / "r.json")
    back = mi.Result.load(tmp_path / "r.json")
    assert back.problem == problem and back.problem.arm.lock == problem.arm.lock
    assert mi.verify(back).verified_error == pytest.approx(result.verified_error, rel=1e-9, abs=1e-15)


# -- the Gen3-class arm: four continuous joints ---------------------------------------------------


def test_gen3_joints_are_continuous_but_three(gen3: mi.Arm) -> None:
    assert gen3.p == 7 and gen3.model.nq == 11  # four (cos, sin) pairs
    np.testing.assert_array_equal(gen3.continuous, [True, False, True, False, True, False, True])
    for j in range(7):
        bound = GEN3_LIMITED.get(j, math.inf)
        assert (gen3.lower[j], gen3.upper[j]) == (-bound, bound)


def test_gen3_at_zero_stands_straight_up(gen3: mi.Arm) -> None:
    # the lateral offsets of joints 2 and 4 add up; the heights are the sum of the |d_i|
    expected = np.array([0.0, -(0.0054 + 0.0064 + 0.0064 + 0.0064), 1.1873])
    np.testing.assert_allclose(gen3.position(np.zeros(7)), expected, rtol=0, atol=1e-12)


def test_gen3_tool_pose_equals_its_dh_table_beyond_a_turn(gen3: mi.Arm) -> None:
    lower = np.array([-3 * math.pi if j not in GEN3_LIMITED else -GEN3_LIMITED[j] for j in range(7)])
    for x in _samples(lower, -lower, seed=9):
        T = gen3_dh(x)
        rotation, position = gen3.placement(x)
        np.testing.assert_allclose(position, T[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(rotation, T[:3, :3], rtol=0, atol=1e-12)


def test_gen3_jacobian_matches_central_differences(gen3: mi.Arm) -> None:
    h = 1e-6
    for x in _samples(np.full(7, -2.2), np.full(7, 2.2), seed=10, n=10):
        _, J = gen3.forward(x)
        J_fd = np.column_stack(
            [(gen3.position(x + h * e) - gen3.position(x - h * e)) / (2 * h) for e in np.eye(7)]
        )
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-7)


# -- every shipped real arm on both platforms, position and pose, with the default algorithm -------

REAL_ARMS = {
    "ur5": (UR5, [0.4, -1.2, 1.5, -0.8, 1.2, 0.3], None, [0.2, 0.0, 0.5]),
    "panda": (
        PANDA,
        [0.6, -0.5, 0.3, -2.0, 0.2, 1.6, 0.7],
        {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
        [0.1, 0.0, 0.4],
    ),
    "gen3": (GEN3, [0.3, 0.6, 0.2, 1.5, 0.4, 1.0, 0.5], None, [0.1, 0.0, 0.3]),
}
STARTS = {"car": [-1.0, 0.5, 0.2, 0.0], "unicycle": [-1.0, 0.5, 0.2]}


@pytest.mark.parametrize("pose", [False, True], ids=["position", "pose"])
@pytest.mark.parametrize("platform", ["car", "unicycle"])
@pytest.mark.parametrize("arm", list(REAL_ARMS))
def test_real_arms_reach_targets_with_the_default_algorithm(arm: str, platform: str, pose: bool) -> None:
    urdf, x0, lock, mount = REAL_ARMS[arm]
    args = {
        "platform": platform,
        "q0": STARTS[platform],
        "urdf": urdf,
        "x0": x0,
        "harmonics": [1, 1],
        "lambda0": [1.0, 0.3, 0.2, 0.3, 0.1, -0.1],
        "mount": mount,
        "lock": lock,
    }
    start = mi.Problem.create(target=[0.0, 0.0, 1.0], **args)  # type: ignore[arg-type]
    # the target: the tool at a configuration drawn within the limits
    z = start.z0 + 0.5 * np.random.default_rng(11).standard_normal(start.z0.size)
    s = start.basis.size
    z[s:] = np.clip(z[s:], start.arm.lower + 0.05, start.arm.upper - 0.05)
    reached = start.kinematics().evaluate(z)
    problem = mi.Problem.create(target=reached.y, rotation=reached.rotation if pose else None, **args)  # type: ignore[arg-type]
    result = mi.verify(mi.solve(problem))
    assert result.converged, result.message
    assert result.verified_position_error is not None and result.verified_position_error <= 1e-9
    if pose:
        assert result.verified_orientation_error is not None and result.verified_orientation_error <= 1e-9
    assert result.limits_mode == "enforce" and not [v for v in result.limits if v.kind == "joint"]
