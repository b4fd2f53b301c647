"""Batches on a Dask cluster: the bases broadcast once, chunks of pickled inputs, a chunk of a
lost worker resubmitted once (see :mod:`mobile_ik.batch`).  Dask is imported only here, when
a batch is given a scheduler."""

from __future__ import annotations

import pickle
import warnings
from typing import Any

from ..errors import MobileIKError, ProblemError
from ..problem import Problem
from ..settings import SolverSettings
from ._work import (
    BatchProgress,
    WorkerLostWarning,
    _chunks,
    _inputs_of,
    _Item,
    _Payload,
    _ranges,
    _solve_item,
)

#: The largest chunk of a Dask task: each costs milliseconds of scheduling, transfer and, in
#: the worker, hand-overs of the GIL between the solving thread and the event loop (64-input
#: chunks made a batch 11 % slower than 256-input ones on a LocalCluster of two).
MAX_DASK_CHUNK = 256

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0


def _run_dask_chunk(bases: list[Problem], settings: SolverSettings, check: bool, items: bytes) -> bytes:
    """Solve one chunk on a Dask worker (the bases are the broadcast ones, held by the worker).

    The chunk's inputs and its payloads travel pickled, one ``bytes`` object each way: Dask
    would serialise each of their small arrays as a frame of its own (30 % of the batch's time).
    """
    payloads = [_solve_item(bases[item[0]], item, settings, check) for item in pickle.loads(items)]
    return pickle.dumps(payloads, protocol=pickle.HIGHEST_PROTOCOL)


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
