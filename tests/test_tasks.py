"""Pose tasks (r = 6): orientation forms, the log6 error and its Jacobian, solves, files, drawing."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mobile_ik as mi
from mobile_ik import files, viz
from mobile_ik.cli import main
from mobile_ik.tasks import Task, target_rotation

from .conftest import EXAMPLES, RTR, paper_tables, toml_text

ROOT = Path(__file__).resolve().parents[1]
UR5 = ROOT / "urdf" / "ur5.urdf"
PANDA = ROOT / "urdf" / "panda.urdf"
FINGERS = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}


def ur5_car(**changes: object) -> mi.Problem:
    args: dict[str, object] = {
        "platform": "car",
        "q0": [-1.0, 0.5, 0.2, 0.1],
        "urdf": UR5,
        "x0": [0.4, -1.2, 1.5, -0.8, 1.2, 0.3],
        "harmonics": [1, 1],
        "lambda0": [1.0, 0.3, 0.2, 0.3, 0.1, -0.1],
        "mount": [0.2, 0.0, 0.5],
        "mount_rpy": [0.1, -0.2, 0.3],
        "target": [0.0, 1.0, 0.9],
        "rpy": [1.3, -0.4, -2.5],
    }
    args.update(changes)
    return mi.Problem.create(**args)  # type: ignore[arg-type]


def panda_unicycle(**changes: object) -> mi.Problem:
    args: dict[str, object] = {
        "platform": "unicycle",
        "q0": [-2.0, 1.0, 0.0],
        "urdf": PANDA,
        "x0": [0.6, -0.5, 0.3, -2.0, 0.2, 1.6, 0.7],
        "harmonics": [1, 1],
        "lambda0": [1.0, 0.3, 0.2, 0.3, 0.1, -0.1],
        "mount": [0.1, 0.0, 0.4],
        "lock": FINGERS,
        "target": [-0.33, 2.43, 1.25],
        "quaternion": [0.0, 0.0, 0.0, 1.0],
    }
    args.update(changes)
    return mi.Problem.create(**args)  # type: ignore[arg-type]


def tool_pose_by_hand(problem: mi.Problem, q: np.ndarray, x: np.ndarray) -> pin.SE3:
    """The tool's world pose from the platform's mount pose and Pinocchio's FK, composed here."""
    px, py, heading = problem.platform.mount_pose(q)
    base = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, float(heading)), np.array([px, py, 0.0]))
    mount = pin.SE3(pin.rpy.rpyToMatrix(problem.mount_rpy), problem.mount)
    data = problem.arm.model.createData()
    pin.framesForwardKinematics(problem.arm.model, data, problem.arm.configuration(x))
    return base * mount * data.oMf[problem.arm.frame_id]


# -- orientation forms ----------------------------------------------------------------------------


def test_the_three_forms_of_one_orientation_agree() -> None:
    rpy = np.array([0.3, -0.7, 2.1])
    R = pin.rpy.rpyToMatrix(rpy)
    quaternion = pin.Quaternion(R).coeffs()  # (x, y, z, w)
    for given in ({"rpy": rpy}, {"quaternion": quaternion}, {"rotation": R.tolist()}):
        np.testing.assert_allclose(target_rotation(**given), R, rtol=0, atol=1e-15)


def test_quaternion_is_scalar_last() -> None:
    half = math.sqrt(0.5)  # a quarter turn about z
    R = target_rotation(quaternion=[0.0, 0.0, half, half])
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], rtol=0, atol=1e-15)


def test_position_task_has_no_orientation() -> None:
    assert target_rotation() is None
    problem = ur5_car(rpy=None)
    assert problem.task.r == 3 and problem.layout.r == 3 and problem.orientation is None


@pytest.mark.parametrize(
    ("given", "key", "words"),
    [
        ({"rpy": [0, 0, 0], "quaternion": [0, 0, 0, 1]}, "rpy", "give one orientation"),
        ({"quaternion": [0, 0, 0, 1.00001]}, "quaternion", "unit quaternion"),
        ({"quaternion": [0, 0, 1]}, "quaternion", "4"),
        ({"rotation": [[1, 0, 0], [0, 1, 0.01], [0, 0, 1]]}, "rotation", "RᵀR differs"),
        ({"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}, "rotation", "reflection"),
        ({"rotation": [[1, 0, 0], [0, 1, 0]]}, "rotation", "3 × 3"),
        ({"rpy": [0, math.nan, 0]}, "rpy", "finite"),
    ],
)
def test_bad_orientations_are_refused_by_key(given: dict[str, object], key: str, words: str) -> None:
    changes: dict[str, object] = {"rpy": None, **given}
    with pytest.raises(mi.ProblemError) as info:
        ur5_car(**changes)
    assert info.value.key == key
    assert words in str(info.value)


def test_a_quaternion_within_the_tolerance_is_normalised() -> None:
    problem = ur5_car(rpy=None, quaternion=[0.0, 0.0, 0.0, 1.0 + 5e-7])
    np.testing.assert_allclose(problem.orientation, np.eye(3), rtol=0, atol=1e-15)


def test_too_few_joints_for_a_pose_names_what_to_change() -> None:
    with pytest.raises(mi.ProblemError) as info:
        mi.Problem.create(
            platform="car",
            q0=[0, 0, 0, 0],
            urdf=RTR,
            x0=[1.0, 0.5, 1.0],
            harmonics=[1, 1],
            lambda0=[1.0] * 6,
            target=[1, 1, 1],
            rpy=[0, 0, 0],
        )
    message = str(info.value)
    assert "p = 3" in message and "r = 6" in message and "[task]" in message and "[arm] urdf" in message


# -- the error and its Jacobian -------------------------------------------------------------------


def test_pose_error_is_log6_of_the_relative_pose() -> None:
    problem = ur5_car()
    ev = problem.kinematics().evaluate(problem.z0)
    tool = tool_pose_by_hand(problem, ev.q_final, problem.x0)
    np.testing.assert_allclose(ev.y, tool.translation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ev.rotation, tool.rotation, rtol=0, atol=1e-12)
    target = pin.SE3(problem.orientation, problem.target)
    np.testing.assert_allclose(ev.e, pin.log6(target.inverse() * tool).vector, rtol=0, atol=1e-12)


def test_the_error_vanishes_at_a_reached_pose() -> None:
    base = ur5_car()
    ev = base.kinematics().evaluate(base.z0)
    reached = ur5_car(target=ev.y, rpy=None, rotation=ev.rotation)
    again = reached.kinematics().evaluate(reached.z0)
    assert float(np.abs(again.e).max()) < 1e-14


def test_position_task_error_and_jacobian_are_unchanged() -> None:
    problem = ur5_car(rpy=None)
    ev = problem.kinematics().evaluate(problem.z0)
    y, C, D = problem.manipulator.tool(ev.q_final, problem.x0)
    np.testing.assert_array_equal(ev.e, y - problem.target)
    np.testing.assert_allclose(ev.J, np.hstack([C @ ev.S, D]), rtol=0, atol=1e-15)


def test_orientation_error_is_the_rotation_angle() -> None:
    R = pin.rpy.rpyToMatrix(0.2, 0.1, -0.3)
    task = Task(np.zeros(3), R)
    turn = pin.exp3(np.array([0.0, 0.0, 0.25]))  # 0.25 rad about z
    assert task.orientation_error(R @ turn) == pytest.approx(0.25, abs=1e-15)
    assert task.position_error(np.array([3.0, 4.0, 0.0])) == 5.0


# -- solving ---------------------------------------------------------------------------------------


def reachable(build, seed: int, scale: float) -> mi.Problem:  # type: ignore[no-untyped-def]
    """A pose target reached by a perturbed start (the tool's pose there)."""
    base = build()
    rng = np.random.default_rng(seed)
    ev = base.kinematics().evaluate(base.z0 + scale * rng.standard_normal(base.z0.size))
    return build(target=ev.y, rpy=None, quaternion=None, rotation=ev.rotation)


@pytest.mark.parametrize(("build", "seed"), [(ur5_car, 1), (panda_unicycle, 2)])
def test_default_algorithm_reaches_a_pose_verified(build, seed: int) -> None:  # type: ignore[no-untyped-def]
    problem = reachable(build, seed, 0.3)
    result = mi.verify(mi.solve(problem))
    assert result.converged, result.message
    assert result.verified_position_error is not None and result.verified_position_error <= 1e-9
    assert result.verified_orientation_error is not None and result.verified_orientation_error <= 1e-9
    # the independent re-check composes the tool pose by hand
    _, qs, _ = mi.simulate(problem, result.z, np.array([0.0, problem.basis.horizon]))
    tool = tool_pose_by_hand(problem, qs[-1], result.x)
    assert np.linalg.norm(tool.translation - problem.target) <= 1e-9
    assert np.linalg.norm(pin.log3(problem.orientation.T @ tool.rotation)) <= 1e-9


@pytest.mark.parametrize("name", ["ur5_car_pose.toml", "panda_unicycle_pose.toml"])
def test_pose_examples_solve_with_the_default_algorithm_within_limits(name: str) -> None:
    problem, settings = mi.load_problem(EXAMPLES / name)
    assert problem.task.r == 6 and settings.algorithm == "auto"
    result = mi.verify(mi.solve(problem, settings))
    assert result.converged and result.limits_mode == "enforce" and result.limits == ()
    assert np.all(result.x >= problem.arm.lower) and np.all(result.x <= problem.arm.upper)
    assert result.verified_position_error <= 1e-9 and result.verified_orientation_error <= 1e-9  # type: ignore[operator]
    assert result.error <= settings.tolerance


# -- files and drawing ------------------------------------------------------------------------------


def test_pose_problem_round_trips_through_its_tables() -> None:
    problem = ur5_car()
    tables = files.problem_tables(problem)
    assert tables["task"]["rotation"] == problem.orientation.tolist()  # type: ignore[union-attr]
    again, _ = files.problem_from_tables(tables, base=None, source="t")
    assert again == problem and again != ur5_car(rpy=[1.3, -0.4, -2.4])
    np.testing.assert_array_equal(again.orientation, problem.orientation)


def test_pose_result_round_trips_with_both_errors(tmp_path: Path) -> None:
    result = mi.verify(mi.solve(reachable(ur5_car, 1, 0.3)))
    path = tmp_path / "r.json"
    result.save(path)
    data = json.loads(path.read_text())
    assert data["orientation_error"] == result.orientation_error
    assert data["verified_position_error"] == result.verified_position_error
    again = mi.Result.load(path)
    assert again.orientation_error == result.orientation_error
    assert again.position_error == result.position_error
    data.pop("orientation_error")
    path.write_text(json.dumps(data))
    with pytest.raises(mi.ResultFileError, match="orientation_error"):
        mi.Result.load(path)


def test_position_result_reports_its_position_error(fig2_result: mi.Result, tmp_path: Path) -> None:
    assert fig2_result.position_error == fig2_result.error
    assert fig2_result.orientation_error is None and fig2_result.verified_orientation_error is None
    data = fig2_result.to_dict()
    for kind in ("position", "orientation"):
        data.pop(f"{kind}_error")
        data.pop(f"verified_{kind}_error")  # a result written before pose tasks
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    assert mi.Result.load(path).position_error == fig2_result.error


def test_cli_refuses_two_orientations(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tables = paper_tables(task={"rpy": [0.0, 0.0, 0.0], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]})
    path = tmp_path / "two.toml"
    path.write_text(toml_text(**tables))
    out = tmp_path / "out.json"
    assert main(["solve", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "two.toml" in err and "task.rotation" in err and "one orientation" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_cli_prints_both_errors_of_a_pose(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", str(EXAMPLES / "ur5_car_pose.toml")]) == 0
    out = capsys.readouterr().out
    assert "position:" in out and "orientation:" in out and "rad" in out


def test_scene_draws_the_target_and_tip_frames() -> None:
    result = mi.solve(reachable(ur5_car, 1, 0.3))
    recorder = viz.Recorder()
    summary = viz.scene(result, recorder.visualizer)
    base = "/meshcat/mobile_ik"
    assert f"{base}/target_frame" in summary.objects and f"{base}/motion/mount/tip_frame" in summary.objects
    target = recorder.node(f"{base}/target_frame").transform
    assert target is not None
    np.testing.assert_allclose(target[:3, :3], result.problem.orientation, rtol=0, atol=1e-6)
    np.testing.assert_allclose(target[:3, 3], result.problem.target, rtol=0, atol=1e-6)


def test_path_scene_of_a_pose_task_moves_both_frames() -> None:
    problem = reachable(ur5_car, 1, 0.3)
    targets = problem.target + np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.02, 0.02, 0.0]])
    path = mi.follow(problem, targets)
    assert all(status is mi.Status.CONVERGED for status in path.statuses)
    recorder = viz.Recorder()
    summary = viz.path_scene(path, recorder.visualizer)
    base = "/meshcat/mobile_ik/path"
    assert {f"{base}/target_frame", f"{base}/mount/tip_frame"} <= set(summary.objects)
    assert {f"{base}/target_frame", f"{base}/mount/tip_frame"} <= set(summary.animated)
    first = recorder.node(f"{base}/target_frame").transform
    assert first is not None
    np.testing.assert_allclose(first[:3, :3], problem.orientation, rtol=0, atol=1e-6)
    np.testing.assert_allclose(first[:3, 3], targets[0], rtol=0, atol=1e-6)
