"""The hyperbolic augmenting map of the paper (eq. 7, §3) and its ε-regularised variant.

Control i is coupled to joint ``j_i``: ``H(λ, x) = (w(x_{j_1}) λ^1, …, w(x_{j_m}) λ^m)``
with ``w(x) = x`` (hyperbolic) or ``w(x) = x² + ε`` (the paper's fix for ``x = 0``).
On a level set ``λ^i = c_i / w(x_{j_i})``: for ``w(x) = x`` the invariant manifolds
``x_i λ^i = c_i`` are hyperbolas.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mobile_ik.maps import CouplingMap, Layout, register_map
from mobile_ik.validate import number

FloatArray = NDArray[np.float64]


@register_map("hyperbolic")
class HyperbolicMap(CouplingMap):
    """The paper's map, ``w(x) = x`` (eq. 7); undefined where a coupled joint is 0."""

    def weight(self, x: FloatArray) -> FloatArray:
        return x[self._joints]

    def weights(self, xs: FloatArray) -> FloatArray:
        return xs[:, self._joints]

    def weight_derivative(self, x: FloatArray) -> FloatArray:
        return self._unit_slopes

    def weight_polynomial(self) -> tuple[float, float, float]:
        return 0.0, 1.0, 0.0

    @functools.cached_property
    def _unit_slopes(self) -> FloatArray:
        """``w' = 1`` per coupled joint, read-only (made once: it is the same at every ``x``)."""
        slopes = np.ones(len(self.joints))
        slopes.setflags(write=False)
        return slopes

    def invariant_terms(self) -> list[tuple[int, int, int]]:
        """``(i, k, j)`` for each product ``x_j λ^i_k``, a component of ``H`` (``w(x) = x``;
        :class:`~mobile_ik.maps.ProductInvariants`)."""
        blocks = self.layout.basis.blocks()
        return [
            (i, k, self.joints[i]) for i, block in enumerate(blocks) for k in range(block.stop - block.start)
        ]

    def project(self, z: FloatArray, level: FloatArray, branch: FloatArray) -> FloatArray:
        """The Euclidean nearest point of ``{x_{j_i} λ^i = c_i}`` to ``z``, per coupled control.

        For control i with point ``(b, a) = (λ^i, x_{j_i})`` and level ``c = c_i``, the point
        ``(c / x, x)`` nearest to ``(b, a)`` solves ``x⁴ − a x³ + (c·b) x − |c|² = 0``
        (docs/design.md §1.5); the real root with the sign of ``x_{j_i}`` in ``branch``
        (the current iterate) and the least distance is taken.  A control with ``c = 0``
        projects to ``(0, a)``.
        """
        s = self._s
        out = z.copy()
        out[s + self._held] = level[s:]  # a held joint's nearest point: its held value
        for i, block in enumerate(self.layout.basis.blocks()):
            j = s + self.joints[i]
            b, a, c = z[block], z[j], level[block]
            cc = float(c @ c)
            if cc == 0.0:
                out[block] = 0.0
                continue
            quartic = np.array([1.0, -a, 0.0, float(c @ b), -cc])
            candidates = np.roots(quartic).real  # a double root may come out slightly complex
            candidates = candidates[np.sign(candidates) == np.sign(branch[j])]
            if candidates.size == 0:  # a stationary point always exists on each branch; never here
                candidates = np.array([a if np.sign(a) == np.sign(branch[j]) else branch[j]])
            distance = [float(np.sum((c / x - b) ** 2) + (x - a) ** 2) for x in candidates]
            x = float(candidates[int(np.argmin(distance))])
            derivative = np.polyder(quartic)
            for _ in range(3):  # polish the root (Newton on the quartic)
                slope = np.polyval(derivative, x)
                if slope != 0.0:
                    x -= np.polyval(quartic, x) / slope
            out[j] = x
            out[block] = c / x
        return out


@register_map("hyperbolic-eps")
class HyperbolicEpsMap(CouplingMap):
    """``w(x) = x² + ε`` (the paper's §5): defined everywhere, no longer hyperbolic.

    Args:
        layout: shape of ``z``.
        joints: the joint coupled to each control; default the first m.
        hold: the ``p − r`` joints held at their initial values (see :class:`CouplingMap`).
        eps: ε > 0.
    """

    def __init__(
        self,
        layout: Layout,
        joints: Sequence[int | str] | None = None,
        hold: Sequence[int | str] | None = None,
        eps: float = 0.1,
    ) -> None:
        super().__init__(layout, joints, hold)
        self.eps = number(eps, "eps", positive=True)

    @property
    def spec(self) -> dict[str, object]:
        """The ``[map]`` table that rebuilds this map, ``eps`` included."""
        return {**super().spec, "eps": self.eps}

    def weight(self, x: FloatArray) -> FloatArray:
        xj = x[self._joints]
        return xj * xj + self.eps

    def weights(self, xs: FloatArray) -> FloatArray:
        xj = xs[:, self._joints]
        return xj * xj + self.eps

    def weight_derivative(self, x: FloatArray) -> FloatArray:
        return 2.0 * x[self._joints]

    def weight_polynomial(self) -> tuple[float, float, float]:
        return 1.0, 0.0, self.eps
