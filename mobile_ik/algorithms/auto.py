"""``auto``, the default: the repeatable solution where one is found, else the least drift.

1. ``newton`` from ``z0`` (:mod:`.newton`), impatient: where it converges, the solution lies
   on the initial invariant manifold (repeatable).  It gives up at its first accepted step
   that decreases ``‖F‖²`` by less than 5 % (no sign of quadratic convergence) instead of
   creeping towards the local minimum of ``‖F‖`` where it would stall.  A solution whose
   platform leaves an enforced state bound counts as stalled.
2. Otherwise the search of the start's level (:mod:`.level_search`), first from where Newton
   stopped, put on the level: the nearest solution it finds is the answer.
3. Where it finds none, ``pseudoinverse`` reaches the target (:mod:`.pseudoinverse`) from where
   Newton stopped (near the manifold, often near the target), or failing that from ``z0``, or
   from the search's closest point, or from other controls (where obstacles or state bounds are
   avoided) and other joints (the target may lie on another branch of the arm: :func:`_other_starts`);
   and from there the solution of least drift is sought —
   ``min ½‖h‖²``, ``h = H(z) − H(z0)``, subject to ``K(z) = y_d`` — by constrained
   Gauss–Newton (SQP) steps: each solves

       [DHᵀDH + μI   Jᵀ] [d]   [−DHᵀh]
       [J            0 ] [ν] = [  −e ]

   (the least-squares step on ``h`` whose task change cancels ``e`` to first order), with
   the damping μ adapted by the gain ratio and steps accepted on the exact-penalty merit
   ``½‖h‖² + σ‖e‖``.  Where a repeatable solution is near, ``h → 0`` and the step is the
   Newton step on ``F`` (quadratic); otherwise the iteration ends where ``½‖h‖²`` has
   settled near the target, where the merit stops decreasing, or after six rejected steps
   in a row — a stationary point (``J̄`` singular there).  Minimum-norm Gauss–Newton steps
   then bring the task error below the tolerance; where they fail, or found no less drift, the
   pseudo-inverse's solution is kept.
4. Where that is not repeatable, the least-drift point and its iterate after
   :data:`LEAST_DRIFT_LEAD` iterations are put on the level and descended from (a search of
   the given starts only, with one block of the design's nearer starts where one leads to a
   solution); where neither does, the least-drift point is the answer, and the message says so
   ("no solution on the start's level found in N starts").

Where the problem checks whole-body collisions (:attr:`mobile_ik.Problem.collides`), these phases
run first as if it had no obstacles, then as if only the footprint were checked, and the first
answer whose motion keeps :data:`FREE_MARGIN` from everything at the dense check is the answer;
only where both are refused do they run with the whole-body penalty (:func:`_free_first`,
docs/design.md §1.11): an avoiding evaluation costs 20–35 obstacle-free ones.

Searching before the pseudo-inverse and the least drift spares them wherever the level holds a
solution the search finds (docs/design.md §1.10 has the figures).

The result says how repeatable it is (``final_drift``, ``repeatable``: ≤ 1e-9) and how hard
it looked (``search``: a :class:`~mobile_ik.results.Search` with no starts where Newton or the
least-drift search was already repeatable).  What each phase costs is in docs/design.md §1.7
and §1.10.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import replace
from functools import partial
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._lapack import LAPACK
from ..kinematics import Evaluation
from ..obstacles import MARGIN
from ..results import Search
from ..settings import REPEATABLE_DRIFT, Status
from ._design import design_ranges, halton
from ._run import Run, StopError, largest_magnitude, reported_joints
from ._steps import least_drift_step
from .base import Algorithm
from .level_search import budget_of, distance, search
from .level_search import prepare as prepare_level_search
from .newton import newton
from .pseudoinverse import prepare as prepare_pseudoinverse
from .pseudoinverse import pseudoinverse

if TYPE_CHECKING:
    from . import SolverSettings

#: The least clearance (metres, the dense check's, every body and the footprint) at which the
#: obstacle-free or footprint-only answer is taken where the problem checks whole-body collisions
#: (:func:`_free_first`): half the footprint's margin (a footprint-only answer keeps about that
#: margin); the re-check at 2,001 instants may find up to a quarter of a step of the solver's
#: samples less between them (a millimetre at the benchmark's speeds).
FREE_MARGIN = MARGIN / 2.0
#: Iterations of each Newton phase (it converges in a handful where it converges).
NEWTON_ITERATIONS = 30
#: Starts of other controls the pseudo-inverse may try where obstacles or state bounds stopped it.
RESTARTS = 8
#: Starts of other joints (λ0's controls) it tries where every pseudo-inverse before stalled: the
#: target may lie on another branch of the arm (elbow, wrist) than the start's.
JOINT_RESTARTS = 8
#: Iterations of each of those pseudo-inverses (where one converges it does in tens).
RESTART_ITERATIONS = 60
#: Iterations of the least-drift search.
LEAST_DRIFT_ITERATIONS = 60
#: The least-drift search's iterate after this many iterations (where it has not ended by then)
#: is a start on the level beside its end point (docs/design.md §1.10).
LEAST_DRIFT_LEAD = 6
#: The least-drift search ends when the merit decreases by less than this share in a step
#: this many times in a row, or when ``½‖h‖²`` does by less than ``_SETTLED`` this many
#: times in a row while the task error is below ``_POLISHABLE`` (metres; the polish's
#: Gauss–Newton steps remove such an error in one or two steps, the drift stays put).
_FLAT, _FLAT_STEPS = 1e-3, 3
_SETTLED, _SETTLED_STEPS, _POLISHABLE = 0.01, 2, 1e-3
#: The least-drift search's damping starts at this share of the largest diagonal entry of
#: ``DHᵀDH`` (Nielsen's τ for a start away from the solution) and it gives up after this
#: many rejected steps in a row.
_INITIAL_DAMPING, _REJECTIONS = 1e-3, 6
#: Minimum-norm steps that polish the task error at the end.
_POLISH_STEPS = 8

Phase = Callable[[Run, "SolverSettings"], tuple[Status, str]]
FloatArray = NDArray[np.float64]


def auto(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """Newton; if it stalls, the least drift along the target, and the search of the start's level
    from there where that is not repeatable (module docstring); where the problem checks
    whole-body collisions, the obstacle-free answer first (:func:`_free_first`)."""
    if run.problem.collides and run.constrained:
        return _free_first(run, settings)
    ended, done = _newton_first(run, settings)
    return done if done is not None else _after_newton(run, settings, ended)


class _Newton(NamedTuple):
    """How ``auto``'s Newton from ``z0`` ended: the start's evaluation, where it stopped, how."""

    start: Evaluation
    stopped: Evaluation
    status: Status
    message: str


def _newton_first(run: Run, settings: SolverSettings) -> tuple[_Newton, tuple[Status, str] | None]:
    """Newton from ``z0`` (step 1): how it ended, and the answer where it is one (converged, its
    motion not refused by :meth:`Run.outside`)."""
    short = replace(settings, max_iterations=min(settings.max_iterations, NEWTON_ITERATIONS))
    start = run.evaluate(run.problem.z0)
    run.accept(start)
    status, message = _phase(run, short, partial(newton, impatient=True))
    stopped = run.accepted
    if status is Status.CONVERGED and run.outside(stopped):
        status, message = Status.STALLED, _REFUSED
    elif status is Status.CONVERGED:
        _unsearched(run, settings, "newton from z0 reached the target on the start's level")
        return _Newton(start, stopped, status, message), (status, f"newton: {message}")
    return _Newton(start, stopped, status, message), None


#: Why a converged motion is refused (:meth:`Run.outside`).
_REFUSED = "its motion enters an obstacle or leaves a state bound"


def _free_first(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """With whole-body collisions: ``auto`` as if the problem had no obstacles (the compiled level
    search, no penalty to evaluate: the obstacle-free solve, the state bounds kept), then, where
    its answer is refused and obstacles stand on the floor, ``auto`` keeping the footprint clear
    alone (the penalty integrated with the platform, :mod:`mobile_ik._penalty`); each answer
    checked as the result's clearance is (:data:`~._run.CLEARANCE_SAMPLES` instants, every body
    and the footprint, :meth:`Run.nearer_than`): the first that converged and keeps
    :data:`FREE_MARGIN` from everything is the answer.  Otherwise ``auto`` avoiding the whole
    body, Newton from ``z0`` not repeated (the penalty does not enter it: the same iterates).
    (The pseudo-inverse from the refused answer instead of where Newton stopped was tried: the
    benchmark's obstacle-free answers lie 0.1–0.5 m deep in a box, and undoing that cost it up to
    137 evaluations where the other took 6.)"""
    problem = run.problem
    budget, guarded = run.budget, run.guard_domain
    stages = [("obstacle-free", False)]
    floor = problem.penalty(False)
    if floor is not None and len(floor[0]):  # obstacles standing on the floor
        stages.append(("footprint-only", True))
    refusals: list[str] = []
    #: the footprint-only search's, where it found nothing: the whole body's would refuse at
    #: least its roots (the same starts and descents; a motion the footprint's penalty refuses,
    #: the whole body's does too), so it is not repeated
    searched: list[_Searched] = []
    for label, footprint in stages:
        kin = problem.kinematics(
            rtol=run.kin.rtol,
            atol=run.kin.atol,
            avoid=True,
            bounded=run.box is not None,
            obstacles=footprint,
            whole_body=False,
        )
        kin.max_steps = run.kin.max_steps
        run.budget, run.guard_domain = budget, guarded
        with run.evaluating_by(kin):
            ended, done = _newton_first(run, settings)
            record = searched if footprint else None
            status, message = done if done is not None else _after_newton(run, settings, ended, record)
            answer = run.accepted
            refused = run.outside(answer)
        why = _REFUSED if status is Status.CONVERGED else f"{status.value} ({message})"
        if status is Status.CONVERGED and not refused:
            lam, x = answer.z[: problem.basis.size], reported_joints(problem, answer.z)
            usable, near = run.nearer_than(lam, x, FREE_MARGIN)
            if usable and near is None:
                gap = run.clearance(lam, x)  # the result's (kept by the run)
                assert gap is not None
                return status, f"{message}; the {label} answer, clear by {gap.distance:.3g} m"
            why = "its motion cannot be integrated" if near is None else near.describe(problem.obstacles)
        refusals.append(f"the {label} answer is refused ({why})")
        run.restart(refusals[-1])
    run.restart(f"{'; '.join(refusals)}: the whole body avoided")
    run.budget, run.guard_domain = budget, guarded
    start = run.evaluate(problem.z0)
    stopped = run.attempt(ended.stopped.z)
    stopped = start if stopped is None else stopped
    if ended.status is Status.CONVERGED:
        ended = _Newton(start, stopped, Status.STALLED, _REFUSED)
    return _after_newton(run, settings, ended._replace(start=start, stopped=stopped), searched)


class _Searched(NamedTuple):
    """A first search of the level that found no solution, and its closest point (:attr:`Run.closest`)."""

    search: Search
    closest: FloatArray | None


def _after_newton(
    run: Run, settings: SolverSettings, ended: _Newton, searched: list[_Searched] | None = None
) -> tuple[Status, str]:
    """Steps 2–4 of the module docstring after Newton from ``z0`` ended (``ended``).  ``searched``:
    where it holds a first search that found nothing, that search is not repeated (one that refused
    no more roots: :func:`_free_first`); where it is empty, this first search is put in it when it
    finds nothing."""
    start, stopped, status, message = ended
    s = run.problem.basis.size
    run.restart(f"newton {status.value} ({message}); a search of the start's level, from where it stopped")
    if searched:
        run.search, run.closest = searched[0]
        run.restart(f"{searched[0].search.reason} (the footprint-only search's, not repeated)")
    else:
        found = search(run, settings, extra=[stopped.z[s:]])
        if found:
            return Status.CONVERGED, f"converged {found} (repeatable)"
        assert run.search is not None
        if searched is not None:
            searched.append(_Searched(run.search, run.closest))
    searched_ = run.search
    assert searched_ is not None
    run.guard_domain = False
    run.restart(f"{searched_.reason}; pseudo-inverse from where newton stopped")
    run.accept(stopped)
    status, message = _reach(run, settings, [stopped, start])
    if status is not Status.CONVERGED:  # from the search's closest point, then other controls
        closest = [] if run.closest is None else [run.attempt(run.closest)]
        run.restart(
            f"pseudo-inverse {status.value} ({message}); pseudo-inverse from the search's closest point"
        )
        status, message = _reach(run, settings, [ev for ev in closest if ev is not None])
        if status is not Status.CONVERGED:
            status, message = _reach_otherwise(run, settings, status, message)
        if status is not Status.CONVERGED:
            return status, f"the target was not reached: pseudo-inverse {status.value} ({message})"
    along = _LeastDrift(run)
    early = None if along.advance(run, settings, LEAST_DRIFT_LEAD) else run.evaluation
    along.advance(run, settings, LEAST_DRIFT_ITERATIONS)
    drift = along.finish(run, settings)
    if drift <= REPEATABLE_DRIFT:
        return Status.CONVERGED, _least_drift_message(drift, searched_.reason)
    answer = run.evaluation
    assert answer is not None
    run.restart("not repeatable; the least-drift points put on the start's level and descended from")
    given = [ev.z[s:] for ev in (answer, early) if ev is not None]
    found = search(run, settings, extra=given, given_only=True)
    assert run.search is not None
    run.search = _merged(searched_, run.search)
    if found:
        return Status.CONVERGED, f"converged {found} (repeatable)"
    run.restart(f"{run.search.reason}; back to the least-drift point")
    run.accept(answer)
    return Status.CONVERGED, _least_drift_message(drift, run.search.reason)


def _merged(first: Search, then: Search) -> Search:
    """The report of the search of the level and of the later descent from the least-drift point
    (``then``): the starts of both (its budget the first's: the later starts are the least-drift
    points), the solutions and distance of ``then``."""
    starts = first.starts + then.starts
    reason = then.reason
    if not then.solutions:  # the first's reason, counting the starts of both
        reason = first.reason.replace(f" in {first.starts} starts", f" in {starts} starts", 1)
    return Search(starts, then.solutions, first.budget, then.distance, reason)


def _unsearched(run: Run, settings: SolverSettings, how: str) -> None:
    """Report a repeatable answer found before any search of the level (:attr:`Run.search`)."""
    z = run.z
    budget = budget_of(run, settings)
    run.search = Search(0, 1, budget, distance(run.problem, z, run.problem.z0), f"{how}: no search")


def _reach(run: Run, settings: SolverSettings, starts: list[Evaluation]) -> tuple[Status, str]:
    """The pseudo-inverse from each of ``starts`` in turn until one reaches the target."""
    status, message = Status.STALLED, "no start"
    for k, ev in enumerate(starts):
        if k:
            run.restart(f"pseudo-inverse {status.value} ({message}); pseudo-inverse from z0")
        if ev is not run.evaluation:
            run.accept(ev)
        status, message = _phase(run, settings, pseudoinverse)
        if status is Status.CONVERGED:
            break
    return status, message


def _reach_otherwise(run: Run, settings: SolverSettings, status: Status, message: str) -> tuple[Status, str]:
    """Where every pseudo-inverse so far stalled: the pseudo-inverse, at most
    :data:`RESTART_ITERATIONS` iterations each, from the starts of :func:`_other_starts` in turn
    until one reaches the target; else back to the attempt of least error."""
    short = replace(settings, max_iterations=min(settings.max_iterations, RESTART_ITERATIONS))
    best = _ended(run, status, message)
    for label, z in _other_starts(run):
        start = run.attempt(z)
        if start is None:
            continue
        run.restart(f"pseudo-inverse {status.value} ({message}); pseudo-inverse from {label}")
        run.accept(start)
        status, message = _phase(run, short, pseudoinverse)
        if status is Status.CONVERGED:
            return status, message
        best = min(best, _ended(run, status, message), key=lambda ended: ended.error)
    if best.evaluation is not run.evaluation:
        run.restart("back to the attempt of least error, task and penalty together")
        run.accept(best.evaluation)
    return best.status, best.message


def _other_starts(run: Run) -> Iterator[tuple[str, FloatArray]]:
    """The other starts of the pseudo-inverse, each with the label its event gives, all fixed
    by the problem (the Halton points ``h_k``, no random draw):

    - where obstacles or state bounds are avoided, :data:`RESTARTS` other controls
      ``λ0 + σ (2 h_k − 1)`` in ``[0, 1)^s``, ``σ = max(1, ‖λ0‖/√s)``, with the joints ``x0``
      (another way round an obstacle is another platform motion; on the obstacle benchmark the
      stalls are near a singular arm configuration, with the footprint still inside);
    - then :data:`JOINT_RESTARTS` other joints with the controls ``λ0``: the Halton points over
      each joint's ``[−π, π]`` (``±PRISMATIC_RANGE`` m) cut to its limits and the enforced box
      (:func:`._design.design_ranges`) — where the target lies on another branch of the arm
      than ``x0``'s, the pseudo-inverse from ``x0`` stalls at a local minimum of ``‖e‖``
      (docs/design.md §1.11).
    """
    problem = run.problem
    s = problem.basis.size
    if run.constrained:
        sigma = max(1.0, float(np.linalg.norm(problem.lambda0)) / math.sqrt(s))
        for k, h in enumerate(halton(1, RESTARTS, s)):
            lam = problem.lambda0 + sigma * (2.0 * h - 1.0)
            yield f"other controls ({k + 1})", np.concatenate([lam, problem.x0])
    box = run.box_arrays()
    lower, upper = design_ranges(problem, (box[0][s:], box[1][s:]))
    for k, h in enumerate(halton(1, JOINT_RESTARTS, problem.x0.size)):
        yield f"other joints ({k + 1})", np.concatenate([problem.lambda0, lower + h * (upper - lower)])


class _Ended(NamedTuple):
    """Where a pseudo-inverse ended, and its error (task and penalty together, squared)."""

    error: float
    status: Status
    message: str
    evaluation: Evaluation


def _ended(run: Run, status: Status, message: str) -> _Ended:
    ev = run.evaluation
    assert ev is not None
    e = run.task(ev)[0]
    return _Ended(float(e @ e), status, message, ev)


def _least_drift_message(drift: float, searched: str) -> str:
    kind = "repeatable" if drift <= REPEATABLE_DRIFT else "not repeatable"
    tail = f": {searched}" if searched else ""
    return f"converged with the least drift found, {drift:.3g} ({kind}){tail}"


def prepare(run: Run, evaluation: Evaluation) -> None:
    """One step of each phase's compiled linear algebra at ``evaluation``, discarded: it loads
    them before the solve is timed (:attr:`mobile_ik.algorithms.Algorithm.prepare`)."""
    prepare_level_search(run, evaluation)
    prepare_pseudoinverse(run, evaluation)
    _Linearisation(run, evaluation, run.h_residual(evaluation.z), run.task(evaluation)[0]).step(1.0)


def _phase(run: Run, settings: SolverSettings, algorithm: Phase) -> tuple[Status, str]:
    try:
        return algorithm(run, settings)
    except StopError as exc:
        if exc.status is Status.WORK_BOUND or (exc.spent and run.evaluations >= run.budget):
            raise  # the whole solve's work is spent
        return exc.status, exc.message


class _Linearisation:
    """The least-drift step's system at one iterate, formed once: a rejected step only changes
    μ (the compiled step, :func:`._steps.least_drift_step`, assembles and solves it).  The
    constraints are the task's and, where the motion enters the margin of an obstacle or a
    state bound, the penalty coordinate's (:meth:`Run.task`; a row of zeros would make the
    system singular, so an inactive one is left out)."""

    def __init__(
        self, run: Run, ev: Evaluation, h: FloatArray, e: FloatArray, norms: tuple[float, float] | None = None
    ) -> None:
        """``e``: :meth:`Run.task`'s error at ``ev``; ``norms``: ``(‖h‖², ‖e‖)`` where the caller has them."""
        J = ev.J
        if run.constrained:
            J = run.task(ev)[1]
            if e[-1] == 0.0:
                e, J = e[:-1], J[:-1]
        self.ev, self.h, self.e, self.J = ev, h, e, J
        self.box = run.box_arrays()
        self.DH = np.asarray(run.hmap.jacobian(ev.z), dtype=float)
        self.normal = self.DH.T @ self.DH
        self.hh, self.e_norm = (float(h @ h), math.sqrt(float(e @ e))) if norms is None else norms

    @functools.cached_property
    def scale(self) -> float:
        """The largest diagonal entry of ``DHᵀDH``, the scale of μ (wanted after a rejection only)."""
        return max(largest_magnitude(self.normal.diagonal()), 1e-300)  # its entries are ≥ 0

    def step(self, mu: float) -> tuple[FloatArray, float, float] | None:
        """``(d, max |ν|, ‖h + DH d‖² + μ‖d‖²)`` of the damped KKT system, or None where it is
        singular; the entries of joints on an enforced limit that the step would push out are
        held at 0."""
        d, solved, largest_nu, model = least_drift_step(
            LAPACK["dgesv"], self.normal, self.DH, self.J, self.h, self.e, self.ev.z, *self.box, mu
        )
        return (d, largest_nu, model) if solved else None


class _Accepted(NamedTuple):
    """A least-drift step that decreased the merit."""

    trial: Evaluation
    h: FloatArray
    e: FloatArray
    #: ``‖h‖²`` and ``‖e‖`` at the trial point
    hh: float
    e_norm: float
    merit: float
    merit_t: float
    gain: float


class _LeastDrift:
    """The least-drift search along the target from the pseudo-inverse's solution (the run's
    iterate when it is made): constrained Gauss–Newton on ``min ½‖h‖² s.t. e = 0`` (module
    docstring), which may pause and resume (:meth:`advance`), then the polish (:meth:`finish`).

    μ starts at :data:`_INITIAL_DAMPING` times the largest diagonal entry of ``DHᵀDH``; it
    follows the gain ratio after an accepted step and grows by Nielsen's rule (×2, ×4, ×8, …
    in a row) after a rejected one.
    """

    def __init__(self, run: Run) -> None:
        ev = run.evaluation
        assert ev is not None
        self.reached, self.reached_drift = ev, run.drift[-1]
        run.restart("towards the least drift along the target")
        self.lin = _Linearisation(run, ev, run.h_residual(ev.z), run.task(ev)[0])
        self.sigma, self.mu, self.grow = 1.0, _INITIAL_DAMPING * self.lin.scale, 2.0
        self.flat = self.settled = self.rejected = 0
        #: the iterations done (accepted and rejected steps), and whether the search has ended
        self.done, self.ended = 0, False

    def advance(self, run: Run, settings: SolverSettings, iterations: int) -> bool:
        """Iterate up to ``iterations`` in all (at most :data:`LEAST_DRIFT_ITERATIONS`) from the
        run's iterate, which must be where it paused; whether the search has ended."""
        if not self.ended:
            _phase(run, settings, partial(self._iterate, until=min(iterations, LEAST_DRIFT_ITERATIONS)))
        return self.ended

    def _iterate(self, run: Run, settings: SolverSettings, until: int) -> tuple[Status, str]:
        self.ended = True  # unless it pauses (a budget that runs out ends it too)
        lin = self.lin
        while self.done < until:
            self.done += 1
            if run.drift[-1] <= REPEATABLE_DRIFT and settings.reached(lin.e_norm):
                return Status.CONVERGED, "repeatable"
            found = lin.step(self.mu)
            if found is not None:
                self.sigma = max(self.sigma, 2.0 * found[1])
            step = None if found is None else _attempt(run, lin, found[0], found[2], self.sigma)
            if step is None:
                self.rejected += 1
                self.mu, self.grow = self.mu * self.grow, 2.0 * self.grow
                if self.rejected >= _REJECTIONS or self.mu > 1e12 * max(lin.scale, 1.0):
                    break
                continue
            self.mu *= max(1.0 / 3.0, 1.0 - (2.0 * step.gain - 1.0) ** 3)
            self.grow, self.rejected = 2.0, 0
            self.flat = self.flat + 1 if step.merit_t > (1.0 - _FLAT) * step.merit else 0
            self.settled = self.settled + 1 if step.hh > (1.0 - _SETTLED) * lin.hh else 0
            run.accept(step.trial, step.h, None if run.constrained else step.e_norm)
            if self.flat >= _FLAT_STEPS or (self.settled >= _SETTLED_STEPS and step.e_norm < _POLISHABLE):
                break
            lin = self.lin = _Linearisation(run, step.trial, step.h, step.e, (step.hh, step.e_norm))
        else:
            self.ended = self.done >= LEAST_DRIFT_ITERATIONS
        return Status.STALLED, "least drift"

    def finish(self, run: Run, settings: SolverSettings) -> float:
        """The polish, once the search has ended; back to the pseudo-inverse's solution where they
        found no less drift, or left a state bound it keeps.  Returns the final drift."""
        assert self.ended
        status = Status.STALLED
        # polishing cannot lower the drift: where the search found no less, it is not tried
        if run.drift[-1] < self.reached_drift:
            status, _ = _phase(run, settings, _polish)
        assert run.evaluation is not None
        leaves = run.outside(run.evaluation) and not run.outside(self.reached)
        if status is not Status.CONVERGED or not run.drift[-1] < self.reached_drift or leaves:
            why = (
                "its motion stays clear of the obstacles and within the state bounds"
                if leaves
                else "no less drift was found"
            )
            run.restart(f"back to the pseudo-inverse's solution ({why})")
            run.accept(self.reached)
        return run.drift[-1]


def _attempt(run: Run, lin: _Linearisation, d: FloatArray, model: float, sigma: float) -> _Accepted | None:
    """The step ``d`` from ``lin``'s iterate if it decreases the merit ``½‖h‖² + σ‖e‖``, else None;
    ``model``: ``‖h + DH d‖² + μ‖d‖²`` (the merit the damped linear model predicts is ``½ model``,
    ``J d = −e``)."""
    merit = 0.5 * lin.hh + sigma * lin.e_norm
    predicted = merit - 0.5 * model
    trial = run.attempt(lin.ev.z + d) if predicted > 0.0 else None
    if trial is None:
        return None
    h, e = run.h_residual(trial.z), run.task(trial)[0]
    hh, e_norm = float(h @ h), math.sqrt(float(e @ e))
    merit_t = 0.5 * hh + sigma * e_norm
    if not merit_t < merit:
        return None
    return _Accepted(trial, h, e, hh, e_norm, merit, merit_t, (merit - merit_t) / predicted)


def _polish(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """Minimum-norm Gauss–Newton steps on the task error from the last iterate, to the tolerance;
    it gives up at the first step that does not decrease the error (too far to polish)."""
    ev = run.evaluation
    assert ev is not None
    e, J = run.task(ev)
    ee = float(e @ e)
    for _ in range(_POLISH_STEPS):
        if settings.reached(math.sqrt(ee)):
            return Status.CONVERGED, "polished"
        trial = run.evaluate(ev.z - np.linalg.lstsq(J, e, rcond=None)[0])
        e_t, J_t = run.task(trial)
        ee_t = float(e_t @ e_t)
        if not ee_t < ee:
            return Status.STALLED, f"a Gauss–Newton step does not decrease the error {math.sqrt(ee):.3g}"
        run.accept(trial, error=None if run.constrained else math.sqrt(ee_t))
        ev, e, J, ee = trial, e_t, J_t, ee_t
    if settings.reached(math.sqrt(ee)):
        return Status.CONVERGED, "polished"
    return Status.MAX_ITERATIONS, f"the task error stays at {math.sqrt(ee):.3g}"


#: ``auto``, the default: ``search_starts``; within the joint limits, clear of the obstacles.
ALGORITHM = Algorithm(
    "auto", auto, options=frozenset({"search_starts"}), bounded=True, avoids=True, prepare=prepare
)
