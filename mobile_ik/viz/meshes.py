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

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote

from ..errors import printable

__all__ = ["MeshRoots", "ResolvedVisuals", "resolve_visuals"]


@dataclass(frozen=True)
class MeshRoots:
    """The folders meshes may be read from.

    Attributes:
        urdf_folder: the URDF's folder (resolved), or ``None`` when the URDF is not on disk as drawn.
        packages: folders holding packages (resolved), in search order.
        withheld: some package folders a result file names are not read from (outside its folder).
    """

    urdf_folder: Path | None
    packages: tuple[Path, ...]
    withheld: bool = False

    @classmethod
    def of(
        cls, urdf: Path, text: str, package_dirs: Sequence[Path] = (), *, withheld: bool = False
    ) -> MeshRoots:
        """The roots of the URDF at ``urdf`` with contents ``text``."""
        try:  # the size first: a result may name any file as its URDF's
            data = text.encode("utf-8")
            own = urdf.is_file() and urdf.stat().st_size == len(data) and urdf.read_bytes() == data
        except (OSError, UnicodeEncodeError):
            own = False
        folder = Path(os.path.abspath(urdf)).parent.resolve() if own else None
        dirs = [Path(d) for d in package_dirs]
        for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
            if entry:
                dirs.append(Path(entry))
        for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
            if entry:
                dirs.append(Path(entry) / "share")
        packages = tuple(dict.fromkeys(d.resolve() for d in dirs if d.is_dir()))
        return cls(folder, packages, withheld)

    def allows(self, path: Path) -> bool:
        """Whether the resolved ``path`` lies under one of the roots."""
        roots = (*self.packages, *([self.urdf_folder] if self.urdf_folder else []))
        return any(path.is_relative_to(root) for root in roots)

    def locate(self, name: str) -> Path | str:
        """The resolved file of the mesh file name ``name``, or why it is not drawn."""
        if name.startswith("package://"):
            package, _, rest = name[len("package://") :].partition("/")
            if not package or not rest:
                return "is not of the form package://NAME/path"
            candidates = [root / package / rest for root in self.packages]
            candidates += [root / rest for root in self.packages if root.name == package]
            where = "in the package folders (package_dirs, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH)"
        elif "://" in name and not name.startswith("file://"):
            return "is not a local file"
        else:
            path = Path(unquote(name[len("file://") :]) if name.startswith("file://") else name)
            if not path.is_absolute() and self.urdf_folder is None:
                return "is relative to a URDF folder that does not hold this URDF"
            candidates = [path if path.is_absolute() else (self.urdf_folder or Path()) / path]
            where = "at that path"
        outside = False
        for candidate in candidates:
            real = candidate.resolve()
            if not real.is_file():
                continue
            if self.allows(real):
                return real
            outside = True
        withheld = (
            "; the result file's package folders outside the result file's folder are not read from"
            if self.withheld
            else ""
        )
        if outside:
            return f"is refused: it lies outside the URDF's folder and the package folders{withheld}"
        return f"is not found {where}{withheld}"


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
