"""SciPy's DOP853 — its Butcher tableau and its solver — without importing ``scipy.integrate``,
and SciPy's LAPACK for compiled code without importing ``scipy.linalg``.

The compiled integrator takes the tableau from SciPy and :func:`mobile_ik.verify` re-checks
every solve with SciPy's DOP853 (docs/design.md §4.1, §4.2).  Importing either through
``scipy.integrate`` runs that package's ``__init__`` first: quadrature, ``solve_bvp``, the
stiff solvers, ``scipy.special`` and ``scipy.optimize``, about 0.3 s of a command's start.
Both live in ``scipy/integrate/_ivp``, in three modules that need only NumPy and
``scipy.sparse`` (``base``, ``common``, ``rk``) and one that needs NumPy alone
(``dop853_coefficients``); this module loads those files, SciPy's own code unchanged, as the
private package ``mobile_ik._scipy_ivp``, but for one line: ``common``'s import of
``scipy.sparse``, whose two names only the implicit solvers' sparse Jacobian calls, is read as
two functions that import it when called (:data:`LAZY_SPARSE`), so that a ``verify`` does not
import ``scipy.sparse`` (0.1–0.2 s).  If SciPy lays its files out otherwise, both come
from ``scipy.integrate`` as before.

    dop853_coefficients: the module of the tableau (``A``, ``B``, ``C``, ``E3``, ``E5``, …);
    DOP853: SciPy's solver class (loaded on first use).

:func:`linalg_extension` loads ``scipy.linalg.cython_lapack``, whose routines' addresses the
compiled linear algebra calls (:mod:`mobile_ik._lapack`), and ``scipy.linalg.cython_blas``,
which numba's context set-up imports to learn that BLAS is there (``numba.np.arraymath``):
importing either by name runs ``scipy.linalg``'s ``__init__`` first (0.17–0.19 s on this
project's machine, most of it ``scipy._lib``'s array-API layer importing NumPy's test, f2py and
masked-array modules), so each extension module is loaded from its file instead, under its own
name, with nothing of ``scipy.linalg`` run; a later import of either, or of ``scipy.linalg``,
finds it in :data:`sys.modules` (docs/design.md §4.1).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.machinery
import importlib.util
import sys
import threading
import types
from pathlib import Path
from typing import Any

__all__ = ["dop853_coefficients", "linalg_extension"]  # and DOP853, loaded on first use (__getattr__)

#: Name of the private package that holds SciPy's ``_ivp`` files.
PACKAGE = "mobile_ik._scipy_ivp"

_LOCK = threading.Lock()


def _ivp_folder() -> Path | None:
    """``scipy/integrate/_ivp``, found without importing ``scipy.integrate``."""
    spec = importlib.util.find_spec("scipy")
    if spec is None or not spec.submodule_search_locations:
        return None
    for location in spec.submodule_search_locations:
        folder = Path(location) / "integrate" / "_ivp"
        if all((folder / f"{name}.py").is_file() for name in ("base", "common", "rk", "dop853_coefficients")):
            return folder
    return None


def _package() -> types.ModuleType | None:
    """The private package over SciPy's ``_ivp`` folder (its ``__init__`` never runs)."""
    with _LOCK:
        package = sys.modules.get(PACKAGE)
        if package is None:
            folder = _ivp_folder()
            if folder is None:
                return None
            spec = importlib.machinery.ModuleSpec(PACKAGE, None, is_package=True)
            spec.submodule_search_locations = [str(folder)]
            package = importlib.util.module_from_spec(spec)
            sys.modules[PACKAGE] = package
        return package


#: The line of SciPy's ``common.py`` importing ``scipy.sparse`` (0.1–0.2 s) for the sparse
#: finite-difference Jacobian of the implicit solvers, which DOP853 never calls; and the line
#: it is read as here: the same two names, importing ``scipy.sparse`` when called.
SPARSE_IMPORT = "from scipy.sparse import find, coo_matrix\n"
LAZY_SPARSE = (
    'find, coo_matrix = (lambda *a, **k: __import__("scipy.sparse").sparse.find(*a, **k)), '
    '(lambda *a, **k: __import__("scipy.sparse").sparse.coo_matrix(*a, **k))\n'
)


class _SparseOnUse(importlib.machinery.SourceFileLoader):
    """SciPy's ``common.py`` compiled from its text with :data:`SPARSE_IMPORT` read as
    :data:`LAZY_SPARSE` (one line for one: the line numbers stay SciPy's); no bytecode file is
    read or written.  A text without that line exactly once is compiled as it is."""

    def get_code(self, fullname: str) -> Any:
        source = self.get_source(fullname)
        if source is None or source.count(SPARSE_IMPORT) != 1:
            return super().get_code(fullname)
        return compile(source.replace(SPARSE_IMPORT, LAZY_SPARSE), self.path, "exec", dont_inherit=True)


def _run(full: str, path: Path, loader: Any) -> types.ModuleType:
    """The module ``full`` of the file ``path`` run by ``loader``, in :data:`sys.modules` (not
    left there if it fails)."""
    spec = importlib.util.spec_from_file_location(full, path, loader=loader)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[full] = module
    try:
        loader.exec_module(module)
    except BaseException:
        sys.modules.pop(full, None)
        raise
    return module


def _common(package: types.ModuleType) -> None:
    """Load ``common`` of the private package with :class:`_SparseOnUse` (``rk`` imports it)."""
    full = f"{PACKAGE}.common"
    with _LOCK:
        if full in sys.modules:
            return
        path = Path(package.__path__[0]) / "common.py"
        _run(full, path, _SparseOnUse(full, str(path)))


def _load(name: str) -> types.ModuleType:
    """SciPy's ``scipy.integrate._ivp.<name>``, from its file when possible."""
    package = _package()
    if package is not None:
        try:
            if name in ("rk", "common"):
                _common(package)
            return importlib.import_module(f"{PACKAGE}.{name}")
        except Exception:  # a SciPy whose files import otherwise: its public package below
            sys.modules.pop(f"{PACKAGE}.{name}", None)
    return importlib.import_module(f"scipy.integrate._ivp.{name}")


dop853_coefficients = _load("dop853_coefficients")


def linalg_extension(name: str) -> types.ModuleType:
    """``scipy.linalg.<name>`` (``cython_lapack``, ``cython_blas``), loaded from its file without
    running ``scipy.linalg``'s ``__init__`` (module docstring); imported by name where
    ``scipy.linalg`` is already loaded or the file is not where SciPy's layout puts it."""
    full = f"scipy.linalg.{name}"
    with _LOCK:
        module = sys.modules.get(full)
        if module is not None or "scipy.linalg" in sys.modules:
            return module or importlib.import_module(full)
        spec = importlib.util.find_spec("scipy")
        for location in () if spec is None else spec.submodule_search_locations or ():
            for suffix in importlib.machinery.EXTENSION_SUFFIXES:
                path = Path(location) / "linalg" / f"{name}{suffix}"
                if path.is_file():
                    return _extension(full, path)
    return importlib.import_module(full)


def _extension(full: str, path: Path) -> types.ModuleType:
    """The extension module at ``path`` imported as ``full``, its parent package left alone until
    it is imported, which then finds it as its attribute (:class:`_Adopter`)."""
    module = _run(full, path, importlib.machinery.ExtensionFileLoader(full, str(path)))
    if not any(isinstance(finder, _Adopter) for finder in sys.meta_path):
        sys.meta_path.insert(0, _Adopter())
    return module


class _Adopter:
    """A finder of ``scipy.linalg`` alone, once: the spec the other finders give, whose module,
    once run, gets the extension modules loaded here as its attributes, as an import of them
    through it would have set (``scipy.linalg.cython_lapack`` after ``import scipy.linalg``)."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != "scipy.linalg":
            return None
        with contextlib.suppress(ValueError):
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        loader = None if spec is None else spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module: types.ModuleType) -> None:
            run(module)
            for name in ("cython_lapack", "cython_blas"):
                child = sys.modules.get(f"{fullname}.{name}")
                if child is not None and not hasattr(module, name):
                    setattr(module, name, child)

        loader.exec_module = exec_module  # type: ignore[method-assign]  # this spec's loader only
        return spec


def __getattr__(name: str) -> Any:
    if name == "DOP853":
        return _load("rk").DOP853
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
