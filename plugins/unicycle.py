"""Unicycle: ``q = (x, y, θ)``, controls ``(v, ω)``."""

from __future__ import annotations

import sympy as sp

from mobile_ik.platforms import Platform, register_platform


@register_platform("unicycle")
class Unicycle(Platform):
    """Differential-drive / unicycle platform: ``ẋ = v cos θ``, ``ẏ = v sin θ``, ``θ̇ = ω``."""

    state = ("x", "y", "theta")
    controls = ("v", "omega")

    def fields(self, q, p):  # type: ignore[no-untyped-def]
        theta = q[2]
        return [[sp.cos(theta), 0], [sp.sin(theta), 0], [0, 1]]

    def pose(self, q, p):  # type: ignore[no-untyped-def]
        return q[0], q[1], q[2]
