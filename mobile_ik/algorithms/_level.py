"""The level ``H = c`` of one level search (:mod:`.level_search`): how a point is put on it,
checked and evaluated, and the reduced Newton step on it (docs/design.md §1.10)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..kinematics import Evaluation, IntegrationError, Kinematics
from ..linalg import SingularError, solve_checked
from ..maps import CouplingMap, Domain, InvariantManifold, Projection, StructuredSolve
from ..settings import Status
from . import _descent
from ._run import WORK_BOUND, Run, StopError

__all__ = [
    "LARGEST_CONTROL",
    "SCREEN_TOLERANCE",
    "SEARCH_TOLERANCE",
    "Level",
    "newton_step",
    "plain_coupling",
    "quiet",
]

FloatArray = NDArray[np.float64]

#: A start whose control coefficients exceed this (in magnitude) is skipped: a coupled joint
#: that near its pole makes the platform race (the problems' controls are of order 1–10).
LARGEST_CONTROL = 60.0
#: The integrator's tolerance (rtol = atol) while searching.
SEARCH_TOLERANCE = 1e-8
#: The integrator's tolerance (rtol = atol) of the screening of candidates: their task error
#: only ranks them, and a chosen one is evaluated again at :data:`SEARCH_TOLERANCE`.
SCREEN_TOLERANCE = 1e-6


class Level:
    """The level ``H = c`` of one search: how a point is put on it, checked and evaluated (the
    map's capabilities looked up once); it counts its evaluations."""

    def __init__(self, run: Run) -> None:
        problem = run.problem
        self.problem, self.hmap, self.level = problem, run.hmap, run.level
        self.s = problem.basis.size
        self.domain = self.hmap if isinstance(self.hmap, Domain) else None
        self.manifold = self.hmap if isinstance(self.hmap, InvariantManifold) else None
        self.projection = self.hmap if isinstance(self.hmap, Projection) else None
        self.structured = self.hmap if isinstance(self.hmap, StructuredSolve) else None
        #: a coupling map whose level, domain, poles and solve are the base class's: many points
        #: are put on the level and checked at once (:meth:`CouplingMap.on_manifold_rows`), and a
        #: descent's steps and trial points are formed from its weights (:meth:`newton_step`,
        #: :meth:`trial`)
        self.rows = plain_coupling(self.hmap)
        self._on_level = np.zeros(len(run.level))  # H's change in a step along the level
        joints = self.manifold.free_joints if self.manifold is not None else range(problem.arm.p)
        self.free = np.asarray(joints, dtype=np.intp)
        self._free_at = self.s + self.free  # the free joints' entries of z
        self._every_free = bool(np.array_equal(self.free, np.arange(problem.arm.p)))  # no held joint
        self.box = None if run.box is None else (run.box[0][self.s :], run.box[1][self.s :])
        #: the search's kinematics: the solve's, at :data:`SEARCH_TOLERANCE` unless it is tighter
        tolerance = max(SEARCH_TOLERANCE, run.kin.rtol), max(SEARCH_TOLERANCE, run.kin.atol)
        self.kin = problem.kinematics(rtol=tolerance[0], atol=tolerance[1])
        self.kin.max_steps = run.kin.max_steps
        #: the screening's kinematics, at :data:`SCREEN_TOLERANCE` unless the search's is tighter
        screening = max(SCREEN_TOLERANCE, tolerance[0]), max(SCREEN_TOLERANCE, tolerance[1])
        self.screening = self.kin
        if screening != tolerance:
            self.screening = problem.kinematics(rtol=screening[0], atol=screening[1])
            self.screening.max_steps = run.kin.max_steps
        self.evaluations = 0
        self.budget = 0
        self.run = run
        #: the point of least task error evaluated, and that error squared
        self.closest: tuple[FloatArray, float] | None = None
        #: the compiled descent's inputs where the problem is one it serves (set by the search:
        #: :func:`._descent.descent_of`), else None: the descent runs in Python
        self.descent: _descent.Descent | None = None

    def point(self, x: FloatArray) -> FloatArray:
        """``z`` on the level at joints ``x``: ``λ = on_manifold(c, x)``; for a map without it, the
        map's projection of ``(λ0, x)`` onto the level where it has one, else ``(λ0, x)``.

        Call it within :func:`quiet`: a coupled joint at its pole gives an infinite coefficient,
        which :meth:`usable` refuses (one context per descent, not per point).
        """
        if self.manifold is not None:
            return np.concatenate([self.manifold.on_manifold(self.level, x), x])
        z = np.concatenate([self.problem.lambda0, x])
        return z if self.projection is None else self.projection.project(z, self.level, z)

    def usable_points(self, joints: Sequence[FloatArray]) -> list[FloatArray]:
        """:meth:`point` at each of ``joints``, the :meth:`usable` ones (the same numbers and the
        same choice, all at once where the map is a plain coupling map)."""
        if self.rows is not None and len(joints):
            xs = np.array(joints, dtype=float, ndmin=2)
            with quiet():
                lam, inside = self.rows.on_manifold_rows(self.level, xs)
            zs = np.concatenate([lam, xs], axis=1)
            usable = inside & np.isfinite(zs).all(axis=1)
            usable[usable] = np.abs(lam[usable]).max(axis=1) <= LARGEST_CONTROL
            return list(zs[usable])
        with quiet():
            points = [self.point(x) for x in joints]
        return [z for z in points if self.usable(z)]

    def newton_step(self, ev: Evaluation) -> FloatArray:
        """The reduced Newton step ``−E⁻¹ e`` over the free joints (eq. 16) at ``ev`` on the level:
        by the map's structured solve of ``[DH; J] d = (0, −e)`` where it has one (its free
        joints' entries are that step, formed and solved in one compiled call), else by ``E``;
        the least-squares step where ``E`` is singular.  A plain coupling map forms it by
        :meth:`CouplingMap.free_step` (the same numbers, fewer operations)."""
        if self.rows is not None:
            try:
                return self.rows.free_step(ev)
            except SingularError:
                pass
        elif self.structured is not None:
            try:
                return self.structured.structured_solve(ev, self._on_level, -ev.e)[self._free_at]
            except SingularError:
                pass
        assert self.manifold is not None
        return newton_step(self.manifold.reduced_matrix(ev), ev.e)

    def weights(self, z: FloatArray) -> FloatArray | None:
        """The coupled weights at ``z`` (:meth:`CouplingMap.weight`) where the map is a plain
        coupling map, else None: what :meth:`trial` needs of the iterate it moves from."""
        return None if self.rows is None else self.rows.weight(z[self.s :])

    def trial(
        self, z: FloatArray, weights: FloatArray | None, d: FloatArray
    ) -> tuple[FloatArray, FloatArray | None] | None:
        """The point on the level at ``z``'s joints with the free ones moved by ``d`` (cut to
        :attr:`box`) and its weights (as :meth:`weights`), where it is :meth:`usable` from ``z``;
        else None.  ``weights``: ``z``'s, from :meth:`weights` or from the trial that gave ``z``.
        A plain coupling map's point is put on the level and checked with one call of its
        weight: the same numbers and the same choice as :meth:`point` and :meth:`usable`.

        Call it within :func:`quiet` (:meth:`point`).
        """
        if self._every_free:
            x = z[self.s :] + d
        else:
            x = z[self.s :].copy()
            x[self.free] += d
        if self.box is not None:
            x = np.minimum(np.maximum(x, self.box[0]), self.box[1])  # np.clip's numbers, quicker
        if self.rows is None:
            point = self.point(x)
            return (point, None) if self.usable(point, z) else None
        assert weights is not None
        w = self.rows.weight(x)
        lam = self.rows.coefficients(self.level, w)
        if not (self._controlled(lam.tolist()) and all(map(math.isfinite, x.tolist()))):
            return None
        if self.rows.crossed(weights, w) is not None or not self.rows.inside(w):
            return None
        return np.concatenate([lam, x]), w

    def usable(self, z: FloatArray, previous: FloatArray | None = None) -> bool:
        """Finite, controls at most :data:`LARGEST_CONTROL`, inside the map's domain (and not
        across a pole from ``previous``)."""
        values = z.tolist()
        if not (self._controlled(values[: self.s]) and all(map(math.isfinite, values[self.s :]))):
            return False
        if self.domain is None:
            return True
        if previous is not None and self.domain.crossing(previous, z):
            return False
        return not self.domain.domain_error(z)

    @staticmethod
    def _controlled(lam: list[float]) -> bool:
        """Whether the control coefficients ``lam`` are finite and at most :data:`LARGEST_CONTROL`
        in magnitude."""
        return all(map(math.isfinite, lam)) and max(map(abs, lam)) <= LARGEST_CONTROL

    def evaluate(self, z: FloatArray, kin: Kinematics | None = None) -> Evaluation | None:
        """The evaluation at ``z`` (by the search's kinematics unless ``kin``), or None where the
        platform cannot be integrated.

        Raises:
            StopError: the search's evaluations are spent.
        """
        self._count()
        kin = kin or self.kin
        try:
            evaluation = kin.evaluate(z)
        except IntegrationError:
            self.run.charge(kin.max_steps)
            return None
        self.run.charge(evaluation.steps)
        self._closer(evaluation.z, evaluation.e)
        return evaluation

    def screen(self, zs: Sequence[FloatArray]) -> list[tuple[float, FloatArray]]:
        """The task error alone at each of ``zs`` (:meth:`Kinematics.residuals`: ``q`` integrated
        without its sensitivity, all in one compiled call; by the compiled descent's screening,
        :func:`._descent.screen`, where :attr:`descent` serves the problem), each counted as an
        evaluation: ``(‖e‖², z)`` per point, the points where the platform cannot be integrated
        left out.

        Raises:
            StopError: the search's evaluations are spent (the points it had left are screened).
        """
        left = max(0, self.budget - self.evaluations)
        self.evaluations += min(len(zs), left)
        states = self.problem.platform.n
        screened = []
        if left and zs and self.descent is not None:
            rows = np.array(zs[:left])
            errors, steps, usable = _descent.screen(self.descent, rows)
            self.run.charge(int(steps.sum()), states)
            for error, z, ok in zip(errors.tolist(), rows, usable.tolist()):
                if ok:
                    self._closest_at(z, error)
                    screened.append((error, z))
        else:
            for residual in self.screening.residuals(np.array(zs[:left])) if left and zs else ():
                if residual is None:
                    self.run.charge(self.screening.max_steps, states)
                    continue
                self.run.charge(residual.steps, states)
                self._closer(residual.z, residual.e)
                screened.append((float(residual.e @ residual.e), residual.z))
        if len(zs) > left:
            self._count()
        return screened

    def descend(self, z: FloatArray, iterations: int, goal: float) -> tuple[bool, FloatArray | None]:
        """The compiled descent (:attr:`descent`, :func:`._descent.descend`) from ``z`` on the
        level at the search's kinematics: whether the platform could be integrated at ``z``, and
        the rough root's ``z`` (None where it found none); its evaluations counted, its
        integration charged and its closest point kept, as :meth:`evaluate` does for each.

        Raises:
            StopError: the search's evaluations are spent, or the solve's work bound.
        """
        assert self.descent is not None
        run = self.run
        found = _descent.descend(
            self.descent,
            z,
            iterations,
            goal,
            self.budget - self.evaluations,
            (WORK_BOUND - run.work) // run._states,  # the integrator steps the bound has left
        )
        self.evaluations += found.evaluations
        run.charge(found.steps)
        if math.isfinite(found.closest_error):
            self._closest_at(found.closest, found.closest_error)
        if found.status == _descent.SPENT:
            raise StopError(Status.MAX_ITERATIONS, f"the search spent its {self.budget} evaluations")
        if found.status == _descent.UNUSABLE:
            return False, None
        return True, found.z if found.status == _descent.ROOT else None

    def _count(self) -> None:
        self.evaluations += 1
        if self.evaluations > self.budget:
            raise StopError(Status.MAX_ITERATIONS, f"the search spent its {self.budget} evaluations")

    def _closer(self, z: FloatArray, e: FloatArray) -> None:
        self._closest_at(z, float(e @ e))

    def _closest_at(self, z: FloatArray, error: float) -> None:
        """Keep ``z`` as :attr:`closest` where its task error squared ``error`` is less."""
        if self.closest is None or error < self.closest[1]:
            self.closest = (z, error)


def newton_step(E: FloatArray, e: FloatArray) -> FloatArray:
    """``−E⁻¹ e``; where ``E`` is singular, the least-squares step."""
    try:
        return -solve_checked(E, e, "the matrix E of eq. (16)")
    except SingularError:
        from scipy.linalg import lstsq  # here: scipy.linalg's import is 0.19 s of a command's start

        return -lstsq(E, e, check_finite=False)[0]


def plain_coupling(hmap: object) -> CouplingMap | None:
    """``hmap`` where it is a coupling map that puts points on a level, bounds its domain, tells a
    pole crossing and solves as :class:`CouplingMap` does (a subclass may override any), else
    None: the maps :class:`Level` forms steps and points for from their weights."""
    if not isinstance(hmap, CouplingMap):
        return None
    names = ("on_manifold", "domain_error", "crossing", "structured_solve")
    return hmap if all(getattr(type(hmap), name) is getattr(CouplingMap, name) for name in names) else None


def quiet() -> np.errstate:
    """The floating-point warnings a point put on the level may raise, silenced: a coupled joint
    at its pole (``w = 0``) gives an infinite or undefined coefficient (:meth:`Level.point`)."""
    return np.errstate(divide="ignore", invalid="ignore", over="ignore")
