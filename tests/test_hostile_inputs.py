"""Bad input that was an internal error, a late failure or a wrong message (issue 30, item 6):
each one line naming the file, key and value, exit 2, refused before any solving."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik import viz
from mobile_ik.settings import INTEGRATOR_TOLERANCES

from .conftest import EXAMPLES, ROOT, forbid, paper_tables, toml_text
from .test_files import refused, write


@pytest.fixture
def no_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    """ "Refused up front": nothing may be solved (the engine's solve fails the test)."""
    forbid(monkeypatch, "mobile_ik.algorithms._prepare", "a solve started")


@pytest.mark.parametrize("algorithm", ["discrete", "reduced", "auto", "level-search"])
def test_a_coupled_joint_at_a_subnormal_is_at_the_pole(
    tmp_path: Path, capsys: Any, no_solve: None, algorithm: str
) -> None:
    """Before: x1 = 5e-324 (w = 4.9e-324, 1/w = inf): overflow warnings, then ``LinAlgError: SVD
    did not converge`` as an internal error (``auto``, ``level-search``, ``reduced``)."""
    solver: dict[str, Any] = {"algorithm": algorithm, "tolerance": 1e-10, "max_iterations": 1000}
    tables = paper_tables(arm={"x0": [5e-324, 0.5, 1.5707963267948966]})
    tables["solver"] = solver | ({"gamma": 0.4} if algorithm in ("discrete", "reduced") else {})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        line = refused(capsys, "solve", str(write(tmp_path, toml_text(**tables))))
    assert "key 'arm.x0', value [5e-324, 0.5, 1.5707963267948966]" in line
    assert line.endswith(
        "outside the map's domain: coupled joint 'x1' reached w(x) = 0 (w = 4.94e-324: 1/w overflows)"
    )
    # the smallest normal weight is inside; the map's own test agrees with the message
    problem = mi.Problem.create(
        platform="car",
        urdf=ROOT / "urdf" / "rtr.urdf",
        q0=[-9, 0, 0, 0],
        x0=[2.2250738585072014e-308, 0.5, 1.0],
        lambda0=[1.0, -0.1],
        target=[0, 0, 1],
        harmonics=[0, 0],
        map="hyperbolic",
    )
    assert problem.map.domain_error(problem.z0) is None


def test_a_start_outside_its_own_bounds_is_refused_up_front(
    tmp_path: Path, capsys: Any, no_solve: None
) -> None:
    """Before: solved, then reported ``state_bound`` at t = 0 (a start inside an obstacle was refused)."""
    tables = paper_tables(platform={"bounds": {"x": [-5.0, 5.0]}})
    line = refused(capsys, "solve", str(write(tmp_path, toml_text(**tables))))
    assert line.endswith(
        "key 'platform.q0', value [-9.0, 0.0, 0.0, 0.0]: the start's x = -9 is outside its bounds [-5, 5]"
    )
    problem, _ = mi.load_problem(
        write(tmp_path, toml_text(**paper_tables(platform={"bounds": {"x": [-9.0, 5.0]}})))
    )
    with pytest.raises(mi.ProblemError, match=r"key 'q0'.*the start's y = 2 is outside its bounds \[-1, 1\]"):
        mi.Problem.create(
            platform="car",
            urdf=problem.arm,
            q0=[-9, 2, 0, 0],
            x0=problem.x0,
            lambda0=[1.0, -0.1],
            target=[0, 0, 1],
            harmonics=[0, 0],
            map="hyperbolic",
            platform_options={"bounds": {"y": (-1.0, 1.0)}},
        )
    with pytest.raises(mi.ProblemError, match="the start's x = -10 is outside its bounds"):
        problem.replace(q0=[-10.0, 0.0, 0.0, 0.0])  # a batch's starts too
    assert problem.replace(q0=[-9.0, 0.0, 0.0, 0.0]).q0[0] == -9.0  # the bound itself is inside


@pytest.mark.parametrize(
    ("key", "value"), [("atol", 1e-300), ("atol", 1e-101), ("atol", 2.5), ("rtol", 1e-17)]
)
def test_an_integrator_tolerance_out_of_its_range_is_refused_with_its_own_key(
    tmp_path: Path, capsys: Any, no_solve: None, key: str, value: float
) -> None:
    """Before: ``atol = 1e-300`` was accepted, and the failure was keyed ``controls.lambda0``
    ("the initial configuration cannot be integrated")."""
    low, high = INTEGRATOR_TOLERANCES[key]
    tables = paper_tables(solver={key: value})
    line = refused(capsys, "solve", str(write(tmp_path, toml_text(**tables))))
    assert f"key 'solver.{key}', value {value:g}: must be within [{low:g}, {high:g}]" in line
    assert "lambda0" not in line


@pytest.mark.parametrize("name", ["paper_fig2.toml", "paper_fig3.toml"])
def test_the_integrator_solves_alike_at_the_floors_of_its_range(name: str) -> None:
    """The floors are inside what the integrator can do: at ``atol`` = 1e-100 and ``rtol`` =
    1e-16 the solves take the default's iterations to the same status (they failed from
    ``atol`` = 1e-160 on, every step rejected)."""
    problem, settings = mi.load_problem(EXAMPLES / name)
    default = mi.solve(problem, settings)
    floors = {key: low for key, (low, _high) in INTEGRATOR_TOLERANCES.items()}
    for key, low in floors.items():
        at_floor = mi.solve(problem, settings.with_changes(**{key: low}))
        assert (at_floor.status, at_floor.iterations) == (default.status, default.iterations), key
        assert abs(at_floor.error - default.error) < 1e-11, key


def test_export_of_controls_that_cannot_be_integrated_names_the_file(tmp_path: Path, capsys: Any) -> None:
    """Before: ``mobile-ik: error: platform integration failed: …`` without the file's name."""
    result = mi.verify(mi.solve(*mi.load_problem(EXAMPLES / "paper_fig2.toml")))
    data = json.loads(result.to_json())
    data["lambda"] = [1e308, 1e308]
    file = write(tmp_path, json.dumps(data), "wild.json")
    out = tmp_path / "m.csv"
    for check in ([], ["--no-check"]):
        line = refused(capsys, "export", str(file), "--out", str(out), *check)
        assert line.startswith(f"mobile-ik: error: {file}: platform integration failed"), line
    assert not out.exists()


def test_a_warning_naming_a_result_urdf_path_is_one_escaped_line(
    rrr_result: mi.Result, tmp_path: Path
) -> None:
    """Before: a result whose URDF path held a newline and an escape sequence printed them raw
    in the missing-mesh warning (a forged second line, a terminal control)."""
    folder = tmp_path / "a\nmobile-ik: forged\x1b[2J"
    folder.mkdir()
    urdf = folder / "rrr.urdf"
    urdf.write_text((ROOT / "urdf" / "rrr.urdf").read_text())  # without its meshes/ folder
    arm = mi.Arm(urdf, rrr_result.problem.arm.tip)
    result = dataclasses.replace(rrr_result, problem=dataclasses.replace(rrr_result.problem, arm=arm))
    with pytest.warns(viz.VizWarning) as caught:
        viz.write_html(result, tmp_path / "page.html")
    messages = [str(w.message) for w in caught]
    assert messages and all("\n" not in m and "\x1b" not in m for m in messages), messages
    assert any("a\\nmobile-ik: forged\\x1b[2J/rrr.urdf" in m and "not found" in m for m in messages), messages
