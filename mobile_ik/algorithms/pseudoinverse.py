"""``pseudoinverse``: the Jacobian pseudo-inverse with Levenberg–Marquardt damping.

The standard non-repeatable baseline: ``z ← z − Jᵀ (J Jᵀ + μ I)⁻¹ e``, the damped
minimum-norm (Moore–Penrose, as μ → 0) step on the task error alone; μ adapts per step by
the gain ratio (Nielsen's rule).  It ignores the augmenting map (the drift is reported, not
controlled).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._lapack import LAPACK
from ..kinematics import Evaluation
from ..settings import Status
from ._run import Run, largest_magnitude
from ._steps import damped_least_squares
from .base import Algorithm

if TYPE_CHECKING:
    from . import SolverSettings

FloatArray = NDArray[np.float64]

#: Initial trust radius (largest change of any entry of ``z`` in one step).
_INITIAL_RADIUS = 1.0
#: Initial damping relative to the largest diagonal entry of ``J Jᵀ``.
_INITIAL_DAMPING = 1e-3
#: Damping beyond this (relative to that entry, at least 1): no step decreases the error.
_MAX_DAMPING = 1e12
#: ``|e|`` decreased by less than this share over this many accepted steps: stalled (creeping
#: towards a singular configuration, where the steps that decrease the error are ever shorter).
_SLOW_SHARE, _SLOW_STEPS = 0.01, 10


def pseudoinverse(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """Damped least squares on ``e = K(z) − y_d`` from the last iterate (``z0`` at first), and
    where the problem has obstacles or enforced state bounds, on the penalty coordinate too
    (:meth:`Run.task`): the target is reached with the motion clear of them.

    Each step is also shortened to a trust radius (no entry of ``z`` changes by more than
    it, :data:`_INITIAL_RADIUS` at first, adapted by the gain ratio like μ): a far step of the
    linearised task is wild for the platform and may land in a poor basin.

    Where joint limits are enforced, a joint on its limit that the step would push out is
    held for that step (its column of ``J`` left out): the step is the damped least-squares
    step of the others.

    Ends ``stalled`` when the damping has to grow past all bounds, or when ``|e|`` decreases
    by less than 1 % in :data:`_SLOW_STEPS` accepted steps (a singular configuration,
    rank ``J`` < r, away from the target).
    """
    run.budget = run.evaluations + 4 * settings.max_iterations + 1
    if run.evaluation is None:
        run.accept(run.evaluate(run.problem.z0))
    ev = run.evaluation
    assert ev is not None
    first = run.iterations
    e, J = run.task(ev)
    ee = float(e @ e)
    err = math.sqrt(ee)
    lower, upper = run.box_arrays()
    normal = J @ J.T
    scale = _scale(normal)
    mu, nu = _INITIAL_DAMPING * scale, 2.0
    radius = _INITIAL_RADIUS
    history = [err]
    for _ in range(4 * settings.max_iterations):
        if settings.reached(err) or run.iterations - first >= settings.max_iterations:
            break
        if mu > _MAX_DAMPING * max(scale, 1.0):
            return Status.STALLED, _stalled(f"no damped step decreases the error {err:.3g}", run, ev, normal)
        if len(history) > _SLOW_STEPS and err > (1.0 - _SLOW_SHARE) * history[-1 - _SLOW_STEPS]:
            slow = f"by less than {100 * _SLOW_SHARE:g} % in {_SLOW_STEPS} iterations"
            return Status.STALLED, _stalled(f"the error {err:.3g} decreased {slow}", run, ev, normal)
        d, solved, length, clipped, predicted = damped_least_squares(
            LAPACK["dposv"], normal, J, e, ev.z, lower, upper, mu, radius
        )
        if not solved:  # not positive definite (J Jᵀ + μ I is, in exact arithmetic)
            mu, nu = mu * nu, 2.0 * nu
            continue
        trial = _trial(run, ev.z + d)
        ee_t = math.inf if trial is None else float(trial[1] @ trial[1])
        actual = ee - ee_t
        if trial is not None and predicted > 0 and actual > 0:
            (ev, e, J), ee = trial, ee_t
            err = math.sqrt(ee_t)
            run.accept(ev, error=None if run.constrained else err)
            if run.evaluation is not ev:  # re-evaluated at a tighter tolerance (Run.accept)
                ev = run.accepted
                e, J = run.task(ev)
                ee = float(e @ e)
                err = math.sqrt(ee)
            history.append(err)
            normal = J @ J.T
            scale = _scale(normal)
            rho = actual / predicted
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if rho > 0.75 and clipped:
                radius *= 2.0
            elif rho < 0.25:
                radius = 0.25 * min(radius, length)
        else:
            mu, nu = mu * nu, 2.0 * nu
            radius = 0.5 * min(radius, length)
    if settings.reached(err):
        return Status.CONVERGED, f"converged in {run.iterations} iterations"
    return Status.MAX_ITERATIONS, f"error {err:.3g} after {run.iterations - first} iterations"


def prepare(run: Run, evaluation: Evaluation) -> None:
    """One damped least-squares step at ``evaluation``, discarded: it loads the compiled step
    before the solve is timed (:attr:`mobile_ik.algorithms.Algorithm.prepare`)."""
    J = evaluation.J
    damped_least_squares(LAPACK["dposv"], J @ J.T, J, evaluation.e, evaluation.z, *run.box_arrays(), 1.0, 1.0)


def _scale(normal: FloatArray) -> float:
    """The largest diagonal entry of ``J Jᵀ``, the scale of μ."""
    return largest_magnitude(normal.diagonal())  # its entries are ≥ 0


def _trial(run: Run, z: FloatArray) -> tuple[Evaluation, FloatArray, FloatArray] | None:
    ev = run.attempt(z)
    return None if ev is None else (ev, *run.task(ev))


def _stalled(why: str, run: Run, ev: Evaluation, normal: FloatArray) -> str:
    """The message of a stall: what stopped, at which error, the singular configuration it
    stopped at, and what it means for the user.  The damped least squares stop where ``Jᵀ e``
    vanishes with ``e ≠ 0``: the tool is as near the target as the arm gets from there (an arm
    stretched towards a target beyond its reach), at the task error ``‖e‖`` the result reports.
    Where a penalty is driven too (obstacles, state bounds), the error of ``why`` is task and
    penalty together, and what stands in the way may be an obstacle or a bound."""
    eigenvalues = np.array2string(np.linalg.eigvalsh(normal), precision=3)
    task = math.sqrt(float(ev.e @ ev.e))
    if run.kin.penalty is not None:
        return (
            f"{why} (task and penalty together; task error {task:.3g}) near a "
            f"singular configuration (J Jᵀ has eigenvalues {eigenvalues}): an obstacle or a state "
            "bound stands in the way, or the target is out of reach from this start"
        )
    return (
        f"{why} near a singular configuration (J Jᵀ has eigenvalues {eigenvalues}): "
        f"the target looks out of reach from this start, the tool stopping at task error {task:.3g}; "
        "move the target nearer the arm's reach, or start the platform or the arm nearer it (q0, x0)"
    )


#: ``pseudoinverse``: no option of its own; it steps by the task alone, within the joint limits,
#: clear of the obstacles.
ALGORITHM = Algorithm(
    "pseudoinverse", pseudoinverse, uses_map=False, bounded=True, avoids=True, prepare=prepare
)
