"""What the commands and the entry point share: the exit statuses, the optional extras, the
lines on stdout that stop quietly when the reader has gone, and the check of an output path."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import MobileIKError, printable

EXIT_OK = 0


EXIT_NOT_CONVERGED = 1


EXIT_USAGE = 2


EXIT_INTERNAL = 3


EXIT_BROKEN_PIPE = 141


#: Optional extras: top-level module → extra of the ``mobile-ik`` distribution.
EXTRAS = {
    "matplotlib": "viz",
    "dask": "cluster",
    "distributed": "cluster",
    "pyarrow": "parquet",
    "yaml": "ros",
}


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


def _check_output(path: str, what: str, *inputs: str | None) -> Path:
    """``path`` as a Path if a file can be written there, and it is none of the command's
    ``inputs`` (the same file by any name: a link, ``./``, another spelling); otherwise a
    one-line error, before anything is read or solved."""
    from .._io import check_target

    out = Path(path)
    shown = printable(path)
    if out.is_dir():
        raise MobileIKError(f"{shown}: cannot write the {what}: it is a folder")
    for given in inputs:
        if given and _same_file(out, Path(given)):
            reason = f"it is the command's input '{printable(given)}'; not replaced"
            raise MobileIKError(f"{shown}: cannot write the {what}: {reason}")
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


def _check_page(path: str, *inputs: str | None) -> Path:
    """:func:`_check_output` of an ``--html`` page, which must be named ``*.html``."""
    if Path(path).suffix.lower() not in (".html", ".htm"):
        raise MobileIKError(f"--html: '{printable(path)}' is not an .html file; name the page NAME.html")
    return _check_output(path, "page", *inputs)


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file (``os.path.samefile`` when both exist: hard and
    symbolic links too), else one resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return a.resolve() == b.resolve()
    except (OSError, RuntimeError):
        return False
