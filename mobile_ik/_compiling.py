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
    "algorithms._descent",
    "algorithms._se3",
    "algorithms._steps",
    "maps.coupling",
)
#: The package's folder: the compiled functions of files below it are stamped.
PACKAGE = Path(__file__).resolve().parent

#: The form in which the package's compiled functions are cached (:func:`_load_lazily`): part
#: of :func:`stamp`, so that a cache of another form is stale, never misread.
CACHE_FORMAT = "lazy-1"

#: The package of the generated platform modules (:mod:`mobile_ik.platforms`), by their name:
#: their compiled functions are cached and loaded as the package's are.
GENERATED = "mobile_ik_generated"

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

    from ._scipy import linalg_extension

    # numba's context set-up (before it loads any cached function) imports this to learn that
    # BLAS is there: loaded from its file, it costs no import of scipy.linalg (mobile_ik._scipy)
    linalg_extension("cython_blas")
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
    digest = hashlib.sha256(f"cache format {CACHE_FORMAT}\n".encode())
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
    overwrites it); for a function of a generated platform module (:data:`GENERATED`), the file's
    own stamp and :data:`CACHE_FORMAT` (its code calls the package's by address only)."""
    from numba.core import caching

    def stamped(base: Any) -> Any:
        class Stamped(base):  # type: ignore[misc, valid-type]
            package = True

            def get_source_stamp(self) -> Any:
                return (super().get_source_stamp(), stamp() if self.package else CACHE_FORMAT)

            @classmethod
            def from_function(cls, py_func: Any, py_file: str) -> Any:
                inside = _in_package(py_file, PACKAGE)
                generated = str(getattr(py_func, "__module__", "")).startswith(f"{GENERATED}.")
                locator = super().from_function(py_func, py_file) if inside or generated else None
                if locator is not None:
                    locator.package = inside
                return locator

        Stamped.__name__ = Stamped.__qualname__ = f"Stamped{base.__name__}"
        return Stamped

    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)
    classes = caching.CacheImpl._locator_classes
    if not any(getattr(cls, "__module__", "") == __name__ for cls in classes):
        classes[:0] = [stamped(base) for base in bases]
        _load_lazily()


@functools.lru_cache(maxsize=256)
def _in_package(py_file: str, package: Path) -> bool:
    """Whether ``py_file`` lies in ``package`` (asked for each compiled function as its module
    is imported: resolved once a file)."""
    try:
        return Path(py_file).resolve().is_relative_to(package)
    except (OSError, ValueError):
        return False


def _ours(impl: Any) -> bool:
    """Whether a cache's implementation stores one of the package's functions (a stamped locator)."""
    return getattr(type(getattr(impl, "locator", None)), "__module__", "") == __name__


#: The numba releases (major, minor) whose cache internals the lazy load was checked against
#: (its tests, ``tests/test_startup.py``); any other loads its cache as numba does.  A new
#: release is added once those tests pass on it.
LAZY_NUMBA = frozenset({(0, 68)})


def lazy_numba(version: str) -> bool:
    """Whether numba ``version`` (``"0.68.1"``) is one the lazy load serves (:data:`LAZY_NUMBA`)."""
    try:
        major, minor = (int(part) for part in version.split(".")[:2])
    except ValueError:
        return False
    return (major, minor) in LAZY_NUMBA


def _load_lazily() -> None:
    """Have numba load the package's cached functions without the work only a compilation needs
    (docs/design.md §4.1), where this numba is one of :data:`LAZY_NUMBA` and has the internals
    it relies on (else as before: the stock load, slower to start, the same machine code).

    numba caches a function as its machine code and its LLVM bitcode (for inlining into a later
    compilation that calls it) and, loading it, parses the bitcode and lists the symbols it
    defines (0.28 s of a batch's 15 loads), and before any load runs its context set-up,
    importing some 200 modules of its lowering (0.16 s).  Here the package's functions are
    cached with the names their library defines and the symbols it needs (:func:`_reduced`), so
    that a load adds the machine code and the names, keeps the bitcode unparsed until a
    compilation links it (:func:`_lazy_library_class`), and sets up the context only if a symbol the
    code needs is not yet defined (:func:`_load_overload`): the same machine code, loaded.
    """
    import numba
    from numba.core import caching, codegen

    if not lazy_numba(numba.__version__):
        return
    needed = (
        (codegen.CPUCodeLibrary, ("_unserialize", "_get_module_for_linking", "_set_compiled_object")),
        (codegen.JitEngine, ("_load_defined_symbols",)),
        (caching.CompileResultCacheImpl, ("reduce", "rebuild")),
        (caching.Cache, ("load_overload", "_load_overload", "_index_key")),
    )
    if not all(hasattr(cls, name) for cls, names in needed for name in names):
        return
    if getattr(caching.FunctionCache._impl_class, "__module__", "") == __name__:
        return  # installed
    unserialize = codegen.CPUCodeLibrary.__dict__["_unserialize"].__func__
    lazy_library = _lazy_library_class()

    def _unserialize(cls: Any, code: Any, state: Any) -> Any:
        name, kind, data = state
        if kind != LAZY_KIND or code._library_class is not codegen.JITCodeLibrary:
            return unserialize(cls, code, (name, "object", data[:2]) if kind == LAZY_KIND else state)
        object_code, bitcode, defined, _needs = data
        library = lazy_library(code, name)
        library.enable_object_caching()
        library._set_compiled_object(object_code)
        library.bitcode = bitcode
        library._finalize_final_module()
        code._engine._defined_symbols.update(defined)
        return library

    codegen.CPUCodeLibrary._unserialize = classmethod(_unserialize)  # type: ignore[method-assign, assignment]
    stock_load = caching.Cache.load_overload

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        if not _ours(self._impl):
            return stock_load(self, sig, target_context)
        return _load_overload(self, sig, target_context)

    caching.Cache.load_overload = load_overload  # type: ignore[method-assign]
    caching.FunctionCache._impl_class = _lazy_impl(caching.CompileResultCacheImpl)  # type: ignore[assignment]


#: The kind of a cached library of the package's (numba's own are ``"object"`` and ``"bitcode"``):
#: numba's ``"object"`` data, then the names the library defines and the ones it needs.
LAZY_KIND = "mobile_ik.object"


def _library_names(module: Any) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The functions and globals an LLVM module defines, and the ones it declares only (what its
    machine code needs from elsewhere; LLVM's intrinsics left out)."""
    defined, needs = [], []
    for group in (module.functions, module.global_variables):
        for value in group:
            if not value.is_declaration:
                defined.append(value.name)
            elif not value.name.startswith("llvm."):
                needs.append(value.name)
    return tuple(defined), tuple(needs)


def _lazy_impl(base: type) -> type:
    """numba's implementation of a function's cache, caching a package function's library as
    :data:`LAZY_KIND` (:func:`_reduced`); any other function's as before."""

    class LazyCompileResultCacheImpl(base):  # type: ignore[misc, valid-type]
        def reduce(self, cres: Any) -> Any:
            payload = super().reduce(cres)
            return _reduced(cres, payload) if _ours(self) else payload

    return LazyCompileResultCacheImpl


def _reduced(cres: Any, payload: tuple[Any, ...]) -> tuple[Any, ...]:
    """numba's cached form of ``cres`` with its library's data of :data:`LAZY_KIND`."""
    (name, kind, data), rest = payload[0], payload[1:]
    if kind != "object":
        return payload
    defined, needs = _library_names(cres.library._get_module_for_linking())
    return ((name, LAZY_KIND, (*data, defined, needs)), *rest)


def _load_overload(cache: Any, sig: Any, target_context: Any) -> Any:
    """numba's ``Cache.load_overload`` for a package function: the context set up
    (``refresh``) only where the cached code needs a symbol not yet defined, or where there is
    nothing cached (the compilation that follows sets it up anyway)."""
    if not cache._enabled:
        return None
    data = cache._cache_file.load(cache._index_key(sig, target_context.codegen()))
    if data is None or not _defined(data[0], target_context):
        target_context.refresh()
    if data is None:
        return None
    return cache._impl.rebuild(target_context, data)


def _defined(library: Any, target_context: Any) -> bool:
    """Whether every symbol a cached library (numba's ``(name, kind, data)``) needs is defined:
    in numba's runtime (initialised here, as the context's set-up would), in code numba has
    loaded, or in the process (numba's helpers, libm)."""
    _name, kind, data = library
    if kind != LAZY_KIND:
        return False
    from llvmlite import binding
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    engine = target_context.codegen()._engine
    return all(name in engine._defined_symbols or binding.address_of_symbol(name) for name in data[3])


def _lazy_library_class() -> type:
    from llvmlite import binding
    from numba.core import codegen

    class LazyLibrary(codegen.JITCodeLibrary):  # type: ignore[misc]
        """A library loaded from the cache whose bitcode is parsed when a compilation links it."""

        bitcode: bytes | None = None

        def _get_module_for_linking(self) -> Any:
            if self._shared_module is None and self.bitcode is not None:
                self._shared_module, self.bitcode = binding.parse_bitcode(self.bitcode), None
            return super()._get_module_for_linking()

    return LazyLibrary
