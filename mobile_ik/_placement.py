"""The tool's placement at the integrated state, compiled (docs/design.md §4.1): the planar
placement, the tool and ``[C S, D]`` at ``q(T)`` in one call, and many tools at once."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from ._calls import call_mount


@numba.njit(cache=True, error_model="numpy")
def place(pose, pose_jacobian, offset, rotation, local, jac, R, y, C, D):  # type: ignore[no-untyped-def]
    """The tool on a platform turned by ``pose = (px, py, θ)`` (``MobileManipulator.tool_frame``).

    With ``Rz = Rz(θ)`` and ``r = Rz (offset + local)``: ``R = Rz rotation``, ``y = r + (px, py, 0)``,
    ``C = [[1, 0, −r_y], [0, 1, r_x], 0, 0, 0, [0, 0, 1]] · pose_jacobian`` (6 × n) and ``D`` the
    arm's 6 × p Jacobian ``jac`` with both of its blocks turned by ``Rz``; all written into
    the given arrays.
    """
    c, s = math.cos(pose[2]), math.sin(pose[2])
    v0, v1, v2 = offset[0] + local[0], offset[1] + local[1], offset[2] + local[2]
    r0, r1 = c * v0 - s * v1, s * v0 + c * v1
    y[0], y[1], y[2] = r0 + pose[0], r1 + pose[1], v2
    for j in range(3):
        R[0, j] = c * rotation[0, j] - s * rotation[1, j]
        R[1, j] = s * rotation[0, j] + c * rotation[1, j]
        R[2, j] = rotation[2, j]
    for k in range(pose_jacobian.shape[1]):
        C[0, k] = pose_jacobian[0, k] - r1 * pose_jacobian[2, k]
        C[1, k] = pose_jacobian[1, k] + r0 * pose_jacobian[2, k]
        C[2, k] = 0.0
        C[3, k] = 0.0
        C[4, k] = 0.0
        C[5, k] = pose_jacobian[2, k]
    for k in range(jac.shape[1]):
        for b in (0, 3):
            D[b, k] = c * jac[b, k] - s * jac[b + 1, k]
            D[b + 1, k] = s * jac[b, k] + c * jac[b + 1, k]
            D[b + 2, k] = jac[b + 2, k]


# -- the tool at q(T) and the Jacobian ---------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def finish(mount, state, platform_prm, offset, rotation, local, jac, n, s, out):  # type: ignore[no-untyped-def]
    """The rest of an evaluation of ``K`` and ``J`` after :func:`integrate_tracked` (docs/design.md §4.1).

    At the integrated ``state = (q(T), vec S(T))`` (n states, s coefficients): the platform's
    compiled ``mount`` (address, :data:`MOUNT_SIGNATURE`) gives the mount pose and its Jacobian,
    :func:`place` the tool's ``R``, ``y``, ``C`` (6 × n) and ``D`` (6 × p), and ``J`` gets
    ``[C S, D]`` in as many rows as ``out`` has room for (3: the position; 6: the full motion;
    0: none).  All written into ``out``, one array, row by row: ``(R, y, C, D, J)``
    (:func:`parts` cuts it).

    It is a call of its own, not fused with the integration (docs/design.md §4.1).
    """
    p = jac.shape[1]
    at_D = 12 + 6 * n
    at_J = at_D + 6 * p
    rows = (out.size - at_J) // (s + p) if s + p else 0
    R, y = out[:9].reshape((3, 3)), out[9:12]
    C, D = out[12:at_D].reshape((6, n)), out[at_D:at_J].reshape((6, p))
    J = out[at_J : at_J + rows * (s + p)].reshape((rows, s + p))
    frame = np.empty(3 + 3 * n)
    call_mount(mount, state, platform_prm, frame)
    place(frame[:3], frame[3:].reshape((3, n)), offset, rotation, local, jac, R, y, C, D)
    for i in range(rows):
        for c in range(s):
            total = 0.0
            for k in range(n):
                total += C[i, k] * state[n + k * s + c]
            J[i, c] = total
        for k in range(p):
            J[i, s + k] = D[i, k]


def room(n: int, s: int, p: int, rows: int) -> int:
    """The length of :func:`finish`'s ``out`` for n states, s coefficients, p joints and ``rows``
    rows of ``J``."""
    return 12 + 6 * (n + p) + rows * (s + p)


def parts(out: Any, n: int, s: int, p: int, rows: int) -> tuple[Any, Any, Any, Any, Any]:
    """:func:`finish`'s ``out`` (n states, s coefficients, p joints, J of ``rows`` rows) cut into
    views: ``R`` (3 × 3), ``y`` (3,), the first ``rows`` rows of ``C`` and ``D``, and ``J``."""
    at_D = 12 + 6 * n
    at_J = at_D + 6 * p
    return (
        out[:9].reshape(3, 3),
        out[9:12],
        out[12 : 12 + rows * n].reshape(rows, n),
        out[at_D : at_D + rows * p].reshape(rows, p),
        out[at_J:].reshape(rows, s + p),
    )


@numba.njit(cache=True, error_model="numpy")
def finish_many(mount, states, platform_prm, offset, rotations, locals_, R, y):  # type: ignore[no-untyped-def]
    """:func:`finish` without Jacobians once per row: the tool's orientation ``R[k]`` and
    position ``y[k]`` at the platform state ``states[k]`` (its first n entries) and the arm's
    placement ``rotations[k]``, ``locals_[k]`` in the mount axes; all written into ``R``, ``y``."""
    n = states.shape[1]
    frame = np.empty(3 + 3 * n)
    C = np.empty((6, n))
    none = np.empty((6, 0))
    for k in range(states.shape[0]):
        call_mount(mount, states[k], platform_prm, frame)
        pose, pose_jacobian = frame[:3], frame[3:].reshape((3, n))
        place(pose, pose_jacobian, offset, rotations[k], locals_[k], none, R[k], y[k], C, none)
