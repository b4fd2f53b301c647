"""Kinematic car (eq. 18): ``q = (x, y, θ, φ)``, controls ``(v, φ̇)``."""

from __future__ import annotations

import sympy as sp

from mobile_ik.platforms import Platform, register_platform


@register_platform("car")
class Car(Platform):
    """Car-like platform with steered front wheels, no lateral slip (eq. 18).

    ``ẋ = v cos θ cos φ``, ``ẏ = v sin θ cos φ``, ``θ̇ = v sin φ / length``, ``φ̇ = u₂``.
    The arm is mounted at ``(x, y)`` with heading ``θ``.
    """

    state = ("x", "y", "theta", "phi")
    controls = ("v", "steering_rate")
    parameters = {"length": 1.0}

    def fields(self, q, p):  # type: ignore[no-untyped-def]
        _, _, theta, phi = q
        return [
            [sp.cos(theta) * sp.cos(phi), 0],
            [sp.sin(theta) * sp.cos(phi), 0],
            [sp.sin(phi) / p.length, 0],
            [0, 1],
        ]

    def pose(self, q, p):  # type: ignore[no-untyped-def]
        return q[0], q[1], q[2]
