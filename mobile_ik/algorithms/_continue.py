"""One continuation step compiled: a neighbour's solution on the level taken to another target
(docs/design.md §1.13, §4.1).

The targets of a batch that share a start share its level ``H = c``; from a solved neighbour's
``z`` (on the level) the level search's compiled descent (:func:`._descent.descend`: the
trust-region Newton of ``e(λ(x), x) = 0`` over the free joints, every iterate on the level)
reaches the next target's root in a few steps.  :class:`Continuation` holds what every step of
one problem's targets shares — one :class:`~._descent.Descent` at the solve's own integration
accuracy, built once — and :meth:`Continuation.step` runs one target in one compiled call: the
start's task error (the neighbour's ``q(T)`` and joints placed for the new target, no
integration), the descent down to the solve's tolerance, and the root integrated once more with
the extremes of its states tracked (and, where the state bounds are enforced, the penalty
integral of their margins, §1.11), so that the answer's error, ``q(T)``, tool pose and state
extremes are those a solve's evaluation at that accuracy gives (the arm placed by the compiled
chain, Pinocchio's to rounding; where the penalty is zero the integrator's steps are the plain
integration's to the bit).  Python then only judges the answer and builds its
:class:`~mobile_ik.Result`: what a batch's record of it needs, no
:class:`~mobile_ik.Kinematics` nor :class:`~mobile_ik.Problem` made per target.

A continued answer is accepted (:meth:`Continuation.step` returns its result) where the descent
reached ``‖e‖ < tolerance`` within the iteration cap, the answer lies on the level to
:data:`~mobile_ik.settings.REPEATABLE_DRIFT`, the status stays ``converged`` once its joint
limits and state bounds are checked as a solve checks them, and — where the state bounds are
enforced — its motion keeps out of their margins (no penalty, as ``auto`` requires).  Its
iterates are the start and the root: the descent's own iterates are not kept (as the level
search's rough descent's are not, :mod:`.level_search`).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _kernel, _penalty, _placement
from ..limits import violations
from ..problem import Problem
from ..results import Result, Search, outside_bounds
from ..settings import DEFAULT_STARTS, REPEATABLE_DRIFT, SolverSettings, Status
from . import MIN_STEP_BOUND, STEP_GROWTH, _descent, _joint_box, limits_mode
from ._chain import chain_frame
from ._descent import Descent, descent_of
from ._level import Level
from ._run import WORK_BOUND, Run, largest_magnitude, reported_joints
from .level_search import _RULES, EVALUATIONS_PER_ITERATION, distance

__all__ = ["ITERATIONS", "Continuation", "Step", "step"]

FloatArray = NDArray[np.float64]

#: Steps the descent of one continued target may take (the continued answers on Fig. 2's level
#: took 4–7 evaluations; a failed one spends at most :data:`EVALUATIONS_PER_ITERATION` times this).
ITERATIONS = 20


class Step(NamedTuple):
    """What one compiled continuation step did: how its descent ended (:data:`._descent.ROOT`,
    ...), the root's ``z`` (the last iterate where there is none), the evaluations and integrator
    steps it spent, the task error squared at the start and at the root, and at the root the
    tool's orientation and position, ``q(T)``, the extremes of the states (4 × n: min, t_min,
    max, t_max; as :attr:`mobile_ik.kinematics.Evaluation.extremes`) and the penalty integral of
    the enforced state bounds' margins (0 where none is integrated)."""

    status: int
    z: FloatArray
    evaluations: int
    steps: int
    start_error: float
    error: float
    rotation: FloatArray
    position: FloatArray
    q_final: FloatArray
    extremes: FloatArray
    penalty: float


#: A root's integration: the right-hand side (an address, or a penalised one,
#: :func:`mobile_ik._penalty.penalised`) and its initial state.
Final = tuple["int | FloatArray", FloatArray]


def step(
    descent: Descent,
    z: FloatArray,
    q_start: FloatArray,
    limits: tuple[int, float, int, int],
    final: Final,
) -> Step:
    """From ``z`` on the level (a neighbour's answer, whose platform ends at ``q_start``) to the
    target of ``descent`` (module docstring); ``limits``: at most so many steps, down to
    ``‖e‖ < goal``, within so many evaluations and integrator steps; the root integrated again by
    ``final``."""
    iterations, goal, left, work = limits
    rhs, y0 = final
    out = _step(descent, np.array(z, dtype=float), q_start, iterations, goal * goal, left, work, rhs, y0)
    status, root, evaluations, steps, start, error, tool, q_final, extremes, penalty = out
    return Step(
        int(status), root, int(evaluations), int(steps), float(start), float(error),
        tool[:9].reshape((3, 3)), tool[9:12], q_final, extremes, float(penalty),
    )  # fmt: skip


class Continuation:
    """The compiled continuation of one problem's targets (:meth:`of`; module docstring).

    Attributes:
        problem, settings: the problem (its target replaced per step) and the batch's settings.
        level: the level ``c`` every answer keeps.
        mode: how the joint limits are treated (:func:`mobile_ik.algorithms.limits_mode`).
        descent: the compiled descent at the solve's accuracy (its target replaced per step).
        run: a run of the problem, for its map's residual ``H(z) − c``.
    """

    def __init__(
        self,
        problem: Problem,
        settings: SolverSettings,
        level: FloatArray,
        mode: str,
        descent: Descent,
        run: Run,
    ) -> None:
        self.problem, self.settings, self.level, self.mode = problem, settings, level, mode
        self.descent, self.run = descent, run
        self.bounds = problem.state_bounds()
        g = descent.integration
        self._final: Final = (g.rhs, g.y0)
        #: where the state bounds are enforced, the answer's motion must keep out of their margins
        #: (as a solve that keeps within them): its penalty integrated with the root
        self._penalised = mode == "enforce" and problem.penalty(True) is not None
        if self._penalised:
            shapes, bounds = problem.penalty(True)  # type: ignore[misc]
            n, s = problem.platform.n, problem.basis.size
            # its scratch space is this object's: one block's steps run one after another
            rhs = _penalty.penalised(g.rhs, g.mount, g.platform_prm, shapes, bounds, n)
            self._final = (rhs, np.concatenate([g.y0, np.zeros(1 + s)]))
        iterations = min(settings.max_iterations, ITERATIONS)
        budget = EVALUATIONS_PER_ITERATION * iterations
        self._limits = (iterations, settings.tolerance, budget, WORK_BOUND // run._states)

    @classmethod
    def of(cls, problem: Problem, settings: SolverSettings, level: FloatArray) -> Continuation | None:
        """The continuation of ``problem``'s targets on ``level`` with ``settings``, or None where
        the compiled descent does not serve the problem (:func:`._descent.descent_of`).

        Raises:
            IntegrationError: the start cannot be integrated.
        """
        mode = limits_mode(problem, settings)
        # the solve's kinematics without a penalty (the compiled descent's), its step bound set
        # as a solve sets it from the start (mobile_ik.algorithms.solve)
        kin = problem.kinematics(rtol=settings.rtol, atol=settings.atol)
        steps = kin.evaluate(problem.z0).steps
        kin.max_steps = min(kin.max_steps, max(MIN_STEP_BOUND, STEP_GROWTH * steps))
        box = _joint_box(problem) if mode == "enforce" else None
        run = Run(problem, kin, problem.map, level, None, box=box)  # type: ignore[arg-type]
        descent = descent_of(Level(run), kin, kin, _RULES)
        return None if descent is None else cls(problem, settings, level, mode, descent, run)

    def step(self, problem: Problem, start: Result, origin: int) -> Result | None:
        """``problem``'s answer continued from ``start``'s (the answer of input ``origin``, on the
        level), as if ``problem`` were solved with the settings; None where it is not accepted
        (module docstring)."""
        began = time.perf_counter()
        descent = self.descent._replace(target=np.array(problem.task.position, dtype=float))
        z0 = start.z
        found = step(descent, z0, start.q_final, self._limits, self._final)
        tolerance = self.settings.tolerance
        if found.status != _descent.ROOT or not found.error < tolerance * tolerance or found.penalty > 0.0:
            return None
        z = found.z
        drift = [largest_magnitude(self.run.h_residual(z0)), largest_magnitude(self.run.h_residual(z))]
        if drift[1] > REPEATABLE_DRIFT:
            return None
        x = reported_joints(problem, z)
        limits = (
            ()
            if self.mode == "ignore"
            else violations(problem.arm, problem.platform, x, found.extremes, self.bounds)
        )
        how = f"continued from input {origin}'s solution on the start's level"
        message = f"{how}: converged in one compiled descent ({found.evaluations} evaluations)"
        status, message = outside_bounds(
            Status.CONVERGED, message, self.mode, limits, avoided=self._penalised
        )
        if status is not Status.CONVERGED:
            return None
        budget = self.settings.search_starts or DEFAULT_STARTS
        errors = np.sqrt([found.start_error, found.error])
        s = problem.basis.size
        return Result(
            status=status,
            iterations=1,
            error=float(errors[1]),
            error_history=errors,
            lam=z[:s].copy(),
            x=x,
            q_final=found.q_final,
            manifold_drift=max(drift),
            drift_history=np.array(drift),
            iterates=np.array([z0, z]),
            message=message,
            events=(),
            seconds=time.perf_counter() - began,
            problem=problem,
            settings=self.settings,
            position_error=problem.task.position_error(found.position),
            orientation_error=problem.task.orientation_error(found.rotation),
            limits=limits,
            limits_mode=self.mode,
            search=Search(0, 1, budget, distance(problem, z, problem.z0), f"{how}: no search", origin),
        )


# -- compiled ---------------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def _error_at(d, state, x, tool):  # type: ignore[no-untyped-def]
    """The task error squared of the tool placed at the platform's final ``state`` (``q(T)``
    first) and the joints ``x`` (:func:`._descent._screen`'s placement); its orientation and
    position into ``tool`` (12: ``R`` row by row, then ``y``)."""
    g, ch = d.integration, d.chain
    n = g.y0.size // (1 + d.control_of.size)
    R, local, jac, none = np.empty((3, 3)), np.empty(3), np.empty((6, x.size)), np.empty((6, 0))
    chain_frame(
        x, ch.kinds, ch.axes, ch.rotations, ch.translations, ch.parents, ch.columns, ch.base,
        ch.tip_joint, ch.tip_rotation, ch.tip_translation, R, local, jac,
    )  # fmt: skip
    out = np.empty(12 + 6 * n)
    _placement.finish(g.mount, state, g.platform_prm, g.offset, R, local, none, n, 0, out)
    e, change = np.empty(d.r), np.empty((6, 6))
    _descent._task(d, out[:9].reshape((3, 3)), out[9:12], e, change)
    tool[:] = out[:12]
    return e @ e


@numba.njit(cache=True, error_model="numpy")
def _step(d, z, q_start, iterations, goal, left, work, rhs, y0):  # type: ignore[no-untyped-def]
    """:func:`step`, compiled: the start's error, the descent (:func:`._descent._descend`) and the
    root integrated again by ``rhs`` from ``y0`` with its states' extremes tracked.  Returns
    ``(status, z, evaluations, steps, start error², root error², tool (12), q(T), extremes,
    penalty)``; the penalty is the state after ``(q, vec S)`` where ``y0`` has one."""
    g, s = d.integration, d.control_of.size
    n = g.y0.size // (1 + s)
    tool, q_final, extremes = np.empty(12), np.full(n, np.nan), np.full((4, n), np.nan)
    start = _error_at(d, q_start, z[s:], tool)
    status, root, evaluations, steps, _, error = _descent._descend(d, z, iterations, goal, left, work)
    penalty = 0.0
    if status == _descent.ROOT:
        prm = g.prm.copy()
        prm[g.lam_at :] = root[:s]
        state, ok, charged = _kernel.integrate_tracked(
            rhs, y0, g.horizon, prm, np.empty(g.work_size), g.rtol, g.atol, g.max_steps, extremes,
            np.empty(0), np.empty((0, 0)),
        )  # fmt: skip
        evaluations += 1
        steps += charged if ok == _kernel.OK else g.max_steps
        if ok != _kernel.OK:  # the penalised integration may need more steps than the plain one
            return _descent.UNUSABLE, root, evaluations, steps, start, error, tool, q_final, extremes, penalty
        error = _error_at(d, state, root[s:], tool)
        q_final[:] = state[:n]
        if y0.size > g.y0.size:
            penalty = state[n + n * s]
    return status, root, evaluations, steps, start, error, tool, q_final, extremes, penalty
