"""The level search's descent compiled end to end (docs/design.md §1.10, §4.5).

One compiled call runs a whole descent of the reduced system ``e(λ(x), x) = 0`` from a start on
the level: the start evaluated, each trust-region Newton step (:func:`._level.Level.newton_step`'s
``−E⁻¹ e``, the compiled solve of :meth:`CouplingMap.free_step`), each trial point moved, cut to
the enforced joint limits, put on the level and checked (:meth:`._level.Level.trial`: the
controls at most ``LARGEST_CONTROL``, no pole crossed, inside the domain) and evaluated — the
compiled integration (:func:`mobile_ik._kernel.integrate`), the arm's compiled placement
(:func:`._chain.chain_frame`) and the tool's (:func:`mobile_ik._placement.finish`) — and the
stopping rules of :func:`.level_search._reduced_descent`, the same operations in the same order.
Python only chooses the starts and keeps the roots: a descent from Python cost 80–100 µs an
iteration, of which the evaluation was 22 µs.

It serves a problem whose task is a position, whose map is a plain coupling map with a weight
``w(x) = a x² + b x + c`` (the shipped hyperbolic maps: ``x`` and ``x² + ε``) and whose arm is a
chain of revolute and prismatic joints (:func:`._chain.chain_of`); :func:`descent_of` gives None
for any other, and the search descends from Python.  The arm's placement agrees with
Pinocchio's to rounding, so a descent agrees with the Python one to rounding too.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _kernel, _placement
from .._lapack import CHECKED_LU
from ..kinematics import Integration, Kinematics
from ..linalg import SINGULAR_CONDITION
from ..manipulator import MobileManipulator
from ..maps.coupling import _free_step
from ._chain import Chain, chain_frame, chain_of
from ._se3 import log6_jacobian

if TYPE_CHECKING:
    from ._level import Level

__all__ = [
    "NONE",
    "ROOT",
    "SPENT",
    "UNUSABLE",
    "WORK",
    "Descent",
    "Found",
    "descend",
    "descent_of",
    "screen",
    "warm",
]

FloatArray = NDArray[np.float64]

#: How a compiled descent ended: at a root, without one, when the search's evaluations or the
#: solve's work bound ran out, or at once (the platform cannot be integrated at the start).
ROOT, NONE, SPENT, WORK, UNUSABLE = 0, 1, 2, 3, 4


class Descent(NamedTuple):
    """Everything a compiled descent of one level needs, fixed for its search (:func:`descent_of`)."""

    integration: Integration
    #: the screening's integration: ``q`` alone, at its own tolerance (:func:`screen`)
    screening: Integration
    chain: Chain
    #: the target position and orientation (the identity for a position task), and the task's
    #: dimension ``r`` (3: a position, 6: a pose, its error ``log6(T_d⁻¹ T)``, :mod:`._se3`)
    target: FloatArray
    rotation: FloatArray
    r: int
    #: the level ``c`` and the map's index arrays (:class:`~mobile_ik.maps.CouplingMap`)
    level: FloatArray
    control_of: NDArray[np.int64]
    to_joints: FloatArray
    held: NDArray[np.int64]
    free: NDArray[np.int64]
    coupled_at: NDArray[np.int64]
    joints: NDArray[np.int64]
    #: the weight's coefficients ``(a, b, c)`` of ``w(x) = a x² + b x + c``
    polynomial: FloatArray
    #: the enforced joint limits (±∞ where none)
    lower: FloatArray
    upper: FloatArray
    largest_control: float
    #: the stopping rules (:mod:`.level_search`)
    hesitant_share: float
    hesitant_steps: int
    initial_radius: float
    #: the LAPACK routines of the reduced solve (:data:`mobile_ik._lapack.CHECKED_LU`)
    lu: tuple[int, int, int]


class Found(NamedTuple):
    """What a compiled descent did: how it ended, where (the root's ``z``), the evaluations and
    integrator steps it spent, and its point of least task error with that error squared."""

    status: int
    z: FloatArray
    evaluations: int
    steps: int
    closest: FloatArray
    closest_error: float


def descent_of(
    level: Level, kin: Kinematics, screening: Kinematics, constants: tuple[float, float, int, float]
) -> Descent | None:
    """The compiled descent's inputs for ``level`` with the search's kinematics ``kin`` and the
    screening's ``screening``, or None where the problem is not one it serves (module docstring).
    ``constants``: the largest control, the hesitation share and steps, the initial trust radius."""
    hmap, problem = level.rows, level.problem
    if hmap is None or kin.penalty is not None:
        return None
    polynomial = _polynomial(hmap, problem.arm.p)
    chain = _chain(problem.manipulator)
    if polynomial is None or chain is None:
        return None
    p = problem.arm.p
    lower, upper = level.box if level.box is not None else (np.full(p, -np.inf), np.full(p, np.inf))
    largest, share, steps, radius = constants
    return Descent(
        kin.integration(),
        screening.integration(states_only=True),
        chain,
        np.array(problem.task.position, dtype=float),
        np.eye(3) if problem.task.rotation is None else np.array(problem.task.rotation, dtype=float),
        problem.task.r,
        np.array(level.level, dtype=float),
        np.asarray(hmap._control_of, dtype=np.int64),
        np.array(hmap._to_joints, dtype=float),
        np.asarray(hmap._held, dtype=np.int64),
        np.asarray(hmap._free, dtype=np.int64),
        np.asarray(hmap._coupled_at, dtype=np.int64),
        np.asarray(hmap._joints, dtype=np.int64),
        polynomial,
        np.array(lower, dtype=float),
        np.array(upper, dtype=float),
        float(largest),
        float(share),
        int(steps),
        float(radius),
        CHECKED_LU,
    )


@functools.lru_cache(maxsize=64)
def _chain(manipulator: MobileManipulator) -> Chain | None:
    """:func:`._chain.chain_of`, kept per manipulator (a problem's own: the search reads it once a
    solve or a batch, the compiled code never writes it)."""
    return chain_of(manipulator)


@functools.lru_cache(maxsize=64)
def _polynomial(hmap: object, p: int) -> FloatArray | None:
    """The coupling map's weight as ``(a, b, c)`` of ``a x² + b x + c`` where it gives it
    (``weight_polynomial``) and its :meth:`weight` and :meth:`weight_derivative` agree with it
    bit for bit at a few points, else None (kept per map: a solve searches up to twice, a batch
    many times; never written, like the chain)."""
    given = getattr(hmap, "weight_polynomial", None)
    coefficients = given() if callable(given) else None
    if coefficients is None:
        return None
    a, b, c = (float(v) for v in coefficients)
    joints = np.asarray(hmap._joints)  # type: ignore[attr-defined]
    for value in (-2.7, -0.3, 0.45, 1.9):
        x = np.full(p, value)
        xj = x[joints]
        same = np.array_equal(hmap.weight(x), a * xj * xj + b * xj + c)  # type: ignore[attr-defined]
        slopes = np.broadcast_to(hmap.weight_derivative(x), xj.shape)  # type: ignore[attr-defined]
        if not (same and np.array_equal(slopes, 2.0 * a * xj + b)):
            return None
    return np.array([a, b, c])


def descend(descent: Descent, z: FloatArray, iterations: int, goal: float, left: int, work: int) -> Found:
    """The compiled descent from ``z`` on the level (module docstring) until ``‖e‖ < goal``, at
    most ``iterations`` steps, ``left`` evaluations and ``work`` integrator steps."""
    status, root, evaluations, steps, closest, error = _descend(
        descent, np.array(z, dtype=float), iterations, goal * goal, left, work
    )
    return Found(int(status), root, int(evaluations), int(steps), closest, float(error))


def screen(descent: Descent, zs: FloatArray) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.bool_]]:
    """The task error squared at each row of ``zs`` by :meth:`Kinematics.residuals`' integration
    (``q`` alone, at the screening's tolerance) and the arm's compiled placement, all in one
    compiled call; each row's integrator steps (the bound on steps where it failed) and whether
    it could be integrated."""
    return _screen(descent, np.ascontiguousarray(zs, dtype=float))  # type: ignore[no-any-return]


def warm(descent: Descent, z: FloatArray) -> None:
    """The compiled descent and screening called with nothing to do (no evaluation left, no row):
    their compiled code is loaded before a solve is timed (``level_search.prepare``)."""
    _descend(descent, np.array(z, dtype=float), 0, 0.0, 0, 0)
    _screen(descent, np.empty((0, z.size)))


# -- compiled ---------------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def _screen(d, zs):  # type: ignore[no-untyped-def]
    """:func:`screen`, compiled: the integration of :func:`mobile_ik._kernel.integrate_many` and
    the placement of :meth:`Kinematics.residual` (:func:`mobile_ik._placement.finish` with no
    coefficients and no joints), row by row."""
    g, ch = d.screening, d.chain
    k, s = zs.shape[0], d.control_of.size
    p, n = zs.shape[1] - s, g.y0.size
    errors, steps, ok = np.full(k, np.inf), np.empty(k, dtype=np.int64), np.zeros(k, dtype=np.bool_)
    prm, work = g.prm.copy(), np.empty(g.work_size)
    R, local, jac, none = np.empty((3, 3)), np.empty(3), np.empty((6, p)), np.empty((6, 0))
    out = np.empty(12 + 6 * n)
    e, change = np.empty(d.r), np.empty((6, 6))
    for row in range(k):
        z = zs[row]
        prm[g.lam_at :] = z[:s]
        state, status, steps[row] = _kernel.integrate(
            g.rhs, g.y0, g.horizon, prm, work, g.rtol, g.atol, g.max_steps
        )
        if status != _kernel.OK:
            steps[row] = g.max_steps
            continue
        chain_frame(
            z[s:], ch.kinds, ch.axes, ch.rotations, ch.translations, ch.parents, ch.columns, ch.base,
            ch.tip_joint, ch.tip_rotation, ch.tip_translation, R, local, jac,
        )  # fmt: skip
        _placement.finish(g.mount, state, g.platform_prm, g.offset, R, local, none, n, 0, out)
        _task(d, out[:9].reshape((3, 3)), out[9:12], e, change)
        errors[row], ok[row] = e @ e, True
    return errors, steps, ok


@numba.njit(cache=True, error_model="numpy")
def _weights(d, x, out):  # type: ignore[no-untyped-def]
    """The coupled weights ``a x_j² + b x_j + c`` into ``out``."""
    a, b, c = d.polynomial[0], d.polynomial[1], d.polynomial[2]
    for i in range(d.joints.size):
        v = x[d.joints[i]]
        out[i] = a * v * v + b * v + c


@numba.njit(cache=True, error_model="numpy")
def _slopes(d, x):  # type: ignore[no-untyped-def]
    """The coupled weights' derivatives ``2 a x_j + b``."""
    out = np.empty(d.joints.size)
    for i in range(d.joints.size):
        out[i] = 2.0 * d.polynomial[0] * x[d.joints[i]] + d.polynomial[1]
    return out


@numba.njit(cache=True, error_model="numpy")
def _task(d, R, y, e, change):  # type: ignore[no-untyped-def]
    """The task error at the tool's ``R``, ``y`` into ``e``; for a pose task also the matrix that
    maps the tool's world-axes motion to the error's rate into ``change`` (6 × 6):
    ``Jlog6(T_d⁻¹ T) · blockdiag(Rᵀ, Rᵀ)`` (:meth:`mobile_ik.tasks.Task.linearised`)."""
    if d.r == 3:
        for i in range(3):
            e[i] = y[i] - d.target[i]
        return
    Rd = d.rotation
    relative, offset = Rd.T @ R, Rd.T @ (y - d.target)
    jlog = np.empty((6, 6))
    log6_jacobian(relative, offset, e, jlog)
    change[:, :3] = jlog[:, :3] @ R.T
    change[:, 3:] = jlog[:, 3:] @ R.T


@numba.njit(cache=True, error_model="numpy")
def _evaluate(d, z, e, J, D):  # type: ignore[no-untyped-def]
    """``e`` (r), ``J`` (r × (s + p)) and ``D`` (r × p) at ``z``, as :meth:`Kinematics.evaluate`
    computes them, written into the arrays; whether the platform could be integrated, and the
    steps to charge (the bound on steps where it could not)."""
    g, ch, r = d.integration, d.chain, d.r
    s, p = d.control_of.size, J.shape[1] - d.control_of.size
    n = (g.y0.size) // (1 + s)
    prm = g.prm.copy()
    prm[g.lam_at :] = z[:s]
    state, status, steps = _kernel.integrate(
        g.rhs, g.y0, g.horizon, prm, np.empty(g.work_size), g.rtol, g.atol, g.max_steps
    )
    if status != _kernel.OK:
        return False, g.max_steps
    R, local, jac = np.empty((3, 3)), np.empty(3), np.empty((6, p))
    chain_frame(
        z[s:], ch.kinds, ch.axes, ch.rotations, ch.translations, ch.parents, ch.columns, ch.base,
        ch.tip_joint, ch.tip_rotation, ch.tip_translation, R, local, jac,
    )  # fmt: skip
    out = np.empty(12 + 6 * (n + p) + r * (s + p))
    _placement.finish(g.mount, state, g.platform_prm, g.offset, R, local, jac, n, s, out)
    at_D = 12 + 6 * n
    at_J = at_D + 6 * p
    motion_D = out[at_D : at_D + r * p].reshape((r, p))
    motion_J = out[at_J : at_J + r * (s + p)].reshape((r, s + p))
    change = np.empty((6, 6))
    _task(d, out[:9].reshape((3, 3)), out[9:12], e, change)
    if r == 3:
        D[:, :] = motion_D
        J[:, :] = motion_J
    else:
        D[:, :] = change @ motion_D
        J[:, :] = change @ motion_J
    return True, steps


@numba.njit(cache=True, error_model="numpy")
def _trial(d, z, weights, step, factor, scaled, out_z, out_w):  # type: ignore[no-untyped-def]
    """:meth:`._level.Level.trial` of a plain coupling map: the free joints of ``z`` moved by
    ``step`` (times ``factor`` where ``scaled``), cut to the limits, put on the level and
    checked against ``z``'s ``weights``; the point and its weights into ``out_z``, ``out_w``;
    whether it is usable."""
    s = d.control_of.size
    x = out_z[s:]
    x[:] = z[s:]
    for k in range(d.free.size):
        x[d.free[k]] += step[k] * factor if scaled else step[k]
    for j in range(x.size):
        if x[j] < d.lower[j]:
            x[j] = d.lower[j]
        if x[j] > d.upper[j]:
            x[j] = d.upper[j]
    _weights(d, x, out_w)
    largest = 0.0
    for c in range(s):
        lam = d.level[c] / out_w[d.control_of[c]]
        out_z[c] = lam
        if not math.isfinite(lam):
            return False
        largest = max(largest, abs(lam))
    if not largest <= d.largest_control:
        return False
    for j in range(x.size):
        if not math.isfinite(x[j]):
            return False
    for i in range(out_w.size):
        w, before = out_w[i], weights[i]
        if not w * before > 0.0 and np.sign(w) != np.sign(before):
            return False  # a pole crossed
        if w == 0.0 or not math.isfinite(w):
            return False  # outside the domain
    return True


@numba.njit(cache=True, error_model="numpy")
def _newton_step(d, z, weights, e, J, D):  # type: ignore[no-untyped-def]
    """``−E⁻¹ e`` over the free joints by the coupling map's compiled solve; the least-squares
    step where ``E`` is singular (:meth:`._level.Level.newton_step`)."""
    dgetrf, dgecon, dgetrs = d.lu
    s = d.control_of.size
    slopes = _slopes(d, z[s:])
    step, rcond = _free_step(
        dgetrf, dgecon, dgetrs, J, D, e, z, weights, slopes, d.control_of, d.to_joints, d.held, d.free,
        d.coupled_at,
    )  # fmt: skip
    if rcond * SINGULAR_CONDITION > 1.0:
        return step
    ratios = z[:s] * (slopes / weights)[d.control_of]
    E = D - (np.ascontiguousarray(J[:, :s]) * ratios) @ d.to_joints
    reduced = np.empty((E.shape[0], d.free.size))
    for k in range(d.free.size):
        reduced[:, k] = E[:, d.free[k]]
    return -np.linalg.lstsq(reduced, e)[0]


@numba.njit(cache=True, error_model="numpy")
def _largest(a):  # type: ignore[no-untyped-def]
    """``max |a_i|``, NaN where an entry is (:func:`._run.largest_magnitude`)."""
    out = 0.0
    for v in a:
        if math.isnan(v):
            return math.nan
        out = max(out, abs(v))
    return out


@numba.njit(cache=True, error_model="numpy")
def _smaller(a, b):  # type: ignore[no-untyped-def]
    """Python's ``min(a, b)`` (``a`` unless ``b < a``: a NaN ``a`` stays)."""
    return b if b < a else a


@numba.njit(cache=True, error_model="numpy")
def _descend(d, z, iterations, goal, left, work):  # type: ignore[no-untyped-def]
    """:func:`descend`, compiled: the trust-region Newton of :func:`.level_search._reduced_descent`
    step for step, each evaluation counted against ``left`` and its integrator steps against
    ``work``.  Returns ``(status, root z, evaluations, steps, closest z, its error squared)``.

    A compiled kernel of one loop, longer than a Python function should be: its branches are the
    Python descent's, one for one, so that the two can be read side by side."""
    s = d.control_of.size
    r, size = d.r, z.size
    e, J, D = np.empty(r), np.empty((r, size)), np.empty((r, size - s))
    e_t, J_t, D_t = np.empty(r), np.empty((r, size)), np.empty((r, size - s))
    trial, w, w_t = np.empty(size), np.empty(d.joints.size), np.empty(d.joints.size)
    closest, best = z.copy(), math.inf
    evaluations, steps = 1, 0
    if left < 1:
        return SPENT, z, 0, 0, closest, best
    ok, charged = _evaluate(d, z, e, J, D)
    steps += charged
    if steps > work:
        return WORK, z, evaluations, steps, closest, best
    if not ok:
        return UNUSABLE, z, evaluations, steps, closest, best
    phi = e @ e
    if phi < best:
        closest[:], best = z, phi
    _weights(d, z[s:], w)
    radius, hesitant, full = d.initial_radius, 0, 0.0
    step = np.empty(d.free.size)
    fresh = False  # whether ``step`` is the current iterate's
    for _ in range(iterations):
        if phi < goal:
            return ROOT, z, evaluations, steps, closest, best
        if not fresh:
            step = _newton_step(d, z, w, e, J, D)
            full, fresh = _largest(step), True
        usable = _trial(d, z, w, step, radius / full if full > radius else 1.0, full > radius, trial, w_t)
        phi_t = math.inf
        if usable:
            evaluations += 1
            if evaluations > left:
                return SPENT, z, evaluations, steps, closest, best
            usable, charged = _evaluate(d, trial, e_t, J_t, D_t)
            steps += charged
            if steps > work:
                return WORK, z, evaluations, steps, closest, best
            if usable:
                phi_t = e_t @ e_t
                if phi_t < best:
                    closest[:], best = trial, phi_t
        if not usable or not phi_t < phi:
            radius = 0.25 * _smaller(full, radius)
            if radius < 1e-9:
                return NONE, z, evaluations, steps, closest, best
            continue
        shortened = _smaller(1.0, radius / full) if full != 0.0 else 1.0
        predicted = phi * (1.0 - (1.0 - shortened) ** 2)
        gain = (phi - phi_t) / predicted if predicted > 0.0 else 0.0
        if gain > 0.75 and full > radius:
            radius *= 2.0
        elif gain < 0.25:
            radius = 0.25 * _smaller(full, radius)
        hesitant = hesitant + 1 if phi_t > (1.0 - d.hesitant_share) * phi else 0
        z, trial = trial, z
        e, e_t, J, J_t, D, D_t, w, w_t = e_t, e, J_t, J, D_t, D, w_t, w
        phi, fresh = phi_t, False
        if hesitant >= d.hesitant_steps and not phi < goal:
            return NONE, z, evaluations, steps, closest, best
    return (ROOT if phi < goal else NONE), z, evaluations, steps, closest, best
