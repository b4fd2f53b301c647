"""Many solves at once: one problem with many targets or start states, or a list of problems.

:func:`solve_many` runs the solves serially in this process, on a pool of local worker
processes, or on a Dask cluster, and returns the results in input order, equal bit for
bit to the serial ones (same iterates, same iterations), and hands each to ``each`` as soon as
it and every one before it are solved (records stream out in input order).

By default the targets of one problem with a shared start are solved by *continuation on the
shared level* (:mod:`._continuation`): in blocks of :data:`CONTINUATION_BLOCK` inputs, each target
from the solution of its nearest solved neighbour on the start's level by the level search's
descent on it, compiled (one call a target), the full solve only where that fails; the result's
``search.origin`` names the neighbour.  The blocks, the order and the neighbours follow from
the inputs alone, so the results are the same for any number of workers and on Dask.
``continuation=False`` solves every input on its own, as :func:`mobile_ik.solve` does.

Work is shipped in chunks of inputs.  Problems are not sent whole with every input: the
problems of a batch share a few *bases* (platform, arm, controls, mount, task orientation
and map: :meth:`Problem.structure`), pickled once per batch and unpickled once per worker
(a local worker at its first chunk of the batch, a Dask broadcast); an input is then only
its arrays ``q0``, ``x0``, ``lambda0`` and ``target``.

The local worker processes stay up after a call, for the next one with as many workers
(:data:`POOL_IDLE_SECONDS` unused; :func:`shutdown_workers` stops them at once): starting
them, with Python, Pinocchio and the compiled kernels, costs about a second.  A local
worker process that dies mid-batch (killed, out of memory, a crash in compiled code)
breaks the pool.  The chunks it had finished are kept; the chunks it was solving are
reported by a :class:`WorkerLostWarning` and retried once, each alone in a fresh
one-process pool, and the chunks that had not started are resubmitted.  A chunk that
kills its worker again raises :class:`WorkerLostError`, which names its inputs and
carries every other result.  On Dask the scheduler first reschedules the tasks of a lost
worker itself; a chunk that still fails (``KilledWorker``) is warned about, resubmitted
once, and then raises :class:`WorkerLostError` the same way.

The package follows these seams: :mod:`.api` (what is solved: :func:`solve_many`'s inputs),
``_work`` (a chunk and its items, shared), ``_continuation`` (the continuation's blocks, order
and neighbours), :mod:`.record` (an input's lean record, which batch files hold), :mod:`.local`
(the local pool) and :mod:`.cluster` (Dask).  The batch files — the targets and starts
``mobile-ik batch`` reads, the JSON lines and Parquet it writes — are the file layer's
(:mod:`mobile_ik.files.rows`, :mod:`mobile_ik.files.batch_records`).
This module only re-exports.
"""

from __future__ import annotations

from ._continuation import BLOCK as CONTINUATION_BLOCK
from ._work import CHUNKS_PER_WORKER, MAX_CHUNK, BatchEach, BatchProgress, WorkerLostError, WorkerLostWarning
from .api import MIN_PARALLEL_CONTINUED, MIN_PARALLEL_INPUTS, default_workers, solve_many
from .cluster import CONNECT_TIMEOUT, MAX_DASK_CHUNK
from .local import POOL_IDLE_SECONDS, shutdown_workers

__all__ = [
    "CHUNKS_PER_WORKER",
    "CONNECT_TIMEOUT",
    "CONTINUATION_BLOCK",
    "MAX_CHUNK",
    "MAX_DASK_CHUNK",
    "MIN_PARALLEL_CONTINUED",
    "MIN_PARALLEL_INPUTS",
    "POOL_IDLE_SECONDS",
    "BatchEach",
    "BatchProgress",
    "WorkerLostError",
    "WorkerLostWarning",
    "default_workers",
    "shutdown_workers",
    "solve_many",
]
