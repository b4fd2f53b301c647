"""Where each value type's file format lives: how ``Result.save`` reaches its format without
importing a layer above it.

The value types (:class:`~mobile_ik.Result`, :class:`~mobile_ik.PathResult`,
:class:`~mobile_ik.ReachabilityMap`) sit below the file layer that reads and writes them
(docs/design.md §2.1), yet keep their persistence methods (``Result.save``, ``Result.load``, …)
for the public API.  The package itself, the layer above both, records here where each format
is read and written when it is imported (:func:`register`); a method asks for its format by
kind (:func:`format_module`), which imports that module on first use.  So no module names a
layer above its own, and importing a value type imports no format.  The settings' validation
(:mod:`mobile_ik.settings`, a leaf) finds the algorithms' registry the same way (kind
``"algorithms"``).
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["format_module", "register"]

#: The module that reads and writes each kind of file, by kind (``"result"``).
_MODULES: dict[str, str] = {}


def register(kind: str, module: str) -> None:
    """Record that the files of ``kind`` are read and written by ``module`` (a full name)."""
    _MODULES[kind] = module


def format_module(kind: str) -> ModuleType:
    """The module of ``kind``'s format (:func:`register`), imported on first use.

    Raises:
        KeyError: no format is registered for ``kind``.
    """
    return importlib.import_module(_MODULES[kind])
