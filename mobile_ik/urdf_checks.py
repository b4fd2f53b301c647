"""What a URDF text must be before Pinocchio reads it: bounded, one tree of links, named once.

Pinocchio's URDF parser trusts its input: a link with two parents or a joint from a link to
itself crashes the process (a segmentation fault, nothing printed), a loop without a root gives
an empty model, and neither the text's size nor its number of joints is bounded.  Every URDF
text, read from a file or carried by a result, passes :func:`check_tree` first (Python's XML
parser; nothing is built), then yourdfpy's validation (:func:`validate_once`), then Pinocchio.
"""

from __future__ import annotations

import io
import logging
import os
import stat
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._io import owner_only
from .errors import URDFError, quoted

__all__ = ["URDF_CAPS", "Mimic", "Tree", "check_tree", "read_urdf", "validate_once"]

#: A URDF of more bytes, or of more joints, is refused before it is parsed or built.
URDF_CAPS = {"bytes": 20 << 20, "joints": 1000}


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
    """The bytes of the URDF file at ``path``, within :data:`URDF_CAPS` (a regular file only).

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
    limit = URDF_CAPS["bytes"]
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

    One ``<robot>`` holding at most ``URDF_CAPS["joints"]`` joints; every link and joint
    named once; every joint from a ``<parent link>`` to another ``<child link>``, both
    declared; one parent per link; one root link, from which every link is reached.

    Returns:
        The tree, or None when the text is not XML (yourdfpy then says why, in its words).

    Raises:
        URDFError: naming the file and the links and joints at fault.
    """
    limit = URDF_CAPS["bytes"]
    if len(text) > limit or len(text.encode("utf-8", "surrogatepass")) > limit:
        raise _refuse(f"larger than {limit >> 20} MiB; not read", path)
    try:
        robot = ET.fromstring(text)
    except ET.ParseError:
        return None
    _local_names(robot)
    if robot.tag != "robot":
        raise _refuse(f"not a valid URDF: the root element is {quoted(robot.tag)}, not 'robot'", path)
    joints = robot.findall("joint")
    if len(joints) > URDF_CAPS["joints"]:
        raise _refuse(f"has {len(joints)} joints; at most {URDF_CAPS['joints']} are read", path)
    links = [link.get("name", "") for link in robot.findall("link")]
    if len(links) > URDF_CAPS["joints"] + 1:
        raise _refuse(f"has {len(links)} links; at most {URDF_CAPS['joints'] + 1} are read", path)
    _once(links, "links", path)
    names = [joint.get("name", "") for joint in joints]
    _once(names, "joints", path)
    parent_of: dict[str, tuple[str, str]] = {}  # link -> (its parent link, the joint)
    declared = set(links)
    for name, joint in zip(names, joints):
        ends = []
        for end in ("parent", "child"):
            found = joint.find(end)
            link = None if found is None else found.get("link")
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


def _local_names(robot: ET.Element) -> None:
    """Every element's tag without its namespace, whatever the namespace and wherever declared.

    Pinocchio's parser (urdfdom on TinyXML) knows no namespaces: to it ``<joint xmlns="urn:x">``
    is a joint like any other, while ElementTree calls it ``{urn:x}joint``; a check matching the
    plain tags alone would not see it (a joint from a link to itself behind it crashed the
    process).  A prefixed ``<x:joint>``, which urdfdom skips, is judged as a joint too: the checks
    see at least what the parser sees, never less.
    """
    for element in robot.iter():
        if isinstance(element.tag, str) and element.tag.startswith("{"):
            element.tag = element.tag.partition("}")[2]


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


# -- yourdfpy's validation, once per text ------------------------------------------------------

#: yourdfpy's logger (``logging.getLogger(__name__)`` in ``yourdfpy/urdf.py``).
_YOURDFPY_LOGGER = "yourdfpy.urdf"

#: URDF joint types an arm may have; the others are refused by name.
_SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")


class _Collect(logging.Handler):
    """Keeps the messages of records at ERROR or above."""

    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.levelno >= logging.ERROR:
            self.messages.append(record.getMessage())


@contextmanager
def _yourdfpy_log() -> Iterator[list[str]]:
    """yourdfpy's log records held back (not printed); yields the error messages, in order."""
    logger = logging.getLogger(_YOURDFPY_LOGGER)
    handler = _Collect()
    saved = logger.propagate, logger.level, logger.handlers[:]
    logger.handlers[:] = [handler]
    logger.propagate = False
    logger.setLevel(logging.WARNING)
    try:
        yield handler.messages
    finally:
        logger.handlers[:] = saved[2]
        logger.propagate = saved[0]
        logger.setLevel(saved[1])


def _validated(text: str, path: Path) -> Any:
    """yourdfpy's model of ``text`` itself (not of the file at ``path``); URDFError if invalid."""
    import yourdfpy

    def refuse(reason: str) -> URDFError:
        return URDFError(f"not a valid URDF: {reason}", key="urdf", value=str(path))

    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError:
        raise URDFError(
            "not UTF-8 text (it holds unpaired surrogates)", key="urdf", value=str(path)
        ) from None
    with _yourdfpy_log() as errors:
        try:
            robot = yourdfpy.URDF.load(
                io.BytesIO(data),
                build_scene_graph=False,
                load_meshes=False,
                build_collision_scene_graph=False,
                load_collision_meshes=False,
            )
        except Exception as exc:  # yourdfpy raises lxml, type and assertion errors alike
            raise refuse(
                errors[0] if errors else f"yourdfpy cannot read it ({type(exc).__name__}: {exc})"
            ) from None
    if errors:  # yourdfpy recovered from malformed XML: Pinocchio would read it otherwise
        raise refuse(errors[0])
    if not robot.validate():
        raise refuse(str(robot.errors[0]) if robot.errors else "yourdfpy's validation failed")
    return robot


def _refuse_unsupported_joints(robot: Any, path: Path) -> None:
    """Planar and floating joints: a clear refusal naming the joint (a mimic joint: by the Arm, once
    its locks are known)."""
    for joint in robot.robot.joints:
        if joint.type not in _SUPPORTED:
            raise URDFError(
                f"joint {quoted(joint.name)} is of type {joint.type}; {joint.type} joints are not supported "
                f"(only {', '.join(_SUPPORTED)})",
                key="urdf",
                value=str(path),
            )


def validate_once(text: str, path: Path) -> None:
    """yourdfpy's validation of ``text`` and its joint types, once per text and checker.

    A text that passed is recorded in the cache folder (:func:`_record`), and later loads of
    the same text skip yourdfpy and the trimesh it imports (a third of a second of every
    command's start).  A text that fails is never recorded: it is refused each time, by the
    same checks and in the same words.

    A record vouches only for the text it names: its file name and its contents are digests of
    the whole text and of the checker (these modules' and yourdfpy's sources), and it counts
    only in a folder of this user's that no one else may write (created ``0o700``).
    """
    record = _record(text)
    if record is not None and _vouches(*record):
        return
    _refuse_unsupported_joints(_validated(text, path), path)
    if record is not None:
        _keep(*record)


def _record(text: str) -> tuple[Path, bytes] | None:
    """The cache file that records that ``text`` passed, and its contents; None if a checker's
    source is unreadable."""
    import hashlib
    import importlib.util

    from .platforms import cache_dir

    spec = importlib.util.find_spec("yourdfpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    checker = hashlib.sha256()
    try:
        for own in ("arm.py", "urdf_checks.py"):
            checker.update(own.encode() + b"\0" + (Path(__file__).parent / own).read_bytes())
        for source in sorted(Path(next(iter(spec.submodule_search_locations))).glob("*.py")):
            checker.update(source.name.encode() + b"\0" + source.read_bytes())
    except OSError:
        return None
    checked = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()
    contents = f"{_RECORD_HEADER}\nchecker {checker.hexdigest()}\ntext {checked}\n".encode()
    name = hashlib.sha256(contents).hexdigest()
    return cache_dir() / "urdf" / f"{name}.passed", contents


#: The first line of a validation record (a record of another form vouches for nothing).
_RECORD_HEADER = "mobile_ik URDF validation record 2"


def _vouches(file: Path, contents: bytes) -> bool:
    """Whether ``file`` is this user's record holding ``contents``, in a folder only this user may write."""
    if not (owner_only(file.parent, folder=True) and owner_only(file.parent.parent, folder=True)):
        return False
    try:
        fd = os.open(file, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return False
    with os.fdopen(fd, "rb") as fh:
        info = os.fstat(fh.fileno())
        if not stat.S_ISREG(info.st_mode) or (os.name == "posix" and info.st_uid != os.getuid()):
            return False
        return fh.read(len(contents) + 1) == contents


def _keep(file: Path, contents: bytes) -> None:
    """Write the record (its folders created owner-only); a cache that cannot be written is skipped."""
    try:
        for folder in (file.parent.parent, file.parent):
            if not folder.is_dir():
                folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not owner_only(file.parent, folder=True):
            return
        partial = file.with_name(f".{file.name}.{os.getpid()}.{threading.get_ident()}")
        with open(partial, "wb") as fh:
            fh.write(contents)
        os.replace(partial, file)
    except OSError:  # a read-only cache: validate every time
        pass
