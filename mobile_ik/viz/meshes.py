"""Where an arm's visual meshes may come from: the URDF's own folder and the declared package folders.

A mesh file name in a URDF (``meshes/x.stl``, ``/abs/x.stl``, ``file:///abs/x.stl``,
``package://NAME/x.stl``) is resolved, symbolic links and ``..`` included, and accepted
only when the file lies under one of the *roots*:

* the URDF's folder, when the file there is the URDF being drawn (a result names its URDF's
  path but carries the text: a path naming another file grants no folder);
* the package folders a caller passes (``package_dirs``), the ``ROS_PACKAGE_PATH`` entries and
  ``<prefix>/share`` of each ``AMENT_PREFIX_PATH`` entry;
* the arm's :attr:`~mobile_ik.Arm.mesh_dirs`: the package folders of the user's own problem,
  and of a result file only those below the result file's folder (a result that names ``/``
  grants nothing: the meshes it names there are left out, with a warning naming each).

``package://NAME/rest`` is looked up as ``<root>/NAME/rest`` in each package folder (and as
``<root>/rest`` for a root that is the package ``NAME`` itself).  Anything else is refused, so
that no file from elsewhere ends up in a page or on a socket.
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
