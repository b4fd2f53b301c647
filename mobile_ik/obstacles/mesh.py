"""A mesh in space, read from an STL, OBJ or DAE file (by coal's loader, on first use)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import ProblemError
from ..validate import vector
from .base import MAX_COORDINATE, Drawing, ObstacleKind, Outline, placed, register_obstacle

__all__ = ["MAX_MESH_BYTES", "MESH_SUFFIXES", "Mesh"]

#: The largest mesh file read, bytes.
MAX_MESH_BYTES = 20 << 20
#: The file types read.
MESH_SUFFIXES = (".stl", ".obj", ".dae")


@register_obstacle("mesh")
@dataclass(frozen=True)
class Mesh(ObstacleKind):
    """A triangle mesh at a pose (the arm's links and the platform's body keep out of it; the
    footprint does not see it).

    Attributes:
        file: the mesh file (STL, OBJ or DAE, at most :data:`MAX_MESH_BYTES`), resolved.
        position: where its origin is, ``(x, y, z)``, world frame, metres.
        rpy: its orientation, roll-pitch-yaw, radians.
    """

    file: str
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "mesh"
    keys: ClassVar[tuple[str, ...]] = ("file",)
    optional: ClassVar[tuple[str, ...]] = ("position", "rpy")
    _vertices: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.file, (str, Path)) or not str(self.file):
            raise ProblemError("must be a mesh file name", key="file", value=self.file)
        path = Path(self.file).resolve()
        if path.suffix.lower() not in MESH_SUFFIXES:
            raise ProblemError(f"must be a {', '.join(MESH_SUFFIXES)} file", key="file", value=str(self.file))
        if not path.is_file():
            raise ProblemError("no such file", key="file", value=str(self.file))
        if path.stat().st_size > MAX_MESH_BYTES:
            raise ProblemError(
                f"larger than {MAX_MESH_BYTES >> 20} MiB; not read", key="file", value=str(path)
            )
        for name in ("position", "rpy"):
            v = vector(getattr(self, name), name, 3, bound=MAX_COORDINATE)
            object.__setattr__(self, name, (float(v[0]), float(v[1]), float(v[2])))
        object.__setattr__(self, "file", str(path))
        object.__setattr__(self, "_vertices", self._read())

    def _read(self) -> Any:
        """The file read by coal: its vertices in the world frame (k × 3)."""
        import coal

        try:
            model = coal.MeshLoader().load(self.file, np.ones(3))
        except (RuntimeError, ValueError) as exc:
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ProblemError(f"not a mesh coal can read: {reason}", key="file", value=self.file) from None
        vertices = np.asarray(model.vertices(), dtype=float).reshape(-1, 3)
        if model.num_tris == 0 or np.ptp(vertices, axis=0).max() <= 0.0:
            raise ProblemError("holds no triangles", key="file", value=self.file)
        return vertices @ self.transform[:3, :3].T + self.transform[:3, 3]

    @cached_property
    def transform(self) -> np.ndarray:
        """Its 4 × 4 world pose."""
        import pinocchio as pin

        return placed(np.asarray(pin.rpy.rpyToMatrix(np.array(self.rpy))), self.position)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "mesh", "file": self.file, "position": list(self.position), "rpy": list(self.rpy)}

    def floor(self) -> None:
        return None

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._vertices.min(axis=0), self._vertices.max(axis=0)

    def drawing(self) -> Drawing:
        return Drawing("mesh", (1.0, 1.0, 1.0), self.transform, self.file)

    def outline(self) -> Outline:
        from scipy.spatial import ConvexHull, QhullError

        flat = self._vertices[:, :2]
        try:
            return Outline("polygon", flat[ConvexHull(flat).vertices])
        except QhullError:  # seen edge-on from above
            lo, hi = flat.min(axis=0), flat.max(axis=0)
            return Outline("rectangle", np.array([lo, hi]))

    def geometry(self) -> tuple[Any, np.ndarray]:
        import coal

        return coal.MeshLoader().load(self.file, np.ones(3)), self.transform

    def __str__(self) -> str:
        return f"mesh {Path(self.file).name} at ({', '.join(f'{v:.4g}' for v in self.position)})"
