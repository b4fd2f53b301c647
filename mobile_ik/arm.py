"""The onboard arm, loaded from URDF into Pinocchio: ``k`` and ``∂k/∂x`` of its tip frame."""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .errors import URDFError

__all__ = ["Arm"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

FloatArray = NDArray[np.float64]


def _check_urdf(path: Path, text: str) -> None:
    """Validate the description with yourdfpy; raise URDFError naming the problem."""
    import yourdfpy

    try:
        robot = yourdfpy.URDF.load(
            path if path.exists() else _write_temp(text),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises lxml and assertion errors alike
        raise URDFError(f"not a valid URDF: {exc}", key="arm.urdf", value=str(path)) from None
    if not robot.validate():
        raise URDFError("URDF fails validation (see yourdfpy's log)", key="arm.urdf", value=str(path))


def _write_temp(text: str) -> Path:
    import tempfile

    fd, name = tempfile.mkstemp(suffix=".urdf")
    with open(fd, "w") as fh:
        fh.write(text)
    return Path(name)


class Arm:
    """A serial arm from URDF, evaluated by Pinocchio in its own base frame.

    Every non-fixed joint must have one degree of freedom (revolute or prismatic); the
    joint positions ``x`` follow Pinocchio's configuration order.

    Args:
        urdf: path of the URDF file.
        tip: frame whose position is the task (a link or a fixed joint of the URDF).
        text: the URDF contents, when already read (a saved result carries them).
    """

    def __init__(self, urdf: str | Path, tip: str, *, text: str | None = None) -> None:
        self.path = Path(urdf)
        if text is None:
            if not self.path.is_file():
                raise URDFError("URDF file not found", key="arm.urdf", value=str(self.path))
            text = self.path.read_text()
        self.text = text
        _check_urdf(self.path, text)
        try:
            self.model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as exc:
            raise URDFError(
                f"Pinocchio cannot read it: {exc}", key="arm.urdf", value=str(self.path)
            ) from None
        self.data = self.model.createData()
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.nq != 1 or joint.nv != 1:
                raise URDFError(
                    f"joint '{self.model.names[j]}' has {joint.nq} configuration variables; "
                    "only revolute and prismatic joints are supported",
                    key="arm.urdf",
                    value=str(self.path),
                )
        if not self.model.existFrame(tip):
            raise URDFError(
                f"no frame '{tip}' in {self.path.name}; frames: {', '.join(self.frame_names)}",
                key="arm.tip",
                value=tip,
            )
        self.tip = tip
        self.frame_id = self.model.getFrameId(tip)

    @cached_property
    def frame_names(self) -> list[str]:
        """Frames of the model other than ``universe``."""
        return [f.name for f in self.model.frames if f.name != "universe"]

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in the order of ``x``."""
        return list(self.model.names[1:])

    @property
    def p(self) -> int:
        """Number of joints."""
        return int(self.model.nq)

    def forward(self, x: Sequence[float] | FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tip position and its Jacobian ``∂p/∂x`` (3 × p), both in the arm's base frame."""
        jac = pin.computeFrameJacobian(self.model, self.data, np.asarray(x, dtype=float), self.frame_id, _LWA)
        # computeFrameJacobian has placed the frame too (data.oMf[frame_id])
        return self.data.oMf[self.frame_id].translation.copy(), jac[:3]

    def position(self, x: Sequence[float] | FloatArray) -> FloatArray:
        """Tip position in the arm's base frame."""
        x = np.asarray(x, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, x)
        return self.data.oMf[self.frame_id].translation.copy()

    def __repr__(self) -> str:
        return f"Arm({str(self.path)!r}, tip={self.tip!r}, p={self.p})"


def mount_transform(pose: FloatArray, offset: FloatArray, local: FloatArray) -> FloatArray:
    """World position of ``local`` (arm base frame) for a mount at planar ``pose``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    v = offset + local
    return np.array([pose[0] + c * v[0] - s * v[1], pose[1] + s * v[0] + c * v[1], v[2]])
