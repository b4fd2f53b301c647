"""Kinematic car (eq. 18): ``q = (x, y, θ, φ)``, controls ``(v, φ̇)``."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mobile_ik.errors import ProblemError
from mobile_ik.platforms import Platform, register_platform
from mobile_ik.visuals import VisualPart, planar_transform, rotation_x, rotation_z

_WHEELS = ("wheel_rear_left", "wheel_rear_right", "wheel_front_left", "wheel_front_right")


@register_platform("car")
class Car(Platform):
    """Car-like platform with steered front wheels, no lateral slip (eq. 18).

    ``ẋ = v cos θ cos φ``, ``ẏ = v sin θ cos φ``, ``θ̇ = v sin φ / length``, ``φ̇ = u₂``.
    The arm is mounted at ``(x, y)`` with heading ``θ``.

    Rate limits ``max_speed`` (``|v|``, the front wheels' speed, m/s), ``max_turn_rate``
    (``|θ̇|``, rad/s) and ``max_steering_rate`` (``|φ̇|``, rad/s).  Wheel commands: the rear
    axle's speed ``rear_speed = v cos φ`` (m/s), the steering angle ``steering = φ`` (rad) and
    its rate ``steering_rate`` (rad/s); with ``wheel_radius`` (m), the rear wheels' rotation
    ``rear = v cos φ / wheel_radius`` (rad/s).
    """

    state = ("x", "y", "theta", "phi")
    controls = ("v", "steering_rate")
    rate_limits = {
        "max_speed": ("controls", "v"),
        "max_turn_rate": ("state_rates", "theta"),
        "max_steering_rate": ("controls", "steering_rate"),
    }
    wheel_keys = ("wheel_radius",)
    #: ``max_steering``: the bound on ``|φ|`` along the trajectory (radians; at ±π/2 the
    #: front wheels would stand across the car)
    parameters = {"length": 1.0, "max_steering": math.pi / 2}

    def check(self) -> None:
        if not self.values["length"] > 0:
            raise ProblemError("the car's length must be > 0", key="length", value=self.values["length"])
        steering = self.values["max_steering"]
        if not 0 < steering <= math.pi / 2:
            raise ProblemError(
                "the car's max_steering must be in (0, π/2]", key="max_steering", value=steering
            )

    def state_bounds(self) -> dict[str, tuple[float, float]]:
        """``|φ| ≤ max_steering``."""
        steering = self.values["max_steering"]
        return {"phi": (-steering, steering)}

    def fields(self, q, p):  # type: ignore[no-untyped-def]
        import sympy as sp  # only when the kernel is (re)generated, not at start-up

        _, _, theta, phi = q
        return [
            [sp.cos(theta) * sp.cos(phi), 0],
            [sp.sin(theta) * sp.cos(phi), 0],
            [sp.sin(phi) / p.length, 0],
            [0, 1],
        ]

    def pose(self, q, p):  # type: ignore[no-untyped-def]
        return q[0], q[1], q[2]

    def wheels(self, q: NDArray[np.float64], u: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """The rear axle's speed (m/s), the steering angle (rad) and rate (rad/s); with
        ``wheel_radius``, the rear wheels' rotation (rad/s)."""
        rear = u[:, 0] * np.cos(q[:, 3])
        out = {"rear_speed": rear, "steering": q[:, 3].copy(), "steering_rate": u[:, 1].copy()}
        if "wheel_radius" in self.drive:
            out["rear"] = rear / self.drive["wheel_radius"]
        return out

    # -- drawing (mobile_ik.visuals protocol) ---------------------------------------------
    def visual_parts(self) -> list[VisualPart]:
        """Body and four wheels, scaled by ``length`` (the wheelbase)."""
        size = self.values["length"]
        radius, width = 0.18 * size, 0.08 * size
        parts = [VisualPart("body", "box", (1.4 * size, 0.6 * size, 0.18 * size), (0.25, 0.45, 0.8, 1.0))]
        parts += [VisualPart(name, "cylinder", (radius, width), (0.15, 0.15, 0.15, 1.0)) for name in _WHEELS]
        return parts

    def visual_poses(self, q: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """World poses at ``q = (x, y, θ, φ)``: (x, y) is the rear axle's midpoint, the front
        wheels (one wheelbase ahead) are steered by φ."""
        size = self.values["length"]
        radius, track = 0.18 * size, 0.35 * size
        car = planar_transform(float(q[0]), float(q[1]), float(q[2]))
        axle = rotation_x(math.pi / 2)  # a wheel's axis (local z of the cylinder) along the car's y
        poses = {"body": car @ _translation(0.5 * size, 0.0, 0.21 * size)}
        for name, (ahead, side) in zip(_WHEELS, [(0.0, track), (0.0, -track), (size, track), (size, -track)]):
            steer = rotation_z(float(q[3])) if ahead else np.eye(4)
            poses[name] = car @ _translation(ahead, side, radius) @ steer @ axle
        return poses


def _translation(x: float, y: float, z: float) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out
