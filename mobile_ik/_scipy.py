"""SciPy's DOP853 — its Butcher tableau and its solver — without importing ``scipy.integrate``.

The compiled integrator takes the tableau from SciPy and :func:`mobile_ik.verify` re-checks
every solve with SciPy's DOP853 (docs/design.md §4.1, §4.2).  Importing either through
``scipy.integrate`` runs that package's ``__init__`` first: quadrature, ``solve_bvp``, the
stiff solvers, ``scipy.special`` and ``scipy.optimize``, about 0.3 s of a command's start.
Both live in ``scipy/integrate/_ivp``, in three modules that need only NumPy and
``scipy.sparse`` (``base``, ``common``, ``rk``) and one that needs NumPy alone
(``dop853_coefficients``); this module loads those files, SciPy's own code unchanged, as the
private package ``mobile_ik._scipy_ivp``.  If SciPy lays its files out otherwise, both come
from ``scipy.integrate`` as before.

    dop853_coefficients: the module of the tableau (``A``, ``B``, ``C``, ``E3``, ``E5``, …);
    DOP853: SciPy's solver class (loaded on first use: ``scipy.sparse`` comes with it).
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
import threading
import types
from pathlib import Path
from typing import Any

__all__ = ["dop853_coefficients"]  # and DOP853, loaded on first use (module __getattr__)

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


def _load(name: str) -> types.ModuleType:
    """SciPy's ``scipy.integrate._ivp.<name>``, from its file when possible."""
    if _package() is not None:
        try:
            return importlib.import_module(f"{PACKAGE}.{name}")
        except Exception:  # a SciPy whose files import otherwise: its public package below
            sys.modules.pop(f"{PACKAGE}.{name}", None)
    return importlib.import_module(f"scipy.integrate._ivp.{name}")


dop853_coefficients = _load("dop853_coefficients")


def __getattr__(name: str) -> Any:
    if name == "DOP853":
        return _load("rk").DOP853
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
