"""Batches on local worker processes: a pool of spawned processes kept for the next call
(:data:`POOL_IDLE_SECONDS` unused; :func:`shutdown_workers`), started without a stop signal
landing half-way, a chunk whose worker died retried once alone (see :mod:`mobile_ik.batch`)."""

from __future__ import annotations

import pickle
import signal
import threading
import uuid
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any, NamedTuple

from ..problem import Problem
from ..settings import SolverSettings
from ._work import (
    WorkerLostWarning,
    _chunks,
    _inputs_of,
    _Item,
    _Payload,
    _ranges,
    _Sink,
    _solve_chunk,
)

#: Seconds the local worker processes of a call stay up, unused, for the next call.
POOL_IDLE_SECONDS = 60.0

#: Called in a worker process with the input numbers of each chunk before it is solved;
#: for tests (a picklable, importable function), None otherwise.
_chunk_hook: Callable[[list[int]], None] | None = None

# The state of a local worker process: the queue it reports started chunks on (set by
# _init_worker) and the bases of the batch it last worked for (see _run_chunk).
_started: Any = None
_batch: str | None = None
_bases: list[Problem] = []


class _Job(NamedTuple):
    """What every chunk of one local batch carries: the batch's token, its bases pickled once
    (a worker unpickles them at its first chunk of the batch), the settings, whether to verify
    and to continue (:mod:`._continuation`), and the test hook."""

    token: str
    bases: bytes
    settings: SolverSettings
    check: bool
    continued: bool
    hook: Callable[[list[int]], None] | None


def _init_worker(started: Any) -> None:
    """A local worker's initializer: the queue it reports each chunk's start on.

    A worker ignores Ctrl-C: a terminal sends it to the whole process group, and the caller
    stops its workers itself (each would print a traceback of its own).  It was started with
    SIGINT blocked (:func:`_spawning`), so none arrives before this point either.
    """
    global _started
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _started = started


#: The signals whose Python handlers :func:`_spawning` defers (SIGALRM: ``mobile-ik``'s retry
#: of a stop signal that came during an import).
_DEFERRED_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGALRM") if hasattr(signal, name)
)


@contextmanager
def _spawning() -> Iterator[None]:
    """Start processes in the block without a stop signal landing half-way.

    SIGINT is blocked in this thread, and the processes started inherit the mask: a Ctrl-C
    during a worker's start-up (seconds of imports, before :func:`_init_worker`) reaches
    only the caller.  In the main thread the Python handlers of SIGINT, SIGTERM (and
    SIGALRM, by which ``mobile-ik`` retries a stop signal that came during an import) only
    record the signal meanwhile, and the recorded one is handled when the block ends, so that
    a KeyboardInterrupt never leaves a process started but not yet known to its pool.
    """
    deferred: list[int] = []
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for signum in _DEFERRED_SIGNALS:
            handler = signal.getsignal(signum)
            if callable(handler):
                previous[signum] = handler
                signal.signal(signum, lambda number, _frame: deferred.append(number))
    # multiprocessing starts its resource tracker with SIGINT blocked and then *unblocks* it:
    # started inside the block (at a pool's first queue), it would undo the mask for the
    # workers started after it
    from multiprocessing import resource_tracker

    masks = hasattr(signal, "pthread_sigmask")  # POSIX
    if masks:
        resource_tracker.ensure_running()
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if masks:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        for restored, handler in previous.items():
            signal.signal(restored, handler)
        for number in deferred[:1]:
            previous[number](number, None)


def _run_chunk(job: _Job, number: int, items: list[_Item]) -> list[_Payload]:
    """Solve one chunk in a local worker (after :func:`_init_worker`)."""
    global _batch, _bases
    if _batch != job.token:  # the first chunk of a batch in this worker: its bases, once
        _bases, _batch = pickle.loads(job.bases), job.token
    _started.put((job.token, number))  # SimpleQueue: written before the solves start
    if job.hook is not None:
        job.hook([item[1] for item in items])
    return _solve_chunk(_bases, items, job.settings, job.check, job.continued)


def _run_local(
    workers: int,
    bases: list[Problem],
    items: list[_Item],
    settings: SolverSettings,
    check: bool,
    continued: bool,
    sink: _Sink,
) -> list[int]:
    """The chunks on local process pools, each handed to ``sink`` as it finishes; a chunk whose
    worker died is retried once, alone.

    The first round runs on the kept pool of ``workers`` processes (:class:`_Pool`), the
    retries each on a fresh one-process pool.

    Returns:
        The lost inputs.
    """
    chunks = _chunks(items, workers, continued=continued)
    job = _Job(uuid.uuid4().hex, pickle.dumps(bases), settings, check, continued, _chunk_hook)
    attempts = [0] * len(chunks)
    normal, alone, failed = list(range(len(chunks))), list[int](), list[int]()
    while normal or alone:
        if normal:  # everything not yet suspected, on a pool of the full width
            batch, width, normal, kept = normal, min(workers, len(normal)), [], True
        else:  # one suspect at a time: if the pool breaks, that chunk did it
            batch, width, alone, kept = alone[:1], 1, alone[1:], False
        began, waiting = _pool_round(width, kept, job, batch, chunks, sink)
        if not began:  # died before any chunk began (in the initializer): all suspected
            began, waiting = waiting, []
        normal.extend(waiting)
        retried = []
        for c in began:
            attempts[c] += 1
            (failed if attempts[c] >= 2 else alone).append(c)
            if attempts[c] < 2:
                retried += _inputs_of(chunks[c])
        if retried:
            warnings.warn(
                f"a worker process died while solving inputs {_ranges(retried)}; retrying them once",
                WorkerLostWarning,
                stacklevel=4,
            )
    return sorted(i for c in failed for i in _inputs_of(chunks[c]))


def _pool_round(
    width: int,
    kept: bool,
    job: _Job,
    batch: list[int],
    chunks: list[list[_Item]],
    sink: _Sink,
) -> tuple[list[int], list[int]]:
    """Run ``batch`` (chunk numbers) on a pool of ``width`` processes, handing each finished chunk
    to ``sink``: the kept
    pool (``kept``, :func:`_take_pool`) or a fresh one.

    Returns:
        The chunks lost to a broken pool: those a worker had started, those still waiting.
    """
    pool: _Pool | None = None
    futures: dict[Future[list[_Payload]], int] = {}
    finished: set[int] = set()
    broken = False
    try:
        with _spawning():  # the pool's processes start at the first submissions
            pool = _take_pool(width) if kept else _Pool(width)
            try:
                futures = {pool.executor.submit(_run_chunk, job, c, chunks[c]): c for c in batch}
            except BrokenProcessPool:  # a kept pool whose worker died while it waited: a fresh one
                pool.close()
                pool = _Pool(width)
                futures = {pool.executor.submit(_run_chunk, job, c, chunks[c]): c for c in batch}
        pending = set(futures)
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in ready:
                c = futures[future]
                try:
                    payloads = future.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                finished.add(c)
                sink.chunk(chunks[c], payloads)
    except BaseException as exc:  # Ctrl-C, SIGTERM: the workers are stopped, not waited for
        if pool is not None:
            pool.close(now=not isinstance(exc, Exception))
        raise
    if broken or not kept:
        began = {number for token, number in pool.started_chunks() if token == job.token}
        pool.close()
    else:
        began = set()
        _keep_pool(pool)
    if not broken:
        return [], []
    lost = [c for c in batch if c not in finished]
    return [c for c in lost if c in began], [c for c in lost if c not in began]


class _Pool:
    """Local worker processes (spawned: no state inherited from the caller) and the queue on
    which they report each chunk they start (which chunks a dead worker had begun)."""

    def __init__(self, width: int) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self.width = width
        self.started = context.SimpleQueue()
        self.executor = ProcessPoolExecutor(
            width, mp_context=context, initializer=_init_worker, initargs=(self.started,)
        )
        self.idle: threading.Timer | None = None

    def started_chunks(self) -> list[tuple[str, int]]:
        """The ``(batch token, chunk)`` reports so far (the queue is emptied)."""
        reports = []
        while not self.started.empty():
            reports.append(self.started.get())
        return reports

    def close(self, *, now: bool = False) -> None:
        """Shut the pool down: after the running chunks, or ``now`` (its processes terminated)."""
        if self.idle is not None:
            self.idle.cancel()
        if now:  # no public way before Python 3.14's ProcessPoolExecutor.terminate_workers
            for process in list(getattr(self.executor, "_processes", {}).values()):
                process.terminate()
        self.executor.shutdown(wait=True, cancel_futures=True)


# The pool kept between calls of solve_many (its processes have loaded Python, Pinocchio and
# the compiled kernels: starting them costs about a second), and its lock.
_kept: _Pool | None = None

_kept_lock = threading.Lock()


def _take_pool(width: int) -> _Pool:
    """The kept pool if it has ``width`` processes and no other call uses it, else a new one."""
    global _kept
    with _kept_lock:
        pool, _kept = _kept, None
    if pool is not None and pool.width == width:
        if pool.idle is not None:
            pool.idle.cancel()
        pool.started_chunks()  # the reports of earlier batches
        return pool
    if pool is not None:
        pool.close()
    return _Pool(width)


def _keep_pool(pool: _Pool) -> None:
    """Keep ``pool`` for the next call; it is shut down after :data:`POOL_IDLE_SECONDS` unused."""
    global _kept
    with _kept_lock:
        previous, _kept = _kept, pool
        pool.idle = threading.Timer(POOL_IDLE_SECONDS, _close_idle, args=(pool,))
        pool.idle.daemon = True
        pool.idle.start()
    if previous is not None:  # another call's pool, kept meanwhile
        previous.close()


def _close_idle(pool: _Pool) -> None:
    global _kept
    with _kept_lock:
        if _kept is not pool:
            return
        _kept = None
    pool.executor.shutdown(wait=True)


def shutdown_workers() -> None:
    """Shut down the local worker processes kept for the next :func:`solve_many` call now
    (they also stop after :data:`POOL_IDLE_SECONDS` unused, and at exit)."""
    global _kept
    with _kept_lock:
        pool, _kept = _kept, None
    if pool is not None:
        pool.close()
