"""The mobile manipulator's kinematics: ``K(λ, x)`` and ``J = [C S(T), D]`` from one
integration (eqs. 2–4, docs/design.md §1), and an independent simulation for checks and drawing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import _kernel, _penalty, _placement
from ._stacked import integrate_stacked
from .controls import FourierBasis
from .errors import MobileIKError
from .manipulator import MobileManipulator
from .settings import DEFAULT_ATOL, DEFAULT_RTOL
from .tasks import Task

if TYPE_CHECKING:
    from .problem import Problem

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_RTOL",
    "MAX_STEPS",
    "SIMULATE_MAX_STEPS",
    "VERIFY_TOLERANCE",
    "Evaluation",
    "Integration",
    "IntegrationError",
    "Kinematics",
    "MobileManipulator",
    "Residual",
    "simulate",
    "simulate_stacked",
    "simulate_states",
]

FloatArray = NDArray[np.float64]

#: Steps one evaluation's integration may take at most (see :attr:`Kinematics.max_steps`).
MAX_STEPS = 100_000

#: rtol = atol of the independent re-integration by :func:`simulate` (SciPy DOP853).
VERIFY_TOLERANCE = 1e-13
#: Steps :func:`simulate` may take before it gives up, so that a loaded result cannot make it
#: run long (a step of SciPy's DOP853 costs about 0.3 ms: 20,000 are about 6 s).  A result whose
#: controls need more cannot be re-checked: :func:`mobile_ik.verify` gives NaN.
SIMULATE_MAX_STEPS = 20_000


#: No stops: the integrator's steps are its step-size control's alone.
_NO_STOPS, _NO_SAMPLES = np.empty(0), np.empty((0, 0))
#: No extremes tracked; no joint columns (:meth:`Kinematics.residual`'s placement alone).
_NO_EXTREMES, _NO_JOINTS = np.empty((4, 0)), np.empty((6, 0))


class IntegrationError(MobileIKError):
    """The platform could not be integrated over the horizon (blow-up or step underflow)."""


class Evaluation(NamedTuple):
    """Everything one evaluation at ``z = (λ, x)`` computed; nothing recomputes it.

    Immutable, its arrays read-only (:meth:`Kinematics.evaluate` makes them so); a named tuple
    rather than a dataclass because one is built per evaluation of ``K`` (about 2 µs less).

    Attributes:
        z: the endogenous configuration ``(λ, x)``.
        y: ``K(z)``, the tool position at time T (world frame), shape (3,).
        e: the task error at time T, shape (r,): ``y − y_d`` for a position task,
            ``log6(T_d⁻¹ T)`` for a pose task (:class:`mobile_ik.tasks.Task`).
        J: its analytic Jacobian ``∂e/∂z = [C S(T), D]``, shape (r, s + p) (eq. 3).
        q_final: platform state ``q(T)``.
        S: sensitivity ``∂q(T)/∂λ``, shape (n, s).
        C: ``∂e/∂q`` at ``q(T)``, shape (r, n).
        D: ``∂e/∂x``, shape (r, p).
        steps: integrator steps taken.
        rotation: the tool orientation at time T (world frame), 3 × 3.
        extremes: the least and greatest value of each platform state over the integrator's
            steps and when (rows: min, t_min, max, t_max), 4 × n.
        penalty: the penalty integral ``ξ(T)`` of obstacles and enforced state bounds
            (docs/design.md §1.11); 0 where there is none, or the motion keeps clear of them.
        penalty_gradient: ``∂ξ(T)/∂z``, shape (s + p,) (zero for the joints); None where the
            kinematics carry no penalty.
    """

    z: FloatArray
    y: FloatArray
    e: FloatArray
    J: FloatArray
    q_final: FloatArray
    S: FloatArray
    C: FloatArray
    D: FloatArray
    steps: int
    rotation: FloatArray
    extremes: FloatArray
    penalty: float = 0.0
    penalty_gradient: FloatArray | None = None


class Residual(NamedTuple):
    """The task error alone at ``z = (λ, x)`` (:meth:`Kinematics.residual`): what a screening of
    many points needs, from an integration of ``q`` without its sensitivity.

    Attributes:
        z: the endogenous configuration ``(λ, x)``.
        y: ``K(z)``, the tool position at time T (world frame).
        e: the task error at time T, shape (r,) (as :attr:`Evaluation.e`).
        q_final: platform state ``q(T)``.
        steps: integrator steps taken.
    """

    z: FloatArray
    y: FloatArray
    e: FloatArray
    q_final: FloatArray
    steps: int


class Integration(NamedTuple):
    """The compiled integration's inputs of one :class:`Kinematics` (:meth:`Kinematics.integration`):
    the right-hand side's and the mount's addresses, the initial state ``(q0, vec S = 0)``, the
    horizon, the parameter vector (λ from ``lam_at`` on), the scratch size, the tolerances and
    step bound, the platform's parameters and the mount offset."""

    rhs: int
    y0: FloatArray
    horizon: float
    prm: FloatArray
    lam_at: int
    work_size: int
    rtol: float
    atol: float
    max_steps: int
    mount: int
    platform_prm: FloatArray
    offset: FloatArray


class Kinematics:
    """Kinematics of a mobile manipulator over the horizon of a control basis.

    The inputs are validated once, by :class:`mobile_ik.Problem`; build it with
    :meth:`mobile_ik.Problem.kinematics`.  One object may be evaluated from several threads
    at once: an evaluation keeps its scratch space to itself.

    Args:
        manipulator: platform, mount and arm.
        basis: the control basis (its ``m`` equals the platform's).
        q0: initial platform state.
        task: the target at time T (its error and Jacobian are evaluated).
        rtol: relative local-error tolerance of the integrator.
        atol: absolute local-error tolerance of the integrator.
        penalty: ``(shapes, bounds)``: the obstacles (rows of :func:`mobile_ik.obstacles.packed`)
            and the state bounds (rows ``(state index, lower, upper)``) whose penalty integral
            is integrated with the platform (:attr:`Evaluation.penalty`); None: none.
        bodies: the whole-body penalty, ``bodies(kinematics, z) → (ξ_b, ∂ξ_b/∂z)``, added to the
            penalty integral (:class:`mobile_ik.collision_penalty.BodyPenalty`; only with a
            ``penalty``); None: none.
    """

    def __init__(
        self,
        manipulator: MobileManipulator,
        basis: FourierBasis,
        q0: Sequence[float] | FloatArray,
        *,
        task: Task,
        rtol: float = DEFAULT_RTOL,
        atol: float = DEFAULT_ATOL,
        penalty: tuple[FloatArray, FloatArray] | None = None,
        bodies: Callable[[Kinematics, FloatArray], tuple[float, FloatArray]] | None = None,
    ) -> None:
        platform = manipulator.platform
        self.manipulator = manipulator
        self.platform = platform
        self.arm = manipulator.arm
        self.basis = basis
        self.q0 = np.asarray(q0, dtype=float)
        self.task = task
        self.mount = manipulator.mount
        self.rtol = float(rtol)
        self.atol = float(atol)
        #: steps an integration may take before it fails (:class:`IntegrationError`); a solve
        #: lowers it to a multiple of the steps at its start, so that controls that grew wild
        #: end the solve instead of costing seconds per evaluation
        self.max_steps = MAX_STEPS
        n, s = platform.n, basis.size
        self.penalty = penalty
        self.bodies = bodies if penalty is not None else None
        self._y0 = np.zeros(n + n * s + (0 if penalty is None else 1 + s))
        self._y0[:n] = self.q0
        head = [basis.omega, float(s), *map(float, basis.harmonics)]
        self._prm = np.concatenate([head, platform.parameter_vector, np.zeros(s)])
        self._lam_at = len(head) + platform.parameter_vector.size
        self._work_size = s + platform.m + n * platform.m + n * n
        # the compiled right-hand side, unrolled for this basis, and the mount pose: by address
        rhs, mount = platform.kernels_for(basis.harmonics)
        self._rhs, self._mount = int(rhs.address), int(mount.address)
        self._rhs_states = int(platform.rhs_states_for(basis.harmonics).address)
        # private, writable copies: a read-only array is another type to numba, and another
        # compilation of the kernel could round differently (a solve must repeat bit for bit)
        self._platform_prm = np.array(platform.parameter_vector, dtype=float)
        self._offset = np.array(self.mount, dtype=float)
        self._horizon = float(basis.horizon)
        self._n, self._s, self._r = n, s, task.r
        self._penalised = (
            None
            if penalty is None
            else _penalty.penalised(self._rhs, self._mount, self._platform_prm, *penalty, n)
        )

    def integration(self, states_only: bool = False) -> Integration:
        """What the compiled integration of an evaluation takes (:meth:`_run`, then
        :func:`mobile_ik._placement.finish`), for a compiled caller that evaluates ``K`` and ``J``
        itself (the level search's descent, :mod:`mobile_ik.algorithms._descent`); the arrays are
        copies.  None of the penalty: a caller needs kinematics without one.  ``states_only``:
        :meth:`residual`'s integration, ``q`` alone by the platform's states-only right-hand side."""
        n = self._n if states_only else self._n * (1 + self._s)
        return Integration(
            self._rhs_states if states_only else self._rhs,
            self._y0[:n].copy(),
            self._horizon,
            self._prm.copy(),
            self._lam_at,
            self._work_size,
            self.rtol,
            self.atol,
            self.max_steps,
            self._mount,
            self._platform_prm.copy(),
            self._offset.copy(),
        )

    @property
    def s(self) -> int:
        """Number of control coefficients."""
        return self.basis.size

    @property
    def p(self) -> int:
        """Number of arm joints."""
        return self.arm.p

    @property
    def r(self) -> int:
        """Task dimension: 3 (position) or 6 (pose)."""
        return self.task.r

    def split(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``z ↦ (λ, x)``."""
        return z[: self.s], z[self.s :]

    def tool(self, q: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``k(q, x)`` with ``C = ∂k/∂q`` and ``D = ∂k/∂x`` (see :class:`MobileManipulator`)."""
        return self.manipulator.tool(q, x)

    def integrate(self, lam: FloatArray) -> tuple[FloatArray, FloatArray, int]:
        """``q(T)`` and ``S(T) = ∂q(T)/∂λ`` under ``u = P(t) λ``.

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        q_final, S, steps, _ = self.integrate_tracked(lam)
        return q_final, S, steps

    def integrate_tracked(self, lam: FloatArray) -> tuple[FloatArray, FloatArray, int, FloatArray]:
        """:meth:`integrate`, and the extremes of ``q(t)`` over the integrator's steps: a 4 × n
        array of the least value of each state, when, the greatest and when.

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        state, steps, extremes = self._integrate(lam)
        n, s = self._n, self._s
        # ``state`` is a fresh array: its two views are handed out without copying
        return state[:n], state[n : n + n * s].reshape(n, s), steps, extremes

    def _integrate(self, lam: FloatArray) -> tuple[FloatArray, int, FloatArray]:
        """``(q(T), vec S(T))`` in one array (then ``ξ(T)`` and ``∂ξ/∂λ`` where there is a
        penalty), the steps and the extremes (:meth:`integrate_tracked`)."""
        extremes = np.empty((4, self._n))
        rhs: Any = self._rhs
        if self._penalised is not None:  # scratch space of its own: evaluations may run in threads
            rhs = self._penalised.copy()
        state, steps = self._run(rhs, self._y0, lam, extremes)
        return state, steps, extremes

    def _run(
        self,
        rhs: Any,
        y0: FloatArray,
        lam: FloatArray,
        extremes: FloatArray,
        stops: FloatArray = _NO_STOPS,
        at_stops: FloatArray = _NO_SAMPLES,
    ) -> tuple[FloatArray, int]:
        """The compiled integration of ``rhs`` from ``y0`` under ``u = P(t) λ`` over the horizon
        (:func:`mobile_ik._kernel.integrate_tracked`): the final state and the steps.

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        prm = self._prm.copy()
        prm[self._lam_at :] = lam
        state, status, steps = _kernel.integrate_tracked(
            rhs,
            y0,
            self._horizon,
            prm,
            np.empty(self._work_size),
            self.rtol,
            self.atol,
            self.max_steps,
            extremes,
            stops,
            at_stops,
        )
        if status != _kernel.OK:
            raise self._failure(status)
        return state, steps

    def sample(self, lam: FloatArray, times: FloatArray) -> FloatArray:
        """The platform's states ``q(t)`` at ``times`` (increasing, in ``[0, T]``) under
        ``u = P(t) λ``, by the compiled integrator with its steps ending at each time: a dense
        sampling of the motion (the clearance a result reports), shape (len(times), n).

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        stops = np.ascontiguousarray(times, dtype=float)
        out = np.empty((stops.size, self._n))
        self._run(self._rhs, self._y0[: self._n * (1 + self._s)], lam, _NO_EXTREMES, stops, out)
        return out

    def sample_sensitivities(self, lam: FloatArray, times: FloatArray) -> FloatArray:
        """:meth:`sample` with the sensitivity: ``(q(t), vec S(t))`` at ``times``, shape
        (len(times), n + n·s), ``S`` row-major (n × s)."""
        stops = np.ascontiguousarray(times, dtype=float)
        size = self._n * (1 + self._s)
        out = np.empty((stops.size, size))
        self._run(self._rhs, self._y0[:size], lam, _NO_EXTREMES, stops, out)
        return out

    def _failure(self, status: int) -> IntegrationError:
        reason = {
            _kernel.TOO_SMALL_STEP: "the step size underflowed",
            _kernel.TOO_MANY_STEPS: f"more than {self.max_steps} steps were needed",
        }.get(status, "the state became non-finite")
        return IntegrationError(f"platform integration failed: {reason}")

    def evaluate(self, z: Sequence[float] | FloatArray) -> Evaluation:
        """Evaluate ``K``, the task error, ``J`` and their parts at ``z = (λ, x)``.

        The compiled integration (:meth:`integrate_tracked`), Pinocchio's placement of the
        arm in the mount frame, then one compiled call (:func:`mobile_ik._placement.finish`)
        places the tool at ``q(T)`` and forms ``[C S, D]``; a pose task turns that motion into
        the rate of its error (:meth:`mobile_ik.tasks.Task.linearised`).

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        z = np.array(z, dtype=float)  # the evaluation owns its z
        s, n, r = self._s, self._n, self._r
        state, steps, extremes = self._integrate(z[:s])
        rotation, local, jac = self.manipulator.arm_frame(z[s:])
        p = jac.shape[1]
        # R, y, C, D and J in one array, made read-only once written: the views cut from it
        # share its flag (one allocation and one flag for the five)
        tool = np.empty(_placement.room(n, s, p, r))
        _placement.finish(
            self._mount, state, self._platform_prm, self._offset, rotation, local, jac, n, s, tool
        )
        for array in (z, state, extremes, tool):
            array.setflags(write=False)
        R, y, C, D, J = _placement.parts(tool, n, s, p, r)
        e, change = self.task.linearised(R, y)
        e.setflags(write=False)
        if change is not None:  # ndarray.dot: the same BLAS product as @, in about half the time
            C, D, J = change.dot(C), change.dot(D), change.dot(J)
            for array in (C, D, J):
                array.setflags(write=False)
        penalty, gradient = 0.0, None
        if self.penalty is not None:
            penalty = float(state[n + n * s])
            gradient = np.zeros(s + p)
            gradient[:s] = state[n + n * s + 1 :]
            if self.bodies is not None:  # the arm's links and the platform's body (§1.11)
                extra, rate = self.bodies(self, z)
                penalty += extra
                gradient += rate
            gradient.setflags(write=False)
        # positional: by keyword, a named tuple is built in about 1 µs more
        return Evaluation(
            z,
            y,
            e,
            J,
            state[:n],
            state[n : n + n * s].reshape(n, s),
            C,
            D,
            steps,
            R,
            extremes,
            penalty,
            gradient,
        )

    def residual(self, z: Sequence[float] | FloatArray) -> Residual:
        """The task error at ``z = (λ, x)`` without its Jacobian: ``q`` alone is integrated
        (``n`` states instead of ``n (1 + s)``, the platform's states-only right-hand side,
        :meth:`mobile_ik.Platform.rhs_states_for`), the arm placed without its Jacobian.

        Its integrator's steps are controlled on ``q`` alone, so ``q(T)`` agrees with
        :meth:`evaluate`'s to the tolerances, not bit for bit.  The penalty of obstacles and
        state bounds is not integrated, nor are the extremes of ``q(t)`` tracked: a screening
        of candidates, whose chosen ones are evaluated in full.

        Raises:
            IntegrationError: when the integration blows up or its step underflows.
        """
        z = np.array(z, dtype=float)
        s, n = self._s, self._n
        state, steps = self._run(self._rhs_states, self._y0[:n], z[:s], _NO_EXTREMES)
        rotation, local = self.manipulator.arm_placement(z[s:])
        # the compiled finish with no coefficients and no joints: the tool's placement alone
        tool = np.empty(_placement.room(n, 0, 0, 0))
        _placement.finish(
            self._mount, state, self._platform_prm, self._offset, rotation, local, _NO_JOINTS, n, 0, tool
        )
        R, y = tool[:9].reshape(3, 3), tool[9:12]  # its head (:func:`mobile_ik._placement.parts`)
        e = self.task.residual(R, y)
        return Residual(z, y, e, state, steps)  # positional, as Evaluation

    def residuals(self, zs: FloatArray) -> list[Residual | None]:
        """:meth:`residual` at each row of ``zs`` (k × (s + p)): the platform integrated for them
        all in one compiled call (:func:`mobile_ik._kernel.integrate_many`) and the tools placed
        in another (:func:`mobile_ik._placement.finish_many`), Pinocchio placing the arm for each
        row; the same numbers as :meth:`residual` row by row (tested bit for bit), at about a
        third less than its cost for a screening of many.

        Returns:
            One :class:`Residual` per row, or None for a row whose integration failed (it blew up,
            its step underflowed or it took more than :attr:`max_steps` steps).
        """
        zs = np.array(zs, dtype=float, ndmin=2)
        s, n, k = self._s, self._n, zs.shape[0]
        prm = self._prm.copy()
        states, status, steps = _kernel.integrate_many(
            self._rhs_states,
            self._y0[:n],
            self._horizon,
            prm,
            self._lam_at,
            np.ascontiguousarray(zs[:, :s]),
            np.empty(self._work_size),
            self.rtol,
            self.atol,
            self.max_steps,
        )
        rotations, locals_ = np.empty((k, 3, 3)), np.empty((k, 3))
        for row, x in enumerate(zs[:, s:]):
            rotations[row], locals_[row] = self.manipulator.arm_placement(x)
        R, y = np.empty((k, 3, 3)), np.empty((k, 3))
        _placement.finish_many(
            self._mount, states, self._platform_prm, self._offset, rotations, locals_, R, y
        )
        error, ok = self.task.residual, _kernel.OK
        # row by row (the views indexing gives), the counts read once as Python ints
        return [
            Residual(z, y_k, error(R_k, y_k), q, count) if code == ok else None
            for z, y_k, R_k, q, count, code in zip(zs, y, R, states, steps.tolist(), status.tolist())
        ]

    def __call__(self, z: Sequence[float] | FloatArray) -> FloatArray:
        """``K(z)``, the tool position at time T."""
        return self.evaluate(z).y


def simulate(
    problem: Problem,
    z: Sequence[float] | FloatArray,
    times: FloatArray | int = 101,
    *,
    tolerance: float = VERIFY_TOLERANCE,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Platform and tool trajectories at ``z = (λ, x)``, integrated independently of the solver
    (:func:`simulate_states`, the tool placed at every sample).

    Returns:
        ``(t, q(t), y(t))`` with shapes (k,), (k, n), (k, 3).

    Raises:
        IntegrationError: as :func:`simulate_states`.
    """
    t, qs = simulate_states(problem, z, times, tolerance=tolerance)
    return t, qs, problem.manipulator.tool_positions(qs, np.asarray(z, dtype=float)[problem.basis.size :])


def simulate_states(
    problem: Problem,
    z: Sequence[float] | FloatArray,
    times: FloatArray | int = 101,
    *,
    tolerance: float = VERIFY_TOLERANCE,
) -> tuple[FloatArray, FloatArray]:
    """The platform's trajectory at ``z = (λ, x)``, integrated independently of the solver.

    ``q̇ = G(q) P(t) λ`` is integrated by SciPy's DOP853 from the plain-Python vector
    fields (no part of the compiled kernel), the tool placed by :class:`MobileManipulator`.
    The integration is bounded (:data:`SIMULATE_MAX_STEPS` steps).

    Args:
        problem: the problem (platform, arm, mount, controls, ``q0``).
        z: the endogenous configuration ``(λ, x)``.
        times: sample times in ``[0, T]``, or their number (evenly spaced).
        tolerance: rtol = atol of the integration.

    Returns:
        ``(t, q(t))`` with shapes (k,), (k, n).

    Raises:
        IntegrationError: non-finite ``z`` or times, or an integration that fails or
            needs more than :data:`SIMULATE_MAX_STEPS` steps.
    """
    from ._scipy import DOP853  # SciPy's, without the rest of scipy.integrate

    z = np.asarray(z, dtype=float)
    basis, platform = problem.basis, problem.platform
    horizon = basis.horizon
    t = np.linspace(0.0, horizon, times) if isinstance(times, int) else np.asarray(times, dtype=float)
    if not (np.isfinite(z).all() and np.isfinite(t).all()):
        raise IntegrationError("cannot simulate a non-finite configuration or time")
    if t.size and (t.min() < 0.0 or t.max() > horizon or np.any(np.diff(t) < 0)):
        raise IntegrationError(f"sample times must increase within [0, T = {horizon:g}]")
    lam = z[: basis.size]

    def rhs(time: float, q: FloatArray) -> FloatArray:
        try:
            return platform.G(q) @ basis.controls(lam, time)
        except (ValueError, OverflowError):  # a blow-up inside a step: a plugin's math.cos(inf)
            return np.full(platform.n, np.nan)

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a blow-up: an error below
        return t, _integrate(
            problem, DOP853(rhs, 0.0, problem.q0, horizon, rtol=tolerance, atol=tolerance), t
        )


def simulate_stacked(
    problems: Sequence[Problem],
    lams: FloatArray,
    times: FloatArray,
    *,
    tolerance: float = VERIFY_TOLERANCE,
    columns: Sequence[int] | None = None,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """:func:`simulate_states` of many problems of one platform (class and parameters) and one
    control basis at once: their states stacked into one integration (:mod:`mobile_ik._stacked`,
    SciPy's DOP853 per problem, in lock-step), the plain vector fields evaluated over the stack
    (the platform's :meth:`~mobile_ik.Platform.G` of a stack of states; it must broadcast,
    :attr:`~mobile_ik.Platform.G_broadcasts`).  Each problem's integration takes the steps
    :func:`simulate_states` takes on it alone; one that fails (a blow-up, a step underflow, more
    than :data:`SIMULATE_MAX_STEPS` steps) is NaN and leaves the others alone.

    Args:
        problems: the problems, each its ``q0``; their platform and basis are the first's.
        lams: the control coefficients λ of the configurations, one row per problem (the
            joints do not move the platform: problems of several arms may share a stack).
        times: sample times increasing in ``[0, T]``.
        tolerance: rtol = atol of the integration.
        columns: the states sampled at every time (default all); all are at the last time.

    Returns:
        ``(q(t), q(times[-1]), ok)``: shapes (N, len(times), len(columns)), (N, n) (NaN where
        not ok) and (N,).
    """
    basis, platform = problems[0].basis, problems[0].platform
    coefficients = np.ascontiguousarray(np.asarray(lams, dtype=float).T)
    y0 = np.array([problem.q0 for problem in problems], dtype=float).T

    def field(t: FloatArray, q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        """``G(q) u`` for the stacked states ``q`` (n, M), ``G`` (n, m, M) as a view."""
        every = index.size == coefficients.shape[1]  # all running: index is 0 … N − 1
        u = basis.controls_stacked(coefficients if every else coefficients[:, index], t)
        G = platform.G(q.T).transpose(1, 2, 0)
        out = G[:, 0] * u[0]
        for j in range(1, u.shape[0]):
            out += G[:, j] * u[j]
        return out

    picked = None if columns is None else np.asarray(columns, dtype=np.intp)
    states, last, ok = integrate_stacked(
        field,
        y0,
        basis.horizon,
        np.asarray(times, dtype=float),
        tolerance=tolerance,
        max_steps=SIMULATE_MAX_STEPS,
        columns=picked,
    )
    return states, last, ok & np.isfinite(coefficients).all(axis=0)


def _integrate(problem: Problem, solver: Any, t: FloatArray) -> FloatArray:
    """:func:`simulate_states`' steps of ``solver`` through the sample times ``t``: ``q`` there."""
    qs = np.empty((t.size, problem.platform.n))
    k = 0
    while k < t.size and t[k] <= 0.0:
        qs[k] = problem.q0
        k += 1
    for _ in range(SIMULATE_MAX_STEPS):
        if k == t.size:
            break
        message = solver.step()
        if solver.status == "failed" or not np.isfinite(solver.y).all():
            raise IntegrationError(f"platform integration failed: {message or 'non-finite state'}")
        end = int(np.searchsorted(t, solver.t, side="right"))
        if end > k:  # the samples within this step, in one call of its interpolant
            qs[k:end] = solver.dense_output()(t[k:end]).T
            k = end
    else:
        raise IntegrationError(f"platform integration needed more than {SIMULATE_MAX_STEPS} steps")
    return qs
