"""What a batch solves: :func:`solve_many`'s inputs checked and expanded (one problem with many
targets or starts, or a list of problems), run serially here, on local workers
(:mod:`.local`) or on a Dask cluster (:mod:`.cluster`), the results in input order."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..algorithms import settings_for
from ..errors import ProblemError
from ..problem import Problem
from ..results import Result
from ..settings import SolverSettings
from ..validate import whole_number
from ._continuation import BLOCK, continues
from ._work import BatchEach, BatchProgress, WorkerLostError, _items, _Sink, _solved, _structure
from .cluster import _run_dask
from .local import _run_local

FloatArray = NDArray[np.float64]


def solve_many(
    problem: Problem | Sequence[Problem],
    targets: ArrayLike | None = None,
    starts: ArrayLike | None = None,
    settings: SolverSettings | None = None,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    progress: BatchProgress | None = None,
    check: bool = False,
    continuation: bool | None = None,
    each: BatchEach | None = None,
) -> list[Result]:
    """Solve many problems; the results in input order, the same bits for any ``workers`` and on Dask.

    Args:
        problem: one problem, or a list of problems (then no ``targets`` nor ``starts``).
        targets: tool targets ``y_d``, shape (k, 3), metres; default: the problem's.
        starts: initial platform states ``q0``, shape (k, n); default: the problem's.  With
            both, the same number of rows, or one of them a single row (used for every input).
        settings: solver settings for every solve (default :class:`SolverSettings`).
        workers: local worker processes; None: :func:`default_workers` (the idle cores, serial
            for a small batch); 1: serial, in this process.
        scheduler: a Dask scheduler address (``"tcp://host:port"``) or a
            ``dask.distributed.Client``: run the chunks on that cluster (``workers`` is
            then ignored).  Dask is imported only then.
        progress: called as ``progress(done, total)`` after each chunk.
        each: called as ``each(index, result)`` with every result in input order, as soon as
            it and all before it are solved (to stream them out).
        check: re-check the results by :func:`mobile_ik.verify_many`, a chunk at a time where it
            was solved (each as :func:`mobile_ik.verify` would).
        continuation: solve the targets of one problem and start from their neighbours'
            solutions on the shared level, the full solve only where that fails
            (:mod:`._continuation`; each continued result's ``search.origin`` names its
            neighbour); None, the default: wherever it applies (one problem, a shared start,
            ``auto`` or ``level-search``, no obstacles, collision checks nor enforced state
            bounds); False: every input solved on its own, as :func:`mobile_ik.solve` would;
            True: refused where it does not apply.

    Returns:
        One :class:`Result` per input, in input order.

    Raises:
        ProblemError: a bad ``targets`` or ``starts`` row (key ``targets[i]``,
            ``starts[i]``), bad ``workers`` or ``continuation``, or what :func:`mobile_ik.solve`
            raises.
        WorkerLostError: a chunk killed its worker process twice (see the module docstring).
        MobileIKError: the Dask scheduler cannot be reached.
    """
    problems = _inputs(problem, targets, starts)
    settings = settings or SolverSettings()
    for base in {_structure(p): p for p in problems}.values():
        settings_for(base, settings)  # refused here, not in every worker
    continued = continues(problems, settings, continuation, isinstance(problem, Problem))
    chosen = workers if workers is not None else default_workers(len(problems), continued=continued)
    count = whole_number(chosen, "workers")
    sink = _Sink(problems, settings, progress, each)
    if scheduler is None and (count == 1 or len(problems) <= 1):
        _serial(problems, settings, check, continued, sink)
        return sink.results  # type: ignore[return-value]
    bases, items = _items(problems)
    if scheduler is not None:
        lost = _run_dask(scheduler, bases, items, settings, check, continued, sink)
    else:
        lost = _run_local(count, bases, items, settings, check, continued, sink)
    if lost:
        raise WorkerLostError(lost, sink.results)
    return sink.results  # type: ignore[return-value]


def _inputs(problem: Problem | Sequence[Problem], targets: Any, starts: Any) -> list[Problem]:
    """The problem of every input, each validated (errors name ``targets[i]``, ``starts[i]``)."""
    if not isinstance(problem, Problem):
        problems = list(problem)
        if targets is not None or starts is not None:
            raise ProblemError("targets and starts go with one problem, not a list", key="targets")
        for i, p in enumerate(problems):
            if not isinstance(p, Problem):
                raise ProblemError("must be a Problem", key=f"problem[{i}]", value=type(p).__name__)
        return problems
    rows = {
        "targets": _rows(targets, "targets", 3),
        "starts": _rows(starts, "starts", problem.platform.n),
    }
    sizes = {name: 0 if r is None else len(r) for name, r in rows.items()}
    counts = {n for n in sizes.values() if n > 1}
    if len(counts) > 1:
        raise ProblemError(
            f"{sizes['starts']} starts for {sizes['targets']} targets; give as many, or a single one",
            key="starts",
        )
    total = counts.pop() if counts else 1
    out = []
    for i in range(total):
        changes = {}
        for name, arg in (("targets", "target"), ("starts", "q0")):
            given = rows[name]
            if given is not None:
                changes[arg] = given[0 if len(given) == 1 else i]
        try:
            out.append(problem.replace(**changes))
        except ProblemError as exc:
            head, bracket, entry = exc.key.partition("[")  # "target" or "target[0]"
            name = "targets" if head == "target" else "starts" if head == "q0" else ""
            if not name:
                raise
            raise exc.rekeyed(f"{name}[{i if sizes[name] > 1 else 0}]{bracket}{entry}") from None
    return out


def _rows(value: Any, key: str, width: int) -> FloatArray | None:
    """``value`` as a (k, width) float array, k ≥ 1 (a single row may be 1-D)."""
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError("must be an array of numbers", key=key) from None
    if arr.ndim == 1 and arr.size == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ProblemError(f"must have shape (k, {width})", key=key, value=list(arr.shape))
    if arr.shape[0] == 0:
        raise ProblemError("has no rows", key=key)
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise ProblemError("must be finite numbers", key=f"{key}[{i}][{j}]", value=float(arr[i, j]))
    return arr


def _serial(
    problems: list[Problem], settings: SolverSettings, check: bool, continued: bool, sink: _Sink
) -> None:
    """The results in this process, handed to ``sink`` a chunk at a time: :data:`SERIAL_CHUNK`
    inputs (whole continuation blocks where ``continued``), verified together."""
    for start in range(0, len(problems), SERIAL_CHUNK):
        part = problems[start : start + SERIAL_CHUNK]
        sink.add(start, _solved(part, range(start, start + len(part)), settings, check, continued))


#: Inputs a serial batch solves (and verifies, by :func:`mobile_ik.verify_many`) at a time,
#: between its ``progress`` calls, a whole number of continuation blocks: a stack of 16
#: re-checks at 3.7 ms a record, of 256 at 0.6; of 128 continued records at 0.32 ms, of 512 at
#: 0.22 (a record's verified fields are the same bits in any stack).
SERIAL_CHUNK = 4 * BLOCK

#: Inputs below which a batch is solved serially by default: starting the worker processes
#: costs about a second (each imports the package and loads the kernels), some hundreds of
#: solves' worth.
MIN_PARALLEL_INPUTS = 256
#: The same for a batch solved by continuation, whose inputs cost about 0.9 ms each, solved and
#: verified, in one process (the compiled continuation step, issue 27): each worker's start costs
#: about 2.5 s of CPU (measured: 2 workers took 4.9 s more CPU than 1 on 4,000 such inputs), so
#: on 2 idle cores 2 workers gain on 1 beyond about 5,500 inputs (docs/guide/batch.md).
MIN_PARALLEL_CONTINUED = 6144


def default_workers(inputs: int, *, continued: bool = False) -> int:
    """The local worker processes a batch of ``inputs`` runs on when none are asked for: one a
    core that is idle (the cores this process may run on, less the 1-minute load average,
    rounded), at least one; serial below :data:`MIN_PARALLEL_INPUTS` inputs
    (:data:`MIN_PARALLEL_CONTINUED` for a batch solved by continuation, ``continued``).

    On a machine whose cores are busy, worker processes only share them with the rest and pay
    their start: on this project's 2-core machine, loaded by other work, 2 workers made
    ``mobile-ik batch`` slower than 1 (docs/guide/batch.md has the figures).
    """
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if inputs < (MIN_PARALLEL_CONTINUED if continued else MIN_PARALLEL_INPUTS) or cores <= 1:
        return 1
    try:
        busy = os.getloadavg()[0]
    except OSError:  # not available here
        busy = 0.0
    return max(1, min(cores, round(cores - busy)))
