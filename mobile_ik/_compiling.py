"""Compiling said once, and cached by every source it depends on.

The first compilation in a process (numba's, or a platform kernel's generation) prints one line
on a terminal's standard error, instead of 10–20 s of silence on a cold cache; a warm cache
compiles nothing and prints nothing.  numba announces a compilation by its event API
(``numba:run_pass``, each compiler pass: an ``njit`` function's and a ``cfunc``'s alike; loading
a cached one runs no pass), which :func:`listen` subscribes to; a platform kernel's generation
calls :func:`announce` itself.

numba's disk cache keeps a function's machine code while the function's own file is unchanged,
but the code holds the functions it calls from other files inlined: a cached caller would keep a
callee from before an edit.  So the package's compiled functions are cached under a stamp of the
sources of all of :data:`COMPILED_MODULES` beside their own file's (:func:`stamp`; the
locators of :func:`listen`): editing any one of them recompiles every compiled function of the
package once (docs/design.md §4.1).  The generated platform kernels are keyed by their file's
name instead (:mod:`mobile_ik.platforms`), and call the package's code by address only.
"""

from __future__ import annotations

import functools
import hashlib
import sys
import threading
from pathlib import Path
from typing import Any

__all__ = ["COMPILED_MODULES", "announce", "listen", "stamp"]

#: The package's modules (relative to it) holding the functions numba compiles, or the
#: overloads and intrinsics compiled code calls: their sources are the stamp of every compiled
#: function's cache (tests/test_compiling.py checks the list against the package's sources).
COMPILED_MODULES = (
    "_calls",
    "_codegen",
    "_contacts",
    "_dop853",
    "_joints",
    "_kernel",
    "_lapack",
    "_penalty",
    "_placement",
    "_rhs",
    "algorithms._chain",
    "algorithms._continue",
    "algorithms._descent",
    "algorithms._se3",
    "algorithms._steps",
    "maps.coupling",
)
#: The package's folder: the compiled functions of files below it are stamped.
PACKAGE = Path(__file__).resolve().parent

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
    """Have numba's first compiler pass in this process call :func:`announce`, and numba cache the
    package's compiled functions under :func:`stamp` (idempotent; a compiled module calls it
    before it defines any compiled function)."""
    with _LOCK:
        if _STATE["listening"]:
            return
        _STATE["listening"] = True
    from numba.core import event

    _stamp_caches()

    class _FirstPass(event.Listener):  # type: ignore[misc]
        def on_start(self, _event: Any) -> None:
            if not _STATE["said"]:
                announce()

        def on_end(self, _event: Any) -> None:
            pass

    event.register("numba:run_pass", _FirstPass())


@functools.cache
def stamp() -> str:
    """The sha256 of the sources of :data:`COMPILED_MODULES`, each after its name (read once a
    process; a file that cannot be read counts as empty, so the stamp still changes with the
    others)."""
    digest = hashlib.sha256()
    for name in COMPILED_MODULES:
        path = PACKAGE.joinpath(*name.split(".")).with_suffix(".py")
        try:
            source = path.read_bytes()
        except OSError:
            source = b""
        digest.update(f"{name}\n{len(source)}\n".encode())
        digest.update(source)
    return digest.hexdigest()


def _stamp_caches() -> None:
    """Put a stamped variant of each of numba's file-backed cache locators first in its list: for a
    function defined in a file of the package, the same cache folder, its index stamped with the
    file's own stamp and :func:`stamp` (an index of another stamp is stale: numba recompiles and
    overwrites it)."""
    from numba.core import caching

    def stamped(base: Any) -> Any:
        class Stamped(base):  # type: ignore[misc, valid-type]
            def get_source_stamp(self) -> Any:
                return (super().get_source_stamp(), stamp())

            @classmethod
            def from_function(cls, py_func: Any, py_file: str) -> Any:
                try:
                    inside = Path(py_file).resolve().is_relative_to(PACKAGE)
                except (OSError, ValueError):
                    inside = False
                return super().from_function(py_func, py_file) if inside else None

        Stamped.__name__ = Stamped.__qualname__ = f"Stamped{base.__name__}"
        return Stamped

    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)
    classes = caching.CacheImpl._locator_classes
    if not any(getattr(cls, "__module__", "") == __name__ for cls in classes):
        classes[:0] = [stamped(base) for base in bases]
