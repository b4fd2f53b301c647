"""Bookkeeping every algorithm shares: evaluations, accepted iterates, errors, drift, events."""

from __future__ import annotations

import contextlib
import math
import operator
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..collisions import joints_along
from ..engine import ExtendedSolver, SingularError, solver_for
from ..kinematics import MAX_STEPS, Evaluation, IntegrationError, Kinematics
from ..limits import extreme_violations, violations, wrapped
from ..maps import AugmentingMap, Domain
from ..obstacles import Clearance
from ..problem import Problem
from ..results import Result, Search, obstructed, outside_bounds
from ..settings import SolverSettings, Status
from ._accuracy import Accuracy, looseness_of

FloatArray = NDArray[np.float64]
#: Lower and upper bounds of ``z``.
Box = tuple[FloatArray, FloatArray]

#: Iterates whose error exceeds this many times the initial error count as diverged.
DIVERGENCE_FACTOR = 1e6
#: Iterates a result keeps: all of them up to this many, then every second, fourth, … one
#: (the first and the last always), so a long solve's memory does not grow with its length.
KEPT_ITERATES = 2048

#: The integrator work a solve may spend, in state-steps (the steps of every integration times
#: the states it carries, ``n (1 + s)``): about 10–40 s on one core.  A solve that needs more has
#: run away (a long horizon, many harmonics, a tiny gain and a large iteration bound) and ends
#: with the status ``work_bound``.
WORK_BOUND = 2_000_000_000

#: The power of the penalty integral that is the avoiding algorithms' extra task coordinate
#: (:meth:`Run.task`).
CONSTRAINT_POWER = 0.4
#: Instants at which a result's motion is checked for its clearance of the obstacles.
CLEARANCE_SAMPLES = 1001

#: ``progress(iteration, error)`` called after every accepted iterate.
Progress = Callable[[int, float], None]


def largest_magnitude(a: FloatArray) -> float:
    """``max |a_i|`` as NumPy gives it (NaN if an entry is NaN; 0 for no entries), in plain
    Python: for the handful of entries of ``z`` or ``H``, quicker than a NumPy reduction."""
    values = a.tolist()
    if math.isnan(sum(values)) and any(map(math.isnan, values)):  # the sum: a cheap first test
        return math.nan
    return max(map(abs, values), default=0.0)


class StopError(Exception):
    """Ends a solve with a status (the last accepted iterate is the result)."""

    def __init__(self, status: Status, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message

    @property
    def spent(self) -> bool:
        """Whether a budget ran out (evaluations or work): no phase may go on, unlike a trial
        point that cannot be evaluated."""
        return self.status in (Status.MAX_ITERATIONS, Status.WORK_BOUND)


@dataclass
class Run:
    """One solve in progress: what was accepted, and the last good evaluation.

    Attributes:
        problem: the problem.
        kin: its kinematics at the settings' accuracy.
        hmap: the problem's map.
        level: the invariant level the drift is measured from (``H(z0)`` unless given).
        progress: called after every accepted iterate.
        flow: a step that jumps over a pole of the map stops the solve (a flow cannot pass
            it) instead of being recorded as an event.
        guard_domain: refuse iterates outside the map's domain (algorithms that use the map).
        budget: evaluations allowed (accepted or trial); exceeding it ends the solve.
        work: the integrator work spent so far, in state-steps (:data:`WORK_BOUND`).
        box: lower and upper bounds on ``z`` (±∞ for λ): with ``[arm] limits = "enforce"``
            every point evaluated is first projected onto them (:mod:`mobile_ik.limits`).
        trail: where a list, every accepted evaluation is appended to it (a search's path).
        search: what a level search did (:mod:`.level_search`), where one ran.
        closest: the point on the level of least task error that search evaluated.
        accuracy: where given, the evaluations' integration tolerance follows the task error
            (:mod:`._accuracy`); None: every evaluation at the solve's (:attr:`kin`'s).
        looseness: the tolerance the next evaluations run at (:mod:`._accuracy`; 0: the
            solve's own): the last accepted iterate's, so that a trial and the iterate it is
            compared with are evaluated alike.
    """

    problem: Problem
    kin: Kinematics
    hmap: AugmentingMap
    level: FloatArray
    progress: Progress | None
    flow: bool = False
    guard_domain: bool = True
    budget: int = 10**9
    work: int = 0
    box: tuple[FloatArray, FloatArray] | None = None
    evaluation: Evaluation | None = None
    events: list[str] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    drift: list[float] = field(default_factory=list)
    evaluations: int = 0
    kept: list[FloatArray] = field(default_factory=list)
    kept_index: list[int] = field(default_factory=list)
    stride: int = 1
    previous: FloatArray | None = None
    trail: list[Evaluation] | None = None
    search: Search | None = None
    closest: FloatArray | None = None
    accuracy: Accuracy | None = None
    looseness: int = 0

    def __post_init__(self) -> None:
        self.domain = self.hmap if isinstance(self.hmap, Domain) else None
        self.solve_extended: ExtendedSolver = solver_for(self.hmap)
        #: :attr:`box` as lists of floats, for a check in plain Python (a handful of entries)
        self._bounds: tuple[tuple[FloatArray, FloatArray], list[float], list[float]] | None = None
        #: :attr:`box` (or None) and its arrays (:meth:`box_arrays`)
        self._box_arrays: tuple[Box | None, Box] | None = None
        #: the last :meth:`clearance` and the controls and joints it was of
        self._checked: tuple[tuple[bytes, bytes], Clearance | None] | None = None
        #: the states one integration carries: ``q`` and its sensitivity to each coefficient
        n, s = self.problem.platform.n, self.problem.basis.size
        self._states = n * (1 + s) + (0 if self.kin.penalty is None else 1 + s)

    @property
    def iterations(self) -> int:
        """Accepted iterates after the initial one."""
        return len(self.errors) - 1

    @property
    def accepted(self) -> Evaluation:
        """The last accepted evaluation: after :meth:`accept`, the one it recorded (the iterate
        re-evaluated where its error called for a tighter tolerance, :mod:`._accuracy`)."""
        assert self.evaluation is not None
        return self.evaluation

    @property
    def z(self) -> FloatArray:
        """The last accepted iterate."""
        assert self.evaluation is not None
        return self.evaluation.z

    @property
    def constrained(self) -> bool:
        """Whether the kinematics carry the penalty of obstacles or state bounds (§1.11)."""
        return self.kin.penalty is not None

    def task(self, evaluation: Evaluation) -> tuple[FloatArray, FloatArray]:
        """The error and Jacobian the avoiding algorithms drive to zero: ``(e, J)``, and where the
        kinematics carry a penalty, ``(e, ξ^(2/5))`` and ``[J; ∂ξ^(2/5)/∂z]`` (a row of zeros where
        ``ξ = 0``).  The power makes the coordinate about linear in the depth of a grazing
        crossing (``ξ`` grows with the depth δ as δ^(5/2)), so that Gauss–Newton steps on it
        converge quickly instead of halving the depth per step."""
        if self.kin.penalty is None:
            return evaluation.e, evaluation.J
        xi = evaluation.penalty
        gradient = evaluation.penalty_gradient
        assert gradient is not None
        value = xi**CONSTRAINT_POWER if xi > 0.0 else 0.0
        row = CONSTRAINT_POWER * xi ** (CONSTRAINT_POWER - 1.0) * gradient if xi > 0.0 else 0.0 * gradient
        e, J = np.append(evaluation.e, value), np.vstack([evaluation.J, row])
        e.setflags(write=False)  # as the evaluation's: one type to the compiled steps
        J.setflags(write=False)
        return e, J

    def error_vector(self, evaluation: Evaluation | None = None) -> FloatArray:
        """The task error ``e`` at ``evaluation`` (default: the last accepted one): ``K(z) − y_d``
        for a position task, ``log6(T_d⁻¹ T)`` for a pose task."""
        ev = evaluation or self.evaluation
        assert ev is not None
        return ev.e

    def box_arrays(self) -> tuple[FloatArray, FloatArray]:
        """:attr:`box` as arrays, ±∞ everywhere where there is none: the compiled steps
        (:mod:`._steps`) hold the entries of ``z`` on a bound that a step pushes outward."""
        if self._box_arrays is None or self._box_arrays[0] is not self.box:
            dim = self.problem.layout.dim
            bounds = self.box or (np.full(dim, -np.inf), np.full(dim, np.inf))
            self._box_arrays = (self.box, bounds)
        return self._box_arrays[1]

    def prepare_extended_solve(self, evaluation: Evaluation) -> None:
        """Solve ``J̄ d = (0, e)`` once at ``evaluation``, the result discarded: it loads the
        compiled solve (numba's cached code) before a solve is timed (:class:`Algorithm`)."""
        try:
            self.solve_extended(evaluation, np.zeros(self.level.size), evaluation.e)
        except SingularError:
            pass

    def h_residual(self, z: FloatArray) -> FloatArray:
        """``H(z) − level``."""
        return np.asarray(self.hmap.value(z), dtype=float) - self.level

    def evaluate(self, z: FloatArray, looseness: int | None = None) -> Evaluation:
        """``K``, ``J`` at ``z``, checked: inside the map's domain, finite, within the budget;
        projected onto the joint limits first where they are enforced (:attr:`box`).  Its
        integration runs at ``looseness`` (default :attr:`looseness`, :mod:`._accuracy`).

        Raises:
            StopError: zero_joint, diverged or max_iterations (budget spent).
        """
        self.evaluations += 1
        if self.evaluations > self.budget:
            raise StopError(Status.MAX_ITERATIONS, f"the solve spent its {self.budget} evaluations")
        values = z.tolist()
        if not all(map(math.isfinite, values)):
            raise StopError(Status.DIVERGED, "the iterate became non-finite")
        if self.box is not None and not self._inside(values):
            z = np.clip(z, *self.box)
        if self.domain is not None and self.guard_domain:
            reason = self.domain.domain_error(z)
            if reason:
                raise StopError(Status.ZERO_JOINT, reason)
        looseness = self.looseness if looseness is None else looseness
        try:
            if self.accuracy is None or looseness == 0:
                evaluation = self.kin.evaluate(z)
            else:
                evaluation = self.accuracy.evaluate(z, looseness)
        except IntegrationError as exc:
            self.charge(self.kin.max_steps)
            lam = np.abs(z[: self.problem.basis.size])
            raise StopError(
                Status.DIVERGED, f"{exc} (the controls ran away: max |λ| = {lam.max():.3g})"
            ) from None
        self.charge(evaluation.steps)
        return evaluation

    def outside(self, evaluation: Evaluation) -> bool:
        """Whether the motion enters the margin of an obstacle or of an enforced state bound
        (:attr:`Evaluation.penalty` > 0), or a platform state leaves its bound (at the
        integrator's steps) where the limits are enforced (:attr:`box`): a solution the
        searching algorithms refuse (the solve would end ``blocked`` or ``state_bound``)."""
        if evaluation.penalty > 0.0:
            return True
        if self.box is None:
            return False
        platform = self.problem.platform
        return bool(extreme_violations(platform.state, self.problem.state_bounds(), evaluation.extremes))

    def attempt(self, z: FloatArray) -> Evaluation | None:
        """:meth:`evaluate`, or None where ``z`` cannot be evaluated (outside the map's domain, or
        the platform cannot be integrated): a trial point the algorithm rejects.

        Raises:
            StopError: a budget ran out (:attr:`StopError.spent`).
        """
        try:
            return self.evaluate(z)
        except StopError as exc:
            if exc.spent:
                raise
            return None

    def charge(self, steps: int, states: int | None = None) -> None:
        """Count an integration of ``steps`` steps (of ``states`` states, by default an
        evaluation's) against :data:`WORK_BOUND`.

        Raises:
            StopError: ``work_bound``, the bound is spent.
        """
        self.work += steps * (self._states if states is None else states)
        if self.work > WORK_BOUND:
            raise StopError(
                Status.WORK_BOUND,
                f"the solve spent its bound of {WORK_BOUND:.3g} integrator state-steps "
                f"({self.evaluations} evaluations of {self._states} states)",
            )

    def _box_lists(self) -> tuple[list[float], list[float]]:
        """:attr:`box` as lists, for checks in plain Python (quicker than NumPy on a handful)."""
        assert self.box is not None
        if self._bounds is None or self._bounds[0] is not self.box:
            self._bounds = (self.box, self.box[0].tolist(), self.box[1].tolist())
        return self._bounds[1], self._bounds[2]

    def _inside(self, values: list[float]) -> bool:
        """Whether the entries ``values`` of a finite ``z`` lie in :attr:`box` (no projection needed)."""
        lower, upper = self._box_lists()
        return all(map(operator.le, lower, values)) and all(map(operator.le, values, upper))

    def accept(
        self, evaluation: Evaluation, h: FloatArray | None = None, error: float | None = None
    ) -> float:
        """Record ``evaluation`` as the next iterate; return its task error ``|e|``.

        ``h`` (``H(z) − level``) and ``error`` (``|e|`` as ``sqrt(e·e)``) at the evaluation,
        where the caller has them, are not recomputed.
        """
        if error is None:
            e = evaluation.e
            error = math.sqrt(float(e @ e))
        if self.accuracy is not None:
            evaluation, error = self._accurate(evaluation, error)
        err = error
        if self.errors and not err < DIVERGENCE_FACTOR * max(self.errors[0], 1.0):
            raise StopError(Status.DIVERGED, f"the task error grew to {err:.3g}")
        if self.domain is not None and self.previous is not None:
            reason = self.domain.crossing(self.previous, evaluation.z)
            if reason and self.flow:
                raise StopError(Status.ZERO_JOINT, reason)
            if reason:
                self.events.append(f"iteration {len(self.errors)}: {reason}")
        self.evaluation = evaluation
        self.previous = evaluation.z
        if self.trail is not None:
            self.trail.append(evaluation)
        self.errors.append(err)
        self._keep(evaluation.z)
        self.drift.append(largest_magnitude(self.h_residual(evaluation.z) if h is None else h))
        if self.progress is not None:
            self.progress(len(self.errors) - 1, err)
        return err

    def _accurate(self, evaluation: Evaluation, error: float) -> tuple[Evaluation, float]:
        """``evaluation`` and its ``error``, re-evaluated at a tighter tolerance where its error
        calls for one (:meth:`Accuracy.looseness_for`), and :attr:`looseness` set for the next
        evaluations (:mod:`._accuracy`): for a guarded algorithm the tolerance the iterate is
        at, so that it only tightens along a phase; for an unguarded one, what its error calls
        for.  An iterate whose error is near the solve's tolerance is always at the solve's own
        integration tolerance.  An algorithm reads the iterate back from :attr:`evaluation` after
        :meth:`accept`.

        Raises:
            StopError: the re-evaluation spent a budget, or cannot be integrated.
        """
        accuracy = self.accuracy
        assert accuracy is not None
        looseness = looseness_of(evaluation)
        wanted = accuracy.looseness_for(error, self.errors)
        while wanted < looseness:
            evaluation = self.evaluate(evaluation.z, wanted)
            looseness, e = wanted, evaluation.e
            error = math.sqrt(float(e @ e))
            wanted = min(wanted, accuracy.looseness_for(error, self.errors))
        self.looseness = looseness if accuracy.guarded else wanted
        return evaluation, error

    def settle(self, status: Status, message: str) -> tuple[Status, str]:
        """The last iterate re-evaluated at the solve's own tolerance where it was evaluated at a
        looser one (a solve that did not converge: a converged iterate always is), so that every
        reported number is the solve's; its error replaces the last one recorded.  A runaway
        iterate that needs more steps there than the solve's bound allows its evaluations gets the
        integrator's own bound (:data:`~mobile_ik.kinematics.MAX_STEPS`); where even that fails,
        the solve has ``diverged`` and says that its numbers are the looser tolerance's."""
        ev = self.evaluation
        if ev is None or looseness_of(ev) == 0:
            return status, message
        self.evaluations += 1
        bound = self.kin.max_steps
        try:
            exact = self.kin.evaluate(ev.z)
        except IntegrationError:
            self.work += bound * self._states
            self.kin.max_steps = MAX_STEPS
            try:
                exact = self.kin.evaluate(ev.z)
            except IntegrationError as exc:
                self.work += MAX_STEPS * self._states
                return Status.DIVERGED, (
                    f"{message}; the last iterate cannot be integrated at the solve's tolerance "
                    f"({exc}): its figures are at a looser one"
                )
            finally:
                self.kin.max_steps = bound
        self.work += exact.steps * self._states
        e = exact.e
        self.evaluation = exact
        self.errors[-1] = math.sqrt(float(e @ e))
        if self.trail is not None and self.trail and self.trail[-1] is ev:
            self.trail[-1] = exact
        self.looseness = 0
        return status, message

    @contextlib.contextmanager
    def evaluating_by(self, kin: Kinematics) -> Iterator[None]:
        """Evaluate by ``kin`` within the block (at its accuracy as the solve's forcing asks,
        :attr:`accuracy`), and by the solve's own kinematics again after it: ``auto``'s
        obstacle-free answer first (:mod:`.auto`)."""
        saved = self.kin, self.accuracy, self._states
        n, s = self.problem.platform.n, self.problem.basis.size
        self.kin, self._states = kin, n * (1 + s) + (0 if kin.penalty is None else 1 + s)
        if saved[1] is not None:
            self.accuracy = Accuracy(kin, saved[1].tolerance, guarded=saved[1].guarded)
        try:
            yield
        finally:
            self.kin, self.accuracy, self._states = saved

    def restart(self, event: str) -> None:
        """A new phase starts from another point: no pole crossing is implied by the jump."""
        self.previous = None
        self.events.append(f"iteration {self.iterations + 1}: {event}")

    def _keep(self, z: FloatArray) -> None:
        k = len(self.errors) - 1
        if k % self.stride:
            return
        self.kept.append(z)
        self.kept_index.append(k)
        if len(self.kept) > KEPT_ITERATES:
            self.stride *= 2
            pairs = [(i, v) for i, v in zip(self.kept_index, self.kept) if i % self.stride == 0]
            self.kept_index = [i for i, _ in pairs]
            self.kept = [v for _, v in pairs]

    def history(self) -> tuple[FloatArray, NDArray[np.int64] | None]:
        """The kept iterates (the last one always) and their numbers (None: all are kept)."""
        assert self.evaluation is not None
        kept, index = list(self.kept), list(self.kept_index)
        if index[-1] != self.iterations:
            kept.append(self.evaluation.z)
            index.append(self.iterations)
        numbers = None if len(index) == self.iterations + 1 else np.asarray(index, dtype=np.int64)
        return np.asarray(kept), numbers

    def result(
        self, status: Status, message: str, *, seconds: float, settings: SolverSettings, limits_mode: str
    ) -> Result:
        """The solve's :class:`~mobile_ik.Result`: the last good iterate (continuous joints'
        angles wrapped where the map allows, :func:`reported_joints`), its histories, and the
        status once the joint limits and state bounds are checked (``limits_mode``)."""
        ev = self.evaluation
        assert ev is not None  # solve raised where no iterate was evaluated
        problem = self.problem
        s = problem.basis.size
        x = reported_joints(problem, ev.z)
        found = (
            ()
            if limits_mode == "ignore"
            else violations(problem.arm, problem.platform, x, ev.extremes, problem.state_bounds())
        )
        status, message = outside_bounds(status, message, limits_mode, found, avoided=self.constrained)
        gap = self.clearance(ev.z[:s], x)
        status, message = obstructed(status, message, gap, problem, avoided=self.constrained)
        iterates, index = self.history()
        return Result(
            status=status,
            iterations=self.iterations,
            error=self.errors[-1],
            error_history=np.asarray(self.errors),
            lam=ev.z[:s].copy(),
            x=x,
            q_final=ev.q_final.copy(),
            manifold_drift=max(self.drift),
            drift_history=np.asarray(self.drift),
            iterates=iterates,
            message=message,
            events=tuple(self.events),
            seconds=seconds,
            problem=problem,
            settings=settings,
            iterate_index=index,
            position_error=problem.task.position_error(ev.y),
            orientation_error=problem.task.orientation_error(ev.rotation),
            limits=found,
            limits_mode=limits_mode,
            search=self.search,
            clearance=gap,
        )

    def nearer_than(self, lam: FloatArray, x: FloatArray, distance: float) -> tuple[bool, Clearance | None]:
        """Whether the motion at ``lam``, ``x`` can be integrated, and a clearance under
        ``distance`` where it comes that near an obstacle or itself (None: it keeps that far),
        sampled as :meth:`clearance` samples it (:meth:`mobile_ik.Problem.clearance_of`'s ``below``)."""
        problem = self.problem
        times = np.linspace(0.0, problem.basis.horizon, CLEARANCE_SAMPLES)
        try:
            qs = self.kin.sample(lam, times)
        except IntegrationError:
            return False, None
        return True, problem.clearance_of(times, qs, joints_along(problem.x0, x, times), below=distance)

    def clearance(self, lam: FloatArray, x: FloatArray) -> Clearance | None:
        """The clearance of the motion at controls ``lam`` and joints ``x`` (reached linearly in
        time from ``x0``) from the problem's obstacles and, where the problem checks collisions,
        of the arm and the platform's body, at :data:`CLEARANCE_SAMPLES` instants by the
        solver's integrator (None where nothing is checked, or the motion cannot be integrated)."""
        problem = self.problem
        if not problem.obstacles and not problem.collides:
            return None
        key = (lam.tobytes(), x.tobytes())
        if self._checked is not None and self._checked[0] == key:  # auto's check, then the result's
            return self._checked[1]
        times = np.linspace(0.0, problem.basis.horizon, CLEARANCE_SAMPLES)
        try:
            qs = self.kin.sample(lam, times)
        except IntegrationError:
            return None
        found = problem.clearance_of(times, qs, joints_along(problem.x0, x, times), compiled=True)
        self._checked = (key, found)
        return found


def reported_joints(problem: Problem, z: FloatArray) -> FloatArray:
    """The joints of ``z``, continuous joints' angles wrapped to (−π, π] where that leaves
    the map's value unchanged (the tool is where it was: the angle enters through cos, sin)."""
    s = problem.basis.size
    x = z[s:].copy()
    turning = problem.arm.continuous
    if turning.any():
        turned = x.copy()
        turned[turning] = wrapped(x[turning])
        hmap = problem.map
        assert hmap is not None
        if np.array_equal(hmap.value(np.concatenate([z[:s], turned])), hmap.value(z)):
            x = turned
    return x
