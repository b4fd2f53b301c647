"""The penalty integral of obstacles and state bounds, integrated with the platform
(docs/design.md §1.11): the packed right-hand side and the penalty's rates."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from ._calls import _call_mount_within

#: The head of a penalised right-hand side (:func:`penalised`): the platform's right-hand side and
#: mount pose (addresses), the states n, the obstacles, the bounds, the platform's parameters.
_HEAD = 6


def penalised(rhs: int, mount: int, platform_prm: Any, shapes: Any, bounds: Any, n: int) -> Any:
    """The right-hand side of ``(q, vec S, ξ, ∂ξ/∂λ)`` for :func:`integrate_tracked`: one float64
    array (numba types an array argument in a fraction of a microsecond, a tuple in 13 µs),
    ``(rhs, mount, n, k, b, len(prm), prm, shapes (k × 6), bounds (b × 3), scratch (3 + 4n))``,
    the addresses exact as floats (below 2⁵³).  Each integration needs a copy of its own (the
    scratch space)."""
    head = [
        float(rhs),
        float(mount),
        float(n),
        float(len(shapes)),
        float(len(bounds)),
        float(len(platform_prm)),
    ]
    parts = [head, platform_prm, np.ravel(shapes), np.ravel(bounds), np.zeros(3 + 4 * n)]
    return np.ascontiguousarray(np.concatenate([np.asarray(part, dtype=float) for part in parts]))


@numba.njit(cache=True, error_model="numpy")
def _penalty(packed, y, dy):  # type: ignore[no-untyped-def]
    """The rates of the penalty integral and its sensitivity (docs/design.md §1.11), after the
    platform's right-hand side has written ``(q̇, vec Ṡ)``: with the state
    ``y = (q, vec S, ξ, ∂ξ/∂λ)``,

        ξ̇ = Σ_k max(0, ρ_k − d_k(p))² + Σ_b (excess of q_b beyond its bound)²,
        (∂ξ/∂λ)˙ = ∇_q ξ̇ · S,

    with ``p = (x, y)`` of the mount pose (the compiled ``mount``, its Jacobian for ``∂p/∂q``),
    ``d_k`` the signed distance to shape k (rows ``(kind, a, b, c, d, ρ)`` of
    :func:`mobile_ik.obstacles.packed`) and bounds rows ``(state index, lower, upper)``, all read
    from ``packed`` (:func:`penalised`).
    """
    n, shapes, bounds, parameters = int(packed[2]), int(packed[3]), int(packed[4]), int(packed[5])
    at_shapes = _HEAD + parameters
    at_bounds = at_shapes + 6 * shapes
    frame = at_bounds + 3 * bounds
    grad = frame + 3 + 3 * n
    s = (y.size - n - 1) // (n + 1)
    base = n + n * s
    rate = 0.0
    gx = 0.0
    gy = 0.0
    px = py = 0.0
    if shapes:  # the mount pose only where there are obstacles (bounds read q itself)
        _call_mount_within(np.int64(packed[1]), y, packed, _HEAD, frame)
        px, py = packed[frame], packed[frame + 1]
    for k in range(shapes):
        row = at_shapes + 6 * k
        reach = packed[row + 5]
        if packed[row] == 0.0:  # a disc: centre (a, b), radius c
            dx, dy_ = px - packed[row + 1], py - packed[row + 2]
            norm = math.sqrt(dx * dx + dy_ * dy_)
            depth = reach - (norm - packed[row + 3])
            if depth > 0.0:
                rate += depth * depth
                if norm > 0.0:
                    gx -= 2.0 * depth * dx / norm
                    gy -= 2.0 * depth * dy_ / norm
        else:  # a box [a, c] × [b, d]
            cx, cy = 0.5 * (packed[row + 1] + packed[row + 3]), 0.5 * (packed[row + 2] + packed[row + 4])
            sx = 1.0 if px >= cx else -1.0
            sy = 1.0 if py >= cy else -1.0
            qx = abs(px - cx) - 0.5 * (packed[row + 3] - packed[row + 1])
            qy = abs(py - cy) - 0.5 * (packed[row + 4] - packed[row + 2])
            if qx > 0.0 or qy > 0.0:  # outside: the distance to the nearest point of the box
                ox, oy = max(qx, 0.0), max(qy, 0.0)
                distance = math.sqrt(ox * ox + oy * oy)
                ddx, ddy = sx * ox / distance, sy * oy / distance
            elif qx > qy:  # inside, nearest to a side of constant x
                distance, ddx, ddy = qx, sx, 0.0
            else:
                distance, ddx, ddy = qy, 0.0, sy
            depth = reach - distance
            if depth > 0.0:
                rate += depth * depth
                gx -= 2.0 * depth * ddx
                gy -= 2.0 * depth * ddy
    for i in range(n):
        packed[grad + i] = gx * packed[frame + 3 + i] + gy * packed[frame + 3 + n + i] if shapes else 0.0
    for b in range(bounds):
        row = at_bounds + 3 * b
        i = int(packed[row])
        if y[i] > packed[row + 2]:
            excess = y[i] - packed[row + 2]
            rate += excess * excess
            packed[grad + i] += 2.0 * excess
        elif y[i] < packed[row + 1]:
            excess = packed[row + 1] - y[i]
            rate += excess * excess
            packed[grad + i] -= 2.0 * excess
    dy[base] = rate
    if rate == 0.0:
        for c in range(s):
            dy[base + 1 + c] = 0.0
        return
    for c in range(s):
        total = 0.0
        for i in range(n):
            total += packed[grad + i] * y[n + i * s + c]
        dy[base + 1 + c] = total
