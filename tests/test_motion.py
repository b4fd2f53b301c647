"""Trajectory export (mobile_ik.motion, mobile_ik.export): q(T) and the tool pose equal the result's,
q(t) equals an independent integration, the files read back equal, bad input refused."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import mobile_ik as mi
from mobile_ik.cli import main
from mobile_ik.export import load_motions, motion_csv, save_motions
from mobile_ik.motion import MAX_SAMPLES, RATES, TOOL_COLUMNS, motion_at

from .conftest import EXAMPLES


@pytest.fixture(scope="module")
def fig2_motion(fig2_result: mi.Result) -> mi.Motion:
    return fig2_result.motion(41)


def _car(lam: np.ndarray, basis: mi.FourierBasis, length: float):
    """The car's vector field (eq. 18) in plain Python, under u = P(t) λ."""

    def rhs(t: float, q: np.ndarray) -> list[float]:
        v, steering_rate = basis.matrix(t) @ lam
        theta, phi = q[2], q[3]
        return [
            v * math.cos(theta) * math.cos(phi),
            v * math.sin(theta) * math.cos(phi),
            v * math.sin(phi) / length,
            steering_rate,
        ]

    return rhs


def test_the_end_is_the_results(fig2_result: mi.Result, fig2_motion: mi.Motion) -> None:
    problem = fig2_result.problem
    np.testing.assert_allclose(fig2_motion.q[-1], fig2_result.q_final, rtol=0, atol=1e-9)
    rotations, positions = problem.manipulator.tool_poses(fig2_result.q_final[None], fig2_result.x)
    np.testing.assert_allclose(fig2_motion.position[-1], positions[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(fig2_motion.rotations()[-1], rotations[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(fig2_motion.position[-1], problem.target, rtol=0, atol=1e-9)
    # the check's error is verify's: the same integration
    assert fig2_motion.error == pytest.approx(fig2_result.verified_error, rel=1e-12, abs=1e-15)
    assert np.array_equal(fig2_motion.x[0], problem.x0) and np.array_equal(fig2_motion.x[-1], fig2_result.x)
    np.testing.assert_allclose(np.linalg.norm(fig2_motion.quaternion, axis=1), 1.0, atol=1e-14)
    assert (
        fig2_motion.quaternion[0, 3] >= 0
        and (np.sum(fig2_motion.quaternion[1:] * fig2_motion.quaternion[:-1], axis=1) > 0).all()
    )


def test_q_is_an_independent_integration(fig2_result: mi.Result, fig2_motion: mi.Motion) -> None:
    problem = fig2_result.problem
    rhs = _car(fig2_result.lam, problem.basis, problem.platform.values["length"])
    t = fig2_motion.t
    assert t[0] == 0.0 and t[-1] == problem.basis.horizon and np.allclose(np.diff(t), t[1])
    ivp = solve_ivp(rhs, (0.0, t[-1]), problem.q0, method="DOP853", t_eval=t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fig2_motion.q, ivp.y.T, rtol=0, atol=1e-8)
    np.testing.assert_allclose(fig2_motion.q[0], problem.q0, rtol=0, atol=0)


def test_controls_joints_and_tool_at_each_sample(fig2_result: mi.Result, fig2_motion: mi.Motion) -> None:
    problem = fig2_result.problem
    basis = problem.basis
    for k in (0, 7, 20, 40):
        t = fig2_motion.t[k]
        np.testing.assert_allclose(fig2_motion.u[k], basis.matrix(t) @ fig2_result.lam, atol=1e-14)
        x = problem.x0 + t / basis.horizon * (fig2_result.x - problem.x0)
        np.testing.assert_allclose(fig2_motion.x[k], x, atol=1e-14)
        rotations, positions = problem.manipulator.tool_poses(fig2_motion.q[k : k + 1], x)
        np.testing.assert_allclose(fig2_motion.position[k], positions[0], atol=1e-12)
        np.testing.assert_allclose(fig2_motion.rotations()[k], rotations[0], atol=1e-12)
    assert fig2_motion.state_names == ("x", "y", "theta", "phi")
    assert fig2_motion.control_names == ("v", "steering_rate")
    assert fig2_motion.joint_names == tuple(problem.arm.joint_names)
    assert fig2_motion.columns[-7:] == TOOL_COLUMNS and fig2_motion.table().shape == (41, 17)
    with pytest.raises(ValueError):
        fig2_motion.q[0, 0] = 1.0


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_files_read_back_equal(tmp_path: Path, fig2_result: mi.Result, suffix: str) -> None:
    out = tmp_path / f"motion{suffix}"
    assert main(["export", str(_saved(tmp_path, fig2_result)), "--samples", "41", "--out", str(out)]) == 0
    back = load_motions(out)
    assert isinstance(back, mi.Motion)
    expected = fig2_result.motion(41)
    for name in ("t", "q", "u", "x", "position", "quaternion", *RATES):
        assert np.array_equal(getattr(back, name), getattr(expected, name)), name
    assert (back.time_law, back.horizon, back.duration, back.wheel_names) == (
        "linear",
        1.0,
        1.0,
        expected.wheel_names,
    )
    assert back.columns == expected.columns and back.error == expected.error
    assert back.interpolation == expected.interpolation
    text = out.read_text()
    if suffix == ".csv":
        header = next(line for line in text.splitlines() if not line.startswith("#"))
        old = "t,x,y,theta,phi,v,steering_rate,x1,x2,x3," + ",".join(TOOL_COLUMNS)
        rates = ",s,state_rate.x,state_rate.y,state_rate.theta,state_rate.phi,joint_rate.x1,"
        assert header.startswith(old + rates) and header.endswith(",wheel.steering_rate")
        assert "# x(t): arm joints, linear in time" in text and "units: t s" in text
    else:
        data = json.loads(text)
        assert data["format"] == "mobile_ik.motion/1" and list(data["states"]) == ["x", "y", "theta", "phi"]
        assert list(data["tool"]) == list(TOOL_COLUMNS) and data["interpolation"].startswith("linear")


def _saved(tmp_path: Path, result: mi.Result, change: float = 0.0) -> Path:
    data = json.loads(result.to_json())
    data["lambda"][0] += change
    path = tmp_path / f"result{change:g}.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("samples", ["1", "0", "-3", str(MAX_SAMPLES + 1)])
def test_bad_sample_counts_are_refused(tmp_path: Path, fig2_result: mi.Result, capsys, samples: str) -> None:
    out = tmp_path / "m.csv"
    assert main(["export", str(_saved(tmp_path, fig2_result)), "--samples", samples, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--samples" in err and samples in err, err
    assert not out.exists()
    for bad in (1, MAX_SAMPLES + 1, 2.0, True):
        with pytest.raises(mi.ProblemError, match="samples"):
            fig2_result.motion(bad)  # type: ignore[arg-type]


def test_a_result_that_does_not_verify_is_refused(tmp_path: Path, fig2_result: mi.Result, capsys) -> None:
    bad = _saved(tmp_path, fig2_result, 1e-3)
    out = tmp_path / "m.json"
    assert main(["export", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and "does not verify" in err, err
    assert not out.exists()
    assert main(["export", str(bad), "--out", str(out), "--no-check", "--samples", "3"]) == 0
    assert load_motions(out).error > 1e-6  # type: ignore[union-attr]
    tampered = mi.Result.load(bad)
    with pytest.raises(mi.NotVerifiedError, match="does not verify"):
        tampered.motion()


def test_other_bad_input_is_one_line_and_writes_nothing(
    tmp_path: Path, fig2_result: mi.Result, capsys
) -> None:
    saved = str(_saved(tmp_path, fig2_result))
    cases = [
        ([saved, "--out", str(tmp_path / "m.txt")], "m.txt"),
        ([str(tmp_path / "missing.json"), "--out", str(tmp_path / "m.csv")], "missing.json"),
        ([saved, "--out", str(tmp_path / "no" / "m.csv")], "m.csv"),
    ]
    for args, words in cases:
        assert main(["export", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result0.json"]


def test_a_write_that_fails_leaves_nothing(tmp_path: Path, fig2_motion: mi.Motion, monkeypatch) -> None:
    out = tmp_path / "m.csv"
    out.write_text("old")

    def broken(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("os.fsync", broken)
    with pytest.raises(mi.MobileIKError, match="No space left"):
        save_motions(fig2_motion, out)
    assert out.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["m.csv"]


@pytest.fixture(scope="module")
def short_path() -> mi.PathResult:
    problem, settings = mi.load_problem(EXAMPLES / "circle_follow.toml")
    targets = [[0.0, 0.0, 1.0], [-0.02, 0.05, 1.0], [-0.06, 0.1, 1.0]]
    return mi.follow(problem, targets, settings)


def test_a_path_gives_one_motion_per_sample(tmp_path: Path, short_path: mi.PathResult) -> None:
    assert short_path.converged
    motions = short_path.motions(11)
    s = short_path.problem.basis.size
    assert len(motions) == 3
    for k, (item, result) in enumerate(zip(motions, short_path.results)):
        start = short_path.problem.x0 if k == 0 else short_path.configurations[k - 1][s:]
        assert np.array_equal(item.x[0], start) and np.array_equal(
            item.x[-1], short_path.configurations[k][s:]
        )
        np.testing.assert_allclose(item.q[-1], result.q_final, atol=1e-9)
        np.testing.assert_allclose(item.position[-1], short_path.targets[k], atol=1e-9)
        same = result.motion(11)  # the sample's own result: the same motion
        assert np.array_equal(same.q, item.q) and np.array_equal(same.x, item.x)
    path_file = tmp_path / "path.json"
    short_path.save(path_file)
    loaded = mi.PathResult.load(path_file).motions(11)  # no results in a file: the same motions
    assert all(np.array_equal(a.table(), b.table()) for a, b in zip(loaded, motions))
    for suffix in (".csv", ".json"):
        out = tmp_path / f"motions{suffix}"
        assert main(["export", str(path_file), "--samples", "11", "--out", str(out)]) == 0
        back = load_motions(out)
        assert isinstance(back, list) and len(back) == 3
        assert all(np.array_equal(a.table(), b.table()) for a, b in zip(back, motions))
    header = next(line for line in motion_csv(motions).splitlines() if not line.startswith("#"))
    assert header.startswith("sample,t,x,y,theta,")


def test_motion_at_a_configuration(fig2_result: mi.Result) -> None:
    problem = fig2_result.problem
    direct = motion_at(problem, fig2_result.z, 5)
    assert np.array_equal(direct.table(), fig2_result.motion(5).table())
    with pytest.raises(mi.NotVerifiedError):
        motion_at(problem, problem.z0, 5)
    assert motion_at(problem, problem.z0, 5, check=False).error > 1e-3


def test_a_pose_task_ends_at_the_target_pose() -> None:
    problem, settings = mi.load_problem(EXAMPLES / "ur5_car_pose.toml")
    result = mi.solve(problem, settings)
    found = result.motion(11)
    assert problem.orientation is not None
    np.testing.assert_allclose(found.rotations()[-1], problem.orientation, rtol=0, atol=1e-9)
    np.testing.assert_allclose(found.position[-1], problem.target, rtol=0, atol=1e-9)
    assert found.error == pytest.approx(mi.verify(result).verified_error, rel=1e-12, abs=1e-15)
    assert found.joint_names == tuple(problem.arm.joint_names) and found.x.shape == (11, 6)
