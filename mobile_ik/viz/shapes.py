"""The arm as meshcat geometries: its URDF visuals (Pinocchio's geometry model) or its skeleton."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import printable
from ..visuals import rotation_x
from .meshes import MeshRoots, resolve_visuals

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ArmShape:
    """One visual of the arm: a meshcat geometry attached to a joint.

    Attributes:
        name: scene name (Pinocchio's geometry name, ``<link>_<i>``, or ``joint_…``/``skeleton_…``).
        joint: index of the Pinocchio joint it moves with.
        placement: 4 × 4 placement in the joint's frame.
        geometry: a meshcat ``Geometry``, or an ``Object`` (the skeleton's lines carry their material).
        colour: RGBA in [0, 1].
        intrinsic: applied to the geometry before the placement (mesh scale, cylinder axis).
    """

    name: str
    joint: int
    placement: FloatArray
    geometry: Any
    colour: tuple[float, float, float, float]
    intrinsic: FloatArray


@dataclass(frozen=True)
class ArmLook:
    """The arm's shapes and how they were obtained.

    Attributes:
        shapes: what is drawn.
        mode: ``"visuals"`` (URDF visuals) or ``"skeleton"`` (lines between joint frames).
        warnings: what was left out or fell back, one line each (for :class:`VizWarning`).
        notes: visuals Pinocchio loaded that meshcat cannot draw (no warning).
    """

    shapes: tuple[ArmShape, ...]
    mode: Literal["visuals", "skeleton"]
    warnings: tuple[str, ...]
    notes: tuple[str, ...]


def arm_look(arm: Any, roots: MeshRoots) -> ArmLook:
    """The arm drawn from its URDF visuals; visuals whose mesh is refused or missing are left out.

    Only when no visual can be drawn (or Pinocchio cannot load them) is the arm drawn as its
    kinematic skeleton.
    """
    where = f"URDF {printable(str(arm.path), 200)}"  # a result's path: no raw newline or escape
    try:
        resolved = resolve_visuals(arm.text, roots)
    except ET.ParseError as exc:
        return _skeleton_look(arm, [f"{where}: unreadable XML ({printable(exc, 200)})"])
    warnings = [f"{where}: {note}" for note in resolved.notes]
    notes: list[str] = []
    try:
        shapes = _visual_shapes(arm.model, resolved.text, resolved.left_out, notes)
    except (RuntimeError, ValueError, OSError) as exc:
        first = printable(str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__, 200)
        return _skeleton_look(arm, [*warnings, f"{where}: Pinocchio cannot load its visuals ({first})"])
    if not shapes:
        return _skeleton_look(arm, [*warnings, f"{where}: no visual can be drawn"])
    return ArmLook(tuple(shapes), "visuals", tuple(warnings), tuple(notes))


def _skeleton_look(arm: Any, why: list[str]) -> ArmLook:
    last = f"{why[-1]}; drawing the arm as its kinematic skeleton"
    return ArmLook(tuple(_skeleton(arm)), "skeleton", (*why[:-1], last), ())


def _skeleton(arm: Any) -> list[ArmShape]:
    """Lines from each joint frame to its children's (and to the tool), a ball at each joint."""
    import meshcat.geometry as mg

    model = arm.model
    ends: dict[int, list[FloatArray]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        ends[model.parents[j]].append(np.asarray(model.jointPlacements[j].translation, dtype=float))
    tip = model.frames[arm.frame_id]
    ends[tip.parentJoint].append(np.asarray(tip.placement.translation, dtype=float))
    shapes = []
    for j in range(model.njoints):
        name = "base" if j == 0 else safe_name(model.names[j])
        segments = [p for e in ends[j] for p in (np.zeros(3), e) if np.linalg.norm(e) > 1e-12]
        if segments:
            points = np.asarray(segments, dtype=np.float32).T
            line = mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=0x303030))
            shapes.append(ArmShape(f"skeleton_{name}", j, np.eye(4), line, (0.2, 0.2, 0.2, 1.0), np.eye(4)))
        shapes.append(
            ArmShape(f"joint_{name}", j, np.eye(4), mg.Sphere(0.03), (0.9, 0.5, 0.1, 1.0), np.eye(4))
        )
    return shapes


def _visual_shapes(model: Any, urdf_text: str, left_out: frozenset[str], notes: list[str]) -> list[ArmShape]:
    """The URDF visuals as meshcat geometries, by Pinocchio's geometry model."""
    import pinocchio as pin

    geom = pin.buildGeomFromUrdfString(model, urdf_text, pin.GeometryType.VISUAL)
    shapes = []
    for obj in geom.geometryObjects:
        if obj.name in left_out:
            continue
        made = _meshcat_geometry(obj)
        if made is None:
            notes.append(f"visual '{obj.name}' ({type(obj.geometry).__name__}) is not drawn")
            continue
        geometry, intrinsic = made
        scale = np.diag([*np.asarray(obj.meshScale, dtype=float), 1.0])
        r, g, b, a = (float(c) for c in np.clip(np.asarray(obj.meshColor, dtype=float), 0.0, 1.0))
        placement = obj.placement.homogeneous.copy()
        shapes.append(
            ArmShape(
                safe_name(obj.name),
                int(obj.parentJoint),
                placement,
                geometry,
                (r, g, b, a),
                scale @ intrinsic,
            )
        )
    return shapes


def _meshcat_geometry(obj: Any) -> tuple[Any, FloatArray] | None:
    """A meshcat geometry of a Pinocchio geometry object, and its intrinsic transform."""
    import coal
    import meshcat.geometry as mg

    shape = obj.geometry
    mesh = str(obj.meshPath)
    suffix = Path(mesh).suffix.lower()
    if isinstance(shape, coal.Box):
        return mg.Box([float(v) for v in 2.0 * np.asarray(shape.halfSide)]), np.eye(4)
    if isinstance(shape, coal.Sphere):
        return mg.Sphere(float(shape.radius)), np.eye(4)
    if isinstance(shape, (coal.Cylinder, coal.Capsule)):
        return mg.Cylinder(2.0 * float(shape.halfLength), float(shape.radius)), rotation_x(math.pi / 2)
    # a mesh: its file was resolved (and admitted) by meshes.resolve_visuals
    if suffix == ".stl":
        return mg.StlMeshGeometry.from_file(mesh), np.eye(4)
    if suffix == ".obj":
        return mg.ObjMeshGeometry.from_file(mesh), np.eye(4)
    if suffix == ".dae":
        return mg.MeshGeometry(Path(mesh).read_text(), "dae"), np.eye(4)
    if isinstance(shape, coal.BVHModelBase):
        from pinocchio.visualize.meshcat_visualizer import loadMesh

        return loadMesh(shape), np.eye(4)
    return None


def safe_name(name: str) -> str:
    """``name`` as one element of a scene path."""
    return name.replace("/", "_") or "_"
