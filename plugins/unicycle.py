"""Unicycle: ``q = (x, y, θ)``, controls ``(v, ω)``."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mobile_ik.platforms import Platform, register_platform
from mobile_ik.visuals import VisualPart, planar_transform, rotation_x


@register_platform("unicycle")
class Unicycle(Platform):
    """Differential-drive / unicycle platform: ``ẋ = v cos θ``, ``ẏ = v sin θ``, ``θ̇ = ω``.

    Rate limits ``max_speed`` (``|v|``, m/s) and ``max_turn_rate`` (``|ω|``, rad/s); as a
    differential drive with ``wheel_radius`` r and ``track`` b (metres, both or neither), the
    wheel commands ``left``, ``right`` = ``(v ∓ ω b/2) / r`` in rad/s.
    """

    state = ("x", "y", "theta")
    controls = ("v", "omega")
    rate_limits = {"max_speed": ("controls", "v"), "max_turn_rate": ("controls", "omega")}
    wheel_keys = ("wheel_radius", "track")

    def fields(self, q, p):  # type: ignore[no-untyped-def]
        import sympy as sp  # only when the kernel is (re)generated, not at start-up

        theta = q[2]
        return [[sp.cos(theta), 0], [sp.sin(theta), 0], [0, 1]]

    def pose(self, q, p):  # type: ignore[no-untyped-def]
        return q[0], q[1], q[2]

    def wheels(self, q: NDArray[np.float64], u: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """The differential drive's wheel speeds, rad/s: ``(v ∓ ω track/2) / wheel_radius``."""
        if not self.drive:
            return {}
        radius, half = self.drive["wheel_radius"], self.drive["track"] / 2.0
        v, omega = u[:, 0], u[:, 1]
        return {"left": (v - omega * half) / radius, "right": (v + omega * half) / radius}

    # -- drawing (mobile_ik.visuals protocol) ---------------------------------------------
    def visual_parts(self) -> list[VisualPart]:
        """A body (a box, longer along the heading) above its single wheel."""
        return [
            VisualPart("body", "box", (0.6, 0.3, 0.12), (0.3, 0.65, 0.45, 1.0)),
            VisualPart("wheel", "cylinder", (0.2, 0.08), (0.15, 0.15, 0.15, 1.0)),
        ]

    def visual_poses(self, q: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """World poses at ``q = (x, y, θ)``: the wheel's contact point is at (x, y)."""
        frame = planar_transform(float(q[0]), float(q[1]), float(q[2]))
        body = frame.copy()
        body[:3, 3] += frame[:3, :3] @ np.array([0.0, 0.0, 0.46])
        wheel = frame.copy()
        wheel[:3, 3] += frame[:3, :3] @ np.array([0.0, 0.0, 0.2])
        return {"body": body, "wheel": wheel @ rotation_x(math.pi / 2)}
