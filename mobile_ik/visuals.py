"""What a platform looks like: the optional drawing protocol of platform plugins.

A platform plugin may describe its body as a few primitive parts, for
:mod:`mobile_ik.viz` to draw::

    def visual_parts(self) -> list[VisualPart]:
        return [VisualPart("body", "box", (0.8, 0.5, 0.2), (0.3, 0.5, 0.8, 1.0))]

    def visual_poses(self, q) -> dict[str, NDArray]:
        x, y, heading = self.mount_pose(q)
        return {"body": planar_transform(x, y, heading, z=0.2)}

Both methods are optional; a platform that defines neither is drawn as a plain box at
its mount pose.  This module needs numpy only (no viewer), so plugins can import it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["Shape", "VisualPart", "VisualPlatform", "planar_transform", "rotation_x", "rotation_z"]

FloatArray = NDArray[np.float64]

#: Primitive shapes a part can have.
Shape = Literal["box", "cylinder", "sphere"]


@dataclass(frozen=True)
class VisualPart:
    """One rigid primitive of a platform's body.

    Attributes:
        name: unique among the platform's parts (a path element of the scene: no ``/``).
        shape: ``"box"``, ``"cylinder"`` or ``"sphere"``.
        size: box ``(lx, ly, lz)``; cylinder ``(radius, length)`` with its axis along the
            part's local z (as in URDF); sphere ``(radius,)``.  Metres.
        colour: RGBA, each in [0, 1].
    """

    name: str
    shape: Shape
    size: tuple[float, ...]
    colour: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)

    def __post_init__(self) -> None:
        expected = {"box": 3, "cylinder": 2, "sphere": 1}
        if self.shape not in expected:
            raise ValueError(f"part '{self.name}': unknown shape {self.shape!r} (box, cylinder, sphere)")
        if len(self.size) != expected[self.shape]:
            raise ValueError(
                f"part '{self.name}': a {self.shape} takes {expected[self.shape]} sizes, got {self.size!r}"
            )
        if not self.name or "/" in self.name:
            raise ValueError(f"part name {self.name!r} must be non-empty and contain no '/'")


@runtime_checkable
class VisualPlatform(Protocol):
    """A platform that draws itself: the parts and their world poses at a state ``q``."""

    def visual_parts(self) -> Sequence[VisualPart]:
        """The parts, each drawn once and moved by :meth:`visual_poses`."""
        ...

    def visual_poses(self, q: FloatArray) -> Mapping[str, FloatArray]:
        """Part name → 4 × 4 homogeneous world transform of the part at state ``q``."""
        ...


def rotation_z(angle: float) -> FloatArray:
    """4 × 4 rotation about z by ``angle`` (radians)."""
    c, s = math.cos(angle), math.sin(angle)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    return out


def rotation_x(angle: float) -> FloatArray:
    """4 × 4 rotation about x by ``angle`` (radians)."""
    c, s = math.cos(angle), math.sin(angle)
    out = np.eye(4)
    out[1:3, 1:3] = [[c, -s], [s, c]]
    return out


def planar_transform(x: float, y: float, heading: float, z: float = 0.0) -> FloatArray:
    """4 × 4 transform of a frame at ``(x, y, z)`` turned by ``heading`` about the vertical."""
    out = rotation_z(heading)
    out[:3, 3] = (x, y, z)
    return out
