"""The ``mobile-ik`` command line: ``solve`` a problem file, ``verify`` a result file."""

from __future__ import annotations

import argparse
import signal
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TextIO

import numpy as np

from .errors import MobileIKError

if TYPE_CHECKING:
    from .results import Result

EXIT_OK = 0
EXIT_NOT_CONVERGED = 1
EXIT_USAGE = 2


def _fmt(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.10g}" for v in values) + "]"


def _summary(result: Result) -> str:
    verified = "not run" if result.verified_error is None else f"{result.verified_error:.6g}"
    lines = [
        f"status:         {result.status.value} ({result.message})",
        f"iterations:     {result.iterations}",
        f"error:          {result.error:.6g}",
        f"verified error: {verified}  (SciPy DOP853, rtol = atol = 1e-13)",
        f"lambda:         {_fmt(result.lam)}",
        f"x:              {_fmt(result.x)}",
        f"q(T):           {_fmt(result.q_final)}",
        f"manifold drift: {result.manifold_drift:.6g}  (max |H(z) - H(z0)|)",
        f"solve time:     {result.seconds:.4f} s",
    ]
    lines += [f"note:           {event}" for event in result.events[:5]]
    if len(result.events) > 5:
        lines.append(f"note:           … and {len(result.events) - 5} more events")
    return "\n".join(lines)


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
        now = self.clock()
        if now - self.start < self.delay or now - self.last < self.interval:
            return
        self.last = now
        self.shown = True
        self.stream.write(f"\riteration {iteration:6d}  error {error:.3e}")
        self.stream.flush()

    def close(self) -> None:
        """Erase the line if anything was shown."""
        if self.shown:
            self.stream.write("\r" + " " * 40 + "\r")
            self.stream.flush()


def _cmd_solve(args: argparse.Namespace) -> int:
    from .algorithms import solve
    from .problem import load_problem
    from .results import verify

    problem, settings = load_problem(args.file)
    progress = None if args.quiet else ProgressLine.for_stream(sys.stderr)
    result = verify(solve(problem, settings, progress=progress))
    if progress is not None:
        progress.close()
    if args.out:
        try:
            result.save(args.out)
        except OSError as exc:
            raise MobileIKError(f"{args.out}: cannot write the result: {exc.strerror}") from None
    print(result.to_json() if args.json else _summary(result), flush=True)
    _show(result, args)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _show(result: Result, args: argparse.Namespace) -> None:
    """Write ``--html`` and, with ``--view`` (or for ``view`` without ``--html``), serve."""
    from . import viz

    if args.html:
        try:
            path = viz.write_html(result, args.html)
        except OSError as exc:
            raise MobileIKError(f"{args.html}: cannot write the page: {exc.strerror}") from None
        print(f"wrote {path}", file=sys.stderr if getattr(args, "json", False) else sys.stdout)
    if args.view:
        _serve(result, args.port)


def _serve(result: Result, port: int | None) -> None:
    """Serve the result on 127.0.0.1 until Ctrl-C or SIGTERM, then close cleanly."""
    from . import viz

    def stop(_signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    viewer = viz.serve(result, port=port)
    try:
        print(f"viewer: {viewer.url}  (Ctrl-C to stop)", file=sys.stderr, flush=True)
        while viewer.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
        signal.signal(signal.SIGTERM, previous)
        print("viewer stopped", file=sys.stderr, flush=True)


def _cmd_view(args: argparse.Namespace) -> int:
    from .results import Result

    result = Result.load(args.file)
    args.view = not args.html
    _show(result, args)
    return EXIT_OK


def _cmd_verify(args: argparse.Namespace) -> int:
    from .results import Result, verify

    result = verify(Result.load(args.file))
    if args.json:
        print(result.to_json())
    else:
        print(_summary(result))
    ok = result.verified_error is not None and result.verified_error <= 10 * float(
        result.settings["tolerance"]
    )
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


def _cmd_plot(args: argparse.Namespace) -> int:
    from . import plots
    from .results import Result

    result = Result.load(args.file)
    out = plots.save(result, args.output)
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_list(args: argparse.Namespace) -> int:
    from .maps import MAPS
    from .platforms import PLATFORMS

    print("platforms: " + ", ".join(PLATFORMS.names()))
    print("maps:      " + ", ".join(MAPS.names()))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobile-ik``."""
    parser = argparse.ArgumentParser(
        prog="mobile-ik",
        description="Extended-Jacobian inverse kinematics for nonholonomic mobile manipulators.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p_solve = sub.add_parser("solve", help="solve a TOML problem file")
    p_solve.add_argument("file", help="problem file (TOML)")
    p_solve.add_argument("--json", action="store_true", help="print the result as JSON")
    p_solve.add_argument("--out", metavar="RESULT.json", help="write the result file")
    p_solve.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p_solve.add_argument("--view", action="store_true", help="play the solution in a live meshcat viewer")
    p_solve.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback")
    p_solve.add_argument("--port", type=int, help="port of the live viewer (default: 7000 or the next free)")
    p_solve.set_defaults(run=_cmd_solve)
    p_view = sub.add_parser("view", help="play a result in meshcat (live, or --html for a file)")
    p_view.add_argument("file", help="result file (JSON)")
    p_view.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback instead")
    p_view.add_argument("--port", type=int, help="port of the live viewer (default: 7000 or the next free)")
    p_view.set_defaults(run=_cmd_view)
    p_verify = sub.add_parser("verify", help="re-check a saved result by an independent integration")
    p_verify.add_argument("file", help="result file (JSON)")
    p_verify.add_argument("--json", action="store_true", help="print the re-checked result as JSON")
    p_verify.set_defaults(run=_cmd_verify)
    p_plot = sub.add_parser("plot", help="paper-style figure of a result (PNG, SVG or PDF)")
    p_plot.add_argument("file", help="result file (JSON)")
    p_plot.add_argument("-o", "--output", required=True, metavar="FIG.png", help="figure file")
    p_plot.set_defaults(run=_cmd_plot)
    p_list = sub.add_parser("list", help="list the registered platforms and maps")
    p_list.set_defaults(run=_cmd_list)
    return parser


def _one_line_warning(message: Warning | str, *_args: object, **_kwargs: object) -> str:
    return f"mobile-ik: warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for a user mistake, without a traceback)."""
    args = build_parser().parse_args(argv)
    warnings.formatwarning = _one_line_warning
    try:
        return int(args.run(args))
    except MobileIKError as exc:
        print(f"mobile-ik: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mobile-ik: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
