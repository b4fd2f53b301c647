"""``level-search``: a solution on the start's invariant level, the nearest one found.

On the level ``H(z) = c`` (``c = H(z0)``) the inverse is a function of the target, so a
solution there is repeatable (docs/design.md §1.6).  Newton from ``z0`` finds one only when
``z0`` lies in its basin; the level set has several parts (each coupled joint's sign, folds
past the poles ``x_j = 0``) and the solutions are often on another part (docs/design.md §1.10).
The search tries a deterministic, well-spread set of starts on the level (docs/design.md
§1.10 has what was measured for each choice):

1. **Starts.**  The first is the start's own joints ``x0``, then any joints the caller gives
   (``auto``: its least-drift point), then ``x0`` with the coupled joints' signs changed
   (every other sign branch, fewest changes first), then the Halton sequence over each free
   joint's range — a revolute joint's ``[−π, π]``, a prismatic joint's ``±PRISMATIC_RANGE`` m,
   a coupled joint's ``COUPLED_REACH`` times that, cut to its URDF limits and to enforced
   limits; in a share ``POLE_SHARE`` of the points (a further Halton coordinate chooses) the
   coupled joints lie evenly in ``log |x|`` on each side of their pole down to ``POLE_FLOOR``
   instead (their coefficients ``c / w(x)`` evenly in ``log |λ|``; :mod:`._design`:
   :func:`~._design.halton`, :func:`~._design.design_ranges`,
   :func:`~._design.coupled_design`, :func:`~._design.toward_poles`).  A map's held joints
   keep their values.  Each start is put on the level (``λ = on_manifold(c, x)``); starts
   outside the map's domain or with a control coefficient above :data:`LARGEST_CONTROL` (a
   coupled joint near its pole) are skipped.
   After the first starts, the candidates come in blocks of ``SCREENED × BLOCK``: the task
   error of each is evaluated once, without its Jacobian (:meth:`Kinematics.residual`: ``q``
   integrated alone, at :data:`SCREEN_TOLERANCE`), and the ``BLOCK`` of least task error are
   descended from, in that order.
2. **Newton on the level.**  For a map with the
   :class:`~mobile_ik.maps.InvariantManifold` capability the level is parametrised by the
   free joints, so the search solves the ``r`` equations ``e(λ(x), x) = 0`` in the ``r`` free
   joints by Newton's method in a trust region (the step ``−E⁻¹ e``, ``E`` of eq. 16, no
   entry changing by more than the radius; a step is accepted when ``‖e‖`` decreases, the
   radius follows the gain ratio), never crossing a pole of the map, within enforced joint
   limits.  Every iterate is on the level to rounding.  It runs at the integrator tolerance
   :data:`SEARCH_TOLERANCE` down to :data:`SEARCH_ERROR`, and the root is then polished at the
   solve's own accuracy (so every reported number is the solve's).  A start is given up after
   :data:`START_ITERATIONS` steps, when the radius collapses, or after
   :data:`HESITANT_STEPS` accepted steps in a row that decrease ``‖e‖²`` by less than
   :data:`HESITANT_SHARE` (no sign of Newton's quadratic convergence: a local minimum of
   ``‖e‖`` on the level).  For another map, ``newton`` on the full ``F(z) = (H − c, e)``
   runs from each start instead (put on the level by the map's projection where it has one).
3. **Which solution.**  Roots found twice (joints within :data:`SAME_ROOT`) count once, and a
   root whose platform leaves an enforced state bound is refused.  The search returns the
   solution nearest to ``z0`` by :func:`distance`.  It stops at a solution from ``x0`` itself;
   after a solution from a given start it tries one block of the design; otherwise, once it
   has a solution, it tries at most :data:`NEARER_STARTS` more starts nearer to ``z0`` than it
   (a Newton run mostly ends near its start, so a farther start rarely gives a nearer solution:
   a heuristic, not a bound), or stops when the budget is spent: ``search_starts`` starts
   (default :data:`DEFAULT_STARTS`, :data:`WIDE_STARTS` where the design spans more than
   :data:`WIDE_DESIGN` joints; ``[solver] search_starts``: :func:`budget_of`) and
   ``4 × max_iterations`` evaluations of ``K``.  Nothing is random: the same problem gives the
   same answer, bit for bit, in every process.

What it did is reported as a :class:`~mobile_ik.results.Search` (``Result.search``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..kinematics import Evaluation, IntegrationError, Kinematics
from ..maps import InvariantManifold, StructuredSolve
from ..problem import Problem
from ..results import Search
from ..settings import DEFAULT_STARTS, REPEATABLE_DRIFT, Status
from ..settings import MAX_STARTS as MAX_STARTS  # its home before mobile_ik.settings
from ._descent import descent_of, warm
from ._design import coupled_design, design, design_ranges
from ._level import LARGEST_CONTROL as LARGEST_CONTROL  # the level's constants, documented above
from ._level import SCREEN_TOLERANCE as SCREEN_TOLERANCE
from ._level import SEARCH_TOLERANCE as SEARCH_TOLERANCE
from ._level import Level, newton_step, plain_coupling, quiet
from ._run import Run, StopError, largest_magnitude
from .base import Algorithm
from .newton import newton

if TYPE_CHECKING:
    from . import SolverSettings

FloatArray = NDArray[np.float64]

#: Newton steps from one start.
START_ITERATIONS = 20
#: A start is given up after this many accepted steps in a row that decrease ``‖e‖²`` by less
#: than this share.
HESITANT_SHARE, HESITANT_STEPS = 0.5, 3
#: The initial trust radius of the reduced Newton (largest change of a joint, rad or m).
_INITIAL_RADIUS = 1.0
#: Two solutions are the same root when no joint differs by more than this (relative to
#: ``1 + ‖x‖∞``).
SAME_ROOT = 1e-6
#: Evaluations of ``K`` the search may spend, per allowed iteration.
EVALUATIONS_PER_ITERATION = 4
#: Candidates screened (their task error evaluated once, without ``J``) per start tried, and the
#: starts taken from each block of screened candidates (the best of ``SCREENED × BLOCK`` by
#: their task error; docs/design.md §1.10 has what was measured).
SCREENED, BLOCK = 8, 4
#: After a solution is found, at most this many of the starts nearer to ``z0`` are tried.
NEARER_STARTS = 4
#: Where the design spans more than ``WIDE_DESIGN`` joints (a 6-joint arm's pose task), the
#: default budget is ``WIDE_STARTS`` starts: the design's points lie sparser in more dimensions
#: (docs/design.md §1.10 has what was measured).
WIDE_DESIGN, WIDE_STARTS = 4, 64
#: The task error (metres or the pose error) to which Newton descends at the search's tolerance
#: (:data:`._level.SEARCH_TOLERANCE`); the solution is then polished at the solve's own accuracy.
SEARCH_ERROR = 1e-7
#: Newton steps at the solve's accuracy from the search's root.
POLISH_ITERATIONS = 6
#: The compiled descent's rules (:func:`._descent.descent_of`): the constants above.
_RULES = (LARGEST_CONTROL, HESITANT_SHARE, HESITANT_STEPS, _INITIAL_RADIUS)


def distance(problem: Problem, z: FloatArray, z0: FloatArray) -> float:
    """The search's distance of ``z = (λ, x)`` from the start ``z0``:
    ``√(‖x − x0‖² / p + ‖λ − λ0‖² / (s σ²))``, ``σ = max(1, ‖λ0‖ / √s)``.

    Joints count in radians or metres, control coefficients relative to the start's
    root-mean-square coefficient (at least 1), each as a mean over its entries, so neither
    the many coefficients of a long Fourier series nor a large start speed dominates.
    """
    s, p = problem.basis.size, problem.arm.p
    lam0 = z0[:s]
    sigma = max(1.0, float(np.linalg.norm(lam0)) / math.sqrt(s))
    dx, dl = z[s:] - z0[s:], z[:s] - lam0
    return math.sqrt(float(dx @ dx) / p + float(dl @ dl) / (s * sigma * sigma))


def budget_of(run: Run, settings: SolverSettings) -> int:
    """The search's budget of starts: ``search_starts`` where it is set, else
    :data:`DEFAULT_STARTS`, or :data:`WIDE_STARTS` where the design spans more than
    :data:`WIDE_DESIGN` joints (the map's free joints; every joint for a map without them)."""
    if settings.search_starts:
        return settings.search_starts
    hmap = run.hmap
    designed = len(hmap.free_joints) if isinstance(hmap, InvariantManifold) else run.problem.arm.p
    return WIDE_STARTS if designed > WIDE_DESIGN else DEFAULT_STARTS


def level_search(run: Run, settings: SolverSettings) -> tuple[Status, str]:
    """The algorithm ``level-search``: the search alone (module docstring), from ``z0``."""
    if run.evaluation is None:
        run.accept(run.evaluate(run.problem.z0))
    found = search(run, settings)
    if found:
        return Status.CONVERGED, f"converged {found} (repeatable)"
    assert run.search is not None
    return Status.STALLED, run.search.reason


def prepare(run: Run, evaluation: Evaluation) -> None:
    """One reduced Newton step's solve and one screening at ``evaluation``, discarded: they load
    the compiled LU and integrations before the solve is timed
    (:attr:`mobile_ik.algorithms.Algorithm.prepare`)."""
    run.prepare_extended_solve(evaluation)
    if run.constrained:  # the search's kinematics carry no penalty: another kind of integration
        run.problem.kinematics().evaluate(evaluation.z)
    run.kin.residuals(evaluation.z[np.newaxis])  # the screening's compiled calls
    if isinstance(run.hmap, InvariantManifold):
        newton_step(run.hmap.reduced_matrix(evaluation), evaluation.e)
    if isinstance(run.hmap, StructuredSolve):
        run.hmap.structured_solve(evaluation, np.zeros(len(run.level)), -evaluation.e)
    coupling = plain_coupling(run.hmap)
    if coupling is not None:  # the search's Newton step on it (Level.newton_step)
        coupling.free_step(evaluation)
        level = Level(run)
        compiled = descent_of(level, level.kin, level.screening, _RULES)
        if compiled is not None:  # the compiled descent and screening, called with nothing to do
            warm(compiled, evaluation.z)


@dataclass
class _Tally:
    """What one search has found so far."""

    #: (distance from z0, start number, the path to the root at full accuracy, and its start's
    #: ``z`` where the path does not begin with the start's evaluation: :func:`_polished`
    #: leaves that to the answer, :func:`_report`), nearest first
    solutions: list[tuple[float, int, list[Evaluation], FloatArray | None]] = field(default_factory=list)
    #: starts descended from, and of them the ones nearer to z0 than a solution found
    tried: int = 0
    nearer: int = 0
    #: why the search ended
    ended: str = "every start was tried"
    #: a given start led to a solution: one block of the design's nearer starts follows
    refine: bool = False
    #: solutions refused: the motion enters an obstacle's or an enforced bound's margin
    outside: int = 0

    def keep(self, run: Run, path: list[Evaluation], start: FloatArray | None) -> bool:
        """Add the root ``path`` ends at to the solutions, nearest to ``z0`` first, unless its
        motion is refused (:meth:`Run.outside`, counted in :attr:`outside`)."""
        if run.outside(path[-1]):
            self.outside += 1
            return False
        problem = run.problem
        self.solutions.append((distance(problem, path[-1].z, problem.z0), self.tried, path, start))
        self.solutions.sort(key=lambda item: item[0])
        return True


def search(
    run: Run, settings: SolverSettings, extra: Sequence[FloatArray] = (), given_only: bool = False
) -> str:
    """Search the level ``run.level`` (module docstring); the nearest solution found becomes the
    run's iterate, after its start.

    ``extra``: joints to start from after ``x0`` (put on the level), before the design: where one
    leads to a solution, one block of the design's starts nearer to ``z0`` is tried too.
    ``given_only``: only from ``extra`` (not ``x0``), and the design only after a solution from
    one of them (``auto``'s descent from its least-drift point, after a search that found none).

    Returns:
        How it was found (``""`` where none was); :attr:`Run.search` reports the search.
    """
    level = Level(run)
    level.descent = descent_of(level, level.kin, level.screening, _RULES)  # None: in Python
    budget = budget_of(run, settings)
    level.budget = EVALUATIONS_PER_ITERATION * settings.max_iterations
    tally = _Tally()
    try:
        candidates = _candidates(level, SCREENED * budget)
        own = next(candidates, None)  # x0 on the level
        priors = [] if own is None or given_only else [own]
        given = level.usable_points([np.array(x, dtype=float) for x in extra])
        _from_priors(run, settings, level, tally, priors + given, len(priors))
        if tally.refine or not given_only:
            _from_design(run, settings, level, tally, candidates, budget)
    except StopError as exc:
        if exc.status is not Status.MAX_ITERATIONS:
            raise  # the solve's work bound: no phase may go on
        tally.ended = exc.message  # the search's evaluations are spent
    finally:
        run.evaluations += level.evaluations
        run.closest = None if level.closest is None else level.closest[0]
    return _report(run, tally, budget)


def _from_priors(
    run: Run, settings: SolverSettings, level: Level, tally: _Tally, priors: list[FloatArray], own: int
) -> None:
    """Descend from ``x0`` on the level (``own``: 1, or 0 where it is not among ``priors``) and the
    given starts, in turn, up to the first solution."""
    for index, z in enumerate(priors, start=1 - own):
        usable, path, start = _descend(run, settings, level, z)
        if not usable:
            continue
        tally.tried += 1
        if path is not None and tally.keep(run, path, start):
            tally.ended = "the start's own joints led to it"
            tally.refine = index > 0  # one block of nearer starts (module docstring)
            if tally.refine:
                tally.ended = "a given start led to it, then the nearer starts of one block were tried"
            return


def _from_design(
    run: Run,
    settings: SolverSettings,
    level: Level,
    tally: _Tally,
    candidates: Iterator[FloatArray],
    budget: int,
) -> None:
    """Descend from the design's candidates, screened by blocks, until a solution (and the nearer
    starts the module docstring names) or the budget of ``budget`` starts."""
    problem = run.problem
    solutions = tally.solutions
    while (tally.refine or not solutions) and tally.tried < budget:
        block = min(BLOCK, budget - tally.tried)
        screened = level.screen(list(itertools.islice(candidates, SCREENED * block)))
        if not screened:
            return
        screened.sort(key=lambda item: item[0])
        for _, candidate in screened[:block]:
            if solutions:
                if distance(problem, candidate, problem.z0) >= solutions[0][0]:
                    continue  # it would hardly give a nearer solution (module docstring)
                if tally.nearer >= NEARER_STARTS:
                    tally.ended = f"{NEARER_STARTS} starts nearer to z0 than the nearest solution were tried"
                    break
                tally.nearer += 1
            tally.tried += 1
            _, path, start = _descend(run, settings, level, candidate)
            if path is None or any(_same_root(problem, path[-1].z, o[2][-1].z) for o in solutions):
                continue
            first = not solutions
            if tally.keep(run, path, start) and first:
                tally.ended = "the starts of its block nearer to z0 were tried"
        if tally.refine:
            return


def _report(run: Run, tally: _Tally, budget: int) -> str:
    """:attr:`Run.search` from ``tally``, and the nearest solution the run's iterate, after its
    start; how it was found, or ``""``."""
    tried, solutions = tally.tried, tally.solutions
    if not solutions:
        reason = f"no solution on the start's level found in {tried} starts"
        if tally.outside:
            reason += f" ({tally.outside} found whose motion enters an obstacle or leaves a state bound)"
        run.search = Search(tried, 0, budget, None, reason)
        return ""
    near, index, path, start = solutions[0]
    reason = f"{len(solutions)} solution(s) on the start's level in {tried} starts; {tally.ended}"
    run.search = Search(tried, len(solutions), budget, near, reason)
    if start is not None:  # the answer's start at the solve's accuracy heads its path
        head = _evaluated(run, start)
        path = path if head is None else [head, *path]
    run.restart(f"level search: the nearest of {reason}, from start {index}")
    for ev in path:
        run.accept(ev)
    return f"on the start's level, the nearest of {len(solutions)} solution(s) found in {tried} starts"


def _descend(
    run: Run, settings: SolverSettings, level: Level, z: FloatArray
) -> tuple[bool, list[Evaluation] | None, FloatArray | None]:
    """One start's descent to a solution on the level from ``z``: whether the platform could be
    integrated at ``z``, the path to the solution evaluated at the solve's accuracy (the first
    evaluations are at the search's, cheaper one, by the compiled descent where
    :attr:`Level.descent` serves the problem) or None, and the start ``z`` where the path does
    not begin with its evaluation (:func:`_polished`), else None."""
    if level.descent is not None:
        usable, rough_z = level.descend(z, START_ITERATIONS, max(settings.tolerance, SEARCH_ERROR))
        if not usable:
            return False, None, None
    else:
        start = level.evaluate(z)  # with J, for Newton's first step
        if start is None:
            return False, None, None
        if level.manifold is None:
            return True, _full_descent(run, settings, level, start.z), None
        rough = _reduced_descent(level, start, START_ITERATIONS, max(settings.tolerance, SEARCH_ERROR))
        rough_z = None if rough is None else rough.z
    if rough_z is None:
        return True, None, None
    return True, _polished(run, settings, level, rough_z), z


def _polished(run: Run, settings: SolverSettings, level: Level, rough: FloatArray) -> list[Evaluation] | None:
    """The rough root ``rough`` at the solve's accuracy, then polished there
    (:data:`POLISH_ITERATIONS` steps): the path, or None.  The start is evaluated at the solve's
    accuracy for the answer alone (:func:`_report`): of the several roots a search may find, one
    is returned (on Fig. 3, 1 of 3)."""
    root = level.evaluate(rough, run.kin)
    if root is None:
        return None
    if largest_magnitude(run.h_residual(root.z)) > REPEATABLE_DRIFT:
        return None  # a held joint off its level value (a start that was not on the level)
    path = [root]
    polished = _reduced_descent(level, root, POLISH_ITERATIONS, settings.tolerance, run.kin, path)
    return None if polished is None else path


def _evaluated(run: Run, z: FloatArray) -> Evaluation | None:
    """The answer's start ``z`` at the solve's accuracy, counted and charged as the search's
    evaluations are (None where it cannot be integrated: the path then begins at the root)."""
    run.evaluations += 1
    try:
        evaluation = run.kin.evaluate(z)
    except IntegrationError:
        run.charge(run.kin.max_steps)
        return None
    run.charge(evaluation.steps)
    return evaluation


def _candidates(level: Level, count: int) -> Iterator[FloatArray]:
    """Up to ``count`` usable points on the level: ``x0``, ``x0`` with the coupled joints' signs
    changed (every other sign branch), then the Halton design (module docstring)."""
    batches = itertools.chain([list(_sign_branches(level))], _designed(level, 64 * count))
    return itertools.islice((z for joints in batches for z in level.usable_points(joints)), count)


def _designed(level: Level, limit: int) -> Iterator[list[FloatArray]]:
    """The first ``limit`` joints of the design over :func:`design_ranges` (the held joints at
    ``x0``'s values; the coupled ones by :func:`coupled_design`, chosen by the design's last
    coordinate; its first point, the corner of every range, left out), in batches of 64: a
    bound where most points are unusable."""
    problem = level.problem
    x0, free = problem.x0, level.free
    coupled = _coupled(level)
    lower, upper = design_ranges(problem, level.box, coupled)
    columns = [int(np.flatnonzero(free == j)[0]) for j in coupled]
    batch = 64
    for drawn in range(1, 1 + limit, batch):
        joints = np.repeat(x0[np.newaxis], batch, axis=0)
        u = design(drawn, batch, free.size + 1)
        u, choice = u[:, :-1], u[:, -1]
        joints[:, free] = lower[free] + u * (upper[free] - lower[free])
        for j, k in zip(coupled, columns, strict=True):
            joints[:, j] = coupled_design(u[:, k], choice, lower[j], upper[j])
        yield list(joints)


def _sign_branches(level: Level) -> Iterator[FloatArray]:
    """``x0``, then ``x0`` with each other combination of the coupled joints' signs (within
    enforced limits), fewest changes first."""
    x0 = level.problem.x0
    yield x0.copy()
    coupled = _coupled(level)
    for k in range(1, len(coupled) + 1):
        for chosen in itertools.combinations(coupled, k):
            x = x0.copy()
            x[list(chosen)] *= -1.0
            if level.box is None or bool(np.all((level.box[0] <= x) & (x <= level.box[1]))):
                yield x


def _coupled(level: Level) -> list[int]:
    """The free joints coupled to a control by the map (none where it names none)."""
    free = set(level.free.tolist())
    return [j for j in getattr(level.hmap, "joints", ()) if j in free]


def _same_root(problem: Problem, z: FloatArray, other: FloatArray) -> bool:
    s = problem.basis.size
    x, y = z[s:], other[s:]
    return bool(np.abs(x - y).max() <= SAME_ROOT * (1.0 + np.abs(x).max()))


def _reduced_descent(
    level: Level,
    ev: Evaluation,
    iterations: int,
    goal: float,
    kin: Kinematics | None = None,
    path: list[Evaluation] | None = None,
) -> Evaluation | None:
    """Newton in a trust region on ``e(λ(x), x) = 0`` over the free joints, from ``ev`` on the
    level (module docstring), until ``‖e‖ < goal``: the root's evaluation, or None.  ``kin``:
    the kinematics to evaluate by (default the search's); ``path`` gets every accepted one."""
    assert level.manifold is not None
    e = ev.e
    phi = float(e @ e)
    radius, hesitant = _INITIAL_RADIUS, 0
    step: FloatArray | None = None  # the Newton step and its largest entry (full), kept until one is accepted
    goal *= goal
    with quiet():  # a point at a pole: refused by Level.trial
        weights = level.weights(ev.z)  # carried from iterate to iterate (Level.trial)
        for _ in range(iterations):
            if phi < goal:
                return ev
            if step is None:
                step = level.newton_step(ev)
                full = largest_magnitude(step)
            d = step * (radius / full) if full > radius else step
            moved = level.trial(ev.z, weights, d)
            trial = None if moved is None else level.evaluate(moved[0], kin)
            phi_t = math.inf if trial is None else float(trial.e @ trial.e)
            if trial is None or not phi_t < phi:
                radius = 0.25 * min(full, radius)
                if radius < 1e-9:
                    return None
                continue
            # the gain ratio against the linear model, whose prediction for the full step is 0
            shortened = min(1.0, radius / full) if full else 1.0
            predicted = phi * (1.0 - (1.0 - shortened) ** 2)
            gain = (phi - phi_t) / predicted if predicted > 0.0 else 0.0
            if gain > 0.75 and full > radius:
                radius *= 2.0
            elif gain < 0.25:
                radius = 0.25 * min(full, radius)
            hesitant = hesitant + 1 if phi_t > (1.0 - HESITANT_SHARE) * phi else 0
            assert moved is not None
            ev, e, phi, step, weights = trial, trial.e, phi_t, None, moved[1]
            if path is not None:
                path.append(ev)
            if hesitant >= HESITANT_STEPS and not phi < goal:
                return None
    return ev if phi < goal else None


def _full_descent(
    run: Run, settings: SolverSettings, level: Level, start: FloatArray
) -> list[Evaluation] | None:
    """``newton`` on ``F = (H − c, e)`` from ``start`` (a map without the level's
    parametrisation) in a run of its own: the accepted evaluations, the root last, or None."""
    sub = Run(run.problem, run.kin, run.hmap, run.level, None, box=run.box, trail=[], work=run.work)
    try:
        ev = sub.attempt(start)
        if ev is None:
            return None
        sub.accept(ev)
        status, _ = newton(sub, replace(settings, max_iterations=START_ITERATIONS), impatient=True)
    finally:
        level.evaluations += sub.evaluations
        run.work = sub.work
    if status is not Status.CONVERGED or sub.drift[-1] > REPEATABLE_DRIFT:
        return None
    return sub.trail


#: ``level-search``: ``search_starts``; within the joint limits, clear of the obstacles; every
#: evaluation at its own tolerances (no forcing).
ALGORITHM = Algorithm(
    "level-search",
    level_search,
    options=frozenset({"search_starts"}),
    bounded=True,
    avoids=True,
    prepare=prepare,
    forcing=None,
)
