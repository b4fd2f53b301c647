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

The package follows its seams: ``entry`` (:func:`main` and its plumbing: exit statuses, stop
signals, error lines, the garbage collector), ``parser`` (:func:`build_parser`), ``commands``
(one function a command) and ``reports`` (the text a command prints).  This module only
re-exports.
"""

from __future__ import annotations

from typing import Any

from ._common import EXIT_BROKEN_PIPE, EXIT_INTERNAL, EXIT_NOT_CONVERGED, EXIT_OK, EXIT_USAGE, EXTRAS
from .entry import GC_THRESHOLD, ONE_SHOT, STOP_RETRY, STOP_SIGNALS, main
from .parser import build_parser
from .reports import ProgressLine

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_INTERNAL",
    "EXIT_NOT_CONVERGED",
    "EXIT_OK",
    "EXIT_USAGE",
    "EXTRAS",
    "GC_THRESHOLD",
    "ONE_SHOT",
    "STOP_RETRY",
    "STOP_SIGNALS",
    "ProgressLine",
    "build_parser",
    "main",
]


def __getattr__(name: str) -> Any:
    """:func:`mobile_ik.results.verification_agrees`, here before it moved next to ``verify``:
    imported on first use, so that ``import mobile_ik.cli`` stays light (PEP 562)."""
    if name != "verification_agrees":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from ..results import verification_agrees

    return verification_agrees
