"""The ``mobile-ik`` command line: ``solve`` a problem file, ``follow`` its ``[path]``,
``verify`` a result file, ``view`` and ``plot`` a result or path result file, ``batch``-solve
a problem file for many targets or start states, map where it ``reach``-es a grid of targets.

Exit status:

* 0: converged (``solve``), every sample converged (``follow``), every input converged
  (``batch``), the re-integration agrees (``verify``), done (other commands; ``reach``
  whatever share of the grid converged);
* 1: solved but not converged (``solve``), a sample did not converge (``follow``), an input
  did not converge (``batch``), the re-integration disagrees (``verify``);
* 2: bad input: any :class:`~mobile_ik.MobileIKError`, a missing optional extra, an
  output path that cannot be written (one line on stderr, no traceback);
* 3: an internal error (any other exception): one line asking for a report; ``--debug``
  prints the traceback instead;
* 130: interrupted (Ctrl-C), 143: terminated (SIGTERM): one line, the worker processes of a
  batch stopped.

When stdout is closed early (``mobile-ik solve p.toml | head -3``), the rest of the output
is dropped quietly and the status is the one the command would have had; a broken pipe
met outside the command's own output gives 141 (128 + SIGPIPE, as a shell reports it).
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import signal
import sys
import threading
import time
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, TextIO

from . import __version__
from .errors import MobileIKError, ProblemError, printable

if TYPE_CHECKING:
    import numpy as np

    from .paths import PathResult
    from .results import Result

EXIT_OK = 0
EXIT_NOT_CONVERGED = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3
EXIT_BROKEN_PIPE = 141

#: Optional extras: top-level module → extra of the ``mobile-ik`` distribution.
EXTRAS = {"matplotlib": "viz", "dask": "cluster", "distributed": "cluster", "pyarrow": "parquet"}


class MissingExtraError(MobileIKError):
    """An optional dependency of the command is not installed."""


def _say(text: str = "") -> None:
    """Print a line on stdout; if the reader has gone (``| head``), drop this and the rest."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        _drop_stdout()


def _drop_stdout() -> None:
    """Point stdout at the null device, so later writes and the final flush succeed."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # no descriptor behind sys.stdout: replace the object
        sys.stdout = open(os.devnull, "w")  # until the process ends


def _check_output(path: str, what: str) -> Path:
    """``path`` as a Path if a file can be written there; otherwise a one-line error."""
    from ._io import check_target

    out = Path(path)
    shown = printable(path)
    if out.is_dir():
        raise MobileIKError(f"{shown}: cannot write the {what}: it is a folder")
    try:  # a FIFO, a device node, a socket or a symbolic link is not replaced
        check_target(out)
    except OSError as exc:
        raise MobileIKError(f"{shown}: cannot write the {what}: {exc.strerror}") from None
    folder = out.parent
    if not folder.is_dir():
        raise MobileIKError(f"{shown}: cannot write the {what}: folder '{printable(folder)}' does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise MobileIKError(f"{shown}: cannot write the {what}: folder '{printable(folder)}' is not writable")
    return out


def _fmt(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.10g}" for v in values) + "]"


def _summary(result: Result) -> str:
    verified = "not run" if result.verified_error is None else f"{result.verified_error:.6g}"
    lines = [
        f"status:         {result.status.value} ({printable(result.message)})",
        f"iterations:     {result.iterations}",
        f"error:          {result.error:.6g}",
        f"verified error: {verified}  (SciPy DOP853, rtol = atol = 1e-13)",
        *_pose_lines(result),
        f"lambda:         {_fmt(result.lam)}",
        f"x:              {_fmt(result.x)}",
        f"q(T):           {_fmt(result.q_final)}",
        f"final drift:    {result.final_drift:.6g}  (|H(z) - H(z0)| at the solution: "
        f"{'repeatable' if result.repeatable else 'not repeatable'})",
        f"manifold drift: {result.manifold_drift:.6g}  (max |H(z) - H(z0)| over the iterates)",
        *_limit_lines(result),
        f"solve time:     {result.seconds:.4f} s",
    ]
    lines += [f"note:           {printable(event)}" for event in result.events[:5]]
    if len(result.events) > 5:
        lines.append(f"note:           … and {len(result.events) - 5} more events")
    return "\n".join(lines)


def _pose_lines(result: Result) -> list[str]:
    """The position and orientation errors of a pose task, each with its re-check."""
    if result.orientation_error is None:
        return []

    def checked(value: float | None) -> str:
        return "" if value is None else f"  (verified {value:.6g})"

    return [
        f"position:       {result.position_error:.6g} m{checked(result.verified_position_error)}",
        f"orientation:    {result.orientation_error:.6g} rad{checked(result.verified_orientation_error)}",
    ]


def _limit_lines(result: Result) -> list[str]:
    """What is outside the joint limits or the platform's state bounds (limits = ignore: nothing)."""
    mode = result.limits_mode
    if mode == "ignore":
        return [f"limits:         not checked (limits = {mode})"]
    if not result.limits:
        return [f"limits:         all within (limits = {mode})"]
    return [f"limits:         {printable(str(violation))}" for violation in result.limits]


class ProgressLine:
    """Iteration and error on one self-overwriting line, once a solve has run ``delay`` seconds.

    Only for a terminal: :meth:`for_stream` gives None for a pipe or a file, so JSON on
    stdout and logs on stderr never mix with it.
    """

    def __init__(
        self,
        stream: TextIO,
        *,
        delay: float = 1.0,
        interval: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream
        self.delay = delay
        self.interval = interval
        self.clock = clock
        self.start = clock()
        self.last = -float("inf")
        self.shown = False

    @classmethod
    def for_stream(cls, stream: TextIO) -> ProgressLine | None:
        """A progress line on ``stream`` if it is a terminal, else None."""
        return cls(stream) if stream.isatty() else None

    def __call__(self, iteration: int, error: float) -> None:
        self.show(lambda: f"iteration {iteration:6d}  error {error:.3e}")

    def samples(self, done: int, total: int) -> None:
        """Path following's progress (:data:`mobile_ik.paths.PathProgress`)."""
        self.show(lambda: f"sample {done:5d} of {total}")

    def show(self, text: Callable[[], str]) -> None:
        """Overwrite the line with ``text()`` (made only when it is shown)."""
        now = self.clock()
        if now - self.start < self.delay or now - self.last < self.interval:
            return
        self.last = now
        self.shown = True
        self.stream.write(f"\r{text()}")
        self.stream.flush()

    def close(self) -> None:
        """Erase the line if anything was shown."""
        if self.shown:
            self.stream.write("\r" + " " * 40 + "\r")
            self.stream.flush()


def _cmd_solve(args: argparse.Namespace) -> int:
    if args.view:  # the viewer must stop on the first Ctrl-C, even one during the start-up
        with _signals_as_flag() as stopping:
            return _solve(args, stopping)
    return _solve(args, None)


def _solve(args: argparse.Namespace, stopping: list[int] | None) -> int:
    from . import load_problem, solve, verify  # the public API, wherever it is defined
    from .files import located

    problem, settings = load_problem(args.file)
    for path, what in ((args.out, "result"), (args.html, "page")):
        if path:  # refused before solving, not after
            _check_output(path, what)
    line = None if args.quiet else ProgressLine.for_stream(sys.stderr)

    def progress(iteration: int, error: float) -> None:
        if stopping:  # a Ctrl-C while solving for the viewer: stop here, not in an import
            raise KeyboardInterrupt
        if line is not None:
            line(iteration, error)

    try:
        result = verify(solve(problem, settings, progress=progress))
    except ProblemError as exc:  # the solve names arguments; the file has keys
        raise located(exc) from None
    finally:
        if line is not None:
            line.close()
    if args.out:
        _save(result, args.out, "the result")
    _say(result.to_json() if args.json else _summary(result))
    _show(result, args, stopping)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _save(result: Result | PathResult, path: str, what: str) -> None:
    """``result.save(path)`` (whole or not at all); an OS error is one line naming the path."""
    try:
        result.save(path)
    except OSError as exc:
        raise MobileIKError(f"{printable(path)}: cannot write {what}: {exc.strerror}") from None


def _cmd_follow(args: argparse.Namespace) -> int:
    from . import follow
    from .files import load_path_problem, located

    problem, settings, spec = load_path_problem(args.file)
    for path, what in ((args.out, "path result"), (args.html, "page")):
        if path:  # refused before solving, not after
            _check_output(path, what)
    line = None if args.quiet else ProgressLine.for_stream(sys.stderr)
    try:
        result = follow(problem, spec, settings, progress=None if line is None else line.samples)
    except ProblemError as exc:  # the solves name arguments; the file has keys
        raise located(exc) from None
    finally:
        if line is not None:
            line.close()
    if args.out:
        _save(result, args.out, "the path result")
    _say(result.to_json() if args.json else _path_summary(result))
    args.view = False
    _show(result, args)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _path_summary(result: PathResult) -> str:
    import numpy as np

    from .results import Status

    count = len(result.statuses)
    failed = [k for k, s in enumerate(result.statuses) if s is not Status.CONVERGED]
    how = (
        "every sample converged"
        if not failed
        else f"first at sample {failed[0]}; {len(failed)} of {count} samples did not converge"
    )
    shape = f"{result.samples} per lap, {result.laps} lap{'s' if result.laps > 1 else ''}, {count} solves"
    gap = "open path" if result.gap is None else f"{result.gap:.6g}  (max |z(end) - z(start)|)"
    lap_gaps = "[" + ", ".join(f"{g:.6g}" for g in result.lap_gaps) + "]"
    lines = [
        f"status:     {result.status.value} ({how})",
        f"algorithm:  {printable(result.algorithm)}",
        f"samples:    {shape}{', closed' if result.closed else ''}",
        f"gap:        {gap}",
        f"lap gaps:   {lap_gaps if result.closed else 'open path'}  (after each lap, from the start)",
        f"max error:  {result.max_error:.6g}",
        f"max drift:  {float(np.max(result.drift)):.6g}  (max |H(z) - c|, c = H(z0))",
        f"solve time: {result.seconds:.4f} s",
    ]
    return "\n".join(lines)


def _show(result: Result | PathResult, args: argparse.Namespace, stopping: list[int] | None = None) -> None:
    """Write ``--html`` and, with ``--view`` (or for ``view`` without ``--html``), serve."""
    if not (args.html or args.view):
        return
    from . import viz

    if args.html:
        try:
            path = viz.write_html(result, args.html)
        except OSError as exc:
            raise MobileIKError(f"{printable(args.html)}: cannot write the page: {exc.strerror}") from None
        print(f"wrote {printable(path)}", file=sys.stderr if getattr(args, "json", False) else sys.stdout)
    if args.view:
        _serve(result, args.port, stopping if stopping is not None else [])


@contextmanager
def _signals_as_flag() -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM only append to the yielded list while the block runs.

    Raised as KeyboardInterrupt during an import, the first Ctrl-C would be swallowed by
    trimesh's ``except BaseException`` around its optional imports (loading a result or a
    problem imports it), and the viewer would never stop.
    """
    stopping: list[int] = []

    def stop(signum: int, _frame: object) -> None:
        stopping.append(signum)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stopping
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _serve(result: Result | PathResult, port: int | None, stopping: list[int]) -> None:
    """Serve the result on 127.0.0.1 until Ctrl-C or SIGTERM (``stopping`` fills), then close."""
    from . import viz

    if stopping:
        return
    viewer = None
    try:
        viewer = viz.serve(result, port=port)
        if not stopping:
            print(f"viewer: {viewer.url}  (Ctrl-C to stop)", file=sys.stderr, flush=True)
        while not stopping and viewer.wait(0.2):
            pass
    finally:
        if viewer is not None:
            viewer.close()
            print("viewer stopped", file=sys.stderr, flush=True)


def _cmd_view(args: argparse.Namespace) -> int:
    from .files import load_any_result

    args.view = not args.html
    if not args.view:
        _show(load_any_result(args.file), args)
        return EXIT_OK
    with _signals_as_flag() as stopping:
        _show(load_any_result(args.file), args, stopping)
    return EXIT_OK


def _cmd_verify(args: argparse.Namespace) -> int:
    from . import Result, verify

    result = verify(Result.load(args.file))
    ok = verification_agrees(result)
    verified = "not run" if result.verified_error is None else f"{result.verified_error:.6g}"
    reported = f"reported error {result.error:.6g}, re-integrated {verified}"
    line = f"verification: {'OK' if ok else 'FAILED'} ({reported})"
    if args.json:
        _say(result.to_json())
        print(line, file=sys.stderr)
    else:
        _say(_summary(result) + "\n" + line)
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


def verification_agrees(result: Result) -> bool:
    """Whether an independent re-integration confirms a result (``mobile-ik verify``).

    With ``tol`` the solver tolerance the result was solved to, ``reported`` its error and
    ``verified`` the error re-integrated by :func:`mobile_ik.verify` (SciPy DOP853):

    * a result that claims convergence agrees when ``verified ≤ 10 · tol``;
    * any other result agrees when ``|verified − reported| ≤ max(1e-9, 1e-6 · reported)``
      (it reports its error truthfully, whatever its status).

    A missing or non-finite ``verified`` never agrees.

    Raises:
        ResultFileError: the result's solver settings carry no usable ``tolerance``.
    """
    from .errors import ResultFileError

    verified = result.verified_error
    if verified is None or not math.isfinite(verified):
        return False
    if not result.converged:
        reported = float(result.error)
        return math.isfinite(reported) and abs(verified - reported) <= max(1e-9, 1e-6 * abs(reported))
    settings: Any = result.settings
    tolerance = (
        settings.get("tolerance") if isinstance(settings, dict) else getattr(settings, "tolerance", None)
    )
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not tolerance > 0:
        raise ResultFileError(f"the result's solver settings have no valid tolerance ({tolerance!r})")
    return verified <= 10 * float(tolerance)


def _cmd_plot(args: argparse.Namespace) -> int:
    from . import plots
    from .files import load_any_result

    out = _check_output(args.output, "figure")
    result = load_any_result(args.file)
    try:
        plots.save(result, out)
    except OSError as exc:
        raise MobileIKError(f"{printable(out)}: cannot write the figure: {exc.strerror}") from None
    _say(f"wrote {printable(out)}")
    return EXIT_OK


def _cmd_batch(args: argparse.Namespace) -> int:
    """``batch``: one result per input, in input order, as JSON Lines (each ``solve --json``'s
    object) or, for ``--out *.parquet``, one Parquet table (:func:`mobile_ik.files.rows.write_parquet`)."""
    from . import load_problem, solve_many
    from ._io import atomic_writer
    from .files import located
    from .files.rows import jsonl_text, read_rows, write_parquet

    _check_workers(args.workers)
    parquet = bool(args.out) and Path(args.out).suffix.lower() == ".parquet"
    if parquet:  # a missing extra is said before solving, not after
        import pyarrow  # noqa: F401
    problem, settings = load_problem(args.file)
    if args.out:  # refused before solving, not after
        _check_output(args.out, "results")
    targets = read_rows(args.targets, ("x", "y", "z"))
    starts = None if args.starts is None else read_rows(args.starts, problem.platform.state)
    if starts is not None and len(starts) != len(targets) and 1 not in (len(starts), len(targets)):
        raise MobileIKError(
            f"{printable(args.starts)}: {len(starts)} start rows for {len(targets)} target rows in "
            f"{printable(args.targets)}; give as many, or a single row"
        )
    began = time.perf_counter()
    with _progress_bar(max(len(targets), 0 if starts is None else len(starts)), args.quiet) as progress:
        try:
            results = solve_many(
                problem,
                targets,
                starts,
                settings,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=progress,
                check=True,
            )
        except ProblemError as exc:  # the solve names arguments; the files have keys
            for name, given in (("targets", args.targets), ("starts", args.starts)):
                if exc.key.startswith(f"{name}["):  # a row of that file: named by its file
                    raise exc.located(given) from None
            raise located(exc) from None
    wall = time.perf_counter() - began
    records = [r.to_dict() for r in results]
    try:
        if parquet:
            write_parquet(records, args.out)
        else:
            text = jsonl_text(records)
            if args.out:
                with atomic_writer(args.out) as fh:
                    fh.write(text.encode())
            else:
                _say(text.removesuffix("\n"))
    except OSError as exc:
        raise MobileIKError(f"{printable(args.out)}: cannot write the results: {exc.strerror}") from None
    print(_batch_summary(results, wall), file=sys.stderr)
    return EXIT_OK if all(r.converged for r in results) else EXIT_NOT_CONVERGED


def _check_workers(workers: int | None) -> None:
    if workers is not None and workers < 1:
        raise MobileIKError(f"--workers: must be a whole number ≥ 1, got {workers}")


@contextmanager
def _progress_bar(total: int, quiet: bool) -> Iterator[Callable[[int, int], None] | None]:
    """A progress bar of ``total`` solves on stderr, if it is a terminal and not ``quiet``:
    yields its ``progress(done, total)`` (else None) and closes it after the block."""
    if quiet or not sys.stderr.isatty():
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, unit="solve", file=sys.stderr)
    try:
        yield lambda done, _total: bar.update(done - bar.n)
    finally:
        bar.close()


def _cmd_reach(args: argparse.Namespace) -> int:
    """``reach``: a grid of targets solved from the problem's start; a heat map and/or its data."""
    import json

    from . import load_problem, reachability
    from ._io import atomic_writer
    from .files import located
    from .plots import FORMATS
    from .reach import ReachGrid

    _check_workers(args.workers)
    try:
        grid = ReachGrid.parse(args.grid)
    except ProblemError as exc:
        raise MobileIKError(f"--grid '{printable(args.grid, 120)}': {exc.reason}") from None
    suffix = Path(args.out).suffix.lower() if args.out else ""
    if args.out and suffix not in (*FORMATS, ".json"):
        kinds = ", ".join((*FORMATS, ".json"))
        raise MobileIKError(
            f"--out: unknown format '{printable(suffix)}' of '{printable(args.out)}' (use {kinds})"
        )
    if suffix in FORMATS:  # a missing extra is said before solving, not after
        import matplotlib  # noqa: F401
    problem, settings = load_problem(args.file)
    if args.out:  # refused before solving, not after
        _check_output(args.out, "map")
    with _progress_bar(grid.nx * grid.ny, args.quiet) as progress:
        try:
            found = reachability(
                problem, grid, settings, workers=args.workers, scheduler=args.scheduler, progress=progress
            )
        except ProblemError as exc:  # the solve names arguments; the file has keys
            raise located(exc) from None
    text = json.dumps(found.to_dict(), allow_nan=False)
    if args.out:
        try:
            if suffix == ".json":
                with atomic_writer(args.out) as fh:
                    fh.write(text.encode() + b"\n")
            else:
                from . import plots

                plots.save(found, args.out)
        except OSError as exc:
            raise MobileIKError(f"{printable(args.out)}: cannot write the map: {exc.strerror}") from None
    _say(text if args.json else _reach_summary(found))
    if args.out:
        print(f"wrote {printable(args.out)}", file=sys.stderr if args.json else sys.stdout)
    return EXIT_OK


def _reach_summary(found: Any) -> str:
    from collections import Counter

    count = found.success.size
    converged, repeatable = int(found.success.sum()), int(found.repeatable.sum())
    failures = Counter(str(s) for s, ok in zip(found.status.ravel(), found.success.ravel()) if not ok)
    lines = [
        f"grid:       {found.grid.nx} × {found.grid.ny} targets at z = {found.z:g} "
        f"(x {found.grid.x0:g} to {found.grid.x1:g}, y {found.grid.y0:g} to {found.grid.y1:g})",
        f"algorithm:  {printable(found.algorithm)}",
        f"converged:  {converged} of {count} ({100 * converged / count:.1f} %), {repeatable} repeatable",
        f"wall time:  {found.seconds:.3g} s",
    ]
    if failures:
        lines.append("failures:   " + ", ".join(f"{k} {n}" for k, n in failures.most_common()))
    return "\n".join(lines)


def _batch_summary(results: list[Result], wall: float) -> str:
    from collections import Counter

    import numpy as np

    count = len(results)
    converged = sum(r.converged for r in results)
    median = float(np.median([r.seconds for r in results])) * 1e3
    failures = Counter(r.status.value for r in results if not r.converged)
    lines = [
        f"batch: {converged} of {count} inputs converged ({100 * converged / count:.1f} %)",
        f"median solve time: {median:.3g} ms; wall time {wall:.3g} s ({count / wall:.4g} solves/s)",
    ]
    if failures:
        lines.append("failures by status: " + ", ".join(f"{k} {n}" for k, n in failures.most_common()))
    return "\n".join(lines)


def _cmd_list(args: argparse.Namespace) -> int:
    from .maps import MAPS
    from .platforms import PLATFORMS

    _say("platforms: " + printable(", ".join(PLATFORMS.names())))
    _say("maps:      " + printable(", ".join(MAPS.names())))
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import export_file

    _say(export_file(args.file, args.out, samples=args.samples, check=not args.no_check))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobile-ik``."""
    parser = argparse.ArgumentParser(
        prog="mobile-ik",
        description="Extended-Jacobian inverse kinematics for nonholonomic mobile manipulators.",
    )
    parser.add_argument("--version", action="version", version=f"mobile-ik {__version__}")
    debug_help = "on an internal error, print the traceback"
    parser.add_argument("--debug", action="store_true", help=debug_help)
    # also accepted after the command (``mobile-ik solve p.toml --debug``)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True)
    p_solve = sub.add_parser("solve", parents=[common], help="solve a TOML problem file")
    p_solve.add_argument("file", help="problem file (TOML)")
    p_solve.add_argument("--json", action="store_true", help="print the result as JSON")
    p_solve.add_argument("--out", metavar="RESULT.json", help="write the result file")
    p_solve.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p_solve.add_argument("--view", action="store_true", help="play the solution in a live meshcat viewer")
    p_solve.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback")
    p_solve.add_argument("--port", type=int, help="port of the live viewer (default: 7000 or the next free)")
    p_solve.set_defaults(run=_cmd_solve)
    p_follow = sub.add_parser(
        "follow", parents=[common], help="follow the [path] of a TOML problem file, warm-started"
    )
    p_follow.add_argument("file", help="problem file (TOML) with a [path] table")
    p_follow.add_argument("--json", action="store_true", help="print the path result as JSON")
    p_follow.add_argument("--out", metavar="PATH.json", help="write the path result file")
    p_follow.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p_follow.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback")
    p_follow.set_defaults(run=_cmd_follow)
    p_view = sub.add_parser(
        "view", parents=[common], help="play a result or path result in meshcat (live, or --html for a file)"
    )
    p_view.add_argument("file", help="result or path result file (JSON)")
    p_view.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback instead")
    p_view.add_argument("--port", type=int, help="port of the live viewer (default: 7000 or the next free)")
    p_view.set_defaults(run=_cmd_view)
    p_verify = sub.add_parser(
        "verify", parents=[common], help="re-check a saved result by an independent integration"
    )
    p_verify.add_argument("file", help="result file (JSON)")
    p_verify.add_argument("--json", action="store_true", help="print the re-checked result as JSON")
    p_verify.set_defaults(run=_cmd_verify)
    p_plot = sub.add_parser(
        "plot", parents=[common], help="paper-style figure of a result or path result (PNG, SVG or PDF)"
    )
    p_plot.add_argument("file", help="result or path result file (JSON)")
    p_plot.add_argument("-o", "--output", required=True, metavar="FIG.png", help="figure file")
    p_plot.set_defaults(run=_cmd_plot)
    p_batch = sub.add_parser(
        "batch", parents=[common], help="solve a problem file for many targets or start states (JSON Lines)"
    )
    p_batch.add_argument("file", help="problem file (TOML)")
    p_batch.add_argument("--targets", required=True, metavar="T.csv|T.npy", help="targets x, y, z: one a row")
    p_batch.add_argument("--starts", metavar="S.csv|S.npy", help="platform start states q0: one a row")
    p_batch.add_argument(
        "--out", metavar="RESULTS.jsonl|.parquet", help="write the results here (default: stdout, JSON Lines)"
    )
    p_batch.add_argument("--workers", type=int, help="local worker processes (default: all cores; 1: serial)")
    p_batch.add_argument("--scheduler", metavar="ADDRESS", help="solve on a Dask cluster (tcp://host:port)")
    p_batch.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p_batch.set_defaults(run=_cmd_batch)
    p_reach = sub.add_parser(
        "reach",
        parents=[common],
        help="solve a grid of targets from the start: where it converges, a heat map",
    )
    p_reach.add_argument("file", help="problem file (TOML)")
    p_reach.add_argument(
        "--grid", required=True, metavar='"x0:x1:nx, y0:y1:ny, z"', help="targets: nx × ny points at height z"
    )
    p_reach.add_argument("--out", metavar="MAP.png|.svg|.pdf|.json", help="write the heat map (or its data)")
    p_reach.add_argument("--json", action="store_true", help="print the map's data as JSON")
    p_reach.add_argument("--workers", type=int, help="local worker processes (default: all cores; 1: serial)")
    p_reach.add_argument("--scheduler", metavar="ADDRESS", help="solve on a Dask cluster (tcp://host:port)")
    p_reach.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p_reach.set_defaults(run=_cmd_reach)
    p_export = sub.add_parser(
        "export", parents=[common], help="write the motion of a result: t, q(t), u(t), x(t), tool pose"
    )
    p_export.add_argument("file", help="result or path result file (JSON)")
    p_export.add_argument(
        "--samples", type=int, default=101, metavar="N", help="times on [0, T] (2 to 100000)"
    )
    p_export.add_argument("--out", required=True, metavar="MOTION.csv|.json", help="motion file")
    p_export.add_argument("--no-check", action="store_true", help="export a result that does not verify")
    p_export.set_defaults(run=_cmd_export)
    p_list = sub.add_parser("list", parents=[common], help="list the registered platforms and maps")
    p_list.set_defaults(run=_cmd_list)
    return parser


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
        _interrupts() as caught,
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
def _interrupts() -> Iterator[list[int]]:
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
            signal.signal(signum, handler)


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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
