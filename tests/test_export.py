"""Motion files with time laws (mobile_ik.export, files.motions, files.ros2_yaml): the rate groups
read back bit for bit, old files still load, the ROS 2 YAML parsed back equals the motion, a path
exports as one motion, names cannot forge a CSV row, a path export is bounded, bad options refused."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import mobile_ik as mi
from mobile_ik.cli import main
from mobile_ik.export import load_motions, motion_csv, motion_dict, save_motions
from mobile_ik.motion import MAX_SAMPLES, RATES, motion_at, path_motion

from .conftest import EXAMPLES, RTR, car_problem


@pytest.fixture(scope="module")
def limited() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "unicycle_rtr.toml"))


@pytest.fixture(scope="module")
def fitted(limited: mi.Result) -> mi.Motion:
    return limited.motion(61, time_law="rest", fit_limits=True)


@pytest.fixture(scope="module")
def short_path() -> mi.PathResult:
    problem, settings = mi.load_problem(EXAMPLES / "circle_follow.toml")
    targets = [
        [0.0, 0.0, 1.0],
        [-0.02, 0.05, 1.0],
        [-0.06, 0.1, 1.0],
        [-0.12, 0.14, 1.0],
        [-0.18, 0.15, 1.0],
        [-0.24, 0.14, 1.0],
    ]
    result = mi.follow(problem, targets, settings)
    assert result.converged
    return result


def _same(a: mi.Motion, b: mi.Motion) -> None:
    for name in ("t", "q", "u", "x", "position", "quaternion", *RATES):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in ("state_names", "control_names", "joint_names", "wheel_names", "time_law", "fitted"):
        assert getattr(a, name) == getattr(b, name), name
    assert (a.duration, a.horizon, a.error, a.interpolation) == (
        b.duration,
        b.horizon,
        b.error,
        b.interpolation,
    )


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_a_fitted_motion_reads_back_bit_for_bit(tmp_path: Path, fitted: mi.Motion, suffix: str) -> None:
    out = tmp_path / f"m{suffix}"
    save_motions(fitted, out)
    back = load_motions(out)
    assert isinstance(back, mi.Motion)
    _same(back, fitted)
    assert back.wheel_names == ("left", "right") and back.fitted == "platform.max_speed = 1.5"
    text = out.read_text()
    if suffix == ".csv":
        assert "# time law: rest (rest to rest" in text and "wheel.left,wheel.right" in text
    else:
        data = json.loads(text)
        assert data["time_law"] == "rest" and data["duration"] == fitted.duration
        assert list(data["wheels"]) == ["left", "right"] and list(data["twist"]) == [
            "forward",
            "lateral",
            "yaw_rate",
        ]


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_a_file_written_before_time_laws_still_loads(tmp_path: Path, fitted: mi.Motion, suffix: str) -> None:
    plain = dataclasses.replace(
        fitted.__class__(**{f.name: getattr(fitted, f.name) for f in dataclasses.fields(fitted)}),
        **dict.fromkeys(RATES),
        wheel_names=(),
        time_law="linear",
        path_horizon=None,
        fitted="",
        interpolation="linear in time: x(t) = x0 + (t / T) (x - x0)",
    )
    out = tmp_path / f"old{suffix}"
    if suffix == ".csv":  # the first version's header: no duration, law or rate lines
        new = ("# duration:", "# path horizon:", "# time law:", "# fitted:", "# rates:")
        out.write_text(
            "".join(line for line in motion_csv(plain).splitlines(True) if not line.startswith(new))
        )
        assert "groups: t 1, states 3, controls 2, joints 3, tool 7\n" in out.read_text()
    else:
        data = motion_dict(plain)
        for key in ("duration", "time_law", "fitted"):
            del data[key]
        out.write_text(json.dumps(data))
    back = load_motions(out)
    assert isinstance(back, mi.Motion)
    assert back.state_rates is None and back.time_law == "linear" and back.duration == back.horizon
    assert np.array_equal(back.table(), fitted.table())


def test_the_ros2_yaml_parsed_back_equals_the_motion(
    tmp_path: Path, fitted: mi.Motion, limited: mi.Result
) -> None:
    out = tmp_path / "m.yaml"
    save_motions(fitted, out)
    data = yaml.safe_load(out.read_text())
    trajectory = data["joint_trajectory"]
    assert trajectory["joint_names"] == list(limited.problem.arm.joint_names) == ["x1", "x2", "x3"]
    assert trajectory["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    points = trajectory["points"]
    assert (
        len(points) == fitted.samples and data["duration"] == fitted.duration and data["time_law"] == "rest"
    )
    assert np.array_equal([p["positions"] for p in points], fitted.x)
    assert np.array_equal([p["velocities"] for p in points], fitted.joint_rates)
    assert np.array_equal([p["accelerations"] for p in points], fitted.joint_accelerations)
    assert all(p["effort"] == [] for p in points)
    times = [p["time_from_start"] for p in points]
    assert all(isinstance(t["sec"], int) and 0 <= t["nanosec"] < 10**9 for t in times)
    np.testing.assert_allclose([t["sec"] + t["nanosec"] * 1e-9 for t in times], fitted.t, rtol=0, atol=5e-10)
    twists = data["base_twist"]
    assert [list(t["header"]["stamp"].values()) for t in twists] == [list(t.values()) for t in times]
    assert {t["header"]["frame_id"] for t in twists} == {"base_link"}
    linear = np.array([[t["twist"]["linear"][k] for k in "xyz"] for t in twists])
    angular = np.array([[t["twist"]["angular"][k] for k in "xyz"] for t in twists])
    assert np.array_equal(linear[:, :2], fitted.twist[:, :2]) and np.array_equal(
        angular[:, 2], fitted.twist[:, 2]
    )
    assert (linear[:, 2] == 0).all() and (angular[:, :2] == 0).all()
    np.testing.assert_allclose(linear[:, 0], fitted.u[:, 0], atol=1e-14)  # a unicycle's twist is (v, 0, ω)


def test_the_cli_writes_each_format(tmp_path: Path, limited: mi.Result, fitted: mi.Motion, capsys) -> None:
    saved = tmp_path / "r.json"
    limited.save(saved)
    for out, extra in (("m.yaml", []), ("m.data", ["--format", "csv"])):
        args = ["export", str(saved), "--samples", "61", "--time-law", "rest", "--fit-limits", "--out"]
        code = main([*args, str(tmp_path / out), *extra])
        if out == "m.data":  # a suffix that is not the format's
            assert code == 2 and "ends in .csv" in capsys.readouterr().err
            continue
        assert code == 0 and "fitted to platform.max_speed = 1.5" in capsys.readouterr().out
    data = yaml.safe_load((tmp_path / "m.yaml").read_text())
    assert np.array_equal([p["positions"] for p in data["joint_trajectory"]["points"]], fitted.x)
    assert mi.export_motion(limited, tmp_path / "p.csv", 5, duration=3.0).duration == 3.0  # type: ignore[union-attr]


def test_a_path_exports_as_one_motion(tmp_path: Path, short_path: mi.PathResult) -> None:
    found = path_motion(short_path, 801, duration=6.0)
    assert found.time_law == "rest" and found.duration == 6.0 and found.horizon == 5.0
    s = short_path.problem.basis.size
    ends = [result.q_final for result in short_path.results]
    np.testing.assert_allclose(found.q[[0, -1]], [ends[0], ends[-1]], atol=1e-9)
    assert np.array_equal(found.x[[0, -1]], short_path.configurations[[0, -1], s:])
    np.testing.assert_allclose(found.position[[0, -1]], short_path.targets[[0, -1]], atol=1e-9)
    h = found.t[1] - found.t[0]
    for values, rates in (
        (found.q, found.state_rates),
        (found.x, found.joint_rates),
        (found.joint_rates, found.joint_accelerations),
    ):
        differences = (values[2:] - values[:-2]) / (2 * h)
        assert np.max(np.abs(differences - rates[1:-1]) / np.max(np.abs(rates), axis=0)) < 1e-4
    for array in (found.u, found.state_rates, found.joint_rates, found.joint_accelerations, found.twist):
        assert (array[[0, -1]] == 0).all()
    assert "least-squares u of G(q) u = q'" in found.interpolation
    out = tmp_path / "path.json"
    short_path.save(out)
    assert (
        main(["export", str(out), "--duration", "6", "--samples", "801", "--out", str(tmp_path / "m.json")])
        == 0
    )
    back = load_motions(tmp_path / "m.json")
    assert isinstance(back, mi.Motion)
    _same(back, found)
    assert main(["export", str(out), "--fit-limits", "--out", str(tmp_path / "f.csv")]) == 0
    fit = load_motions(tmp_path / "f.csv")
    assert isinstance(fit, mi.Motion) and fit.fitted and fit.duration > 0


def test_a_path_export_is_bounded(tmp_path: Path, short_path: mi.PathResult, capsys) -> None:
    out, path = tmp_path / "m.csv", tmp_path / "path.json"
    short_path.save(path)
    samples = MAX_SAMPLES // 6 + 1  # 16,667 x 6 path samples: over the bound
    assert main(["export", str(path), "--samples", str(samples), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        len(err.splitlines()) == 1 and "--samples" in err and str(samples) in err and "100,002 rows" in err
    ), err
    assert not out.exists()
    with pytest.raises(mi.ProblemError, match="at most 16666 samples") as caught:
        short_path.motions(samples)
    assert caught.value.key == "samples"


def _renamed(fig2_result: mi.Result, name: str) -> mi.Problem:
    text = RTR.read_text().replace('<joint name="x3"', f'<joint name="{name}"')
    arm = mi.Arm(RTR, "tool", text=text)
    base = fig2_result.problem
    return car_problem(harmonics=base.basis.harmonics, lam=base.lambda0, urdf=arm)


def test_a_joint_name_cannot_forge_a_csv_row(tmp_path: Path, fig2_result: mi.Result) -> None:
    forged = _renamed(fig2_result, "x3&#10;0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0")
    assert "\n" in forged.arm.joint_names[2]
    found = motion_at(forged, fig2_result.z, 5, check=False)
    out = tmp_path / "m.csv"
    with pytest.raises(mi.MobileIKError, match="control character") as caught:
        save_motions(found, out)
    assert "\n" not in str(caught.value) and not out.exists()
    save_motions(found, tmp_path / "m.json")  # JSON quotes any name
    assert load_motions(tmp_path / "m.json").joint_names == tuple(forged.arm.joint_names)  # type: ignore[union-attr]
    quoted = _renamed(fig2_result, "x3,&quot;b&quot;")
    found = motion_at(quoted, fig2_result.z, 5, check=False)
    save_motions(found, out)
    header = next(line for line in out.read_text().splitlines() if not line.startswith("#"))
    assert ',"x3,""b""",' in header
    back = load_motions(out)
    assert isinstance(back, mi.Motion) and back.joint_names[2] == 'x3,"b"'
    assert back.samples == 5 and np.array_equal(back.table(), found.table())


def test_bad_export_options_are_one_line(tmp_path: Path, fig2_result: mi.Result, capsys) -> None:
    saved = tmp_path / "r.json"
    fig2_result.save(saved)
    text = RTR.read_text().replace('velocity="10"', 'velocity="0"')
    unlimited = tmp_path / "u.json"
    data = json.loads(saved.read_text())
    data["problem"]["urdf_text"] = text
    unlimited.write_text(json.dumps(data))
    cases = [
        ([str(saved), "--duration", "0"], "--duration"),
        ([str(saved), "--duration", "-1"], "--duration"),
        ([str(saved), "--duration", "nan"], "--duration"),
        ([str(saved), "--duration", "inf"], "--duration"),
        ([str(saved), "--duration", "2", "--fit-limits"], "not both"),
        ([str(unlimited), "--fit-limits"], "no limit to fit"),
    ]
    out = tmp_path / "m.csv"
    for args, words in cases:
        assert main(["export", *args, "--out", str(out)]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err and "Traceback" not in err, err
        assert not out.exists()


@pytest.mark.parametrize(
    ("platform", "key", "words"),
    [
        ({"track": 0.5}, "platform.track", "wheels: wheel_radius"),
        ({"max_speed": 0.0}, "platform.max_speed", "must be > 0"),
        ({"max_steering_rate": -1.0}, "platform.max_steering_rate", "must be > 0"),
    ],
)
def test_bad_limit_keys_in_a_problem_file(
    tmp_path: Path, capsys, platform: dict, key: str, words: str
) -> None:
    file = tmp_path / "p.toml"
    text = (
        (EXAMPLES / "paper_fig2.toml")
        .read_text()
        .replace('name = "car"', 'name = "car"\n' + "\n".join(f"{k} = {v}" for k, v in platform.items()))
    )
    file.write_text(text.replace('"../urdf/', f'"{RTR.parent}/'))
    assert main(["solve", str(file), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"key '{key}'" in err and words in err, err


def test_limits_and_wheels_survive_a_result_file(tmp_path: Path, limited: mi.Result) -> None:
    out = tmp_path / "r.json"
    limited.save(out)
    back = mi.Result.load(out)
    assert back.problem.platform.drive == {
        "max_speed": 1.5,
        "max_turn_rate": 1.5,
        "wheel_radius": 0.1,
        "track": 0.5,
    }
    assert back.problem.max_acceleration == (("x1", 2.0), ("x2", 2.0), ("x3", 2.0))
    assert back.problem == limited.problem
    _same(
        back.motion(11, time_law="rest", fit_limits=True),
        limited.motion(11, time_law="rest", fit_limits=True),
    )


def test_the_viewer_plays_at_the_exported_timing(tmp_path: Path, limited: mi.Result, capsys) -> None:
    from .viz_helpers import BASE, _keys, _recorded

    exported = limited.motion(41, time_law="rest", fit_limits=True)
    recorder, summary = _recorded(limited, samples=41, duration=exported.duration, time_law="rest")
    positions, _ = _keys(recorder, f"{BASE}/motion/mount")
    assert summary.duration == exported.duration
    np.testing.assert_allclose([key["time"] for key in positions], exported.t, rtol=1e-12)
    manipulator = limited.problem.manipulator
    mounts = np.array([manipulator.base_transform(q)[:3, 3] for q in exported.q])
    np.testing.assert_allclose([key["value"] for key in positions], mounts, atol=1e-6)
    saved = tmp_path / "r.json"
    limited.save(saved)
    page = tmp_path / "v.html"
    assert main(["view", str(saved), "--html", str(page), "--duration", "20", "--time-law", "rest"]) == 0
    assert page.stat().st_size > 0
    assert main(["view", str(saved), "--html", str(tmp_path / "w.html"), "--duration", "-3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--duration" in err and "-3" in err and not (tmp_path / "w.html").exists()
