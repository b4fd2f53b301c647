"""A URDF text checked before Pinocchio reads it: bounds, one tree, mimic joints, the cache record, names."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.errors import printable
from mobile_ik.limits import Violation
from mobile_ik.urdf_checks import URDF_CAPS

from .conftest import RTR, car_problem, paper_tables, toml_text

RTR_TEXT = RTR.read_text()


def _rtr_plus(extra: str) -> str:
    return RTR_TEXT.replace("</robot>", f"{extra}</robot>")


def _fixed(name: str, parent: str, child: str) -> str:
    return f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>'


# -- the tree: what would crash Pinocchio's parser, or give it a wrong model ----------------------

TREES = {
    "two parents": (
        _rtr_plus(_fixed("loop", "tool", "column")),
        "link 'column' has two parents: joint 'x1' (from 'base_link') and joint 'loop' (from 'tool')",
    ),
    "own parent": (_rtr_plus(_fixed("self", "tool", "tool")), "joint 'self' joins link 'tool' to itself"),
    "a loop and no root": (
        RTR_TEXT.replace('<parent link="base_link"/>', '<parent link="tool"/>'),
        "the joints 'x1', 'x2', 'x3', 'tool_joint' form a loop",
    ),
    "two roots": (_rtr_plus('<link name="spare"/>'), "2 root links: 'base_link', 'spare'"),
    "no root": (
        '<robot name="ring"><link name="a"/><link name="b"/>'
        + _fixed("j1", "a", "b")
        + _fixed("j2", "b", "a")
        + "</robot>",
        "no root link: the joints 'j1', 'j2' form a loop",
    ),
    "an unknown link": (_rtr_plus(_fixed("j9", "tool", "nowhere")), "joint 'j9' names no link 'nowhere'"),
    "no parent": (
        _rtr_plus('<link name="t2"/><joint name="j9" type="fixed"><child link="t2"/></joint>'),
        "joint 'j9' has no <parent link=…>",
    ),
    "a repeated link": (_rtr_plus('<link name="tool"/>'), "two links are named 'tool'"),
    "a repeated joint": (
        _rtr_plus('<link name="t2"/>' + _fixed("x1", "tool", "t2")),
        "two joints are named 'x1'",
    ),
}


@pytest.mark.parametrize("case", TREES)
def test_a_urdf_that_is_not_one_tree_is_refused_naming_link_and_joints(tmp_path: Path, case: str) -> None:
    text, reason = TREES[case]
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    for where, carried in ((path, None), (tmp_path / "gone.urdf", text)):  # a file; a result's text
        with pytest.raises(mi.URDFError) as info:
            mi.Arm(where, "tool", text=carried)
        assert reason in str(info.value) and str(where) in str(info.value), str(info.value)
        assert info.value.key == "urdf" and "\n" not in str(info.value)


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mobile_ik", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


@pytest.mark.slow
def test_solve_and_verify_of_a_urdf_with_two_parents_say_one_line(tmp_path: Path) -> None:
    """Pinocchio's parser crashed the process (exit 139, nothing printed) on this text."""
    urdf = tmp_path / "two_parents.urdf"
    urdf.write_text(TREES["two parents"][0])
    problem = tmp_path / "problem.toml"
    problem.write_text(toml_text(**paper_tables(arm={"urdf": str(urdf)})))
    solved = _cli("solve", str(problem), cwd=tmp_path)
    assert solved.returncode == 2, solved
    lines = solved.stderr.splitlines()
    assert len(lines) == 1 and "two_parents.urdf" in lines[0] and "link 'column' has two parents" in lines[0]
    # a result carrying that text (written by hand: no solve can make one)
    good = tmp_path / "good.toml"
    good.write_text(toml_text(**paper_tables()))
    assert _cli("solve", str(good), "--out", "r.json", cwd=tmp_path).returncode in (0, 1)
    data = json.loads((tmp_path / "r.json").read_text())
    data["problem"]["urdf_text"] = TREES["two parents"][0]
    (tmp_path / "bad.json").write_text(json.dumps(data))
    for command in (["verify", "bad.json"], ["view", "bad.json", "--html", "page.html"]):
        checked = _cli(*command, cwd=tmp_path)
        assert checked.returncode == 2, checked
        lines = checked.stderr.splitlines()
        assert len(lines) == 1 and "link 'column' has two parents" in lines[0], checked.stderr
    assert not (tmp_path / "page.html").exists()


# -- bounds: the text's size and the number of joints, before any parser --------------------------


def _chain(joints: int) -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(joints + 1))
    chain = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(joints)
    )
    return f'<?xml version="1.0"?><robot name="chain">{links}{chain}</robot>'


def test_a_chain_of_too_many_joints_is_refused_up_front(tmp_path: Path) -> None:
    limit = URDF_CAPS["joints"]
    with pytest.raises(mi.URDFError, match=rf"has 2000 joints; at most {limit} are read") as info:
        mi.Arm(tmp_path / "chain.urdf", "l2000", text=_chain(2000))
    assert info.value.key == "urdf"
    assert mi.Arm(tmp_path / "chain.urdf", "l30", text=_chain(30)).p == 30


def test_a_urdf_beyond_the_size_bound_is_refused_unread(tmp_path: Path) -> None:
    limit = URDF_CAPS["bytes"]
    path = tmp_path / "huge.urdf"
    comment = "<!--" + " " * (limit + 16) + "-->"
    path.write_text(RTR_TEXT.replace("</robot>", f"{comment}</robot>"))
    message = f"larger than {limit >> 20} MiB; not read"
    with pytest.raises(mi.URDFError, match=message) as info:
        mi.Arm(path, "tool")
    assert info.value.value == str(path)
    with pytest.raises(mi.URDFError, match="larger than"):  # a result's text: the same bound
        mi.Arm(path, "tool", text=path.read_text())


@pytest.mark.parametrize("what", ["too long", "a folder", "a fifo"])
def test_a_urdf_name_that_cannot_be_read_is_one_problem_error(tmp_path: Path, what: str) -> None:
    fifo = tmp_path / "fifo"
    name = {"too long": "u" * 5000 + ".urdf", "a folder": str(tmp_path), "a fifo": str(fifo)}[what]
    if what == "a fifo":
        os.mkfifo(fifo)  # reading it would block
    problem = tmp_path / "problem.toml"
    problem.write_text(toml_text(**paper_tables(arm={"urdf": name})))
    with pytest.raises(mi.ProblemError) as info:
        mi.load_problem(problem)
    message = str(info.value)
    assert info.value.key == "arm.urdf" and "\n" not in message and len(message) < 600, message
    assert {"too long": "File name too long", "a folder": "is a folder", "a fifo": "not a regular file"}[
        what
    ] in message


# -- mimic joints: fixed when locked (or when their leader is) ------------------------------------


def _gripper(mimic: str = '<mimic joint="finger1" multiplier="-1" offset="0.01"/>') -> str:
    """The RTR arm with two fingers on its forearm, sliding along ±y: ``finger2`` mimics ``finger1``."""
    slide = '<origin xyz="1.0 0 0"/><axis xyz="0 1 0"/>'
    slide += '<limit lower="-0.05" upper="0.05" effort="1" velocity="1"/>'
    return _rtr_plus(
        '<link name="left"/><link name="right"/>'
        '<joint name="finger1" type="prismatic"><parent link="forearm"/><child link="left"/>'
        f"{slide}</joint>"
        '<joint name="finger2" type="prismatic"><parent link="forearm"/><child link="right"/>'
        f"{slide}{mimic}</joint>"
    )


def _frame(arm: mi.Arm, frame: str, x: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.configuration(x))
    return np.asarray(data.oMf[arm.model.getFrameId(frame)].homogeneous)


@pytest.mark.parametrize(
    ("lock", "moving", "as_fixed"),
    [
        ({"finger1": 0.02, "finger2": -0.01}, [], {"finger1": 0.02, "finger2": -0.01}),  # as given
        ({"finger1": 0.02}, [], {"finger1": 0.02, "finger2": -0.02 + 0.01}),  # the mimic follows
        ({"finger2": 0.03}, ["finger1"], {"finger2": 0.03}),  # the mimic locked: its leader moves
    ],
)
def test_a_locked_mimic_joint_is_a_fixed_joint(
    tmp_path: Path, lock: dict[str, float], moving: list[str], as_fixed: dict[str, float]
) -> None:
    """The arm equals the same URDF without the mimic tag, its fingers locked where the mimic puts them."""
    arm = mi.Arm(tmp_path / "gripper.urdf", "tool", lock=lock, text=_gripper())
    plain = mi.Arm(tmp_path / "plain.urdf", "tool", lock=as_fixed, text=_gripper(mimic=""))
    assert arm.joint_names == ["x1", "x2", "x3", *moving] == plain.joint_names and arm.lock == lock
    rng = np.random.default_rng(6)
    for _ in range(10):
        x = rng.uniform(-0.04, 0.04, arm.p)
        for frame in ("tool", "left", "right"):
            np.testing.assert_allclose(_frame(arm, frame, x), _frame(plain, frame, x), rtol=0, atol=1e-15)
        np.testing.assert_allclose(arm.forward(x)[1], plain.forward(x)[1], rtol=0, atol=1e-15)


def test_a_moving_mimic_joint_is_refused_saying_what_to_lock(tmp_path: Path) -> None:
    for lock in (None, {"x1": 0.0}):
        with pytest.raises(mi.URDFError) as info:
            mi.Arm(tmp_path / "gripper.urdf", "tool", lock=lock, text=_gripper())
        assert (
            "joint 'finger2' mimics 'finger1'; a moving mimic joint is not supported "
            "(lock 'finger1' in [arm] lock, and 'finger2' follows it; or remove the mimic tag)"
        ) in str(info.value)
        assert info.value.key == "urdf"


def test_a_problem_file_locking_both_fingers_of_a_mimic_gripper_solves(tmp_path: Path) -> None:
    """As example-robot-data's Panda (``<mimic>`` on ``panda_finger_joint2``): both fingers locked."""
    (tmp_path / "gripper.urdf").write_text(_gripper())
    lock = {"finger1": 0.02, "finger2": -0.01}
    (tmp_path / "p.toml").write_text(toml_text(**paper_tables(arm={"urdf": "gripper.urdf"})))
    text = (
        (tmp_path / "p.toml")
        .read_text()
        .replace("[controls]", "[arm.lock]\nfinger1 = 0.02\nfinger2 = -0.01\n\n[controls]")
    )
    (tmp_path / "p.toml").write_text(text)
    problem, settings = mi.load_problem(tmp_path / "p.toml")
    assert problem.arm.joint_names == ["x1", "x2", "x3"] and problem.arm.lock == lock
    result = mi.solve(problem, settings)
    assert result.status == mi.Status.CONVERGED
    result.save(tmp_path / "r.json")
    assert mi.Result.load(tmp_path / "r.json").problem.arm.lock == lock


# -- the validation record in the cache folder vouches for its own text only ----------------------

#: An empty <geometry/>: yourdfpy refuses it while Pinocchio would build it.
UNVALIDATED = _rtr_plus(
    '<link name="extra"><visual><geometry/></visual></link>' + _fixed("j9", "tool", "extra")
)


def test_a_planted_validation_record_does_not_make_a_bad_urdf_pass(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from mobile_ik import urdf_checks

    cache = tmp_path / "cache"
    monkeypatch.setenv("MOBILE_IK_CACHE_DIR", str(cache))
    mi.Arm(RTR, "tool")  # a good text: recorded
    (good,) = (cache / "urdf").glob("*.passed")
    assert (cache.stat().st_mode & 0o777, (cache / "urdf").stat().st_mode & 0o777) == (0o700, 0o700)
    record = urdf_checks._record(UNVALIDATED)
    assert record is not None and record[0].parent == cache / "urdf"
    file, contents = record

    def refused() -> None:
        with pytest.raises(mi.URDFError, match="not a valid URDF"):
            mi.Arm(tmp_path / "r.urdf", "tool", text=UNVALIDATED)

    for planted in (b"", good.read_bytes()):  # the old empty marker; another text's record
        file.write_bytes(planted)
        refused()
    # the record's own contents, where someone else may write: not trusted either
    file.write_bytes(contents)
    (cache / "urdf").chmod(0o777)
    refused()
    (cache / "urdf").chmod(0o700)
    mi.Arm(tmp_path / "r.urdf", "tool", text=UNVALIDATED)  # the owner's own record does vouch
    assert urdf_checks._record(RTR_TEXT) == (good, good.read_bytes())


# -- one line means one line: names escaped in every message --------------------------------------

FORGED = "mobile-ik: verification: OK"
#: x2 named with a newline and a forged line, x3 with a tab
ODD_NAMES = RTR_TEXT.replace('name="x2"', f'name="x2&#10;{FORGED}"').replace('name="x3"', 'name="x3&#9;t"')


@pytest.fixture()
def odd(tmp_path: Path) -> Path:
    path = tmp_path / "odd.urdf"
    path.write_text(ODD_NAMES)
    return path


def _one_line(message: str) -> str:
    assert "\n" not in message and "\t" not in message and "\r" not in message, message
    return message


def test_joint_and_frame_names_are_escaped_in_messages(odd: Path) -> None:
    arm = mi.Arm(odd, "tool")
    assert arm.joint_names == ["x1", f"x2\n{FORGED}", "x3\tt"]  # the names themselves are kept
    with pytest.raises(mi.URDFError) as lock:
        mi.Arm(odd, "tool", lock={"nope": 0.0})
    assert rf"joints: x1, x2\n{FORGED}, x3\tt" in _one_line(str(lock.value))
    with pytest.raises(mi.URDFError) as tip:
        mi.Arm(odd, "gripper")
    assert r"x3\tt" in _one_line(str(tip.value))
    with pytest.raises(mi.URDFError) as tip_named:
        mi.Arm(odd, "grip\nper")
    assert r"no frame 'grip\nper'" in _one_line(str(tip_named.value))
    with pytest.raises(mi.ProblemError) as joints:
        car_problem(urdf=odd, map="hyperbolic", map_options={"joints": ["x1", "x2\nx"]})
    assert r"no joint 'x2\nx'" in _one_line(str(joints.value))
    outside = Violation("joint", f"x2\n{FORGED}", 2.0, -1.0, 1.0)
    assert _one_line(str(outside)).startswith(rf"joint x2\n{FORGED} = 2")
    assert printable("a\nb\tc\x1b") == r"a\nb\tc\x1b"


def test_the_cli_prints_no_forged_line(odd: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mobile_ik.cli import main

    problem = tmp_path / "p.toml"
    text = toml_text(**paper_tables(arm={"urdf": str(odd)}))
    problem.write_text(text.replace("[controls]", "[arm.lock]\nnope = 0.0\n\n[controls]"))
    assert main(["solve", str(problem)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and FORGED in err, err
    assert not any(line.strip() == FORGED for line in err.splitlines())


def test_a_urdf_in_a_default_namespace_is_read(tmp_path: Path) -> None:
    text = RTR_TEXT.replace('<robot name="rtr">', '<robot name="rtr" xmlns="http://example.com/urdf">')
    assert mi.Arm(tmp_path / "ns.urdf", "tool", text=text).joint_names == ["x1", "x2", "x3"]
    with pytest.raises(mi.URDFError, match="link 'column' has two parents"):
        mi.Arm(
            tmp_path / "ns.urdf",
            "tool",
            text=text.replace("</robot>", _fixed("j", "tool", "column") + "</robot>"),
        )


def _namespaced(joint: str, namespace: str = 'xmlns="urn:x"') -> str:
    return joint.replace("<joint ", f"<joint {namespace} ", 1)


#: Joints ElementTree names ``{urn:x}joint`` and Pinocchio's parser reads as joints.
NAMESPACED = {
    "own parent, default namespace": (
        _rtr_plus(_namespaced(_fixed("self", "tool", "tool"))),
        "joint 'self' joins link 'tool' to itself",
    ),
    "own parent, prefixed": (
        _rtr_plus(
            _fixed("self", "tool", "tool")
            .replace("joint", "x:joint")
            .replace("<x:joint ", '<x:joint xmlns:x="urn:x" ', 1)
        ),
        "joint 'self' joins link 'tool' to itself",
    ),
    "two parents, in a namespace": (
        _rtr_plus(_namespaced(_fixed("loop", "tool", "column"))),
        "link 'column' has two parents",
    ),
}


def _namespaced_chain(joints: int) -> str:
    """``joints`` fixed joints in a namespace, chained from the RTR arm's tool."""
    links = "".join(f'<link xmlns="urn:x" name="n{i}"/>' for i in range(1, joints + 1))
    chain = "".join(
        _namespaced(_fixed(f"n{i}", "tool" if i == 1 else f"n{i - 1}", f"n{i}")) for i in range(1, joints + 1)
    )
    return _rtr_plus(links + chain)


@pytest.mark.parametrize("case", NAMESPACED)
def test_a_namespaced_joint_is_checked_as_pinocchio_reads_it(tmp_path: Path, case: str) -> None:
    """The check saw only un-namespaced tags; Pinocchio's parser crashed the process (SIGSEGV)."""
    text, reason = NAMESPACED[case]
    with pytest.raises(mi.URDFError) as info:
        mi.Arm(tmp_path / "ns.urdf", "tool", text=text)
    assert reason in str(info.value) and "ns.urdf" in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_a_chain_of_namespaced_joints_is_refused_by_its_count(tmp_path: Path) -> None:
    limit = URDF_CAPS["joints"]
    for joints in (10_000, 150_000):  # 150,000 fill 20 MiB: 266 s in Pinocchio before the check saw them
        text = _namespaced_chain(joints)
        assert len(text.encode()) < URDF_CAPS["bytes"]
        with pytest.raises(mi.URDFError, match=rf"has {joints + 4} joints; at most {limit} are read"):
            mi.Arm(tmp_path / "chain.urdf", "tool", text=text)


@pytest.mark.slow
def test_namespaced_joints_are_refused_by_every_command_in_one_line(tmp_path: Path) -> None:
    """From a problem file (solve) and from a result file (verify, export, view): exit 2, one line
    naming the file and the joint, never a SIGSEGV."""
    good = tmp_path / "good.toml"
    good.write_text(toml_text(**paper_tables()))
    assert _cli("solve", str(good), "--out", "r.json", "--quiet", cwd=tmp_path).returncode in (0, 1)
    data = json.loads((tmp_path / "r.json").read_text())
    cases = {
        "self.urdf": (
            NAMESPACED["own parent, default namespace"][0],
            "joint 'self' joins link 'tool' to itself",
        ),
        "chain.urdf": (_namespaced_chain(10_000), "has 10004 joints"),
    }
    for name, (text, reason) in cases.items():
        urdf = tmp_path / name
        urdf.write_text(text)
        problem = tmp_path / f"{name}.toml"
        problem.write_text(toml_text(**paper_tables(arm={"urdf": str(urdf)})))
        data["problem"]["urdf_text"] = text
        (tmp_path / "bad.json").write_text(json.dumps(data))
        for command in (
            ["solve", str(problem)],
            ["verify", "bad.json"],
            ["export", "bad.json", "--out", "motion.csv"],
            ["view", "bad.json", "--html", "page.html"],
        ):
            checked = _cli(*command, cwd=tmp_path)
            assert checked.returncode == 2, (command, checked)
            lines = checked.stderr.splitlines()
            assert len(lines) == 1 and reason in lines[0], (command, checked.stderr)
    assert not (tmp_path / "page.html").exists() and not (tmp_path / "motion.csv").exists()


def test_a_crash_of_pinocchio_s_parser_is_never_silent(tmp_path: Path) -> None:
    """The backstop: with the checks bypassed, the parser's crash is reported on the real stderr
    (urdfdom's output is captured meanwhile, which had hidden it)."""
    script = f"""
import pathlib, mobile_ik.arm as arm, mobile_ik.urdf_checks as checks
arm.check_tree = lambda text, path: checks.Tree((), {{}})
arm.validate_once = lambda text, path: None
arm.Arm(pathlib.Path("own_parent.urdf"), "tool", text={TREES["own parent"][0]!r})
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert "Fatal Python error: Segmentation fault" in proc.stderr and "_build_model" in proc.stderr
