"""Many solves at once: one problem with many targets or start states, or a list of problems.

:func:`solve_many` runs the solves serially in this process, on a pool of local worker
processes, or on a Dask cluster, and returns the results in input order, equal bit for
bit to the serial ones (same iterates, same iterations).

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

:func:`read_rows` reads the targets and starts files of ``mobile-ik batch``;
:func:`write_parquet` writes its results as one Parquet table.
"""

from __future__ import annotations

import math
import os
import pickle
import signal
import threading
import uuid
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .algorithms import settings_for, solve
from .errors import MobileIKError, ProblemError
from .problem import Problem
from .results import Result, verify
from .settings import SolverSettings

__all__ = [
    "BatchProgress",
    "WorkerLostError",
    "WorkerLostWarning",
    "flat_record",
    "read_rows",
    "shutdown_workers",
    "solve_many",
    "write_parquet",
]

FloatArray = NDArray[np.float64]

#: ``progress(done, total)``: inputs solved so far, after each chunk.
BatchProgress = Callable[[int, int], None]

#: Chunks per worker a batch is cut into (enough to balance the load, few enough that the
#: per-task overhead stays small), and the largest chunk.
CHUNKS_PER_WORKER = 4
MAX_CHUNK = 64
#: The largest chunk of a Dask task: each costs milliseconds of scheduling, transfer and, in
#: the worker, hand-overs of the GIL between the solving thread and the event loop (64-input
#: chunks made a batch 11 % slower than 256-input ones on a LocalCluster of two).
MAX_DASK_CHUNK = 256
#: Seconds the local worker processes of a call stay up, unused, for the next call.
POOL_IDLE_SECONDS = 60.0
#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0

#: Called in a worker process with the input numbers of each chunk before it is solved;
#: for tests (a picklable, importable function), None otherwise.
_chunk_hook: Callable[[list[int]], None] | None = None

_RESULT_FIELDS = tuple(f.name for f in fields(Result) if f.name not in ("problem", "settings"))


class WorkerLostWarning(UserWarning):
    """A worker process died mid-batch; the chunk it was solving is being retried."""


class WorkerLostError(MobileIKError):
    """A chunk of a batch killed its worker process twice.

    Attributes:
        inputs: the input numbers (0-based, input order) that have no result.
        results: every result in input order, None for the lost inputs.
    """

    def __init__(self, inputs: list[int], results: list[Result | None]) -> None:
        self.inputs = inputs
        self.results = results
        kept = len(results) - len(inputs)
        super().__init__(
            f"a worker process died twice while solving inputs {_ranges(inputs)} (retried once); "
            f"the other {kept} results are in the error's .results"
        )


#: One input: the number of its base and its arrays (q0, x0, lambda0, target).
_Item = tuple[int, int, FloatArray, FloatArray, FloatArray, FloatArray]
#: What a worker sends back for one input: the fields of its result but the problem and settings.
_Payload = dict[str, Any]

# The state of a local worker process: the queue it reports started chunks on (set by
# _init_worker) and the bases of the batch it last worked for (see _run_chunk).
_started: Any = None
_batch: str | None = None
_bases: list[Problem] = []


def _structure(problem: Problem) -> tuple[Any, ...]:
    """What problems of one base share: :meth:`Problem.structure`, and where they came from."""
    return (*problem.structure(), str(problem.arm.path), problem.source)


def _solve_item(base: Problem, item: _Item, settings: SolverSettings, check: bool) -> _Payload:
    _, _, q0, x0, lambda0, target = item
    problem = base.replace(q0=q0, x0=x0, lambda0=lambda0, target=target)
    result = solve(problem, settings)
    if check:
        result = verify(result)
    return {name: getattr(result, name) for name in _RESULT_FIELDS}


class _Job(NamedTuple):
    """What every chunk of one local batch carries: the batch's token, its bases pickled once
    (a worker unpickles them at its first chunk of the batch), the settings and the test hook."""

    token: str
    bases: bytes
    settings: SolverSettings
    check: bool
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
    return [_solve_item(_bases[item[0]], item, job.settings, job.check) for item in items]


def _run_dask_chunk(bases: list[Problem], settings: SolverSettings, check: bool, items: bytes) -> bytes:
    """Solve one chunk on a Dask worker (the bases are the broadcast ones, held by the worker).

    The chunk's inputs and its payloads travel pickled, one ``bytes`` object each way: Dask
    would serialise each of their small arrays as a frame of its own (30 % of the batch's time).
    """
    payloads = [_solve_item(bases[item[0]], item, settings, check) for item in pickle.loads(items)]
    return pickle.dumps(payloads, protocol=pickle.HIGHEST_PROTOCOL)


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
) -> list[Result]:
    """Solve many problems; the results in input order, equal bit for bit to serial solves.

    Args:
        problem: one problem, or a list of problems (then no ``targets`` nor ``starts``).
        targets: tool targets ``y_d``, shape (k, 3), metres; default: the problem's.
        starts: initial platform states ``q0``, shape (k, n); default: the problem's.  With
            both, the same number of rows, or one of them a single row (used for every input).
        settings: solver settings for every solve (default :class:`SolverSettings`).
        workers: local worker processes; None: ``os.cpu_count()``; 1: serial, in this process.
        scheduler: a Dask scheduler address (``"tcp://host:port"``) or a
            ``dask.distributed.Client``: run the chunks on that cluster (``workers`` is
            then ignored).  Dask is imported only then.
        progress: called as ``progress(done, total)`` after each chunk.
        check: re-check each result by :func:`mobile_ik.verify` where it was solved.

    Returns:
        One :class:`Result` per input, in input order.

    Raises:
        ProblemError: a bad ``targets`` or ``starts`` row (key ``targets[i]``,
            ``starts[i]``), bad ``workers``, or what :func:`mobile_ik.solve` raises.
        WorkerLostError: a chunk killed its worker process twice (see the module docstring).
        MobileIKError: the Dask scheduler cannot be reached.
    """
    problems = _inputs(problem, targets, starts)
    settings = settings or SolverSettings()
    for base in {_structure(p): p for p in problems}.values():
        settings_for(base, settings)  # refused here, not in every worker
    count = workers if workers is not None else (os.cpu_count() or 1)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ProblemError("must be a whole number ≥ 1", key="workers", value=workers)
    if scheduler is None and (count == 1 or len(problems) <= 1):
        return _serial(problems, settings, check, progress)
    bases, items = _items(problems)
    if scheduler is not None:
        payloads, lost = _run_dask(scheduler, bases, items, settings, check, progress)
    else:
        payloads, lost = _run_local(count, bases, items, settings, check, progress)
    results = [
        None if payload is None else Result(**payload, problem=p, settings=settings)
        for payload, p in zip(payloads, problems)
    ]
    if lost:
        raise WorkerLostError(lost, results)
    return results  # type: ignore[return-value]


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
            raise exc.with_key(f"{name}[{i if sizes[name] > 1 else 0}]{bracket}{entry}") from None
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
    problems: list[Problem], settings: SolverSettings, check: bool, progress: BatchProgress | None
) -> list[Result]:
    out = []
    for done, p in enumerate(problems, 1):
        result = solve(p, settings)
        out.append(verify(result) if check else result)
        if progress is not None:
            progress(done, len(problems))
    return out


def _items(problems: list[Problem]) -> tuple[list[Problem], list[_Item]]:
    index: dict[tuple[Any, ...], int] = {}
    bases: list[Problem] = []
    items: list[_Item] = []
    for i, p in enumerate(problems):
        key = _structure(p)
        if key not in index:
            index[key] = len(bases)
            bases.append(p)
        items.append((index[key], i, p.q0, p.x0, p.lambda0, p.target))
    return bases, items


def _chunks(items: list[_Item], workers: int, largest: int = MAX_CHUNK) -> list[list[_Item]]:
    size = max(1, min(largest, math.ceil(len(items) / (workers * CHUNKS_PER_WORKER))))
    return [items[i : i + size] for i in range(0, len(items), size)]


def _ranges(inputs: Sequence[int]) -> str:
    """``[0, 1, 2, 5]`` → ``"0–2, 5"``."""
    spans: list[list[int]] = []
    for i in sorted(inputs):
        if spans and spans[-1][1] == i - 1:
            spans[-1][1] = i
        else:
            spans.append([i, i])
    return ", ".join(str(a) if a == b else f"{a}–{b}" for a, b in spans)


def _inputs_of(chunk: list[_Item]) -> list[int]:
    return [item[1] for item in chunk]


def _run_local(
    workers: int,
    bases: list[Problem],
    items: list[_Item],
    settings: SolverSettings,
    check: bool,
    progress: BatchProgress | None,
) -> tuple[list[_Payload | None], list[int]]:
    """The chunks on local process pools; a chunk whose worker died is retried once, alone.

    The first round runs on the kept pool of ``workers`` processes (:class:`_Pool`), the
    retries each on a fresh one-process pool.

    Returns:
        The payloads in input order (None where lost) and the lost inputs.
    """
    chunks = _chunks(items, workers)
    job = _Job(uuid.uuid4().hex, pickle.dumps(bases), settings, check, _chunk_hook)
    out: list[_Payload | None] = [None] * len(items)
    done = [0]
    attempts = [0] * len(chunks)
    normal, alone, failed = list(range(len(chunks))), list[int](), list[int]()
    while normal or alone:
        if normal:  # everything not yet suspected, on a pool of the full width
            batch, width, normal, kept = normal, min(workers, len(normal)), [], True
        else:  # one suspect at a time: if the pool breaks, that chunk did it
            batch, width, alone, kept = alone[:1], 1, alone[1:], False
        began, waiting = _pool_round(width, kept, job, batch, chunks, out, done, progress)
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
    return out, sorted(i for c in failed for i in _inputs_of(chunks[c]))


def _pool_round(
    width: int,
    kept: bool,
    job: _Job,
    batch: list[int],
    chunks: list[list[_Item]],
    out: list[_Payload | None],
    done: list[int],
    progress: BatchProgress | None,
) -> tuple[list[int], list[int]]:
    """Run ``batch`` (chunk numbers) on a pool of ``width`` processes, filling ``out``: the kept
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
                for item, payload in zip(chunks[c], payloads):
                    out[item[1]] = payload
                finished.add(c)
                done[0] += len(payloads)
                if progress is not None:
                    progress(done[0], len(out))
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


def _run_dask(
    scheduler: Any,
    bases: list[Problem],
    items: list[_Item],
    settings: SolverSettings,
    check: bool,
    progress: BatchProgress | None,
) -> tuple[list[_Payload | None], list[int]]:
    """The chunks on a Dask cluster: the payloads in input order (None where lost), the lost inputs."""
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = _connect(scheduler) if own else scheduler
    try:
        width = max(1, len(client.scheduler_info().get("workers", {})))
        chunks = _chunks(items, width, MAX_DASK_CHUNK)
        # a key of its own (hash=False): with the default, content-hashed key, a batch after an
        # equal one could scatter its bases while the scheduler was still releasing the earlier
        # batch's copy under the same key, and that release cancelled the new batch's tasks
        shared = client.scatter(bases, broadcast=True, hash=False)
        out: list[_Payload | None] = [None] * len(items)
        attempts = [0] * len(chunks)
        failed: list[int] = []

        def submit(c: int) -> Any:
            inputs = pickle.dumps(chunks[c], protocol=pickle.HIGHEST_PROTOCOL)
            future = client.submit(_run_dask_chunk, shared, settings, check, inputs, pure=False)
            futures[future] = c
            return future

        futures: dict[Any, int] = {}
        # the client's loop given: a client of our own is nobody's default (without it,
        # as_completed looked for a default client: "No clients found" on a real cluster)
        running = as_completed([submit(c) for c in range(len(chunks))], loop=client.loop)
        done = 0
        for future in running:
            c = futures.pop(future)
            try:
                payloads = pickle.loads(future.result())
            except MobileIKError:
                raise
            except Exception as exc:
                if _is_lost_worker(exc):
                    attempts[c] += 1
                    if attempts[c] >= 2:
                        failed.append(c)
                    else:
                        warnings.warn(
                            f"a Dask worker was lost while solving inputs {_ranges(_inputs_of(chunks[c]))}"
                            f" ({type(exc).__name__}); retrying them once",
                            WorkerLostWarning,
                            stacklevel=3,
                        )
                        running.add(submit(c))
                    continue
                raise
            for item, payload in zip(chunks[c], payloads):
                out[item[1]] = payload
            done += len(payloads)
            if progress is not None:
                progress(done, len(items))
        return out, sorted(i for c in failed for i in _inputs_of(chunks[c]))
    finally:
        if own:
            client.close()


def _is_lost_worker(exc: BaseException) -> bool:
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    return isinstance(exc, (KilledWorker, FutureCancelledError, OSError))


def _connect(address: Any) -> Any:
    """A Dask client of the scheduler at ``address``, or a one-line error within the timeout."""
    from distributed import Client

    if not isinstance(address, str):
        raise ProblemError(
            "must be a scheduler address (tcp://host:port) or a dask.distributed.Client",
            key="scheduler",
            value=type(address).__name__,
        )
    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MobileIKError(
            f"Dask scheduler '{address}': cannot connect within {CONNECT_TIMEOUT:g} s ({reason})"
        ) from None


# -- input files --------------------------------------------------------------------------

#: Rows a targets or starts file may hold, and the bytes it may have: both are checked before
#: the file is parsed whole (the size before it is read; the rows as they are parsed, 8 bytes
#: a number kept), so that a file of millions of rows is refused in bounded memory.  128 MiB
#: holds a million rows of full-precision numbers in a CSV file, or of 16 columns in a .npy.
MAX_ROWS = 1_000_000
MAX_ROWS_BYTES = 128 << 20


def read_rows(path: str | os.PathLike[str], columns: Sequence[str]) -> FloatArray:
    """A (k, len(columns)) array of finite numbers from a ``.csv`` or ``.npy`` file, k ≥ 1.

    A CSV file has one row per line, comma-separated; blank lines and lines starting with
    ``#`` are skipped, and a first line of names (``x,y,z``) is a header; a UTF-8 byte-order
    mark is skipped, and a quote left open is refused.  A ``.npy`` file holds a 2-D array of
    real numbers (or a 1-D one: a single row).  The file must be a regular file of at most
    :data:`MAX_ROWS_BYTES` bytes and :data:`MAX_ROWS` rows.

    Raises:
        ProblemError: naming the file, the row and column (key) and the value at fault.
    """
    from ._io import read_bytes

    shown = os.fspath(path)
    suffix = os.path.splitext(shown)[1].lower()
    if suffix not in (".csv", ".npy"):
        raise ProblemError("must be a .csv or .npy file", source=shown)

    def error(reason: str) -> ProblemError:
        return ProblemError(reason, source=shown)

    data = read_bytes(shown, MAX_ROWS_BYTES, error)
    rows = _npy_rows(data, shown, len(columns)) if suffix == ".npy" else _csv_rows(data, shown, columns)
    if rows.shape[0] == 0:
        raise ProblemError(
            f"has no rows; needs rows of {len(columns)} numbers ({', '.join(columns)})", source=shown
        )
    bad = np.argwhere(~np.isfinite(rows))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise ProblemError(
            "must be a finite number",
            key=f"row {i + 1}, column {columns[j]}",
            value=float(rows[i, j]),
            source=shown,
        )
    return rows


def _csv_rows(data: bytes, path: str, columns: Sequence[str]) -> FloatArray:
    """The rows of a CSV file's bytes, converted as they are parsed (at most :data:`MAX_ROWS`)."""
    import csv
    import io
    from array import array

    width = len(columns)
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark is not part of the first cell
    except UnicodeDecodeError:
        raise ProblemError("cannot read it as CSV: not UTF-8 text", source=path) from None
    del data
    lines = (
        line for line in io.StringIO(text, newline="") if line.strip() and not line.lstrip().startswith("#")
    )
    values = array("d")
    count = 0
    try:
        for number, cells in enumerate(csv.reader(lines, strict=True)):
            if number == 0 and all(not _is_float(cell) for cell in cells):
                continue  # a header
            count += 1
            if count > MAX_ROWS:
                raise ProblemError(
                    f"has more than {MAX_ROWS} rows; at most {MAX_ROWS} are accepted", source=path
                )
            if len(cells) != width:
                raise ProblemError(
                    f"has {len(cells)} columns; needs {width} ({', '.join(columns)})",
                    key=f"row {count}",
                    value=",".join(cells),
                    source=path,
                )
            for j, cell in enumerate(cells):
                if not _is_float(cell):
                    raise ProblemError(
                        "must be a number",
                        key=f"row {count}, column {columns[j]}",
                        value=cell.strip(),
                        source=path,
                    )
                values.append(float(cell))
    except csv.Error as exc:
        raise ProblemError(f"cannot read it as CSV: {exc}", source=path) from None
    return np.frombuffer(values, dtype=float).reshape(count, width).copy()


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _npy_rows(data: bytes, path: str, width: int) -> FloatArray:
    """The rows of a ``.npy`` file's bytes: real numbers only (no complex, object or bool array)."""
    import io

    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ProblemError(f"not a .npy array of numbers: {exc}", source=path) from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iuf":
        kind = str(getattr(arr, "dtype", type(arr).__name__))
        raise ProblemError("must hold an array of real numbers (integer or float)", source=path, value=kind)
    if arr.ndim == 1 and arr.size == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        shape = "×".join(str(n) for n in arr.shape)
        raise ProblemError(f"has shape {shape}; needs k rows of {width} columns", source=path)
    if arr.shape[0] > MAX_ROWS:
        raise ProblemError(f"has {arr.shape[0]} rows; at most {MAX_ROWS} are accepted", source=path)
    with np.errstate(over="ignore"):  # a float128 beyond a float's range: inf, refused as such
        return np.array(arr, dtype=float)


# -- output files -------------------------------------------------------------------------


def flat_record(record: dict[str, Any]) -> dict[str, Any]:
    """A JSON record with its nested objects flattened to dotted keys (``problem.platform.q0``,
    ``solver.algorithm``); lists (vectors, histories, iterates, events) are kept whole."""
    out: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), item)
        else:
            out[prefix] = value

    walk("", record)
    return out


def write_parquet(records: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Write JSON records (``Result.to_dict()``) as one Parquet table, whole or not at all.

    One row per record, in order; one column per key of :func:`flat_record` (first seen
    first; a record without the key has null there): numbers, text and flags as such, ``null``
    as null, vectors as list columns (``lambda``, ``x``, ``q_final``, ``error_history``, …,
    ``iterates`` a list of lists).  A column whose values do not share one type is written as
    their JSON text.  Needs the ``parquet`` extra (pyarrow).
    """
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from ._io import atomic_writer

    rows = [flat_record(record) for record in records]
    names = list(dict.fromkeys(name for row in rows for name in row))
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: the JSON text of each
            columns[name] = pa.array([None if v is None else json.dumps(v) for v in values], pa.string())
    table = pa.table(columns)
    with atomic_writer(path) as fh:
        pq.write_table(table, fh)
