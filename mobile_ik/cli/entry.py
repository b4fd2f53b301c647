"""The entry point and its plumbing: :func:`main` parses, runs the command with fewer garbage
collections, turns Ctrl-C and SIGTERM into one line and exit 128 + the signal, and an error
into its line and exit status (see :mod:`mobile_ik.cli`)."""

from __future__ import annotations

import argparse
import gc
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import FrameType
from typing import Any

from ..errors import MobileIKError, printable
from ._common import EXIT_BROKEN_PIPE, EXIT_INTERNAL, EXIT_USAGE, EXTRAS, _drop_stdout
from .parser import build_parser


def _one_line_warning(message: Warning | str, *_args: object, **_kwargs: object) -> str:
    return f"mobile-ik: warning: {message}\n"


def _missing_extra(exc: ImportError) -> str | None:
    """The extra that provides the module ``exc`` failed to import, if it is one."""
    module = (exc.name or "").partition(".")[0]
    return EXTRAS.get(module)


def _internal_error(exc: BaseException) -> str:
    text = printable(" ".join(str(exc).splitlines()), 400)
    return (
        f"mobile-ik: internal error: {type(exc).__name__}: {text} (please report it at the project's "
        "issue tracker with the command you ran; rerun with --debug for the traceback)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (see the module docstring).

    Called without ``argv`` (the ``mobile-ik`` program, ``python -m mobile_ik``), the process
    ends when it returns: what is left is frozen out of the garbage collector's final pass.
    """
    args = build_parser().parse_args(argv)
    warnings.formatwarning = _one_line_warning
    with (
        _fewer_collections(paused=args.command in ONE_SHOT and not getattr(args, "view", False)),
        _interrupts(ending=argv is None) as caught,
    ):
        status = _run(args, caught)
    if argv is None:
        gc.freeze()
    return status


#: A command imports more than a thousand modules, whose objects live to its end; the cyclic
#: garbage collector would traverse them again and again (at Python's default threshold of
#: 700 new objects, a sixth of a ``solve``'s start) and find nothing to free.  The commands
#: that solve or read once and end run with it paused (a solve leaves a few dozen cyclic
#: objects); the others (many solves, a server) with a first threshold of :data:`GC_THRESHOLD`.
ONE_SHOT = ("solve", "verify", "plot", "list")


GC_THRESHOLD = 50_000


@contextmanager
def _fewer_collections(*, paused: bool) -> Iterator[None]:
    """The block runs with the collector paused or at :data:`GC_THRESHOLD`; then as before."""
    previous, enabled = gc.get_threshold(), gc.isenabled()
    if paused:
        gc.disable()
    else:
        gc.set_threshold(max(GC_THRESHOLD, previous[0]), *previous[1:])
    try:
        yield
    finally:
        gc.set_threshold(*previous)
        if enabled:
            gc.enable()


#: The signals that stop a command, and the line it ends with (exit status 128 + the signal).
STOP_SIGNALS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}


#: Seconds after which a stop signal that came during an import is tried again (SIGALRM).
STOP_RETRY = 0.02


@contextmanager
def _interrupts(*, ending: bool = False) -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM raise KeyboardInterrupt once, and are recorded in the yielded list.

    Raised where it lands, a Ctrl-C may surface as another error: inside numba's dispatch of
    a compiled function it became ``SystemError: … returned a result with an exception set``
    (an internal error, exit 3, in 12 of 30 tries).  With the signal recorded, whatever the
    command then raises (or even if a library swallowed the KeyboardInterrupt) ends as
    stopped: one line, exit 128 + the signal.  It is not raised inside an import or code run
    by ``exec`` of a string (scipy imports NumPy so): a half-imported module would stay
    broken, and a KeyboardInterrupt out of ``exec`` makes Python end the process by SIGINT
    whatever its exit status; it is tried again :data:`STOP_RETRY` s later (SIGALRM) until
    it lands outside.  A second signal while the command cleans up (the worker processes of
    a batch are stopped) is recorded, not raised into the clean-up.  Only the main thread of
    a process whose handlers are Python's defaults installs them (a SIGINT ignored by the
    shell, ``nohup`` or ``&``, stays ignored).

    ``ending``: the process ends after the block (the ``mobile-ik`` program).  Its handlers
    are then not given back to Python's defaults but set to ignore the stop signals: a second
    Ctrl-C 10–200 ms after the first, arriving as the command returns, had raised a
    KeyboardInterrupt out of :func:`main` (a traceback, and the process ended by SIGINT).
    """
    caught: list[int] = []
    raised: list[bool] = []

    alarm = getattr(signal, "SIGALRM", None)  # POSIX

    def stop(signum: int, frame: FrameType | None) -> None:
        if signum != alarm:
            caught.append(signum)
        if not caught or raised:
            return
        if alarm is not None and _inside_import_or_exec(frame):
            signal.setitimer(signal.ITIMER_REAL, STOP_RETRY)
            return
        raised.append(True)
        # what the interrupted code leaves half-built may fail in its finaliser ("Exception
        # ignored in: <function ObjectRef.__del__ …>" from llvmlite): the process is ending
        sys.unraisablehook = _ignore_unraisable
        raise KeyboardInterrupt

    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for signum, default in defaults.items():
            if signal.getsignal(signum) is default:
                previous[signum] = signal.signal(signum, stop)
        if previous and alarm is not None and signal.getsignal(alarm) is signal.SIG_DFL:
            previous[alarm] = signal.signal(alarm, stop)
        elif alarm is not None:
            alarm = None  # not ours: a stop signal is raised where it lands
    try:
        yield caught
    finally:
        if alarm in previous:
            signal.setitimer(signal.ITIMER_REAL, 0)
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if ending and signum in STOP_SIGNALS else handler)


def _inside_import_or_exec(frame: FrameType | None) -> bool:
    """Whether ``frame`` runs inside an import or code that ``exec`` compiled from a string,
    within the command (the frames that called :func:`_run`, ``python -c`` among them, are
    not looked at)."""
    while frame is not None and frame.f_code is not _run.__code__:
        name = frame.f_code.co_filename
        if name == "<string>" or name.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _ignore_unraisable(_unraisable: Any) -> None:
    """``sys.unraisablehook`` once the command was stopped: nothing more is printed."""


def _stopped_by(caught: list[int], exc: BaseException | None) -> int | None:
    """The signal that stopped the command: recorded, or a KeyboardInterrupt raised or found in
    the chain of ``exc`` (a SystemError of numba's holds it as its context); else None."""
    if caught:
        return caught[0]
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return int(signal.SIGINT)
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _run(args: argparse.Namespace, caught: list[int] | None = None) -> int:
    """The command ``args`` names; errors become their exit status (see the module docstring).

    ``caught``: the stop signals received meanwhile (:func:`_interrupts`).
    """
    caught = [] if caught is None else caught
    args.stop_signals = caught  # a live viewer starts from them (commands._signals_as_flag)
    try:
        status = int(args.run(args))
    except BaseException as exc:
        signum = _stopped_by(caught, exc)
        return _failed(exc, args.debug) if signum is None else _stopped(signum)
    if caught:  # a library swallowed the KeyboardInterrupt; the command was stopped all the same
        return _stopped(caught[0])
    return status


def _stopped(signum: int) -> int:
    print(f"mobile-ik: {STOP_SIGNALS.get(signal.Signals(signum), 'interrupted')}", file=sys.stderr)
    return 128 + signum


def _failed(exc: BaseException, debug: bool) -> int:
    """The exit status of a command that raised ``exc`` (not a stop signal), after its line."""
    if isinstance(exc, MobileIKError):
        print(f"mobile-ik: error: {printable(exc)}", file=sys.stderr)
        return EXIT_USAGE
    if isinstance(exc, ImportError):
        extra = _missing_extra(exc)
        if extra is None:
            return _report_internal(exc, debug)
        module = printable(exc.name)
        print(
            f'mobile-ik: error: this command needs the "{extra}" extra ({module} is not installed): '
            f'pip install "mobile-ik[{extra}]"',
            file=sys.stderr,
        )
        return EXIT_USAGE
    if isinstance(exc, BrokenPipeError):  # the reader of stdout has gone, outside _say
        _drop_stdout()
        return EXIT_BROKEN_PIPE
    if isinstance(exc, Exception):
        return _report_internal(exc, debug)
    raise exc  # SystemExit and the like


def _report_internal(exc: BaseException, debug: bool) -> int:
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    else:
        print(_internal_error(exc), file=sys.stderr)
    return EXIT_INTERNAL
