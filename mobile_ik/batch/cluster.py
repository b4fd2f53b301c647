"""Batches on a Dask cluster: the bases broadcast once, chunks of pickled inputs, a chunk of a
lost worker resubmitted once (see :mod:`mobile_ik.batch`).  Dask is imported only here, when
a batch is given a scheduler."""

from __future__ import annotations

import pickle
import warnings
from typing import Any

from ..errors import MobileIKError, ProblemError, printable
from ..problem import Problem
from ..settings import SolverSettings
from ._work import (
    WorkerLostWarning,
    _chunks,
    _inputs_of,
    _Item,
    _ranges,
    _Sink,
    _solve_chunk,
)

#: The largest chunk of a Dask task: each costs milliseconds of scheduling, transfer and, in
#: the worker, hand-overs of the GIL between the solving thread and the event loop (64-input
#: chunks made a batch 11 % slower than 256-input ones on a LocalCluster of two).
MAX_DASK_CHUNK = 256

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0


def _run_dask_chunk(
    bases: list[Problem], settings: SolverSettings, check: bool, continued: bool, items: bytes
) -> bytes:
    """Solve one chunk on a Dask worker (the bases are the broadcast ones, held by the worker).

    The chunk's inputs and its payloads travel pickled, one ``bytes`` object each way: Dask
    would serialise each of their small arrays as a frame of its own (30 % of the batch's time).
    """
    payloads = _solve_chunk(bases, pickle.loads(items), settings, check, continued)
    return pickle.dumps(payloads, protocol=pickle.HIGHEST_PROTOCOL)


def _run_dask(
    scheduler: Any,
    bases: list[Problem],
    items: list[_Item],
    settings: SolverSettings,
    check: bool,
    continued: bool,
    sink: _Sink,
) -> list[int]:
    """The chunks on a Dask cluster, each handed to ``sink`` as it finishes: the lost inputs."""
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = _connect(scheduler) if own else scheduler
    try:
        width = max(1, len(client.scheduler_info().get("workers", {})))
        chunks = _chunks(items, width, MAX_DASK_CHUNK, continued)
        # a key of its own (hash=False): with the default, content-hashed key, a batch after an
        # equal one could scatter its bases while the scheduler was still releasing the earlier
        # batch's copy under the same key, and that release cancelled the new batch's tasks
        shared = client.scatter(bases, broadcast=True, hash=False)
        attempts = [0] * len(chunks)
        failed: list[int] = []

        def submit(c: int) -> Any:
            inputs = pickle.dumps(chunks[c], protocol=pickle.HIGHEST_PROTOCOL)
            future = client.submit(_run_dask_chunk, shared, settings, check, continued, inputs, pure=False)
            futures[future] = c
            return future

        futures: dict[Any, int] = {}
        # the client's loop given: a client of our own is nobody's default (without it,
        # as_completed looked for a default client: "No clients found" on a real cluster)
        running = as_completed([submit(c) for c in range(len(chunks))], loop=client.loop)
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
            sink.chunk(chunks[c], payloads)
        return sorted(i for c in failed for i in _inputs_of(chunks[c]))
    finally:
        if own:
            client.close()


def _is_lost_worker(exc: BaseException) -> bool:
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    return isinstance(exc, (KilledWorker, FutureCancelledError, OSError))


def _connect(address: Any) -> Any:
    """A Dask client of the scheduler at ``address``, or a one-line error within the timeout.

    The address is checked first (:func:`scheduler_address`), then the peer is asked who it is
    (:func:`_probe`, bounded as a whole): Dask's own client waited for good on a peer that
    accepts TCP but never answers as a scheduler (an HTTP server, a silent or trickling socket).
    """
    from distributed import Client

    if not isinstance(address, str):
        raise ProblemError(
            "must be a scheduler address (tcp://host:port) or a dask.distributed.Client",
            key="scheduler",
            value=type(address).__name__,
        )
    address = scheduler_address(address)
    _probe(address)
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise _unreachable(address, exc) from None
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError):
        client.close()
        raise MobileIKError(
            f"Dask scheduler '{printable(address)}' has no workers (none joined within "
            f"{CONNECT_TIMEOUT:g} s): start some with `dask worker {printable(address)}`"
        ) from None
    return client


def scheduler_address(text: str) -> str:
    """``tcp://HOST:PORT`` from a ``--scheduler`` value (``HOST:PORT`` is taken as TCP, as Dask
    takes it); anything else is one line saying what is wrong.

    Only TCP is spoken here: ``tls://`` needs a security configuration, ``ucx://`` the UCX
    libraries, ``ws://`` a websocket stack; a :class:`dask.distributed.Client` built for them
    can be passed to :func:`mobile_ik.solve_many` instead.

    Raises:
        MobileIKError: a scheme other than ``tcp``, no host, a port that is not a number in
            1..65535.
    """
    shown = printable(text, 120)
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme.lower() != "tcp":
        raise MobileIKError(
            f"Dask scheduler '{shown}': only tcp://HOST:PORT addresses are spoken here, not "
            f"'{printable(scheme, 20)}://' (for TLS, UCX or websockets, pass a dask.distributed.Client "
            "to mobile_ik.solve_many)"
        )
    host, colon, port = rest.rpartition(":")
    if not colon or not host or "/" in rest:
        raise MobileIKError(f"Dask scheduler '{shown}': needs the form tcp://HOST:PORT")
    if not (port.isascii() and port.isdigit()):
        raise MobileIKError(f"Dask scheduler '{shown}': the port '{printable(port, 20)}' is not a number")
    if not 1 <= int(port) <= 65535:
        raise MobileIKError(f"Dask scheduler '{shown}': the port {int(port)} is not in 1..65535")
    return f"tcp://{host}:{int(port)}"


def _probe(address: str) -> None:
    """Ask the peer at ``address`` who it is, all within :data:`CONNECT_TIMEOUT` seconds.

    Raises:
        MobileIKError: nothing listens there, nothing answered in time, or the answer is not
            a Dask scheduler's.
    """
    import asyncio
    import socket
    import time

    from distributed.comm import connect

    # A plain connection first: Dask's connect retries a refused port until its timeout, which
    # would leave "nothing listens there" indistinguishable from "a server that never answers".
    began = time.monotonic()
    host, _, port = address.removeprefix("tcp://").rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as exc:
        raise _unreachable(address, exc) from None
    left = max(CONNECT_TIMEOUT - (time.monotonic() - began), 0.1)

    async def identity() -> Any:
        comm = await connect(address, timeout=left)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(identity(), left))
    except TimeoutError:
        raise MobileIKError(
            f"Dask scheduler '{printable(address)}': no Dask scheduler answered within "
            f"{CONNECT_TIMEOUT:g} s (is it another kind of server?)"
        ) from None
    except OSError as exc:
        raise _unreachable(address, exc) from None
    except Exception as exc:  # a peer speaking another protocol: whatever its parse raised
        raise _not_a_scheduler(address, f"{type(exc).__name__}") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise _not_a_scheduler(address, f"it answered as {printable(str(kind), 40)}")


def _not_a_scheduler(address: str, why: str) -> MobileIKError:
    return MobileIKError(
        f"Dask scheduler '{printable(address)}': the server there is not a Dask scheduler ({why})"
    )


def _unreachable(address: str, exc: BaseException) -> MobileIKError:
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return MobileIKError(
        f"Dask scheduler '{printable(address)}': cannot connect within {CONNECT_TIMEOUT:g} s "
        f"({printable(reason, 200)})"
    )
