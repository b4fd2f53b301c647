"""The whole-body penalty's contact work compiled (docs/design.md §1.11, "Compiled contacts"):
the arm's joints placed along the motion, the distances of convex primitives by GJK, and the
penalty's value and gradient, in one compiled call per evaluation.

Shapes are rows ``(kind, a, b, c)`` in their own frame: :data:`SPHERE` ``(r, 0, 0)``,
:data:`CAPSULE` ``(r, half length along z, 0)``, :data:`BOX` ``(half sides x, y, z)``,
:data:`CYLINDER` ``(r, half height along z, 0)``.  A sphere and a capsule are a point and a
segment (their *core*) swept by their radius, so their signed distance is the cores' less the
radii, exact however deep they overlap while the cores are apart.  GJK (Gilbert, Johnson and
Keerthi 1988; the sub-simplex step is Ericson's closest point of a triangle and a tetrahedron,
*Real-Time Collision Detection*, 2005, §5.1.5-6) finds the cores' distance and witness points:
exact for two polytopes (finitely many steps), converged to a relative 1e-14 for the curved ones
(against coal on 20,000 random pairs: within 4e-15 m).  Where the cores overlap (a penetration
depth, which coal's EPA gives) the separating axes give it (:func:`_axes`); where GJK stops
without converging (a step that gains nothing in floating point while the gap still allows an
error over :data:`SETTLED`), the pair and sample are handed back to coal
(:mod:`mobile_ik.collision_penalty`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._calls import call_mount
from ._joints import REVOLUTE, turn

__all__ = ["BOX", "CAPSULE", "CYLINDER", "SPHERE", "distance", "gjk", "least", "penalty", "place"]

#: The primitive kinds of a shape row.
SPHERE, CAPSULE, BOX, CYLINDER = 0, 1, 2, 3
#: GJK's iterations and its stop: ``|v|² − v·w ≤ TOLERANCE |v|²`` (``v`` the nearest point of
#: the simplex, ``w`` the support point towards it).
ITERATIONS = 128
TOLERANCE = 1e-14
#: Where a step gains nothing in floating point, the distance is taken when the gap bounds its
#: error (``|v| − d ≤ gap / |v|``) by this (metres); else coal's.
SETTLED = 1e-10
#: What :func:`distance` returns: converged; not converged (for coal); the cores overlap and the
#: depth is the separating axes' (:func:`_axes`).
APART, UNCONVERGED, AXES = 0, 2, 3


@numba.njit(cache=True, error_model="numpy")
def _support(shape, R, t, dx, dy, dz, out):  # type: ignore[no-untyped-def]
    """The core's point farthest along the world direction ``d``, world frame, into ``out``."""
    lx = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
    ly = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
    lz = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
    kind = shape[0]
    px = py = pz = 0.0
    if kind == CAPSULE:
        pz = shape[2] if lz >= 0.0 else -shape[2]
    elif kind == BOX:
        px = shape[1] if lx >= 0.0 else -shape[1]
        py = shape[2] if ly >= 0.0 else -shape[2]
        pz = shape[3] if lz >= 0.0 else -shape[3]
    elif kind == CYLINDER:
        rho = math.sqrt(lx * lx + ly * ly)
        if rho > 0.0:
            px, py = shape[1] * lx / rho, shape[1] * ly / rho
        pz = shape[2] if lz >= 0.0 else -shape[2]
    for i in range(3):
        out[i] = R[i, 0] * px + R[i, 1] * py + R[i, 2] * pz + t[i]


@numba.njit(cache=True, error_model="numpy")
def _swept(shape):  # type: ignore[no-untyped-def]
    """The radius a shape's core is swept by (a sphere's, a capsule's; 0 for the others)."""
    return shape[1] if shape[0] == SPHERE or shape[0] == CAPSULE else 0.0


@numba.njit(cache=True, error_model="numpy")
def _dot(a, b):  # type: ignore[no-untyped-def]
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(cache=True, error_model="numpy")
def _triangle(W, i, j, k, weights):  # type: ignore[no-untyped-def]
    """The point of triangle ``W[i] W[j] W[k]`` nearest the origin (Ericson §5.1.5): its weights
    over the three (``weights``, −1 for a vertex it does not need); returns its |·|²."""
    a, b, c = W[i], W[j], W[k]
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ac0, ac1, ac2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    d1 = -(ab0 * a[0] + ab1 * a[1] + ab2 * a[2])
    d2 = -(ac0 * a[0] + ac1 * a[1] + ac2 * a[2])
    u = v = 0.0
    region = 0
    if d1 <= 0.0 and d2 <= 0.0:
        region = 1  # vertex a
    else:
        d3 = -(ab0 * b[0] + ab1 * b[1] + ab2 * b[2])
        d4 = -(ac0 * b[0] + ac1 * b[1] + ac2 * b[2])
        d5 = -(ab0 * c[0] + ab1 * c[1] + ab2 * c[2])
        d6 = -(ac0 * c[0] + ac1 * c[1] + ac2 * c[2])
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            region = 2  # vertex b
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            region, u = 4, d1 / (d1 - d3)  # edge ab
        elif d6 >= 0.0 and d5 <= d6:
            region = 3  # vertex c
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            region, v = 5, d2 / (d2 - d6)  # edge ac
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            region, v = 6, (d4 - d3) / ((d4 - d3) + (d5 - d6))  # edge bc
        else:
            total = va + vb + vc
            region, u, v = 7, vb / total, vc / total  # the face
    weights[0] = weights[1] = weights[2] = -1.0
    if region == 1:
        weights[0] = 1.0
    elif region == 2:
        weights[1] = 1.0
    elif region == 3:
        weights[2] = 1.0
    elif region == 4:
        weights[0], weights[1] = 1.0 - u, u
    elif region == 5:
        weights[0], weights[2] = 1.0 - v, v
    elif region == 6:
        weights[1], weights[2] = 1.0 - v, v
    else:
        weights[0], weights[1], weights[2] = 1.0 - u - v, u, v
    total = 0.0
    for r in range(3):
        x = max(weights[0], 0.0) * a[r] + max(weights[1], 0.0) * b[r] + max(weights[2], 0.0) * c[r]
        total += x * x
    return total


@numba.njit(cache=True, error_model="numpy")
def _outside(W, i, j, k, opposite):  # type: ignore[no-untyped-def]
    """Whether the origin lies on the other side of the plane of ``W[i] W[j] W[k]`` from
    ``W[opposite]`` (or the tetrahedron is flat there)."""
    a, b, c, d = W[i], W[j], W[k], W[opposite]
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ac0, ac1, ac2 = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    n0, n1, n2 = ab1 * ac2 - ab2 * ac1, ab2 * ac0 - ab0 * ac2, ab0 * ac1 - ab1 * ac0
    side_origin = -(n0 * a[0] + n1 * a[1] + n2 * a[2])
    side_d = n0 * (d[0] - a[0]) + n1 * (d[1] - a[1]) + n2 * (d[2] - a[2])
    return side_origin * side_d <= 0.0 or abs(side_d) <= 1e-30


@numba.njit(cache=True, error_model="numpy")
def _reduce(W, A, B, count, lam, scratch):  # type: ignore[no-untyped-def]
    """Reduce the simplex ``W`` (supports ``A − B``) to the vertices its point nearest the
    origin needs, their weights in ``lam``; returns the new count (0: the origin is inside).
    ``scratch``: 7 floats of working space."""
    weights, use = scratch[0:3], scratch[3:7]
    if count == 1:
        lam[0] = 1.0
        return 1
    if count == 2:
        a, b = W[0], W[1]
        e0, e1, e2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        length = e0 * e0 + e1 * e1 + e2 * e2
        u = -(e0 * a[0] + e1 * a[1] + e2 * a[2]) / length if length > 0.0 else 0.0
        if u <= 0.0:
            lam[0] = 1.0
            return 1
        if u >= 1.0:
            W[0], A[0], B[0] = W[1], A[1], B[1]
            lam[0] = 1.0
            return 1
        lam[0], lam[1] = 1.0 - u, u
        return 2
    if count == 3:
        _triangle(W, 0, 1, 2, weights)
        for r in range(3):
            use[r] = weights[r]
    else:
        best = math.inf
        faces = ((0, 1, 2, 3), (0, 2, 3, 1), (0, 3, 1, 2), (1, 3, 2, 0))
        inside = True
        for f in range(4):
            i, j, k, opposite = faces[f]
            if not _outside(W, i, j, k, opposite):
                continue
            inside = False
            found = _triangle(W, i, j, k, weights)
            if found < best:
                best = found
                use[opposite] = -1.0
                use[i], use[j], use[k] = weights[0], weights[1], weights[2]
        if inside:
            return 0
    n = 0
    for r in range(count):
        if use[r] >= 0.0:
            lam[n] = use[r]
            for c in range(3):
                W[n, c], A[n, c], B[n, c] = W[r, c], A[r, c], B[r, c]
            n += 1
    return n


@numba.njit(cache=True, error_model="numpy")
def distance(shape1, R1, t1, shape2, R2, t2, out):  # type: ignore[no-untyped-def]
    """:func:`gjk` with its own working space."""
    return gjk(shape1, R1, t1, shape2, R2, t2, out, np.empty((27, 3)), np.empty(15))


@numba.njit(cache=True, error_model="numpy")
def gjk(shape1, R1, t1, shape2, R2, t2, out, work, scalars):  # type: ignore[no-untyped-def]
    """The signed distance of two primitives at world placements (rotation, translation) into
    ``out = (d, p1 (3), p2 (3), n (3))``: ``p1``, ``p2`` the witness points on each, ``n`` the
    unit normal from the first to the second (see the module);
    returns :data:`APART`, :data:`AXES` (the cores overlap: the separating axes' depth,
    :func:`_axes`) or :data:`UNCONVERGED` (nothing written).  ``work`` (27 × 3) and ``scalars``
    (15) are its working space (allocated once by the caller of many)."""
    W, A, B = work[0:4], work[4:8], work[8:12]
    kept, kept_A, kept_B = work[12:16], work[16:20], work[20:24]
    a, b, v = work[24], work[25], work[26]
    lam, kept_lam, scratch = scalars[0:4], scalars[4:8], scalars[8:15]
    dx, dy, dz = t2[0] - t1[0], t2[1] - t1[1], t2[2] - t1[2]
    if dx == 0.0 and dy == 0.0 and dz == 0.0:
        dx = 1.0
    _support(shape1, R1, t1, dx, dy, dz, a)
    _support(shape2, R2, t2, -dx, -dy, -dz, b)
    for r in range(3):
        A[0, r], B[0, r], W[0, r] = a[r], b[r], a[r] - b[r]
        v[r] = W[0, r]
    count, lam[0] = 1, 1.0
    status = UNCONVERGED
    for _ in range(ITERATIONS):
        vv = _dot(v, v)
        _support(shape1, R1, t1, -v[0], -v[1], -v[2], a)
        _support(shape2, R2, t2, v[0], v[1], v[2], b)
        w0, w1, w2 = a[0] - b[0], a[1] - b[1], a[2] - b[2]
        gap = vv - (v[0] * w0 + v[1] * w1 + v[2] * w2)  # |v| − d ≤ gap / |v|
        if gap <= TOLERANCE * vv:
            status = APART
            break
        repeated = False
        for r in range(count):
            if W[r, 0] == w0 and W[r, 1] == w1 and W[r, 2] == w2:
                repeated = True
        if repeated:  # no new support point: converged if the gap says so
            if not gap <= SETTLED * math.sqrt(vv):
                return UNCONVERGED
            status = APART
            break
        last = count  # the simplex the gap was taken of, kept
        for i in range(count):
            kept_lam[i] = lam[i]
            for r in range(3):
                kept[i, r], kept_A[i, r], kept_B[i, r] = W[i, r], A[i, r], B[i, r]
        for r in range(3):
            A[count, r], B[count, r] = a[r], b[r]
        W[count, 0], W[count, 1], W[count, 2] = w0, w1, w2
        count = _reduce(W, A, B, count + 1, lam, scratch)
        if count == 0:
            return _axes(shape1, R1, t1, shape2, R2, t2, out)
        for r in range(3):
            v[r] = 0.0
            for i in range(count):
                v[r] += lam[i] * W[i, r]
        if _dot(v, v) >= vv:  # no progress in floating point: the last simplex, if its gap says so
            if not gap <= SETTLED * math.sqrt(vv):
                return UNCONVERGED
            count = last
            for i in range(count):
                lam[i] = kept_lam[i]
                for r in range(3):
                    W[i, r], A[i, r], B[i, r] = kept[i, r], kept_A[i, r], kept_B[i, r]
            for r in range(3):
                v[r] = 0.0
                for i in range(count):
                    v[r] += lam[i] * W[i, r]
            status = APART
            break
    core = math.sqrt(_dot(v, v))
    if not core > 1e-12:
        return _axes(shape1, R1, t1, shape2, R2, t2, out)
    for r in range(3):
        p1 = p2 = 0.0
        for i in range(count):
            p1 += lam[i] * A[i, r]
            p2 += lam[i] * B[i, r]
        n = -v[r] / core  # from the first to the second
        out[1 + r] = p1 + _swept(shape1) * n
        out[4 + r] = p2 - _swept(shape2) * n
        out[7 + r] = n
    out[0] = core - _swept(shape1) - _swept(shape2)
    return status


@numba.njit(cache=True, error_model="numpy")
def _width(shape1, R1, t1, shape2, R2, t2, u0, u1, u2, a, b):  # type: ignore[no-untyped-def]
    """``u·(b − a) − r₁ − r₂`` with ``a`` the first core's support along ``u``, ``b`` the
    second's along ``−u`` (written): the signed gap of the two along the unit axis ``u``."""
    _support(shape1, R1, t1, u0, u1, u2, a)
    _support(shape2, R2, t2, -u0, -u1, -u2, b)
    return u0 * (b[0] - a[0]) + u1 * (b[1] - a[1]) + u2 * (b[2] - a[2]) - _swept(shape1) - _swept(shape2)


@numba.njit(cache=True, error_model="numpy")
def _radial(R, t, other, out):  # type: ignore[no-untyped-def]
    """The direction from the axis (``R``'s third column through ``t``) to the point ``other``."""
    along = (other[0] - t[0]) * R[0, 2] + (other[1] - t[1]) * R[1, 2] + (other[2] - t[2]) * R[2, 2]
    for r in range(3):
        out[r] = other[r] - t[r] - along * R[r, 2]


@numba.njit(cache=True, error_model="numpy")
def _axes(shape1, R1, t1, shape2, R2, t2, out):  # type: ignore[no-untyped-def]
    """The signed distance of two overlapping cores as the separating-axis test gives it: the
    most over candidate axes ``u`` of the gap along ``u`` (:func:`_width`), each a lower bound of
    the signed distance (it is the most over every unit ``u``).  The candidates: each shape's
    three axes, their nine cross products, the centres' difference and, for a cylinder, the
    direction from its axis to the other's centre; they hold the deepest axis of two boxes, a
    point or a segment in a box and a point in a cylinder (there exact), not in general of a
    cylinder (there a lower bound: more penalty).  Writes ``out`` as :func:`distance` does, the
    witness points the supports along the best axis; returns :data:`AXES`."""
    candidates = np.empty((17, 3))
    for i in range(3):
        for r in range(3):
            candidates[i, r] = R1[r, i]
            candidates[3 + i, r] = R2[r, i]
    for i in range(3):
        for j in range(3):
            c = 6 + 3 * i + j
            candidates[c, 0] = R1[1, i] * R2[2, j] - R1[2, i] * R2[1, j]
            candidates[c, 1] = R1[2, i] * R2[0, j] - R1[0, i] * R2[2, j]
            candidates[c, 2] = R1[0, i] * R2[1, j] - R1[1, i] * R2[0, j]
    for r in range(3):
        candidates[15, r] = t2[r] - t1[r]
        candidates[16, r] = 0.0
    if shape1[0] == CYLINDER:  # from the cylinder's axis towards the other's centre
        _radial(R1, t1, t2, candidates[16])
    elif shape2[0] == CYLINDER:
        _radial(R2, t2, t1, candidates[16])
    a, b = np.empty(3), np.empty(3)
    best, at, chosen = -math.inf, np.zeros(3), 0
    for c in range(17):
        length = math.sqrt(_dot(candidates[c], candidates[c]))
        if not length > 1e-12:
            continue
        for sign in (1.0, -1.0):
            u0, u1, u2 = (
                sign * candidates[c, 0] / length,
                sign * candidates[c, 1] / length,
                sign * candidates[c, 2] / length,
            )
            gap = _width(shape1, R1, t1, shape2, R2, t2, u0, u1, u2, a, b)
            if gap > best:
                best, chosen = gap, c
                at[0], at[1], at[2] = u0, u1, u2
    _width(shape1, R1, t1, shape2, R2, t2, at[0], at[1], at[2], a, b)
    out[0] = best
    # the witness points on the axis' line, where the contact is: on the face's plane over the
    # other's support (a face axis), the two edges' nearest points (a cross product), else over
    # the first's support; so a point fixed on a body moves as the depth does (∂d = n·(∂p₂ − ∂p₁))
    r1, r2 = _swept(shape1), _swept(shape2)
    for r in range(3):
        out[1 + r] = a[r] + r1 * at[r]
        out[4 + r] = b[r] - r2 * at[r]
        out[7 + r] = at[r]
    if chosen < 3:
        for r in range(3):
            out[1 + r] = out[4 + r] - best * at[r]
    elif 6 <= chosen < 15:
        i, j = (chosen - 6) // 3, (chosen - 6) % 3
        e1, e2 = R1[:, i], R2[:, j]
        w0 = np.empty(3)
        for r in range(3):
            w0[r] = a[r] - b[r]
        B_, D_, E_ = _dot(e1, e2), _dot(e1, w0), _dot(e2, w0)
        denom = 1.0 - B_ * B_  # the axes are unit vectors
        s_ = (B_ * E_ - D_) / denom
        t_ = (E_ - B_ * D_) / denom
        for r in range(3):
            out[1 + r] = a[r] + s_ * e1[r] + r1 * at[r]
            out[4 + r] = b[r] + t_ * e2[r] - r2 * at[r]
    else:
        for r in range(3):
            out[4 + r] = out[1 + r] + best * at[r]
    return AXES


@numba.njit(cache=True, error_model="numpy")
def _compose(R1, t1, R2, t2, R, t):  # type: ignore[no-untyped-def]
    """``(R, t) = (R1, t1) ∘ (R2, t2)``."""
    for i in range(3):
        t[i] = R1[i, 0] * t2[0] + R1[i, 1] * t2[1] + R1[i, 2] * t2[2] + t1[i]
        for j in range(3):
            R[i, j] = R1[i, 0] * R2[0, j] + R1[i, 1] * R2[1, j] + R1[i, 2] * R2[2, j]


@numba.njit(cache=True, error_model="numpy")
def place(  # type: ignore[no-untyped-def]
    mount, prm, states, xs, offset, mount_rotation, chain, bodies, platform, frames, mounts, poses
):
    """The bodies' world placements at every sample: ``poses`` (k × bodies × 4 × 4), the
    joints' world frames ``frames`` (k × joints × 3 × 4: rotation, origin) and the planar mount
    pose with its Jacobian ``mounts`` (k × (3 + 3n): the pose, then ∂pose/∂q row-major), at the
    platform states ``states[k, :n]`` and the joints ``xs[k]``.

    ``chain`` = (kinds, axes, rotations, translations, parents, columns) of the arm's joints
    (their placements in their parents, Pinocchio's order); ``bodies`` = (joint, rotation,
    translation) of each link's body in its joint's frame (joint 0: the base); ``platform`` =
    (height, given poses): the platform's body a box centred ``height`` over the planar mount
    pose, or (height < 0) the given k × 4 × 4 poses.
    """
    kinds, axes, rotations, translations, parents, columns = chain
    body_joint, body_R, body_t = bodies
    height, given = platform
    joints = kinds.size
    base_R, base_t = np.empty((3, 3)), np.empty(3)
    rot, R, t = np.eye(3), np.empty((3, 3)), np.empty(3)
    zero = np.zeros(3)
    planar, where = np.eye(3), np.zeros(3)
    for k in range(states.shape[0]):
        frame = mounts[k]
        call_mount(mount, states[k], prm, frame)
        c, s = math.cos(frame[2]), math.sin(frame[2])
        planar[0, 0], planar[0, 1], planar[1, 0], planar[1, 1] = c, -s, s, c
        where[0], where[1] = frame[0], frame[1]
        _compose(planar, where, mount_rotation, offset, base_R, base_t)  # the arm's base
        for i in range(joints):
            parent = parents[i]
            if parent == 0:
                _compose(base_R, base_t, rotations[i], translations[i], R, t)
            else:
                _compose(
                    frames[k, parent - 1, :, :3],
                    frames[k, parent - 1, :, 3],
                    rotations[i],
                    translations[i],
                    R,
                    t,
                )
            value = xs[k, columns[i]]
            if kinds[i] == REVOLUTE:
                turn(axes[i], value, rot)
                _compose(R, t, rot, zero, frames[k, i, :, :3], frames[k, i, :, 3])
            else:
                frames[k, i, :, :3] = R
                for r in range(3):
                    frames[k, i, r, 3] = t[r] + value * (
                        R[r, 0] * axes[i, 0] + R[r, 1] * axes[i, 1] + R[r, 2] * axes[i, 2]
                    )
        for b in range(body_joint.size):
            j = body_joint[b]
            out = poses[k, b]
            if j < 0:  # the platform's body
                if height >= 0.0:
                    out[:3, :3] = planar
                    out[0, 3], out[1, 3], out[2, 3] = frame[0], frame[1], height
                else:
                    out[:3, :] = given[k, :3, :]
            elif j == 0:
                _compose(base_R, base_t, body_R[b], body_t[b], R, t)
                out[:3, :3], out[:3, 3] = R, t
            else:
                _compose(frames[k, j - 1, :, :3], frames[k, j - 1, :, 3], body_R[b], body_t[b], R, t)
                out[:3, :3], out[:3, 3] = R, t
            out[3, 0] = out[3, 1] = out[3, 2] = 0.0
            out[3, 3] = 1.0


@numba.njit(cache=True, error_model="numpy")
def _point_distance(shape, R, t, p):  # type: ignore[no-untyped-def]
    """The signed distance from the world point ``p`` to a primitive (closed forms)."""
    u0 = R[0, 0] * (p[0] - t[0]) + R[1, 0] * (p[1] - t[1]) + R[2, 0] * (p[2] - t[2])
    u1 = R[0, 1] * (p[0] - t[0]) + R[1, 1] * (p[1] - t[1]) + R[2, 1] * (p[2] - t[2])
    u2 = R[0, 2] * (p[0] - t[0]) + R[1, 2] * (p[1] - t[1]) + R[2, 2] * (p[2] - t[2])
    kind = shape[0]
    if kind == SPHERE:
        return math.sqrt(u0 * u0 + u1 * u1 + u2 * u2) - shape[1]
    if kind == CAPSULE:
        h = min(max(u2, -shape[2]), shape[2])
        return math.sqrt(u0 * u0 + u1 * u1 + (u2 - h) * (u2 - h)) - shape[1]
    if kind == BOX:
        q0, q1, q2 = abs(u0) - shape[1], abs(u1) - shape[2], abs(u2) - shape[3]
        o0, o1, o2 = max(q0, 0.0), max(q1, 0.0), max(q2, 0.0)
        return math.sqrt(o0 * o0 + o1 * o1 + o2 * o2) + min(max(q0, max(q1, q2)), 0.0)
    radial, axial = math.sqrt(u0 * u0 + u1 * u1) - shape[1], abs(u2) - shape[2]
    o0, o1 = max(radial, 0.0), max(axial, 0.0)
    return math.sqrt(o0 * o0 + o1 * o1) + min(max(radial, axial), 0.0)


@numba.njit(cache=True, error_model="numpy")
def _point_rate(k, b, p, g, factor, body_joint, chain, frames, mounts, states, gradient):  # type: ignore[no-untyped-def]
    """Add ``g·∂p/∂z`` to ``gradient`` (s + p) for the world point ``p`` fixed on body ``b`` at
    sample ``k``: the platform's share ``g·∂p/∂(px, py, θ) · ∂pose/∂q · S(t_k)`` and the
    joints' ``factor · g·(a × (p − o))`` (revolute) or ``factor · g·a`` (prismatic) along the
    chain from the body's joint to the base (``a`` the world axis, ``o`` the joint's origin)."""
    kinds, axes, _, _, parents, columns = chain
    n = (mounts.shape[1] - 3) // 3
    s = (states.shape[1] - n) // n
    mount = mounts[k]
    gp0, gp1 = g[0], g[1]
    gp2 = g[1] * (p[0] - mount[0]) - g[0] * (p[1] - mount[1])
    for c in range(s):
        total = 0.0
        for i in range(n):
            share = gp0 * mount[3 + i] + gp1 * mount[3 + n + i] + gp2 * mount[3 + 2 * n + i]
            total += share * states[k, n + i * s + c]
        gradient[c] += total
    j = body_joint[b]
    while j > 0:
        i = j - 1
        F = frames[k, i]
        a0 = F[0, 0] * axes[i, 0] + F[0, 1] * axes[i, 1] + F[0, 2] * axes[i, 2]
        a1 = F[1, 0] * axes[i, 0] + F[1, 1] * axes[i, 1] + F[1, 2] * axes[i, 2]
        a2 = F[2, 0] * axes[i, 0] + F[2, 1] * axes[i, 1] + F[2, 2] * axes[i, 2]
        if kinds[i] == REVOLUTE:
            r0, r1, r2 = p[0] - F[0, 3], p[1] - F[1, 3], p[2] - F[2, 3]
            a0, a1, a2 = a1 * r2 - a2 * r1, a2 * r0 - a0 * r2, a0 * r1 - a1 * r0
        gradient[s + columns[i]] += factor * (g[0] * a0 + g[1] * a1 + g[2] * a2)
        j = parents[i]


@numba.njit(cache=True, error_model="numpy")
def _steps(poses, centres, radii, steps):  # type: ignore[no-untyped-def]
    """The most any point of each body moves from each sample to the next, ``|Δc| + r·Δφ``
    ((k − 1) × bodies; :func:`mobile_ik.collisions._steps`'s bound)."""
    for k in range(poses.shape[0] - 1):
        for b in range(poses.shape[1]):
            moved = 0.0
            trace = 0.0
            for i in range(3):
                d = centres[k + 1, b, i] - centres[k, b, i]
                moved += d * d
                for j in range(3):
                    trace += poses[k, b, j, i] * poses[k + 1, b, j, i]
            cosine = min(max((trace - 1.0) / 2.0, -1.0), 1.0)
            steps[k, b] = math.sqrt(moved) + radii[b] * math.acos(cosine)


@numba.njit(cache=True, error_model="numpy")
def _bounding(poses, local_centres, radii):  # type: ignore[no-untyped-def]
    """The bodies' bounding centres at each sample (samples × bodies × 3, placed by ``poses``)
    and how far each body moves from one sample to the next (:func:`_steps`)."""
    samples, count = poses.shape[0], poses.shape[1]
    centres = np.empty((samples, count, 3))
    for k in range(samples):
        for b in range(count):
            for i in range(3):
                centres[k, b, i] = (
                    poses[k, b, i, 0] * local_centres[b, 0]
                    + poses[k, b, i, 1] * local_centres[b, 1]
                    + poses[k, b, i, 2] * local_centres[b, 2]
                    + poses[k, b, i, 3]
                )
    steps = np.zeros((max(samples - 1, 0), count))
    _steps(poses, centres, radii, steps)
    return centres, steps


@numba.njit(cache=True, error_model="numpy")
def penalty(  # type: ignore[no-untyped-def]
    poses,
    frames,
    mounts,
    states,
    factors,
    chain,
    body_joint,
    shapes,
    local_centres,
    radii,
    obstacles,
    obstacle_rotations,
    obstacle_translations,
    pairs,
    reach,
    weight,
    gradient,
    fallback,
):
    """``Σ_k weight Σ_pairs max(0, reach − d)²`` over the placed bodies (:func:`place`), its
    gradient added to ``gradient`` (s + p); returns ``(value, count)``: the ``count`` rows
    ``(pair, sample)`` written to ``fallback`` are those for coal (see the module).

    ``pairs`` rows ``(body, other)``: ``other ≥ 0`` an obstacle (``obstacles``, rows of shapes
    at ``obstacle_rotations``, ``obstacle_translations``), ``other < 0`` the body ``−other − 1``.
    A sample of a pair is skipped where a lower bound of its distance reaches ``reach``: the
    bounding centre's closed form distance to the obstacle (or the centres' distance) less the
    bounding radii, and the earlier exact distances and bounds less how far the pair has moved since (both are
    1-Lipschitz in the pair's motion, whose steps bound it), so a far pair costs few samples.
    """
    samples = poses.shape[0]
    centres, steps = _bounding(poses, local_centres, radii)
    out = np.empty(10)
    g = np.empty(3)
    work, scalars = np.empty((27, 3)), np.empty(15)
    value = 0.0
    flagged = 0
    for m in range(pairs.shape[0]):
        a, other = pairs[m, 0], pairs[m, 1]
        b = -other - 1
        along = 0.0
        known = -math.inf  # the most of (an exact distance + how far the pair had moved then)
        for k in range(samples):
            if k > 0:
                along += steps[k - 1, a] + (steps[k - 1, b] if other < 0 else 0.0)
            if known - along >= reach:
                continue
            if other >= 0:
                bound = _point_distance(
                    obstacles[other], obstacle_rotations[other], obstacle_translations[other], centres[k, a]
                )
                bound -= radii[a]
            else:
                d0 = centres[k, a, 0] - centres[k, b, 0]
                d1 = centres[k, a, 1] - centres[k, b, 1]
                d2 = centres[k, a, 2] - centres[k, b, 2]
                bound = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radii[a] - radii[b]
            if bound >= reach:  # the bound is 1-Lipschitz in the pair's motion too: later samples
                known = max(known, bound + along)  # are ruled out until the pair has moved
                continue
            Ra, ta = poses[k, a, :3, :3], poses[k, a, :3, 3]
            if other >= 0:
                R2, t2 = obstacle_rotations[other], obstacle_translations[other]
                status = gjk(shapes[a], Ra, ta, obstacles[other], R2, t2, out, work, scalars)
            else:
                R2, t2 = poses[k, b, :3, :3], poses[k, b, :3, 3]
                status = gjk(shapes[a], Ra, ta, shapes[b], R2, t2, out, work, scalars)
            if status != APART and status != AXES:
                fallback[flagged, 0], fallback[flagged, 1] = m, k
                flagged += 1
                continue
            known = max(known, out[0] + along)
            depth = reach - out[0]
            if not depth > 0.0:
                continue
            value += weight * depth * depth
            # ∂d = n·(∂p₂ − ∂p₁), n from p₁ to p₂: the gradient gains −2 weight depth ∂d
            scale = -2.0 * weight * depth
            n0, n1, n2 = out[7], out[8], out[9]
            g[0], g[1], g[2] = -scale * n0, -scale * n1, -scale * n2
            _point_rate(k, a, out[1:4], g, factors[k], body_joint, chain, frames, mounts, states, gradient)
            if other < 0:
                g[0], g[1], g[2] = scale * n0, scale * n1, scale * n2
                _point_rate(
                    k, b, out[4:7], g, factors[k], body_joint, chain, frames, mounts, states, gradient
                )
    return value, flagged


#: :func:`least` bounds a pair's distance over blocks of this many samples first, from the
#: block's ends (the bound is 1-Lipschitz in the pair's motion), and only in a block that may
#: come below the least found at every sample.
STRIDE = 16


@numba.njit(cache=True, error_model="numpy")
def _bound(centres, radii, obstacles, obstacle_rotations, obstacle_translations, a, other, k):  # type: ignore[no-untyped-def]
    """A lower bound of a pair's distance at sample ``k``: the bounding centre's closed-form
    distance to the obstacle (or the two centres' distance) less the bounding radii."""
    if other >= 0:
        bound = _point_distance(
            obstacles[other], obstacle_rotations[other], obstacle_translations[other], centres[k, a]
        )
        return bound - radii[a]
    b = -other - 1
    d0 = centres[k, a, 0] - centres[k, b, 0]
    d1 = centres[k, a, 1] - centres[k, b, 1]
    d2 = centres[k, a, 2] - centres[k, b, 2]
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radii[a] - radii[b]


@numba.njit(cache=True, error_model="numpy")
def _low(  # type: ignore[no-untyped-def]
    poses,
    centres,
    radii,
    steps,
    obstacles,
    obstacle_rotations,
    obstacle_translations,
    a,
    other,
    low,
    allowance,
    along,
    threshold,
):
    """One pair's lower bounds at every sample less its sweep allowance (``low``; +∞ in a block
    of :data:`STRIDE` samples that cannot come below ``threshold``), the allowance (half the
    larger of the pair's two steps, as :class:`mobile_ik.collisions.CollisionScene`'s pairs have
    it) and how far the pair has moved by each sample (``along``), as :func:`least` reads them;
    returns the least bound computed (the allowance not taken off).  Two of the robot's bodies
    have moved by what the second's points moved in the first's frame (:func:`_relative_steps`):
    their distance depends on that alone."""
    samples = centres.shape[0]
    b = -other - 1
    along[0] = 0.0
    for k in range(samples):
        step = 0.0
        if k < samples - 1:
            step = steps[k, a] + (steps[k, b] if other < 0 else 0.0)
            along[k + 1] = along[k] + step
        before = along[k] - along[k - 1] if k > 0 else 0.0
        allowance[k] = 0.5 * max(step, before)
    lowest, needed = math.inf, False
    for j in range(0, samples, STRIDE):
        stop = min(j + STRIDE, samples)
        end = stop - 1
        first = _bound(centres, radii, obstacles, obstacle_rotations, obstacle_translations, a, other, j)
        last = _bound(centres, radii, obstacles, obstacle_rotations, obstacle_translations, a, other, end)
        lowest = min(lowest, first, last)
        widest = 0.0
        for i in range(j, stop):
            widest = max(widest, allowance[i])
        if 0.5 * (first + last - (along[end] - along[j])) - widest >= threshold:  # the block is clear
            for i in range(j, stop):
                low[i] = math.inf
            continue
        needed = True
        for i in range(j, stop):
            bound = _bound(centres, radii, obstacles, obstacle_rotations, obstacle_translations, a, other, i)
            low[i] = bound - allowance[i]
            lowest = min(lowest, bound)
    if other < 0 and needed:
        _relative_steps(poses, centres, radii, a, b, along)
    return lowest


@numba.njit(cache=True, error_model="numpy")
def _relative_steps(poses, centres, radii, a, b, along):  # type: ignore[no-untyped-def]
    """How far any point of body ``b`` has moved in body ``a``'s frame by each sample
    (cumulative): ``|Δc| + r·Δφ`` of ``b``'s bounding sphere centre ``c`` and rotation in that
    frame, as :func:`_steps` bounds a body's own motion."""
    previous, current = np.empty(3), np.empty(3)
    Q0, Q1 = np.empty((3, 3)), np.empty((3, 3))
    along[0] = 0.0
    for k in range(centres.shape[0]):
        for i in range(3):
            current[i] = 0.0
            for r in range(3):
                current[i] += poses[k, a, r, i] * (centres[k, b, r] - poses[k, a, r, 3])
                Q1[i, r] = 0.0
                for j in range(3):
                    Q1[i, r] += poses[k, a, j, i] * poses[k, b, j, r]
        if k > 0:
            moved, trace = 0.0, 0.0
            for i in range(3):
                d = current[i] - previous[i]
                moved += d * d
                for j in range(3):
                    trace += Q0[i, j] * Q1[i, j]
            cosine = min(max((trace - 1.0) / 2.0, -1.0), 1.0)
            along[k] = along[k - 1] + math.sqrt(moved) + radii[b] * math.acos(cosine)
        previous[:] = current
        Q0[:, :] = Q1


@numba.njit(cache=True, error_model="numpy")
def least(  # type: ignore[no-untyped-def]
    poses,
    local_centres,
    radii,
    shapes,
    obstacles,
    obstacle_rotations,
    obstacle_translations,
    pairs,
    keys,
    best,
    at,
    handed,
    stop,
):
    """The clearance of the placed bodies (:func:`place`) over the samples, as
    :meth:`mobile_ik.collisions.CollisionScene.clearances` computes it by coal: for each key
    (``keys[m]``: the pair's), the least over its pairs and the samples of the distance less the
    sweep allowance, into ``best[key]`` (in: a bound already known, +∞ for none) and the pair and
    sample where it is into ``at[key]``.  ``pairs`` rows as :func:`penalty`'s.

    Each pair's exact distance is taken first at its sample of least lower bound (which makes
    ``best`` near its final value at once), then along the samples wherever the lower bound is
    below ``best``: each exact distance ``d`` at sample ``k`` bounds the later ones from below by
    ``d`` less how far the pair has moved since (1-Lipschitz), so few are computed.  A sample
    where the cores overlap (a depth: the separating axes', :func:`_axes`, is a lower bound for a
    cylinder, not coal's EPA) or GJK stops without converging is left to coal: ``handed[m, k]``
    (NaN in) gets its sweep allowance.  It returns at once when a key's
    least falls below ``stop`` (−∞: never; a check of whether the motion comes that near).
    """
    samples = poses.shape[0]
    centres, steps = _bounding(poses, local_centres, radii)
    pairs_count = pairs.shape[0]
    lows = np.empty((pairs_count, samples))
    allowances = np.empty((pairs_count, samples))
    alongs = np.empty((pairs_count, samples))
    first = np.empty(pairs_count)
    out = np.empty(10)
    work, scalars = np.empty((27, 3)), np.empty(15)
    if samples == 0:
        return
    for m in range(pairs_count):  # the exact distance where a coarse bound is least: best near its value
        a, other, key = pairs[m, 0], pairs[m, 1], keys[m]
        first[m], k = math.inf, 0
        for j in range(0, samples, STRIDE):
            bound = _bound(centres, radii, obstacles, obstacle_rotations, obstacle_translations, a, other, j)
            if bound < first[m]:
                first[m], k = bound, j
        if first[m] < best[key] and _exact(
            poses,
            shapes,
            obstacles,
            obstacle_rotations,
            obstacle_translations,
            a,
            other,
            k,
            out,
            work,
            scalars,
        ):
            before = steps[k - 1, a] + (steps[k - 1, -other - 1] if other < 0 else 0.0) if k > 0 else 0.0
            step = steps[k, a] + (steps[k, -other - 1] if other < 0 else 0.0) if k < samples - 1 else 0.0
            if out[0] - 0.5 * max(before, step) < best[key]:
                best[key] = out[0] - 0.5 * max(before, step)
                at[key, 0], at[key, 1] = m, k
                if best[key] < stop:
                    return
    for m in range(pairs_count):
        first[m] = _low(
            poses,
            centres,
            radii,
            steps,
            obstacles,
            obstacle_rotations,
            obstacle_translations,
            pairs[m, 0],
            pairs[m, 1],
            lows[m],
            allowances[m],
            alongs[m],
            best[keys[m]],
        )
    for m in np.argsort(first, kind="mergesort"):
        key, low = keys[m], lows[m]
        for k in range(samples):
            if low[k] < best[key]:
                _visit(
                    poses,
                    shapes,
                    obstacles,
                    obstacle_rotations,
                    obstacle_translations,
                    pairs,
                    keys,
                    m,
                    k,
                    low,
                    allowances[m],
                    alongs[m],
                    best,
                    at,
                    handed,
                    out,
                    work,
                    scalars,
                )
                if best[key] < stop:
                    return


@numba.njit(cache=True, error_model="numpy")
def _exact(  # type: ignore[no-untyped-def]
    poses, shapes, obstacles, obstacle_rotations, obstacle_translations, a, other, k, out, work, scalars
):
    """GJK's distance of body ``a`` and ``other`` (an obstacle, or ``−other − 1`` a body) at
    sample ``k`` into ``out`` (:func:`gjk`); whether the cores were apart and it converged."""
    Ra, ta = poses[k, a, :3, :3], poses[k, a, :3, 3]
    if other >= 0:
        status = gjk(
            shapes[a],
            Ra,
            ta,
            obstacles[other],
            obstacle_rotations[other],
            obstacle_translations[other],
            out,
            work,
            scalars,
        )
    else:
        b = -other - 1
        status = gjk(
            shapes[a], Ra, ta, shapes[b], poses[k, b, :3, :3], poses[k, b, :3, 3], out, work, scalars
        )
    return status == APART


@numba.njit(cache=True, error_model="numpy")
def _visit(  # type: ignore[no-untyped-def]
    poses,
    shapes,
    obstacles,
    obstacle_rotations,
    obstacle_translations,
    pairs,
    keys,
    m,
    k,
    low,
    allowance,
    along,
    best,
    at,
    handed,
    out,
    work,
    scalars,
):
    """:func:`least`'s exact distance of pair ``m`` at sample ``k``: the key's least kept, the
    pair's lower bounds lifted on both sides as far as they can still rule a sample out, sample
    ``k`` marked done (its bound +∞); a sample GJK hands back gets its allowance in ``handed``."""
    a, other, key = pairs[m, 0], pairs[m, 1], keys[m]
    if not _exact(
        poses, shapes, obstacles, obstacle_rotations, obstacle_translations, a, other, k, out, work, scalars
    ):
        handed[m, k] = allowance[k]
        low[k] = math.inf
        return
    raw = out[0]
    if raw - allowance[k] < best[key]:
        best[key] = raw - allowance[k]
        at[key, 0], at[key, 1] = m, k
    low[k] = math.inf
    for step in (1, -1):
        i = k + step
        while 0 <= i < low.size:
            lifted = raw - abs(along[i] - along[k])
            if not lifted > best[key]:  # no later sample can be ruled out by it
                break
            low[i] = max(low[i], lifted - allowance[i])
            i += step
