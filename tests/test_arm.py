"""The RTR arm from URDF: Pinocchio's kinematics on the car equals eq. (18)."""

from __future__ import annotations

import logging
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi

from .conftest import RTR, car_problem, paper_tables, toml_text


def eq18(q: np.ndarray, x: np.ndarray, l2: float = 0.5, l3: float = 1.0) -> np.ndarray:
    reach = l2 + l3 * np.cos(x[2])
    return np.array(
        [
            q[0] + reach * np.cos(q[2] + x[0]),
            q[1] + reach * np.sin(q[2] + x[0]),
            x[1] + l3 * np.sin(x[2]),
        ]
    )


@pytest.mark.slow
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
    assert info.value.key == "tip"  # relative to the [arm] table; the problem-file layer adds "arm."
    assert info.value.value == "gripper"


def test_missing_and_invalid_urdf(tmp_path) -> None:
    with pytest.raises(mi.URDFError, match="not found"):
        mi.Arm(tmp_path / "nope.urdf", "tool")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(mi.URDFError, match=r"valid URDF|Pinocchio"):
        mi.Arm(bad, "a")


LIMIT = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'


def _two_joint_urdf(second: str, extra: str = "") -> str:
    joint = (
        '<joint name="{name}" type="{type}"><parent link="{parent}"/><child link="{child}"/>'
        '<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>' + LIMIT + "{extra}</joint>"
    )
    return (
        '<?xml version="1.0"?><robot name="r2"><link name="l0"/><link name="l1"/><link name="l2"/>'
        + joint.format(name="j1", type="revolute", parent="l0", child="l1", extra="")
        + joint.format(name="j2", type=second, parent="l1", child="l2", extra=extra)
        + "</robot>"
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            _two_joint_urdf("revolute", '<mimic joint="j1" multiplier="2"/>'),
            "joint 'j2' mimics 'j1'; a moving mimic joint is not supported (lock 'j1' in [arm] lock, "
            "and 'j2' follows it; or remove the mimic tag)",
        ),
        (_two_joint_urdf("planar"), "joint 'j2' is of type planar; planar joints are not supported"),
        (_two_joint_urdf("floating"), "joint 'j2' is of type floating; floating joints are not supported"),
    ],
)
def test_unsupported_joints_are_refused_by_name(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "two.urdf"
    path.write_text(text)
    with pytest.raises(mi.URDFError) as info:
        mi.Arm(path, "l2")
    assert message in str(info.value)
    assert info.value.key == "urdf" and info.value.value == str(path)


def test_a_urdf_that_is_not_utf8_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "latin1.urdf"
    path.write_bytes(RTR.read_bytes().replace(b'name="rtr"', b'name="r\xe9sum\xe9"', 1))
    with pytest.raises(mi.URDFError, match=r"not UTF-8 text \(byte 0xe9 at offset \d+\)") as info:
        mi.Arm(path, "tool")
    assert info.value.key == "urdf"


def test_the_text_validated_is_the_text_used(tmp_path: Path, monkeypatch) -> None:
    # an empty <geometry/> fails yourdfpy while Pinocchio builds it: the file at `urdf` is valid
    broken = RTR.read_text().replace(
        "</robot>", '<link name="extra"><visual><geometry/></visual></link></robot>'
    )
    assert broken != RTR.read_text()
    with pytest.raises(mi.URDFError, match="not a valid URDF"):
        mi.Arm(RTR, "tool", text=broken)

    def no_temporary_files(*_args, **_kwargs):
        raise AssertionError("a temporary file was created")

    monkeypatch.setattr(tempfile, "mkstemp", no_temporary_files)
    monkeypatch.setattr(tempfile, "NamedTemporaryFile", no_temporary_files)
    arm = mi.Arm(tmp_path / "moved-away.urdf", "tool", text=RTR.read_text())  # as a saved result
    assert arm.joint_names == ["x1", "x2", "x3"]


BROKEN = {
    "mismatched tags": ("<robot name='x'><link name='a'></robot>", "Opening and ending tag mismatch"),
    "two root links": ("<robot name='r'><link name='a'/><link name='b'/></robot>", "2 root links: 'a', 'b'"),
    "bad joint type": (_two_joint_urdf("bogus"), "not part of allowed values"),
}


@pytest.mark.parametrize("name", BROKEN)
def test_a_broken_urdf_is_one_line_and_nothing_else_printed(tmp_path: Path, capfd, caplog, name: str) -> None:
    text, reason = BROKEN[name]
    path = tmp_path / "broken.urdf"
    path.write_text(text)
    caplog.set_level(logging.DEBUG)
    with pytest.raises(mi.URDFError) as info:
        mi.Arm(path, "a")
    message = str(info.value)
    assert reason in message and "\n" not in message, message
    assert info.value.key == "urdf"
    assert capfd.readouterr() == ("", "")  # neither yourdfpy's log nor urdfdom's C++ output
    assert not [r for r in caplog.records if r.name.startswith("yourdfpy")]


@pytest.mark.slow
@pytest.mark.parametrize("name", BROKEN)
def test_the_cli_says_one_line_for_a_broken_urdf(tmp_path: Path, name: str) -> None:
    urdf = tmp_path / "broken.urdf"
    urdf.write_text(BROKEN[name][0])
    problem = tmp_path / "problem.toml"
    problem.write_text(toml_text(**paper_tables(arm={"urdf": str(urdf)})))
    proc = subprocess.run(
        [sys.executable, "-m", "mobile_ik", "solve", str(problem)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and BROKEN[name][1] in lines[0] and "broken.urdf" in lines[0], proc.stderr
    assert proc.stdout == ""


def test_a_continuous_joint_is_one_angle(tmp_path: Path) -> None:
    """The same chain with j2 continuous and with j2 revolute: same positions and Jacobians."""
    continuous, revolute = tmp_path / "c.urdf", tmp_path / "r.urdf"
    continuous.write_text(_two_joint_urdf("continuous"))
    revolute.write_text(_two_joint_urdf("revolute").replace('lower="-3" upper="3"', 'lower="-30" upper="30"'))
    a, b = mi.Arm(continuous, "l2"), mi.Arm(revolute, "l2")
    assert a.p == 2 and a.model.nq == 3 and a.joint_names == ["j1", "j2"]
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform(-2.5, 2.5, 2) * [1, 4]  # the continuous joint beyond ±π too
        np.testing.assert_allclose(a.position(x), b.position(x), rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.forward(x)[1], b.forward(x)[1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.configuration(x)[1:], [np.cos(x[1]), np.sin(x[1])], rtol=0, atol=0)
    locked = mi.Arm(continuous, "l2", lock={"j2": 4.0})
    np.testing.assert_allclose(locked.position([0.7]), b.position([0.7, 4.0]), rtol=0, atol=1e-12)
