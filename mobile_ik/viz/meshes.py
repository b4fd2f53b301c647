"""The arm's visual meshes for a scene: every ``<visual>`` mesh of a URDF pointed at the file that
:class:`~mobile_ik.mesh_files.MeshRoots` accepts for it (the rules of where a mesh may come from
are that module's), or the visual left out with a note naming its mesh; so that no file from
elsewhere ends up in a page or on a socket.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import printable
from ..mesh_files import MeshRoots

__all__ = ["MeshRoots", "ResolvedVisuals", "resolve_visuals"]


@dataclass(frozen=True)
class ResolvedVisuals:
    """A URDF whose visual meshes name resolved files, and the visuals left out.

    Attributes:
        text: the URDF text; a left-out visual's geometry is a tiny placeholder sphere.
        left_out: Pinocchio's names (``<link>_<i>``) of the visuals left out.
        notes: one line per left-out visual, naming its mesh and why.
    """

    text: str
    left_out: frozenset[str]
    notes: tuple[str, ...]


def resolve_visuals(text: str, roots: MeshRoots) -> ResolvedVisuals:
    """Point every visual mesh of the URDF ``text`` at its resolved file, or leave the visual out.

    Raises:
        xml.etree.ElementTree.ParseError: the text is not XML.
    """
    robot = ET.fromstring(text)
    left_out, notes = set(), []
    for link in robot.iterfind("./link"):
        for index, visual in enumerate(link.iterfind("./visual")):
            geometry = visual.find("./geometry")
            mesh = None if geometry is None else geometry.find("./mesh")
            if geometry is None or mesh is None:
                continue
            name = mesh.get("filename", "")
            found = roots.locate(name)
            if isinstance(found, Path):
                mesh.set("filename", str(found))
                continue
            left_out.add(f"{link.get('name', '')}_{index}")
            notes.append(f"mesh {printable(repr(name), 160)} {found}; its visual is not drawn")
            for child in list(geometry):
                geometry.remove(child)
            ET.SubElement(geometry, "sphere", radius="0.001")
    return ResolvedVisuals(ET.tostring(robot, encoding="unicode"), frozenset(left_out), tuple(notes))
