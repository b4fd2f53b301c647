"""Compiling said once: the first compilation in a process (numba's, or a platform kernel's
generation) prints one line on a terminal's standard error, instead of 10–20 s of silence on a
cold cache; a warm cache compiles nothing and prints nothing.

numba announces a compilation by its event API (``numba:run_pass``, each compiler pass: an
``njit`` function's and a ``cfunc``'s alike; loading a cached one runs no pass), which
:func:`listen` subscribes to; a platform kernel's generation calls :func:`announce` itself.
"""

from __future__ import annotations

import sys
import threading
from typing import Any

__all__ = ["announce", "listen"]

#: The line, without its end.
NOTICE = "mobile_ik: compiling the numerical kernels (once: they are cached for the next runs; 10–20 s)"

_STATE = {"said": False, "listening": False}
_LOCK = threading.Lock()


def announce() -> None:
    """Print :data:`NOTICE` on standard error once per process, if it is a terminal."""
    with _LOCK:
        if _STATE["said"]:
            return
        _STATE["said"] = True
    stream = sys.stderr
    try:
        if stream is not None and stream.isatty():
            print(NOTICE, file=stream, flush=True)
    except (OSError, ValueError):  # a closed or broken stream: say nothing
        pass


def listen() -> None:
    """Have numba's first compiler pass in this process call :func:`announce` (idempotent)."""
    with _LOCK:
        if _STATE["listening"]:
            return
        _STATE["listening"] = True
    from numba.core import event

    class _FirstPass(event.Listener):  # type: ignore[misc]
        def on_start(self, _event: Any) -> None:
            if not _STATE["said"]:
                announce()

        def on_end(self, _event: Any) -> None:
            pass

    event.register("numba:run_pass", _FirstPass())
