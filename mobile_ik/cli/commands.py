"""The commands of ``mobile-ik``: one ``_cmd_NAME(args) -> exit status`` each, importing what
they use when they run (``mobile-ik --version`` loads no numerical library)."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import MobileIKError, ProblemError, printable
from ._common import EXIT_NOT_CONVERGED, EXIT_OK, _check_output, _check_page, _same_file, _say
from .reports import ProgressLine, _batch_summary, _path_summary, _reach_summary, _summary

if TYPE_CHECKING:
    from ..batch.api import FloatArray
    from ..paths import PathResult
    from ..problem import Problem
    from ..results import Result


def _cmd_solve(args: argparse.Namespace) -> int:
    if args.view:  # the viewer must stop on the first Ctrl-C, even one during the start-up
        with _signals_as_flag(args) as stopping:
            status = _solve(args, stopping)
        return _stopped_status(stopping, status)
    return _solve(args, None)


def _solve(args: argparse.Namespace, stopping: list[int] | None) -> int:
    from .. import load_problem, solve, verify  # the public API, wherever it is defined
    from ..files import file_key

    problem, settings = load_problem(args.file)
    _check_outputs(args, "result")
    line = None if args.quiet else ProgressLine.for_stream(sys.stderr)

    def progress(iteration: int, error: float) -> None:
        if stopping:  # a Ctrl-C while solving for the viewer: stop here, not in an import
            raise KeyboardInterrupt
        if line is not None:
            line(iteration, error)

    try:
        result = verify(solve(problem, settings, progress=progress))
    except ProblemError as exc:  # the solve names arguments; the file has keys
        raise exc.rekeyed(file_key) from None
    finally:
        if line is not None:
            line.close()
    if args.out:
        _save(result, args.out, "the result")
    _say(result.to_json() if args.json else _summary(result))
    _show(result, args, stopping)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _check_outputs(args: argparse.Namespace, what: str) -> None:
    """``--out`` and ``--html`` of ``solve`` or ``follow``, refused before solving, not after:
    neither the input file, nor one file twice, a page an .html file."""
    if args.out:
        _check_output(args.out, what, args.file)
    if args.html:
        _check_page(args.html, args.file)
        if args.out and _same_file(Path(args.out), Path(args.html)):
            raise MobileIKError(f"--html '{printable(args.html)}': the file --out writes too; name another")


def _save(result: Result | PathResult, path: str, what: str) -> None:
    """``result.save(path)`` (whole or not at all); an OS error is one line naming the path."""
    try:
        result.save(path)
    except OSError as exc:
        raise MobileIKError(f"{printable(path)}: cannot write {what}: {exc.strerror}") from None


def _cmd_follow(args: argparse.Namespace) -> int:
    from .. import follow
    from ..files import file_key, load_path_problem

    problem, settings, spec = load_path_problem(args.file)
    _check_outputs(args, "path result")
    line = None if args.quiet else ProgressLine.for_stream(sys.stderr)
    try:
        result = follow(problem, spec, settings, progress=None if line is None else line.samples)
    except ProblemError as exc:  # the solves name arguments; the file has keys
        raise exc.rekeyed(file_key) from None
    finally:
        if line is not None:
            line.close()
    if args.out:
        _save(result, args.out, "the path result")
    _say(result.to_json() if args.json else _path_summary(result))
    args.view = False
    _show(result, args)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _show(
    result: Result | PathResult,
    args: argparse.Namespace,
    stopping: list[int] | None = None,
    options: dict[str, Any] | None = None,
) -> None:
    """Write ``--html`` and, with ``--view`` (or for ``view`` without ``--html``), serve;
    ``options`` go to the scene (``view``'s playback timing)."""
    if not (args.html or args.view):
        return
    from .. import viz

    options = dict(options or {})
    folders = _package_dirs(getattr(args, "package_dir", []))
    if folders:  # --package-dir: the user's own folders, beside the result's
        options["package_dirs"] = folders
    if args.html:
        try:
            path = viz.write_html(result, args.html, **options)
        except OSError as exc:
            raise MobileIKError(f"{printable(args.html)}: cannot write the page: {exc.strerror}") from None
        print(f"wrote {printable(path)}", file=sys.stderr if getattr(args, "json", False) else sys.stdout)
    if args.view:
        _serve(result, args.port, stopping if stopping is not None else [], options)


@contextmanager
def _signals_as_flag(args: argparse.Namespace) -> Iterator[list[int]]:
    """Ctrl-C and SIGTERM only append to the yielded list while the block runs.

    Raised as KeyboardInterrupt during an import, the first Ctrl-C would be swallowed by
    trimesh's ``except BaseException`` around its optional imports (loading a result or a
    problem imports it), and the viewer would never stop.  The list starts with the stop
    signals the entry point already recorded (``args.stop_signals``): one that came during an
    import just before, whose retry (SIGALRM) is then cancelled — raised inside the block,
    trimesh swallowed it too, and the viewer kept running (2 of 2 under a loaded full suite).
    """
    stopping: list[int] = list(getattr(args, "stop_signals", []))
    if stopping and hasattr(signal, "setitimer"):
        signal.setitimer(signal.ITIMER_REAL, 0)

    def stop(signum: int, _frame: object) -> None:
        stopping.append(signum)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stopping
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _package_dirs(given: list[str]) -> list[Path]:
    """``--package-dir`` folders: each must be a folder (one line naming it otherwise)."""
    for folder in given:
        if not Path(folder).is_dir():
            raise MobileIKError(f"--package-dir '{printable(folder)}': not a folder")
    return [Path(folder) for folder in given]


def _serve(
    result: Result | PathResult, port: int | None, stopping: list[int], options: dict[str, Any] | None = None
) -> None:
    """Serve the result on 127.0.0.1 until Ctrl-C or SIGTERM (``stopping`` fills), then close."""
    from .. import viz

    if stopping:  # stopped while the result was loaded or solved
        print("viewer stopped before it started", file=sys.stderr, flush=True)
        return
    viewer = None
    try:
        viewer = viz.serve(result, port=port, **(options or {}))
        if not stopping:
            print(f"viewer: {viewer.url}  (Ctrl-C to stop)", file=sys.stderr, flush=True)
        while not stopping and viewer.wait(0.2):
            pass
    finally:
        if viewer is not None:
            viewer.close()
            print("viewer stopped", file=sys.stderr, flush=True)


def _cmd_view(args: argparse.Namespace) -> int:
    from ..files import load_any_result

    args.view = not args.html
    if not args.view:
        _check_page(args.html, args.file)
        result = load_any_result(args.file)
        _show(result, args, options=_playback(args, result))
        return EXIT_OK
    with _signals_as_flag(args) as stopping:
        result = load_any_result(args.file)
        _show(result, args, stopping, _playback(args, result))
    return _stopped_status(stopping, EXIT_OK)


def _stopped_status(stopping: list[int], status: int) -> int:
    """The exit status of a live viewer: 128 + the first stop signal (130 after Ctrl-C, 143
    after SIGTERM, as every command's; its line is ``viewer stopped``), else ``status``."""
    return 128 + stopping[0] if stopping else status


def _playback(args: argparse.Namespace, result: Result | PathResult) -> dict[str, Any]:
    """``view --duration``, ``--time-law``: the scene's playback timing (checked, one line)."""
    from ..results import Result
    from ..timing import duration

    options: dict[str, Any] = {}
    if args.duration is not None:
        options["duration"] = duration(args.duration, "--duration")
    if args.time_law is not None:
        if not isinstance(result, Result):
            raise ProblemError(
                "a path result plays its samples evenly", key="--time-law", value=args.time_law
            )
        options["time_law"] = args.time_law
    return options


def _cmd_verify(args: argparse.Namespace) -> int:
    from .. import Result, verify
    from ..results import verification_agrees

    loaded = Result.load(args.file)
    result = verify(loaded)
    line, ok = _verification_line(result, verification_agrees(result, loaded.status))
    if args.json:
        _say(result.to_json())
        print(line, file=sys.stderr)
    else:
        _say(_summary(result) + "\n" + line)
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


def _verification_line(result: Result, agrees: bool) -> tuple[str, bool]:
    """``verify``'s last line, and whether the result is a confirmed solution (exit 0).

    ``OK`` only for a converged result the re-integration confirms; a result that did not
    converge (``blocked``, ``stalled``, …) whose numbers re-check is said to be confirmed as
    what it is, not a solution (exit 1, as for ``solve``); any other is ``FAILED``.
    """
    verified = "not run" if result.verified_error is None else f"{result.verified_error:.6g}"
    checked = f"reported error {result.error:.6g}, re-integrated {verified}"
    if result.problem.obstacles and result.verified_clearance is not None:
        checked += f", clearance re-checked at {result.verified_clearance.samples} instants"
    if not agrees:
        return f"verification: FAILED ({checked})", False
    if not result.converged:
        status = result.status.value
        return (
            f"verification: not a solution: the result is {status}, and re-checks as such ({checked})",
            False,
        )
    return f"verification: OK ({checked})", True


def _cmd_plot(args: argparse.Namespace) -> int:
    from .. import plots
    from ..files import load_any_result

    out = _check_output(args.output, "figure", args.file)
    result = load_any_result(args.file)
    try:
        plots.save(result, out)
    except OSError as exc:
        raise MobileIKError(f"{printable(out)}: cannot write the figure: {exc.strerror}") from None
    _say(f"wrote {printable(out)}")
    return EXIT_OK


def _cmd_batch(args: argparse.Namespace) -> int:
    """``batch``: one record per input, in input order, streamed as the solves finish: lean JSON
    Lines (a header with the problem, then a lean record an input,
    :mod:`mobile_ik.files.batch_records`), whole results with ``--full`` (each ``solve --json``'s
    object), or for ``--out *.parquet`` one Parquet table (:func:`mobile_ik.files.rows.write_parquet`)."""
    from .. import load_problem, solve_many
    from ..batch.record import BatchRecord
    from ..files import file_key
    from ..files.batch_records import batch_header, record_to_dict
    from ..files.rows import write_parquet

    _check_workers(args.workers)
    parquet = bool(args.out) and Path(args.out).suffix.lower() == ".parquet"
    if parquet:  # a missing extra is said before solving, not after
        import pyarrow  # noqa: F401
    problem, settings = load_problem(args.file)
    if args.out:  # refused before solving, not after
        _check_output(args.out, "results", args.file, args.targets, args.starts)
    targets, starts = _batch_rows(args, problem)
    total = max(len(targets), 0 if starts is None else len(starts))
    # the header's problem: the first input's
    first = problem.replace(target=targets[0], **({} if starts is None else {"q0": starts[0]}))
    records: list[dict[str, Any]] = []  # Parquet's, written whole at the end
    began = time.perf_counter()
    with _batch_output(args.out if not parquet else None) as write:

        def each(i: int, result: Result) -> None:
            record = result.to_dict() if args.full else record_to_dict(BatchRecord.of(result, i))
            if parquet:
                records.append(record)
                return
            if i == 0 and not args.full:  # with the first record: nothing is printed before one is ready
                write(json.dumps(batch_header(first, settings, total), allow_nan=False))
            write(json.dumps(record, allow_nan=False))

        with _progress_bar(total, args.quiet) as progress:
            try:
                results = solve_many(
                    problem,
                    targets,
                    starts,
                    settings,
                    workers=args.workers,
                    scheduler=args.scheduler,
                    progress=progress,
                    check=not args.no_verify,
                    continuation=False if args.no_continuation else None,
                    each=each,
                )
            except ProblemError as exc:  # the solve names arguments; the files have keys
                for name, given in (("targets", args.targets), ("starts", args.starts)):
                    if exc.key.startswith(f"{name}["):  # a row of that file: named by its file
                        raise exc.rekeyed(source=given) from None
                raise exc.rekeyed(file_key) from None
    if parquet:
        header = None if args.full else batch_header(first, settings, total)
        try:
            write_parquet(records, args.out, header=header)
        except OSError as exc:
            raise MobileIKError(f"{printable(args.out)}: cannot write the results: {exc.strerror}") from None
    wall = time.perf_counter() - began
    print(_batch_summary(results, wall, verified=not args.no_verify), file=sys.stderr)
    return EXIT_OK if all(r.converged for r in results) else EXIT_NOT_CONVERGED


def _batch_rows(args: argparse.Namespace, problem: Problem) -> tuple[FloatArray, FloatArray | None]:
    """The targets and starts files' rows (one of them may be a single row)."""
    from ..files.rows import read_rows

    targets = read_rows(args.targets, ("x", "y", "z"))
    starts = None if args.starts is None else read_rows(args.starts, problem.platform.state)
    if starts is not None and len(starts) != len(targets) and 1 not in (len(starts), len(targets)):
        raise MobileIKError(
            f"{printable(args.starts)}: {len(starts)} start rows for {len(targets)} target rows in "
            f"{printable(args.targets)}; give as many, or a single row"
        )
    return targets, starts


@contextmanager
def _batch_output(out: str | None) -> Iterator[Callable[[str], None]]:
    """``write(line)``: a line to ``out`` (whole or not at all: a temporary file renamed when the
    block ends normally), or to stdout as it comes where ``out`` is None.  A failure to write is
    one line naming ``out``; an error of the block itself passes through (the file discarded)."""
    from .._io import atomic_writer

    if out is None:
        yield _say
        return

    def failed(exc: OSError) -> MobileIKError:
        return MobileIKError(f"{printable(out)}: cannot write the results: {exc.strerror}")

    writer = atomic_writer(out)
    try:
        fh = writer.__enter__()
    except OSError as exc:
        raise failed(exc) from None

    def write(line: str) -> None:
        try:
            fh.write(line.encode() + b"\n")
        except OSError as exc:
            raise failed(exc) from None

    try:
        yield write
    except BaseException:
        writer.__exit__(*sys.exc_info())
        raise
    try:
        writer.__exit__(None, None, None)
    except OSError as exc:
        raise failed(exc) from None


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

    from .. import load_problem, reachability
    from .._io import atomic_writer
    from ..files import file_key
    from ..files.reach_json import reach_json
    from ..plots import FORMATS
    from ..reach import ReachGrid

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
        _check_output(args.out, "map", args.file)
    with _progress_bar(grid.nx * grid.ny, args.quiet) as progress:
        try:
            found = reachability(
                problem,
                grid,
                settings,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=progress,
                continuation=False if args.no_continuation else None,
            )
        except ProblemError as exc:  # the solve names arguments; the file has keys
            raise exc.rekeyed(file_key) from None
    text = reach_json(found)
    if args.out:
        try:
            if suffix == ".json":
                with atomic_writer(args.out) as fh:
                    fh.write(text.encode() + b"\n")
            else:
                from .. import plots

                plots.save(found, args.out)
        except OSError as exc:
            raise MobileIKError(f"{printable(args.out)}: cannot write the map: {exc.strerror}") from None
    _say(text if args.json else _reach_summary(found))
    if args.out:
        print(f"wrote {printable(args.out)}", file=sys.stderr if args.json else sys.stdout)
    return EXIT_OK


def _cmd_list(args: argparse.Namespace) -> int:
    from ..maps import MAPS
    from ..platforms import PLATFORMS

    _say("platforms: " + printable(", ".join(PLATFORMS.names())))
    _say("maps:      " + printable(", ".join(MAPS.names())))
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from ..export import export_file

    _check_output(args.out, "motion", args.file)
    line = export_file(
        args.file,
        args.out,
        samples=args.samples,
        check=not args.no_check,
        duration=args.duration,
        time_law=args.time_law,
        fit_limits=args.fit_limits,
        format=args.format,
    )
    _say(line)
    return EXIT_OK
