"""What a URDF text must be before Pinocchio reads it: bounded, one tree of links, named once.

Pinocchio's URDF parser trusts its input: a link with two parents or a joint from a link to
itself crashes the process (a segmentation fault, nothing printed), a loop without a root gives
an empty model, and neither the text's size nor its number of joints is bounded.  Every URDF
text, read from a file or carried by a result, passes :func:`check_tree` first (Python's XML
parser; nothing is built), then yourdfpy's validation (:mod:`mobile_ik.arm`), then Pinocchio.
"""

from __future__ import annotations

import stat
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .errors import URDFError, quoted

__all__ = ["URDF_LIMITS", "Mimic", "Tree", "check_tree", "read_urdf"]

#: A URDF of more bytes, or of more joints, is refused before it is parsed or built.
URDF_LIMITS = {"bytes": 20 << 20, "joints": 1000}


@dataclass(frozen=True)
class Mimic:
    """A ``<mimic>`` tag: the joint's position is ``multiplier × leader + offset``."""

    leader: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class Tree:
    """What the checks found: the joints' names (in file order) and their mimic tags."""

    joints: tuple[str, ...]
    mimics: Mapping[str, Mimic]


def _refuse(reason: str, path: Path) -> URDFError:
    return URDFError(reason, key="urdf", value=str(path))


def read_urdf(path: Path) -> bytes:
    """The bytes of the URDF file at ``path``, within :data:`URDF_LIMITS` (a regular file only).

    Raises:
        URDFError: the file is missing, not a regular file, unreadable or too large.
    """
    try:
        info = path.stat()
    except FileNotFoundError:
        raise _refuse("URDF file not found", path) from None
    except OSError as exc:
        raise _refuse(f"cannot read it: {exc.strerror}", path) from None
    if stat.S_ISDIR(info.st_mode):
        raise _refuse("is a folder, not a URDF file", path)
    if not stat.S_ISREG(info.st_mode):  # a FIFO or a device would block or never end
        raise _refuse("not a regular file", path)
    limit = URDF_LIMITS["bytes"]
    try:
        with path.open("rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise _refuse(f"cannot read it: {exc.strerror}", path) from None
    if len(data) > limit:
        raise _refuse(f"larger than {limit >> 20} MiB; not read", path)
    return data


def check_tree(text: str, path: Path) -> Tree | None:
    """The joints of the URDF ``text`` once it is known to be one bounded tree of links.

    One ``<robot>`` holding at most ``URDF_LIMITS["joints"]`` joints; every link and joint
    named once; every joint from a ``<parent link>`` to another ``<child link>``, both
    declared; one parent per link; one root link, from which every link is reached.

    Returns:
        The tree, or None when the text is not XML (yourdfpy then says why, in its words).

    Raises:
        URDFError: naming the file and the links and joints at fault.
    """
    limit = URDF_LIMITS["bytes"]
    if len(text) > limit or len(text.encode("utf-8", "surrogatepass")) > limit:
        raise _refuse(f"larger than {limit >> 20} MiB; not read", path)
    try:
        robot = ET.fromstring(text)
    except ET.ParseError:
        return None
    if robot.tag != "robot":
        raise _refuse(f"not a valid URDF: the root element is {quoted(robot.tag)}, not 'robot'", path)
    joints = robot.findall("joint")
    if len(joints) > URDF_LIMITS["joints"]:
        raise _refuse(f"has {len(joints)} joints; at most {URDF_LIMITS['joints']} are read", path)
    links = [link.get("name", "") for link in robot.findall("link")]
    if len(links) > URDF_LIMITS["joints"] + 1:
        raise _refuse(f"has {len(links)} links; at most {URDF_LIMITS['joints'] + 1} are read", path)
    _once(links, "links", path)
    names = [joint.get("name", "") for joint in joints]
    _once(names, "joints", path)
    parent_of: dict[str, tuple[str, str]] = {}  # link -> (its parent link, the joint)
    declared = set(links)
    for name, joint in zip(names, joints):
        ends = []
        for end in ("parent", "child"):
            element = joint.find(end)
            link = None if element is None else element.get("link")
            if link is None:
                raise _refuse(f"not a valid URDF: joint {quoted(name)} has no <{end} link=…>", path)
            if link not in declared:
                raise _refuse(f"not a valid URDF: joint {quoted(name)} names no link {quoted(link)}", path)
            ends.append(link)
        parent, child = ends
        if parent == child:
            reason = f"joint {quoted(name)} joins link {quoted(child)} to itself"
            raise _refuse(f"not a valid URDF: {reason}", path)
        if child in parent_of:
            first_parent, first = parent_of[child]
            raise _refuse(
                f"not a valid URDF: link {quoted(child)} has two parents: joint {quoted(first)} (from "
                f"{quoted(first_parent)}) and joint {quoted(name)} (from {quoted(parent)})",
                path,
            )
        parent_of[child] = (parent, name)
    _one_root(links, names, parent_of, path)
    return Tree(tuple(names), _mimics(names, joints, path))


def _once(names: list[str], what: str, path: Path) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise _refuse(f"not a valid URDF: two {what} are named {quoted(name)}", path)
        seen.add(name)


def _one_root(
    links: list[str], joints: list[str], parent_of: Mapping[str, tuple[str, str]], path: Path
) -> None:
    """One root link, every link reached from it (one parent per link is already known)."""
    roots = [link for link in links if link not in parent_of]
    if len(roots) > 1:
        shown = ", ".join(quoted(root) for root in roots[:5]) + (", …" if len(roots) > 5 else "")
        raise _refuse(f"not a valid URDF: {len(roots)} root links: {shown}; a URDF has one", path)
    reached = set(roots)
    children: dict[str, list[str]] = {}
    for child, (parent, _) in parent_of.items():
        children.setdefault(parent, []).append(child)
    stack = list(roots)
    while stack:
        for child in children.get(stack.pop(), []):
            reached.add(child)
            stack.append(child)
    unreached = [link for link in links if link not in reached]
    if not unreached:
        return
    link, on_loop = unreached[0], []  # up the parents from an unreached link: it ends in a loop
    while link not in on_loop:
        on_loop.append(link)
        link = parent_of[link][0]
    loop = set(on_loop[on_loop.index(link) :])
    loop_joints = {parent_of[child][1] for child in loop}
    shown = ", ".join(quoted(name) for name in joints if name in loop_joints)
    prefix = "no root link: " if not roots else ""
    raise _refuse(f"not a valid URDF: {prefix}the joints {shown} form a loop", path)


def _mimics(names: list[str], joints: list[ET.Element], path: Path) -> dict[str, Mimic]:
    out = {}
    for name, joint in zip(names, joints):
        tag = joint.find("mimic")
        if tag is None:
            continue
        try:
            multiplier = float(tag.get("multiplier", "1"))
            offset = float(tag.get("offset", "0"))
        except ValueError:
            reason = f"joint {quoted(name)}'s <mimic> has a non-number"
            raise _refuse(f"not a valid URDF: {reason}", path) from None
        out[name] = Mimic(tag.get("joint", ""), multiplier, offset)
    return out
