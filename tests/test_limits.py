"""Joint limits (enforce, check, ignore), platform state bounds, wrapped continuous joints."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import cli, files
from mobile_ik.cli import main
from mobile_ik.limits import Violation, extreme_violations, sampled_extremes, wrapped

from .conftest import EXAMPLES, RTR, paper_tables, toml_text

ROOT = Path(__file__).resolve().parents[1]
PANDA = ROOT / "urdf" / "panda.urdf"


def rtr_text(**limits: tuple[float, float]) -> str:
    """The RTR arm's URDF with some joints' limits changed (``x2=(0.3, 0.8)``)."""
    text = RTR.read_text()
    for joint, (low, high) in limits.items():
        head, tail = text.split(f'<joint name="{joint}"', 1)
        tail = tail.replace('lower="-100" upper="100"', f'lower="{low}" upper="{high}"', 1)
        text = f'{head}<joint name="{joint}"{tail}'
    return text


@pytest.fixture(scope="module")
def tight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("urdf") / "rtr_tight.urdf"
    path.write_text(rtr_text(x2=(0.3, 0.8)))
    return path


def fig2_with(urdf: Path | mi.Arm, **changes: object) -> mi.Problem:
    problem, _ = mi.load_problem(EXAMPLES / "paper_fig2.toml")
    args: dict[str, object] = {
        "platform": "car",
        "q0": problem.q0,
        "urdf": urdf,
        "x0": problem.x0,
        "harmonics": [0, 0],
        "lambda0": problem.lambda0,
        "target": problem.target,
    }
    args.update(changes)
    return mi.Problem.create(**args)  # type: ignore[arg-type]


# -- the limits of an arm ----------------------------------------------------------------------


def test_limits_are_read_from_the_urdf() -> None:
    panda = mi.Arm(PANDA, "tool")
    lower = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973, 0.0, 0.0]
    upper = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973, 0.04, 0.04]
    np.testing.assert_array_equal(panda.lower, lower)
    np.testing.assert_array_equal(panda.upper, upper)
    assert not panda.continuous.any()


def test_a_continuous_joint_has_no_limits(tmp_path: Path) -> None:
    path = tmp_path / "c.urdf"
    path.write_text(
        RTR.read_text().replace('<joint name="x3" type="revolute"', '<joint name="x3" type="continuous"')
    )
    arm = mi.Arm(path, "tool")
    assert arm.lower[2] == -math.inf and arm.upper[2] == math.inf
    np.testing.assert_array_equal(arm.continuous, [False, False, True])


def test_a_limit_with_lower_above_upper_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "crossed.urdf"
    path.write_text(rtr_text(x2=(0.8, 0.3)))
    with pytest.raises(mi.URDFError) as info:
        mi.Arm(path, "tool")
    assert "joint 'x2' has lower limit 0.8 > upper limit 0.3" in str(info.value) and info.value.key == "urdf"
    problem = tmp_path / "p.toml"
    problem.write_text(toml_text(**paper_tables(arm={"urdf": str(path)})))
    assert main(["solve", str(problem)]) == 2
    err = capsys.readouterr().err
    assert (
        "arm.urdf" in err
        and "lower limit 0.8 > upper limit 0.3" in err
        and len(err.strip().splitlines()) == 1
    )


# -- enforce, check, ignore ----------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["pseudoinverse", "auto"])
def test_check_reports_what_enforce_avoids(tight: Path, algorithm: str) -> None:
    checked = mi.verify(mi.solve(fig2_with(tight, limits="check"), algorithm=algorithm))
    assert checked.converged and checked.limits_mode == "check"
    (violation,) = checked.limits
    assert (violation.kind, violation.name, violation.lower, violation.upper) == ("joint", "x2", 0.3, 0.8)
    assert violation.value == checked.x[1] > 0.8

    enforced = mi.verify(mi.solve(fig2_with(tight), algorithm=algorithm))  # enforce: their default
    assert enforced.limits_mode == "enforce" and enforced.converged and enforced.limits == ()
    assert enforced.verified_error is not None and enforced.verified_error <= 1e-9
    s = enforced.problem.basis.size
    x2 = enforced.iterates[:, s + 1]
    assert x2.min() >= 0.3 and x2.max() <= 0.8  # every iterate, not only the last


@pytest.mark.parametrize(("algorithm", "at_most"), [("pseudoinverse", 12), ("auto", 40)])
def test_a_joint_on_its_limit_is_held_not_pushed(tight: Path, algorithm: str, at_most: int) -> None:
    """The active set: a step that would push x2 past 0.8 moves the other entries instead
    (projecting such steps alone took 37 and 116 iterations here)."""
    result = mi.solve(fig2_with(tight), algorithm=algorithm)
    assert result.converged and result.iterations <= at_most
    assert result.x[1] == pytest.approx(0.8, abs=0.11)  # on or near the limit it was held at


def test_ignore_reports_nothing(tight: Path) -> None:
    result = mi.verify(mi.solve(fig2_with(tight, limits="ignore"), algorithm="pseudoinverse"))
    assert result.converged and result.x[1] > 0.8 and result.limits == ()


def test_paper_algorithms_check_by_default_and_cannot_enforce(tight: Path) -> None:
    result = mi.solve(fig2_with(tight), algorithm="discrete", gamma=0.4)
    assert result.limits_mode == "check"
    with pytest.raises(mi.ProblemError) as info:
        mi.solve(fig2_with(tight, limits="enforce"), algorithm="discrete", gamma=0.4)
    assert info.value.key == "limits" and "auto, level-search, newton, pseudoinverse" in str(info.value)


def test_an_enforced_start_must_be_inside(tight: Path) -> None:
    with pytest.raises(mi.ProblemError) as info:
        mi.solve(fig2_with(tight, x0=[1.5, 0.9, 1.5]))
    assert info.value.key == "x0" and "x2 = 0.9" in str(info.value)
    assert mi.solve(fig2_with(tight, x0=[1.5, 0.9, 1.5], limits="check")).limits_mode == "check"


def test_an_unknown_mode_is_refused_with_its_file_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(mi.ProblemError) as info:
        fig2_with(RTR, limits="soft")
    assert info.value.key == "limits"
    path = tmp_path / "p.toml"
    path.write_text(toml_text(**paper_tables(arm={"limits": "soft"})))
    out = tmp_path / "r.json"
    assert main(["solve", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "arm.limits" in err and "'soft'" in err and not out.exists()


def test_the_mode_round_trips_through_the_file_tables(tight: Path) -> None:
    problem = fig2_with(tight, limits="check")
    tables = files.problem_tables(problem)
    assert tables["arm"]["limits"] == "check"
    assert files.problem_from_tables(tables, base=None, source="t")[0] == problem != fig2_with(tight)


# -- platform state bounds ------------------------------------------------------------------------


def test_car_steering_bound_is_checked_along_the_trajectory() -> None:
    problem, settings = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    steering = 0.1  # Fig. 3's solution steers to about -0.2 rad
    tables = files.problem_tables(problem)
    tables["platform"]["max_steering"] = steering
    bounded, _ = files.problem_from_tables(tables, base=None, source="t")
    result = mi.solve(bounded, settings)
    (violation,) = [v for v in result.limits if v.kind == "state"]
    assert (violation.name, violation.lower, violation.upper) == ("phi", -steering, steering)
    # the recorded extreme is a point of the trajectory: the independent integration agrees there
    assert violation.time is not None and 0.0 <= violation.time <= problem.basis.horizon
    _, qs, _ = mi.simulate(bounded, result.z, np.array([0.0, violation.time]))
    assert violation.value == pytest.approx(qs[-1, 3], abs=1e-9) and violation.value < -steering
    # verify re-checks at 1,001 times: its worst value is as far out, to the sampling
    checked = mi.verify(result)
    (dense,) = [v for v in checked.limits if v.kind == "state"]
    assert dense.value == pytest.approx(violation.value, abs=1e-3)
    assert mi.simulate(bounded, result.z, 1001)[1][:, 3].min() == dense.value


def test_default_steering_bound_holds_on_the_paper_problems(
    fig2_result: mi.Result, fig3_result: mi.Result
) -> None:
    for result in (fig2_result, fig3_result):
        assert result.limits == ()
        assert result.problem.platform.state_bounds() == {"phi": (-math.pi / 2, math.pi / 2)}


def test_state_violations_pick_the_worst_excursion() -> None:
    times = np.linspace(0.0, 1.0, 5)
    qs = np.array([[0.0, 0.0], [0.5, 2.0], [1.5, -3.0], [0.2, 0.0], [0.0, 1.2]])
    found = extreme_violations(("a", "b"), {"a": (-1.0, 1.0), "b": (-2.5, 1.0)}, sampled_extremes(times, qs))
    assert found == [
        Violation("state", "a", 1.5, -1.0, 1.0, 0.5),
        Violation("state", "b", 2.0, -2.5, 1.0, 0.25),  # 1.0 above beats 0.5 below
    ]


def test_car_steering_bound_must_be_a_quarter_turn_at_most() -> None:
    with pytest.raises(mi.ProblemError) as info:
        mi.Problem.create(
            platform="car",
            platform_options={"max_steering": 2.0},
            q0=[0, 0, 0, 0],
            urdf=RTR,
            x0=[1.5, 0.5, 1.5],
            harmonics=[0, 0],
            lambda0=[1.0, -0.1],
            target=[0, 0, 1],
        )
    assert info.value.key == "platform_options.max_steering"


# -- continuous joints ----------------------------------------------------------------------------


def test_wrapped_is_in_the_half_open_interval() -> None:
    angles = np.array([math.pi, -math.pi, 3 * math.pi, 0.5 + 8 * math.pi, -0.5 - 4 * math.pi])
    np.testing.assert_allclose(wrapped(angles), [math.pi, math.pi, math.pi, 0.5, -0.5], rtol=0, atol=1e-12)


def test_continuous_joint_angle_is_reported_wrapped(tmp_path: Path) -> None:
    path = tmp_path / "c.urdf"
    path.write_text(
        RTR.read_text().replace('<joint name="x3" type="revolute"', '<joint name="x3" type="continuous"')
    )
    problem = fig2_with(path, x0=[math.pi / 2, 0.5, math.pi / 2 + 4 * math.pi])
    result = mi.verify(mi.solve(problem))
    assert result.converged and -math.pi < result.x[2] <= math.pi
    last = result.iterates[-1, problem.basis.size + 2]
    assert abs(last) > math.pi  # the iterate itself went on from 4π ...
    assert math.remainder(last - result.x[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)  # ... same angle
    assert result.verified_error is not None and result.verified_error <= 1e-9


# -- result files ----------------------------------------------------------------------------------


def test_limits_round_trip_through_a_result_file(tight: Path, tmp_path: Path) -> None:
    result = mi.solve(fig2_with(tight, limits="check"), algorithm="pseudoinverse")
    path = tmp_path / "r.json"
    result.save(path)
    data = json.loads(path.read_text())
    assert data["limits_mode"] == "check"
    assert data["limits"] == [
        {"kind": "joint", "name": "x2", "value": result.x[1], "lower": 0.3, "upper": 0.8, "time": None}
    ]
    again = mi.Result.load(path)
    assert again.limits == result.limits and again.limits_mode == "check"
    data["limits"][0]["name"] = "x9"
    path.write_text(json.dumps(data))
    with pytest.raises(mi.ResultFileError, match=r"limits\[0\]\.name"):
        mi.Result.load(path)


@pytest.mark.parametrize(
    ("arm", "solver", "key", "words"),
    [
        ({"limits": "enforce"}, {}, "arm.limits", "cannot keep its iterates within the joint limits"),
        ({"package_dirs": "ros"}, {}, "arm.package_dirs", "must be a list of folder names"),
        ({"package_dirs": ["ros", 3]}, {}, "arm.package_dirs[1]", "must be a folder name"),
        ({"x0": [1.5, 0.9, 1.5]}, {"algorithm": "auto", "gamma": None}, "arm.x0", "x2 = 0.9"),
    ],
)
def test_bad_limits_input_is_one_line_and_exit_2(
    tight: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    arm: dict[str, object],
    solver: dict[str, object],
    key: str,
    words: str,
) -> None:
    tables = paper_tables(arm={"urdf": str(tight), **arm}, solver=solver)
    tables["solver"] = {k: v for k, v in tables["solver"].items() if v is not None}
    path = tmp_path / "p.toml"
    path.write_text(toml_text(**tables))
    out = tmp_path / "r.json"
    assert main(["solve", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "p.toml" in err and f"key '{key}'" in err and words in err
    assert "Traceback" not in err and not out.exists()


def test_a_setting_refused_at_solve_time_names_the_file_and_its_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The projection needs a map that can project: refused before solving, in file terms."""
    tables = paper_tables(map={"name": "hyperbolic-eps"}, solver={"projection": "orthogonal"})
    tables["map"].pop("joints")
    path = tmp_path / "p.toml"
    path.write_text(toml_text(**tables))
    assert main(["solve", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "p.toml" in err and "key 'solver.projection'" in err
    assert "needs a map with project()" in err


def steering_bounded(steering: float, limits: str) -> tuple[mi.Problem, mi.SolverSettings]:
    """Fig. 3 (whose solutions steer beyond 0.1 rad) with ``|φ| ≤ steering`` and ``[arm] limits``."""
    problem, _ = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    tables = files.problem_tables(problem)
    tables["platform"]["max_steering"] = steering
    tables["arm"]["limits"] = limits
    tables["solver"] = {"algorithm": "auto"}
    return files.problem_from_tables(tables, base=None, source="t")


def test_under_enforce_a_solve_that_cannot_keep_a_state_bound_ends_state_bound(
    tmp_path: Path, capsys: Any
) -> None:
    problem, settings = steering_bounded(0.01, "enforce")
    result = mi.solve(problem, settings)
    (violation,) = [v for v in result.limits if v.kind == "state"]
    assert result.status is mi.Status.STATE_BOUND and not result.converged
    # auto keeps the steering within its bound as well as it can, and cannot reach the target so
    assert result.error > 1e3 * settings.tolerance
    assert str(violation) in result.message and "no motion within the state bounds" in result.message
    assert abs(violation.value) > 0.01
    checked = mi.verify(result)  # the dense re-check agrees
    assert checked.status is mi.Status.STATE_BOUND
    assert checked.verified_error == pytest.approx(result.error, rel=1e-6)
    # checked, not enforced, the same solve converges and reports the excursion
    relaxed = mi.solve(steering_bounded(0.01, "check")[0], settings)
    assert relaxed.converged and [v.name for v in relaxed.limits if v.kind == "state"] == ["phi"]
    # the command line exits 1 and the result file keeps the status
    text = (EXAMPLES / "paper_fig3.toml").read_text().replace('"../urdf/', f'"{EXAMPLES.parent}/urdf/')
    text = text.replace("[platform]\n", "[platform]\nmax_steering = 0.01\n")
    text = text.replace("[arm]\n", '[arm]\nlimits = "enforce"\n')
    text = text[: text.index("[solver]")] + '[solver]\nalgorithm = "auto"\n'
    path, out = tmp_path / "p.toml", tmp_path / "r.json"
    path.write_text(text)
    assert cli.main(["solve", str(path), "--out", str(out)]) == 1
    assert mi.Result.load(out).status is mi.Status.STATE_BOUND
    assert "state_bound" in capsys.readouterr().out
