"""The coupling maps ``H = (w(x_{j_i}) λ^i)_i`` for a scalar weight ``w`` (the base of the shipped
hyperbolic maps), their joints, and their structured solve (eqs. 13/16, compiled)."""

from __future__ import annotations

import math
import operator
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from .._lapack import CHECKED_LU, checked_lu_solve
from ..errors import ProblemError, printable, quoted
from ..linalg import check_condition
from .base import Layout

if TYPE_CHECKING:
    from ..kinematics import Evaluation

FloatArray = NDArray[np.float64]

#: The least ``|w(x_j)|`` inside the domain: the smallest normal float.  A subnormal weight
#: (a coupled joint at 5e-324 beside its pole) made ``w'/w`` and ``λ = c/w`` overflow, then
#: LAPACK fail (``LinAlgError``); it is at the pole, as ``w = 0`` is.
WEIGHT_FLOOR = sys.float_info.min


def coupled_joints(layout: Layout, joints: Sequence[int | str] | None) -> tuple[int, ...]:
    """Validate the pairing of controls to joints (default: the first m joints)."""
    m = layout.m
    if joints is None:
        if layout.p < m:
            raise ProblemError(f"{m} controls need at least {m} joints to couple", key="joints", value=None)
        return tuple(range(m))
    if isinstance(joints, (str, bytes)) or not isinstance(joints, Sequence):
        raise ProblemError("must be a list of joint names or indices", key="joints", value=joints)
    joints = list(joints)
    if len(joints) != m:
        raise ProblemError(f"one joint per control is needed ({m})", key="joints", value=joints)
    index = tuple(layout.joint_index(j) for j in joints)
    if len(set(index)) != m:
        raise ProblemError("each control needs its own joint", key="joints", value=joints)
    return index


def held_joints(layout: Layout, hold: Sequence[int | str] | None, coupled: Sequence[int]) -> tuple[int, ...]:
    """The joints a coupling map holds at their initial values: ``p − r`` of them.

    Default: the last ``p − r`` joints not coupled to a control.  Errors name the ``[map]`` keys
    a user writes.
    """
    extra = layout.p - layout.r
    if extra < 0:
        remedy = "choose an arm with more joints ([arm] urdf)"
        if layout.r == 6:
            remedy += " or give the position alone (no [task] quaternion, rpy or rotation)"
        raise ProblemError(
            f"the arm has p = {layout.p} joints, fewer than the task's r = {layout.r} coordinates: "
            f"this map cannot make the extended Jacobian square; {remedy}",
            key="name",
        )
    uncoupled = [j for j in range(layout.p) if j not in coupled]
    if hold is None:
        return tuple(uncoupled[len(uncoupled) - extra :]) if extra else ()
    if isinstance(hold, (str, bytes)) or not isinstance(hold, Sequence):
        raise ProblemError("must be a list of joint names or indices", key="hold", value=hold)
    index = tuple(layout.joint_index(j, key="hold") for j in hold)
    if len(set(index)) != len(index):
        raise ProblemError("names a joint twice", key="hold", value=list(hold))
    both = [layout.joint_names[j] for j in index if j in coupled]
    if both:
        raise ProblemError(
            f"joint {quoted(both[0])} is coupled to a control ([map] joints); a held joint must be another",
            key="hold",
            value=list(hold),
        )
    if len(index) != extra:
        free = ", ".join(printable(layout.joint_names[j]) for j in uncoupled)
        raise ProblemError(
            f"the arm has p = {layout.p} joints and the task r = {layout.r} coordinates: hold exactly "
            f"p − r = {extra} joints (uncoupled: {free})",
            key="hold",
            value=list(hold),
        )
    return index


class CouplingMap:
    """``H = (w(x_{j_i}) λ^i)_i``: control i coupled to joint ``j_i`` by a scalar weight ``w``.

    The base of the shipped hyperbolic maps (``w(x) = x``, ``w(x) = x² + ε``); a subclass
    gives :meth:`weight` and :meth:`weight_derivative`.  It implements the capabilities
    :class:`Domain`, :class:`StructuredSolve` and :class:`InvariantManifold`.  An arm with
    more joints than task coordinates (``p > r``) gets ``p − r`` more components, ``x_k`` of
    the held joints: they keep their initial values on the level set.

    Args:
        layout: shape of ``z``.
        joints: the joint (index or URDF name) coupled to each control; default the first m.
        hold: the ``p − r`` joints held at their initial values; default the last uncoupled ones.
    """

    #: the registered name (set by :func:`register_map` on a class registered by name)
    name: str = ""

    def __init__(
        self,
        layout: Layout,
        joints: Sequence[int | str] | None = None,
        hold: Sequence[int | str] | None = None,
    ) -> None:
        self.layout = layout
        self.joints = coupled_joints(layout, joints)
        self.held = held_joints(layout, hold, self.joints)
        self.free_joints = tuple(j for j in range(layout.p) if j not in self.held)
        self._given_joints = None if joints is None else list(joints)
        self._given_hold = None if hold is None else list(hold)
        self._held = np.array(self.held, dtype=np.intp)
        self._free = np.array(self.free_joints, dtype=np.intp)
        sizes = [b.stop - b.start for b in layout.basis.blocks()]
        self._joints = np.array(self.joints, dtype=np.intp)
        #: the control of each coefficient of λ
        self._control_of = np.repeat(np.arange(len(sizes)), sizes)
        #: ``Q[k, j] = 1`` where coefficient k's control is coupled to joint j (s × p)
        self._to_joints = np.zeros((layout.s, layout.p))
        self._to_joints[np.arange(layout.s), self._joints[self._control_of]] = 1.0
        #: the joint each coefficient of λ is coupled to
        self._coupled_of = self._joints[self._control_of]
        self._coupled_at = layout.s + self._coupled_of
        self._s = layout.s
        # DH's constant part (a unit row per held joint) and, in its flat index, where the
        # weights (the λ-block diagonal) and their slopes (joint j_i's column) go
        rows, diagonal = layout.s + len(self.held), np.arange(layout.s)
        self._jacobian_template = np.zeros((rows, layout.dim))
        self._jacobian_template[layout.s + np.arange(len(self.held)), layout.s + self._held] = 1.0
        self._weight_at = diagonal * layout.dim + diagonal
        self._slope_at = diagonal * layout.dim + layout.s + self._coupled_of

    @property
    def spec(self) -> dict[str, object]:
        """The ``[map]`` table that rebuilds this map: its registered name and options."""
        spec: dict[str, object] = {"name": self.name or type(self).__name__}
        if self._given_joints is not None:
            spec["joints"] = list(self._given_joints)
        if self._given_hold is not None:
            spec["hold"] = list(self._given_hold)
        return spec

    # -- the weight: what a subclass gives ------------------------------------------------
    def weight(self, x: FloatArray) -> FloatArray:
        """``w(x_j)`` for the coupled joints."""
        raise NotImplementedError

    def weight_derivative(self, x: FloatArray) -> FloatArray:
        """``w'(x_j)`` for the coupled joints."""
        raise NotImplementedError

    def weights(self, xs: FloatArray) -> FloatArray:
        """:meth:`weight` at each row of ``xs`` (k × p): k × m.  Row by row here; a subclass whose
        weight is one NumPy expression on the coupled joints gives them all at once (the same
        numbers), for the designs of many starts (:meth:`on_manifold_rows`)."""
        return np.array([self.weight(x) for x in xs], dtype=float).reshape(len(xs), len(self.joints))

    # -- the map --------------------------------------------------------------------------
    def value(self, z: FloatArray) -> FloatArray:
        """``H(z)``: block i is ``w(x_{j_i}) λ^i``; then the held joints ``x_k``."""
        s = self._s
        coupled = z[:s] * self.weight(z[s:])[self._control_of]
        return np.concatenate([coupled, z[s + self._held]]) if self.held else coupled

    def jacobian(self, z: FloatArray) -> FloatArray:
        """``DH(z)`` (eq. 9): ``w`` on the λ-block diagonal, ``λ^i w'`` in joint j_i's column;
        a unit row per held joint."""
        s = self._s
        x = z[s:]
        out = self._jacobian_template.copy()
        flat = out.reshape(-1)
        flat[self._weight_at] = self.weight(x)[self._control_of]
        flat[self._slope_at] = z[:s] * self.weight_derivative(x)[self._control_of]
        return out

    # -- Domain ---------------------------------------------------------------------------
    def domain_error(self, z: FloatArray) -> str | None:
        """Why ``z`` is outside the domain (a coupled weight ``w(x_j)`` at zero), or None."""
        w = self.weight(z[self._s :])
        if self.inside(w):
            return None
        bad = (np.abs(w) < WEIGHT_FLOOR) | ~np.isfinite(w)
        i = int(np.argmax(bad))
        name = quoted(self.layout.joint_names[self.joints[i]])
        if w[i] == 0.0 or not math.isfinite(w[i]):
            return f"coupled joint {name} reached w(x) = 0"
        return f"coupled joint {name} reached w(x) = 0 (w = {w[i]:.3g}: 1/w overflows)"

    def crossing(self, previous: FloatArray, z: FloatArray) -> str | None:
        """A coupled weight that changed sign from ``previous`` to ``z``, or None.

        A flow (continuous, reduced) cannot pass ``w = 0``, the pole of ``λ = c / w``;
        a discrete step of eq. (19) can jump over it, leaving the invariant manifold.
        """
        s = self._s
        w, w_prev = self.weight(z[s:]), self.weight(previous[s:])
        i = self.crossed(w_prev, w)
        if i is None:
            return None
        name = self.layout.joint_names[self.joints[i]]
        return f"coupled joint {quoted(name)} crossed w(x) = 0 (from {w_prev[i]:.6g} to {w[i]:.6g})"

    def inside(self, w: FloatArray) -> bool:
        """Whether the coupled weights ``w`` (:meth:`weight`) are inside the domain: finite and
        none at zero, or so near it that ``1/w`` overflows (:data:`WEIGHT_FLOOR`;
        :meth:`domain_error`'s test)."""
        weights = w.tolist()  # a handful: plain Python is quicker than NumPy's reductions
        return min(map(abs, weights), default=1.0) >= WEIGHT_FLOOR and all(map(math.isfinite, weights))

    def crossed(self, previous: FloatArray, w: FloatArray) -> int | None:
        """The first coupled joint (its index in :attr:`joints`) whose weight changed sign from
        the weights ``previous`` to ``w`` (:meth:`weight`), or None (:meth:`crossing`'s test)."""
        if all(map((0.0).__lt__, map(operator.mul, w.tolist(), previous.tolist()))):
            return None
        changed = np.sign(w) != np.sign(previous)
        if not changed.any():  # a product that underflowed
            return None
        return int(np.argmax(changed))

    # -- StructuredSolve and InvariantManifold ----------------------------------------------
    def _ratios(self, z: FloatArray) -> FloatArray:
        """``ρ = λ^i w'(x_{j_i}) / w(x_{j_i})`` per coefficient."""
        s = self._s
        x = z[s:]
        return z[:s] * (self.weight_derivative(x) / self.weight(x))[self._control_of]

    def reduced_matrix(self, evaluation: Evaluation) -> FloatArray:
        """``E = [−C S diag{ρ_i} + D_m, D_{r−m}]`` (eq. 16) over the free joints: the Jacobian of
        ``x_free ↦ K(λ(x), x)`` on the level set (r × r)."""
        return self._reduced(evaluation, self._ratios(evaluation.z))[:, self._free]

    def _reduced(self, evaluation: Evaluation, ratios: FloatArray) -> FloatArray:
        """``D − J_λ diag(ρ) Q`` over all joints (r × p)."""
        return evaluation.D - (evaluation.J[:, : self._s] * ratios) @ self._to_joints

    def structured_solve(self, evaluation: Evaluation, rhs_h: FloatArray, rhs_task: FloatArray) -> FloatArray:
        """``[DH; J] d = (rhs_h, rhs_task)`` by eq. (13/16), generalised to ``rhs_h ≠ 0``.

        The rows of ``DH`` give ``d_λ = rhs_h / w − ρ d_{x_j}`` per coefficient and the held
        joints' steps; then ``E d_free = rhs_task − J_λ (rhs_h / w) − D_held d_held``, one r × r
        solve.
        """
        x = evaluation.z[self._s :]
        out, rcond = _weighted_solve(
            *CHECKED_LU,
            evaluation.J,
            evaluation.D,
            evaluation.z,
            self.weight(x),
            self.weight_derivative(x),
            self._control_of,
            self._to_joints,
            self._held,
            self._free,
            self._coupled_at,
            # copies: writable whatever the caller's are (a read-only array is another type to
            # numba, and so another compilation to load)
            np.array(rhs_h, dtype=float),
            np.array(rhs_task, dtype=float),
        )
        check_condition(rcond, "the matrix E of eq. (16)")
        return out  # type: ignore[no-any-return]

    def free_step(self, evaluation: Evaluation) -> FloatArray:
        """The reduced Newton step ``−E⁻¹ e`` over the free joints (eq. 16) at ``evaluation`` on
        a level: the free joints' entries of :meth:`structured_solve` ``(evaluation, 0, −e)``,
        the same numbers, with the right-hand side formed and the entries taken in the same
        compiled call.

        Raises:
            SingularError: ``E`` is singular (:func:`~mobile_ik.linalg.check_condition`).
        """
        x = evaluation.z[self._s :]
        step, rcond = _free_step(
            *CHECKED_LU,
            evaluation.J,
            evaluation.D,
            evaluation.e,
            evaluation.z,
            self.weight(x),
            self.weight_derivative(x),
            self._control_of,
            self._to_joints,
            self._held,
            self._free,
            self._coupled_at,
        )
        check_condition(rcond, "the matrix E of eq. (16)")
        return step  # type: ignore[no-any-return]

    def on_manifold(self, level: FloatArray, x: FloatArray) -> FloatArray:
        """``λ`` on the level set ``H = level`` at joints ``x``: ``λ^i = c_i / w(x_{j_i})``."""
        return self.coefficients(level, self.weight(x))

    def coefficients(self, level: FloatArray, w: FloatArray) -> FloatArray:
        """``λ`` on the level set ``H = level`` where the coupled weights are ``w`` (:meth:`weight`;
        or a row of weights per point, :meth:`weights`): ``λ^i = c_i / w_i`` (:meth:`on_manifold`
        once the weights are known)."""
        return level[: self._s] / w[..., self._control_of]

    def on_manifold_rows(self, level: FloatArray, xs: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """:meth:`on_manifold` at each row of ``xs`` (k × p), k × s, the same numbers row by row;
        and whether each row is inside the domain (:meth:`domain_error` finds nothing there):
        many points put on a level at once.  Call it where division by zero is silenced (a
        coupled joint at its pole gives an infinite coefficient)."""
        w = self.weights(xs)
        inside = np.isfinite(w).all(axis=1) & (w != 0.0).all(axis=1)  # inside(w), row by row
        return self.coefficients(level, w), inside


@numba.njit(cache=True, error_model="numpy")
def _coupled_solve(  # type: ignore[no-untyped-def]
    dgetrf, dgecon, dgetrs, J, D, w, ratios, to_joints, held, free, coupled_at, rhs_h, rhs_task
):
    """:meth:`CouplingMap.structured_solve` in one compiled call, the same operations as NumPy
    (BLAS products, LAPACK's LU): the step ``d`` and the reciprocal condition estimate of ``E``
    over the free joints (0 where it is exactly singular)."""
    s = w.size
    lam_jacobian = np.ascontiguousarray(J[:, :s])
    base = rhs_h[:s] / w
    rhs = rhs_task - lam_jacobian @ base
    E = D - (lam_jacobian * ratios) @ to_joints  # CouplingMap._reduced, over all joints
    out = np.empty(J.shape[1])
    d_x = out[s:]
    if held.size:
        held_rhs = rhs_h[s:]
        for k in range(held.size):
            d_x[held[k]] = held_rhs[k]
        rhs = rhs - np.ascontiguousarray(D[:, held]) @ held_rhs
        solution, rcond = checked_lu_solve(dgetrf, dgecon, dgetrs, np.ascontiguousarray(E[:, free]), rhs)
        for k in range(free.size):
            d_x[free[k]] = solution[k]
    else:  # every joint is free
        solution, rcond = checked_lu_solve(dgetrf, dgecon, dgetrs, E, rhs)
        d_x[:] = solution
    for c in range(s):
        out[c] = base[c] - ratios[c] * out[coupled_at[c]]
    return out, rcond


@numba.njit(cache=True, error_model="numpy")
def _weighted_solve(  # type: ignore[no-untyped-def]
    dgetrf,
    dgecon,
    dgetrs,
    J,
    D,
    z,
    weights,
    slopes,
    control_of,
    to_joints,
    held,
    free,
    coupled_at,
    rhs_h,
    rhs_task,
):
    """:meth:`CouplingMap.structured_solve` in one compiled call: the coupled ``weights`` and their
    ``slopes`` gathered per coefficient, ``w`` and the ratios ``ρ = λ w' / w``, then
    :func:`_coupled_solve`; the step and the reciprocal condition estimate of ``E``."""
    s = control_of.size
    w = weights[control_of]
    ratios = z[:s] * slopes[control_of] / w
    return _coupled_solve(
        dgetrf, dgecon, dgetrs, J, D, w, ratios, to_joints, held, free, coupled_at, rhs_h, rhs_task
    )


@numba.njit(cache=True, error_model="numpy")
def _free_step(  # type: ignore[no-untyped-def]
    dgetrf, dgecon, dgetrs, J, D, e, z, weights, slopes, control_of, to_joints, held, free, coupled_at
):
    """:meth:`CouplingMap.free_step` in one compiled call: :func:`_weighted_solve` of ``(0, −e)``,
    its free joints' entries and the reciprocal condition estimate of ``E``."""
    s = control_of.size
    rhs_h = np.zeros(s + held.size)
    out, rcond = _weighted_solve(
        dgetrf,
        dgecon,
        dgetrs,
        J,
        D,
        z,
        weights,
        slopes,
        control_of,
        to_joints,
        held,
        free,
        coupled_at,
        rhs_h,
        -e,
    )
    return out[s + free], rcond
