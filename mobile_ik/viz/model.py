"""What the drawing needs from a result: its models, its motion and the arm base's transform.

:class:`_Model` is the one place that reads the result's problem; the rest of the package
asks it for the platform, the arm, the target, trajectories and the arm base's transform.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ResultFileError
from ..kinematics import IntegrationError, simulate
from ..paths import PathResult
from ..results import Result

FloatArray = NDArray[np.float64]

#: rtol = atol of the integrations behind the drawing (pixels, not digits).
DRAW_TOLERANCE = 1e-9


class _Model:
    """The result's (or path result's) problem, as the drawing uses it.

    Args:
        result: the result or path result to draw.
        package_dirs: folders holding URDF packages (see :mod:`.meshes`).

    Raises:
        ResultFileError: not a result.
    """

    def __init__(self, result: Result | PathResult, package_dirs: Sequence[str | Path] = ()) -> None:
        if not isinstance(result, (Result, PathResult)):
            raise ResultFileError(f"expected a mobile_ik.Result or PathResult, got {type(result).__name__}")
        problem = result.problem
        self.source = result
        self.problem = problem
        self.platform: Any = problem.platform
        self.arm = problem.arm
        self.target = np.asarray(problem.target, dtype=float)
        #: the target's 4 × 4 pose of a pose task, None for a position task
        self.target_pose: FloatArray | None = None
        if problem.orientation is not None:
            self.target_pose = np.eye(4)
            self.target_pose[:3, :3] = problem.orientation
            self.target_pose[:3, 3] = self.target
        #: the obstacles on the floor (none: nothing of the floor is drawn)
        self.obstacles = tuple(problem.obstacles)
        self.horizon = float(problem.basis.horizon)
        self.s = int(problem.basis.size)  # z[:s] is λ, z[s:] is x
        self.package_dirs = tuple(Path(d) for d in package_dirs)
        self._manipulator = problem.manipulator
        self._data = self.arm.model.createData()  # this drawing's own (the Arm's is per thread)

    @property
    def result(self) -> Result:
        """The solve result drawn (a path result's scene has none)."""
        if not isinstance(self.source, Result):
            raise TypeError("a path result's scene has no single solve result")
        return self.source

    @property
    def path(self) -> PathResult:
        """The path result drawn."""
        if not isinstance(self.source, PathResult):
            raise TypeError("not a path result's scene")
        return self.source

    def motion(
        self, times: FloatArray, z: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(t, q(t), y(t))`` at the configuration ``z`` (default: the solution), by SciPy.

        Raises:
            ResultFileError: the controls cannot be integrated.
        """
        z = self.result.z if z is None else z
        try:
            return simulate(self.problem, z, times, tolerance=DRAW_TOLERANCE)
        except (IntegrationError, FloatingPointError) as exc:
            raise ResultFileError(f"cannot integrate the result's controls for drawing: {exc}") from None

    def base_transform(self, q: FloatArray) -> FloatArray:
        """4 × 4 world transform of the arm base at platform state ``q``."""
        return self._manipulator.base_transform(q)

    def mount_poses(self, qs: FloatArray) -> FloatArray:
        """The platform's planar mount pose ``(x, y, heading)`` at each state of ``qs`` (k × 3)."""
        return np.array([self.platform.mount_pose(q) for q in qs], dtype=float).reshape(-1, 3)

    @property
    def footprint(self) -> float:
        """The radius of the platform's footprint (:attr:`mobile_ik.Problem.footprint`), metres."""
        return float(self.problem.footprint)

    def ground_path(self, qs: FloatArray) -> FloatArray:
        """The platform's mount pose on the ground (just above it, so that the grid does not hide it)."""
        poses = self.mount_poses(qs)
        return np.column_stack([poses[:, 0], poses[:, 1], np.full(len(poses), 0.005)])

    def tip_placement(self, x: FloatArray) -> FloatArray:
        """4 × 4 placement of the tip frame in the arm's base frame at joint positions ``x``."""
        rotation, position = self.arm.placement(x)
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = rotation, position
        return out

    def joint_placements(self, x: FloatArray) -> list[FloatArray]:
        """4 × 4 placement of every joint (0 is the base) in the arm's base frame at joint positions ``x``."""
        import pinocchio as pin

        model, data = self.arm.model, self._data
        pin.forwardKinematics(model, data, self.arm.configuration(x))
        return [data.oMi[j].homogeneous.copy() for j in range(model.njoints)]
