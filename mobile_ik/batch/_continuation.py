"""Continuation on the shared level: the targets of one batch solved from their neighbours' solutions.

The inputs of one problem with many targets and a shared start share the start's level
``H(z) = c``, ``c = H(z0)``: on it the inverse is a function of the target, and a neighbour's
solution is a start a few Newton steps from the answer.  The inputs are cut into blocks of
:data:`BLOCK` in input order (the last one shorter); nothing crosses a block.  Within a block
the targets are taken in the order of a nearest-neighbour spanning tree (Prim's, from the
block's first input; ties to the lowest input): each next target is the one nearest to those
taken before it.  A target is solved from the solution of the nearest target taken before it
whose answer lies on the level, by the level search's descent on the level compiled
(:class:`mobile_ik.algorithms._continue.Continuation`: one call a target, one
:class:`~mobile_ik.algorithms._descent.Descent` a block); that answer is accepted where the
descent reaches the tolerance within :data:`~mobile_ik.algorithms._continue.ITERATIONS` steps
(on the level to 1e-9, within the joint limits and, where the state bounds are enforced, with a
motion outside their margins: the penalty integral that ``auto`` keeps at zero is zero there
too, :mod:`mobile_ik.algorithms.auto`).  For a problem the compiled descent does not serve it is
Newton on the full system ``F(z) = (H(z) − c, K(z) − y_d)`` from Python
(:func:`mobile_ik.algorithms.newton.newton`, the level kept at ``c``, :data:`NEWTON_ITERATIONS`
iterations).  Any other target — the block's first,
one with no solved neighbour, one whose continuation fails — gets the batch's own solve, from
``z0``.  Block, order and neighbours follow from the inputs alone, so the records are the same
bit for bit for any number of workers and on a Dask cluster.

A continued answer's :class:`~mobile_ik.results.Search` names the input it was continued from
(``origin``).  Where the level holds several roots for a target, the continuation follows its
neighbour's root, the solve from ``z0`` the one its search finds nearest to ``z0``: they may
differ (docs/design.md §1.13).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..algorithms import ALGORITHM_REGISTRY, limits_mode, solve
from ..algorithms._continue import Continuation
from ..algorithms.level_search import distance
from ..errors import ProblemError
from ..kinematics import IntegrationError, Kinematics
from ..problem import Problem
from ..results import Result, Search
from ..settings import DEFAULT_STARTS, SolverSettings
from ..validate import flag

__all__ = ["BLOCK", "NEWTON_ITERATIONS", "continues", "solve_block", "spanning_order"]

FloatArray = NDArray[np.float64]

#: Inputs per block of the continuation, in input order (fixed: the records must not depend on
#: how many workers share the batch).
BLOCK = 128
#: Iterations of the continuation by Newton from Python, where the compiled step does not
#: serve the problem (the continued answers on Fig. 2's level took 3–6; a failed continuation
#: costs them all).
NEWTON_ITERATIONS = 6


def continues(problems: Sequence[Problem], settings: SolverSettings, asked: Any, single: bool) -> bool:
    """Whether a batch of ``problems`` is solved by continuation: ``asked`` (``continuation=``:
    None, the default, where it applies; True: it must; False: never).  It applies to one
    problem (``single``) whose inputs share the start, solved by an algorithm that searches the
    start's level (one that takes ``search_starts``: ``auto``, ``level-search``), without
    obstacles or collision checks (the clearance of an arm's motion depends on its start).

    Raises:
        ProblemError: ``asked`` is not None, True or False (key ``continuation``), or True for a
            batch it does not apply to (the reason said).
    """
    if asked is None:
        wanted = None
    else:
        wanted = flag(asked, "continuation")
        if not wanted:
            return False
    why = _why_not(problems, settings, single)
    if why and wanted:
        raise ProblemError(f"cannot continue on the shared level: {why}", key="continuation", value=True)
    return not why


def _why_not(problems: Sequence[Problem], settings: SolverSettings, single: bool) -> str:
    """Why a batch cannot be solved by continuation (``""``: it can)."""
    if not single:
        return "a list of problems has no shared level"
    first = problems[0]
    if "search_starts" not in ALGORITHM_REGISTRY.get(settings.algorithm).options:
        return f"algorithm '{settings.algorithm}' does not search the start's level"
    if any(not (np.array_equal(p.q0, first.q0) and np.array_equal(p.z0, first.z0)) for p in problems[1:]):
        return "the inputs do not share their start"
    if first.collides or first.obstacles:
        return "the problem has obstacles or collision checks"
    return ""


def spanning_order(points: FloatArray) -> list[int]:
    """The rows of ``points`` in the order of Prim's nearest-neighbour spanning tree from row 0:
    each next row the one nearest (Euclidean) to the rows before it, the lowest on a tie."""
    count = len(points)
    order = [0]
    taken = np.zeros(count, dtype=bool)
    taken[0] = True
    nearest = _squared(points, points[0])
    for _ in range(count - 1):
        k = int(np.argmin(np.where(taken, np.inf, nearest)))
        order.append(k)
        taken[k] = True
        nearest = np.minimum(nearest, _squared(points, points[k]))
    return order


def _squared(points: FloatArray, point: FloatArray) -> FloatArray:
    d = points - point
    return (d * d).sum(axis=1)  # no BLAS: the same bits wherever it runs


def solve_block(
    problems: Sequence[Problem], inputs: Sequence[int], settings: SolverSettings, compiled: bool = True
) -> list[Result]:
    """The results of one block's ``problems`` (input numbers ``inputs``), in their order, by
    continuation (module docstring); ``compiled``: by the compiled step where it serves the
    problem (else by Newton from Python, as for a problem it does not serve)."""
    targets = np.array([p.target for p in problems], dtype=float)
    first = problems[0]
    assert first.map is not None
    level = np.asarray(first.map.value(first.z0), dtype=float)
    step = _compiled_step(first, settings, level) if compiled else None
    if step is None:
        step = _newton_step(first, settings, level)
    results: list[Result | None] = [None] * len(problems)
    on_level: list[int] = []  # the positions whose answers lie on the level, in the order solved
    for k in spanning_order(targets):
        result = None
        if on_level:
            near = on_level[int(np.argmin(_squared(targets[on_level], targets[k])))]
            neighbour = results[near]
            assert neighbour is not None
            result = step(problems[k], neighbour, inputs[near])
        if result is None:
            result = solve(problems[k], settings)
        if result.converged and result.repeatable:
            on_level.append(k)
        results[k] = result
    return results  # type: ignore[return-value]


#: ``step(problem, neighbour, origin)``: ``problem``'s answer continued from ``neighbour``'s (the
#: answer of input ``origin``), or None where the continuation fails.
_Step = Callable[[Problem, Result, int], "Result | None"]


def _compiled_step(first: Problem, settings: SolverSettings, level: FloatArray) -> _Step | None:
    """The compiled continuation step (:class:`mobile_ik.algorithms._continue.Continuation`) of
    ``first``'s block, None where it does not serve the problem (or its start cannot be
    integrated: every target is then solved, and refused, on its own)."""
    try:
        continuation = Continuation.of(first, settings, level)
    except IntegrationError:
        return None
    return None if continuation is None else continuation.step


def _newton_step(first: Problem, settings: SolverSettings, level: FloatArray) -> _Step:
    """The continuation step by ``newton`` from Python (:func:`_continued`)."""
    bounded = limits_mode(first, settings) == "enforce" and first.penalty(True) is not None
    # the penalty of the enforced state bounds' margins: auto refuses an answer where it is not 0
    margins = (
        first.kinematics(rtol=settings.rtol, atol=settings.atol, avoid=True, bounded=True)
        if bounded
        else None
    )
    newton = SolverSettings(
        algorithm="newton",
        tolerance=settings.tolerance,
        max_iterations=min(settings.max_iterations, NEWTON_ITERATIONS),
        rtol=settings.rtol,
        atol=settings.atol,
    )
    return functools.partial(_continued, settings=settings, newton=newton, level=level, margins=margins)


def _continued(
    problem: Problem,
    neighbour: Result,
    origin: int,
    *,
    settings: SolverSettings,
    newton: SolverSettings,
    level: FloatArray,
    margins: Kinematics | None,
) -> Result | None:
    """Newton (settings ``newton``) from ``neighbour``'s solution to ``problem``'s target at
    ``level``: the result, as if of ``problem`` and ``settings``, where it converged on the level
    (and its motion keeps out of the state bounds' margins: no penalty by ``margins``, where
    given); else None."""
    try:
        found = solve(problem.replace(x0=neighbour.x, lambda0=neighbour.lam), newton, level=level)
    except ProblemError:  # a start the solve refuses (it is the neighbour's answer): solved from z0
        return None
    if not (found.converged and found.repeatable):
        return None
    if margins is not None and _penalised(margins, found.z):
        return None
    how = f"continued from input {origin}'s solution on the start's level"
    search = Search(
        0,
        1,
        settings.search_starts or DEFAULT_STARTS,
        distance(problem, found.z, problem.z0),
        f"{how}: no search",
        origin,
    )
    message = f"{how}: newton {found.message}"
    return dataclasses.replace(found, problem=problem, settings=settings, message=message, search=search)


def _penalised(margins: Kinematics, z: FloatArray) -> bool:
    """Whether the motion at ``z`` enters the margin of an enforced state bound (or cannot be
    integrated with the penalty)."""
    try:
        return margins.evaluate(z).penalty > 0.0
    except IntegrationError:
        return True
