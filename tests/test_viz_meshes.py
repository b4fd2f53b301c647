"""mobile_ik.viz.meshes: meshes are read from the URDF's folder and the declared package folders only."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import warnings
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik import viz

from .conftest import EXAMPLES, ROOT
from .viz_helpers import (
    BASE,
    _recorded,
    _with_urdf,
)

# -- meshes: the URDF's folder and the declared package folders only -----------------------------

MARKER = "mobile-ik-secret-7d1c0e"
SECRET_STL = f"solid {MARKER}\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\n"
SECRET_STL += f"endloop\nendfacet\nendsolid {MARKER}\n"


def _rrr_naming(tmp_path: Path, mesh: str) -> Path:
    """The RRR arm in tmp_path/robot/, its shoulder mesh named ``mesh``."""
    folder = tmp_path / "robot"
    folder.mkdir(exist_ok=True)
    text = (
        (ROOT / "urdf" / "rrr.urdf")
        .read_text()
        .replace('filename="meshes/rrr_shoulder.stl"', f'filename="{mesh}"')
    )
    (folder / "rrr.urdf").write_text(text)
    return folder / "rrr.urdf"


def _page_payloads(page: str) -> bytes:
    """Every base64 payload of a page, decoded and joined (meshcat's messages, meshes included)."""
    return b"".join(base64.b64decode(m) for m in re.findall(r"base64,([A-Za-z0-9+/=]+)", page))


@pytest.fixture()
def secret(tmp_path: Path) -> Path:
    """A mesh file outside the URDF's folder, with a marker in its bytes."""
    (tmp_path / "outside").mkdir()
    path = tmp_path / "outside" / "secret.stl"
    path.write_text(SECRET_STL)
    return path


def test_a_mesh_in_the_urdf_folder_is_embedded(rrr_result: mi.Result, tmp_path: Path) -> None:
    """The positive control of the refusals below: the marker is found when the mesh is allowed."""
    urdf = _rrr_naming(tmp_path, "meshes/secret.stl")
    (urdf.parent / "meshes").mkdir()
    (urdf.parent / "meshes" / "secret.stl").write_text(SECRET_STL)
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        page = viz.write_html(_with_urdf(rrr_result, urdf), tmp_path / "page.html").read_text()
    assert MARKER.encode() in _page_payloads(page)


@pytest.mark.parametrize("form", ["absolute", "dotdot", "file-url", "package-url", "symlink", "elsewhere"])
def test_a_mesh_outside_the_roots_is_refused(
    rrr_result: mi.Result, tmp_path: Path, secret: Path, form: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    package_dirs: list[Path] = []
    name = {
        "absolute": str(secret),
        "dotdot": "../outside/secret.stl",
        "file-url": secret.as_uri(),
        "package-url": "package://robot/../../outside/secret.stl",
        "symlink": "meshes/link.stl",
        "elsewhere": "meshes/secret.stl",
    }[form]
    urdf = _rrr_naming(tmp_path, name)
    result = _with_urdf(rrr_result, urdf)
    if form == "package-url":
        package_dirs = [tmp_path / "packages"]
        (tmp_path / "packages" / "robot").mkdir(parents=True)
    if form == "symlink":
        (urdf.parent / "meshes").mkdir()
        (urdf.parent / "meshes" / "link.stl").symlink_to(secret)
    if form == "elsewhere":  # a result that names this URDF's path but carries another text
        (secret.parent / "meshes").mkdir()
        shutil.copy(secret, secret.parent / "meshes" / "secret.stl")
        result = _with_urdf(rrr_result, secret.parent / "rrr.urdf", text=urdf.read_text())
    with pytest.warns(viz.VizWarning) as caught:
        page = viz.write_html(result, tmp_path / "page.html", package_dirs=package_dirs).read_text()
    assert MARKER.encode() not in _page_payloads(page) and MARKER not in page
    messages = [str(w.message) for w in caught]
    assert any(name in m and "not drawn" in m for m in messages), messages
    # the arm is drawn without that one visual
    with pytest.warns(viz.VizWarning):
        recorder, summary = _recorded(result, package_dirs=package_dirs)
    assert summary.arm == "visuals"
    assert not any(o.endswith("/turret_1/shape") for o in summary.objects)
    for visual in ("base_link_0", "turret_0", "upper_arm_0", "upper_arm_1", "forearm_0", "tool_0"):
        assert f"{BASE}/motion/mount/arm/{visual}/shape" in summary.objects
    assert not any(MARKER.encode() in m for m in recorder.messages())


def test_a_missing_mesh_leaves_out_its_visual_only(rrr_result: mi.Result, tmp_path: Path) -> None:
    urdf = tmp_path / "rrr.urdf"
    shutil.copy(ROOT / "urdf" / "rrr.urdf", urdf)  # without its meshes/ folder
    with pytest.warns(viz.VizWarning, match=r"rrr\.urdf.*meshes/rrr_shoulder\.stl.*not found"):
        _, summary = _recorded(_with_urdf(rrr_result, urdf))
    assert summary.arm == "visuals"
    assert f"{BASE}/motion/mount/arm/turret_0/shape" in summary.objects
    assert not any(o.endswith("turret_1/shape") for o in summary.objects)


def _ros_package(tmp_path: Path) -> Path:
    package = tmp_path / "ros" / "my_arm"
    (package / "urdf").mkdir(parents=True)
    shutil.copytree(ROOT / "urdf" / "meshes", package / "meshes")
    text = (ROOT / "urdf" / "rrr.urdf").read_text()
    (package / "urdf" / "rrr.urdf").write_text(
        text.replace('filename="meshes/', 'filename="package://my_arm/meshes/')
    )
    return package / "urdf" / "rrr.urdf"


@pytest.mark.parametrize("declared", ["package_dirs", "ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"])
def test_package_url_meshes_resolve_in_declared_folders(
    rrr_result: mi.Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, declared: str
) -> None:
    result = _with_urdf(rrr_result, _ros_package(tmp_path))
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    options: dict[str, Any] = {}
    if declared == "package_dirs":
        options["package_dirs"] = [tmp_path / "ros"]
    elif declared == "ROS_PACKAGE_PATH":
        monkeypatch.setenv(
            "ROS_PACKAGE_PATH", os.pathsep.join([str(tmp_path / "nothing"), str(tmp_path / "ros")])
        )
    else:  # <prefix>/share/<package>
        (tmp_path / "prefix").mkdir()
        (tmp_path / "ros").rename(tmp_path / "prefix" / "share")
        result = _with_urdf(rrr_result, tmp_path / "prefix" / "share" / "my_arm" / "urdf" / "rrr.urdf")
        monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        _, summary = _recorded(result, **options)
    assert summary.arm == "visuals"
    assert f"{BASE}/motion/mount/arm/turret_1/shape" in summary.objects


def test_package_dirs_of_a_problem_file_resolve_its_meshes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``[arm] package_dirs``, relative to the problem file, travels with the problem and its result."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    _ros_package(tmp_path)
    text = (EXAMPLES / "rrr_car.toml").read_text()
    text = text.replace(
        'urdf = "../urdf/rrr.urdf"', 'urdf = "ros/my_arm/urdf/rrr.urdf"\npackage_dirs = ["ros"]'
    )
    (tmp_path / "p.toml").write_text(text)
    problem, settings = mi.load_problem(tmp_path / "p.toml")
    assert problem.arm.package_dirs == (tmp_path / "ros",)
    result = mi.solve(problem, settings)
    result.save(tmp_path / "r.json")
    for drawn in (result, mi.Result.load(tmp_path / "r.json")):
        with warnings.catch_warnings():
            warnings.simplefilter("error", viz.VizWarning)
            _, summary = _recorded(drawn)
        assert f"{BASE}/motion/mount/arm/turret_1/shape" in summary.objects


def test_package_url_is_not_searched_in_the_urdf_ancestors(
    rrr_result: mi.Result, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.warns(
        viz.VizWarning, match=r"package://my_arm/meshes/rrr_shoulder\.stl.*not found.*package_dirs"
    ):
        _, summary = _recorded(_with_urdf(rrr_result, _ros_package(tmp_path)))
    assert not any(o.endswith("turret_1/shape") for o in summary.objects)


@pytest.mark.parametrize("folder", ["root", "dotdot"])
def test_a_result_file_names_no_folder_meshes_are_read_from(
    rrr_result: mi.Result,
    tmp_path: Path,
    secret: Path,
    monkeypatch: pytest.MonkeyPatch,
    folder: str,
) -> None:
    """A result's ``package_dirs`` count only below the result file's own folder: ``/`` (or
    ``../../…``) and a ``package://`` mesh naming a file there embedded its bytes in the page."""
    from mobile_ik.cli import main

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    (tmp_path / "results").mkdir()
    result_file = tmp_path / "results" / "r.json"
    rrr_result.save(result_file)
    data = json.loads(result_file.read_text())
    mesh = "package://" + str(secret).lstrip("/")  # package "tmp" (or the like) in the folder "/"
    data["problem"]["arm"]["package_dirs"] = {"root": ["/"], "dotdot": ["/".join([".."] * 40)]}[folder]
    data["problem"]["urdf_text"] = (
        (ROOT / "urdf" / "rrr.urdf")
        .read_text()
        .replace('filename="meshes/rrr_shoulder.stl"', f'filename="{mesh}"')
    )
    result_file.write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path)
    page = tmp_path / "page.html"
    with pytest.warns(viz.VizWarning) as caught:
        assert main(["view", str(result_file), "--html", str(page)]) == 0
    assert MARKER.encode() not in _page_payloads(page.read_text()) and MARKER not in page.read_text()
    (message,) = [str(w.message) for w in caught]
    assert mesh in message and "not drawn" in message and "outside the result file's folder" in message
    loaded = mi.Result.load(result_file)
    with pytest.warns(viz.VizWarning, match=re.escape(mesh)):
        recorder, summary = _recorded(loaded)
    assert not any(MARKER.encode() in m for m in recorder.messages())
    assert summary.arm == "visuals"  # the other visuals drawn
    # the folders are the result's still (saved again as they were), only not read from
    assert loaded.to_dict()["problem"]["arm"]["package_dirs"] == data["problem"]["arm"]["package_dirs"]
    # the user's own folder, given as package_dirs=, is read from
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        recorder, _ = _recorded(loaded, package_dirs=["/"])
    assert any(MARKER.encode() in m for m in recorder.messages())


# -- a result's own meshes: recorded digests, and --package-dir (issue 30, item 7) -----------------


def _result_of_a_ros_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Path]:
    """A result solved from a problem whose meshes come from a package folder ``ros/``, saved in
    ``results/``, away from it: the result file and the mesh."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    _ros_package(tmp_path)
    text = (EXAMPLES / "rrr_car.toml").read_text()
    text = text.replace(
        'urdf = "../urdf/rrr.urdf"', 'urdf = "ros/my_arm/urdf/rrr.urdf"\npackage_dirs = ["ros"]'
    )
    (tmp_path / "p.toml").write_text(text)
    (tmp_path / "results").mkdir()
    result_file = tmp_path / "results" / "r.json"
    mi.solve(*mi.load_problem(tmp_path / "p.toml")).save(result_file)
    return result_file, tmp_path / "ros" / "my_arm" / "meshes" / "rrr_shoulder.stl"


def test_a_result_records_the_digests_of_its_meshes_and_view_reads_them_when_they_match(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    """Before: ``view result.json`` left out every mesh of a package folder outside the result's
    folder.  Now the result records each mesh's SHA-256 when it is written, and a mesh is read
    from the folders the result names only when its bytes still have that digest."""
    import hashlib

    from mobile_ik.cli import main

    result_file, mesh = _result_of_a_ros_package(tmp_path, monkeypatch)
    data = json.loads(result_file.read_text())
    digests = data["problem"]["mesh_digests"]
    assert digests == {
        "package://my_arm/meshes/rrr_shoulder.stl": hashlib.sha256(mesh.read_bytes()).hexdigest()
    }
    loaded = mi.Result.load(result_file)
    assert loaded.problem.arm.recorded_digests and loaded.problem.arm.mesh_digests == digests
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        _, summary = _recorded(loaded)
    assert f"{BASE}/motion/mount/arm/turret_1/shape" in summary.objects
    loaded.save(tmp_path / "again.json")  # saved again: the record, not new digests
    assert json.loads((tmp_path / "again.json").read_text())["problem"]["mesh_digests"] == digests
    original = mesh.read_bytes()
    mesh.write_bytes(original + b"\n")  # the bytes changed since: not read
    with pytest.warns(viz.VizWarning, match="with the digest the result recorded") as caught:
        _, summary = _recorded(mi.Result.load(result_file))
    assert not any(o.endswith("turret_1/shape") for o in summary.objects)
    assert len(caught) == 1
    # --package-dir: the user's own folder is read from, digests or none (an older result)
    mesh.write_bytes(original)
    result_file.write_text(
        json.dumps({**data, "problem": {k: v for k, v in data["problem"].items() if k != "mesh_digests"}})
    )
    with pytest.warns(viz.VizWarning, match="rrr_shoulder"):
        _recorded(mi.Result.load(result_file))  # without the digests or the folder: left out
    page = tmp_path / "page.html"
    with warnings.catch_warnings():
        warnings.simplefilter("error", viz.VizWarning)
        code = main(["view", str(result_file), "--html", str(page), "--package-dir", str(tmp_path / "ros")])
    assert code == 0
    assert original[:64] in _page_payloads(page.read_text())  # the mesh embedded
    assert refused_line(
        capsys, main, ["view", str(result_file), "--html", str(page), "--package-dir", str(mesh)]
    )
    data["problem"]["mesh_digests"] = {"package://my_arm/meshes/rrr_shoulder.stl": "0" * 63}
    result_file.write_text(json.dumps(data))
    with pytest.raises(mi.ResultFileError, match=r"mesh_digests.*must be a SHA-256 digest"):
        mi.Result.load(result_file)
    del data["problem"]["mesh_digests"]  # a result written before them still loads
    result_file.write_text(json.dumps(data))
    assert not mi.Result.load(result_file).problem.arm.mesh_digests


def refused_line(capsys: Any, main: Any, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--package-dir" in err and "not a folder" in err, err
    return err
