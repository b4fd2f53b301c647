"""Where an arm's visual meshes may come from: the URDF's own folder, the declared package folders,
and a result's recorded folders where a mesh's bytes match the digest the result recorded.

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

* a result's own recorded folders (its URDF's folder, every package folder it names), for a
  mesh whose bytes have the SHA-256 digest the result recorded for it when it was written
  (:func:`mesh_digests`; ``problem.mesh_digests`` in the result file): the user's own mesh
  then, unchanged, wherever the result file is.

``package://NAME/rest`` is looked up as ``<root>/NAME/rest`` in each package folder (and as
``<root>/rest`` for a root that is the package ``NAME`` itself).  Anything else is refused, so
that no file from elsewhere ends up in a page or on a socket.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote

__all__ = ["MAX_DIGESTS", "MAX_MESH_BYTES", "MeshRoots", "file_digest", "mesh_digests", "mesh_names"]


@dataclass(frozen=True)
class MeshRoots:
    """The folders meshes may be read from.

    Attributes:
        urdf_folder: the URDF's folder (resolved), or ``None`` when the URDF is not on disk as drawn.
        packages: folders holding packages (resolved), in search order.
        withheld: some package folders a result file names are not read from (outside its folder).
        vouched: SHA-256 digests (hex) of mesh file names, as a result recorded them.
        recorded: the folders a result recorded (its URDF's folder, its package folders),
            read from only for a mesh of ``vouched`` whose bytes match its digest.
    """

    urdf_folder: Path | None
    packages: tuple[Path, ...]
    withheld: bool = False
    vouched: Mapping[str, str] = field(default_factory=dict)
    recorded: tuple[Path, ...] = ()

    @classmethod
    def of(
        cls,
        urdf: Path,
        text: str,
        package_dirs: Sequence[Path] = (),
        *,
        withheld: bool = False,
        vouched: Mapping[str, str] | None = None,
        recorded: Sequence[Path] = (),
    ) -> MeshRoots:
        """The roots of the URDF at ``urdf`` with contents ``text``; ``vouched`` and ``recorded``:
        a result's digests and folders (its URDF's folder is added to ``recorded``)."""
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
        if not vouched:
            return cls(folder, packages, withheld)
        own_folder = Path(os.path.abspath(urdf)).parent.resolve()  # first: relative names resolve there
        folders = (own_folder, *dict.fromkeys(Path(d).resolve() for d in recorded if Path(d).is_dir()))
        return cls(folder, packages, withheld, dict(vouched), folders)

    def allows(self, path: Path) -> bool:
        """Whether the resolved ``path`` lies under one of the roots."""
        roots = (*self.packages, *([self.urdf_folder] if self.urdf_folder else []))
        return any(path.is_relative_to(root) for root in roots)

    def locate(self, name: str) -> Path | str:
        """The resolved file of the mesh file name ``name``, or why it is not drawn: under the
        roots, else (a result's mesh) under its recorded folders with the recorded digest."""
        found = self._locate(name)
        if isinstance(found, Path) or name not in self.vouched:
            return found
        folder, packages = (self.recorded[0], self.recorded[1:]) if self.recorded else (None, ())
        for candidate in _candidates(name, folder, packages):
            real = candidate.resolve()
            if _sized(real) and file_digest(real) == self.vouched[name]:
                return real
        return f"{found} (nor, with the digest the result recorded, in the folders it recorded)"

    def _locate(self, name: str) -> Path | str:
        if name.startswith("package://"):
            package, _, rest = name[len("package://") :].partition("/")
            if not package or not rest:
                return "is not of the form package://NAME/path"
            where = "in the package folders (package_dirs, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH)"
        elif "://" in name and not name.startswith("file://"):
            return "is not a local file"
        else:
            path = Path(unquote(name[len("file://") :]) if name.startswith("file://") else name)
            if not path.is_absolute() and self.urdf_folder is None:
                return "is relative to a URDF folder that does not hold this URDF"
            where = "at that path"
        candidates = _candidates(name, self.urdf_folder, self.packages)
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


def _candidates(name: str, folder: Path | None, packages: Sequence[Path]) -> list[Path]:
    """The paths the mesh file name ``name`` may stand for: under the package folders for
    ``package://NAME/rest``, else the path itself or under ``folder`` (the URDF's)."""
    if name.startswith("package://"):
        package, _, rest = name[len("package://") :].partition("/")
        if not package or not rest:
            return []
        return [root / package / rest for root in packages] + [
            root / rest for root in packages if root.name == package
        ]
    if "://" in name and not name.startswith("file://"):
        return []
    path = Path(unquote(name[len("file://") :]) if name.startswith("file://") else name)
    if path.is_absolute():
        return [path]
    return [] if folder is None else [folder / path]


#: The largest mesh file whose digest is taken (recorded or checked): 256 MiB.
MAX_MESH_BYTES = 256 << 20

#: The most meshes a result records the digests of.
MAX_DIGESTS = 1000


def _sized(path: Path) -> bool:
    """Whether ``path`` is a regular file of at most :data:`MAX_MESH_BYTES`."""
    try:
        return path.is_file() and path.stat().st_size <= MAX_MESH_BYTES
    except OSError:
        return False


def file_digest(path: Path) -> str:
    """The SHA-256 digest (hex) of the file at ``path``, read in blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def mesh_names(text: str) -> list[str]:
    """The mesh file names of the visuals of the URDF ``text``, in order, each once."""
    try:
        robot = ET.fromstring(text)
    except ET.ParseError:
        return []
    names = (mesh.get("filename", "") for mesh in robot.iterfind("./link/visual/geometry/mesh"))
    return list(dict.fromkeys(name for name in names if name))


def mesh_digests(urdf: Path, text: str, package_dirs: Sequence[Path] = ()) -> dict[str, str]:
    """The SHA-256 digests of the meshes the URDF ``text`` at ``urdf`` names, as they resolve
    from its own roots (:class:`MeshRoots`; the user's own problem): what a result records so
    that those meshes are read again later only when their bytes are the same."""
    roots = MeshRoots.of(urdf, text, package_dirs)
    out: dict[str, str] = {}
    for name in mesh_names(text)[:MAX_DIGESTS]:
        found = roots.locate(name)
        if isinstance(found, Path) and _sized(found):
            out[name] = file_digest(found)
    return out
