"""Name registries filled by a decorator and, lazily, by an entry-point group.

The idiom is xarray's backends: passing an object is the primary API; a name resolves
through the registry, whose entry points are loaded once, on first use, with a warning
(never a crash) for a broken third-party plugin.
"""

from __future__ import annotations

import functools
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

from .errors import ProblemError, UnknownNameError, printable

__all__ = ["Registry", "RegistryError"]

T = TypeVar("T")


class RegistryError(ProblemError):
    """A name is already registered for another object (pass ``replace=True`` to replace it).

    Attributes:
        kind: what the registry holds (``"map"``).
        name: the name asked for.
    """

    def __init__(self, reason: str, *, kind: str, name: str) -> None:
        self.kind = kind
        self.name = name
        super().__init__(reason, value=name)

    def _message(self) -> str:  # the reason already names the kind and the name
        return printable(self.reason)


@functools.lru_cache(maxsize=4)
def _entry_points(path: tuple[str, ...]) -> Any:
    """Every entry point of the distributions on ``path`` (``sys.path``): one scan of their
    metadata (6–9 ms with 143 distributions) for all the registries a command asks."""
    return entry_points()  # a SelectableGroups before Python 3.12, EntryPoints after: both select


def _qualified(obj: Any) -> str:
    module = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", None) or type(obj).__qualname__
    return f"{module}.{qualname}" if module else str(qualname)


class Registry(Generic[T]):
    """Objects registered by name, for one kind of plugin.

    Args:
        kind: what the registry holds, for messages (``"platform"``).
        group: entry-point group searched on first lookup (``"mobile_ik.platforms"``).
        adopt: called as ``adopt(name, obj)`` on each object loaded from an entry point,
            returning the object to register (a platform class learns its name there); an
            exception it raises is reported as a broken plugin.
    """

    def __init__(self, kind: str, group: str, *, adopt: Callable[[str, T], T] | None = None) -> None:
        self.kind = kind
        self.group = group
        self._adopt = adopt
        self._items: dict[str, T] = {}
        self._loaded = False
        self._lock = threading.RLock()  # entry points are loaded once, also under concurrent lookups

    def register(self, name: str, *, replace: bool = False) -> Callable[[T], T]:
        """Decorator registering its argument under ``name`` (see :meth:`add`)."""

        def decorate(obj: T) -> T:
            self.add(name, obj, replace=replace)
            return obj

        return decorate

    def add(self, name: str, obj: T, *, replace: bool = False) -> None:
        """Register ``obj`` under ``name``.

        Re-registering the same object is allowed (a shipped plugin registers itself through
        its decorator when its entry point is loaded).

        Raises:
            RegistryError: ``name`` is registered for another object and ``replace`` is false.
        """
        current = self._items.get(name)
        if current is not None and current is not obj and not replace:
            raise RegistryError(
                f"{self.kind} '{name}' is already registered (by {_qualified(current)}); "
                "pass replace=True to replace it",
                kind=self.kind,
                name=name,
            )
        self._items[name] = obj

    def _load_entry_points(self) -> None:
        with self._lock:
            if not self._loaded:
                self._loaded = True
                self._load_group()

    def _load_group(self) -> None:
        for ep in _entry_points(tuple(sys.path)).select(group=self.group):
            if ep.name in self._items:
                continue
            try:
                obj = ep.load()
                if self._adopt is not None:
                    obj = self._adopt(ep.name, obj)
            except Exception as exc:  # a broken third-party plugin must not break the rest
                warnings.warn(
                    f"could not load {self.kind} plugin '{ep.name}' ({ep.value}): {exc}",
                    RuntimeWarning,
                    stacklevel=4,
                )
                continue
            self._items.setdefault(ep.name, obj)

    def get(self, name: str) -> T:
        """The object registered under ``name``.

        Raises:
            UnknownNameError: listing the available names.
        """
        if name not in self._items:
            self._load_entry_points()
        if name not in self._items:
            raise UnknownNameError(
                f"unknown {self.kind} '{name}'; available: {', '.join(self.names()) or 'none'}",
                value=name,
            )
        return self._items[name]

    def names(self) -> list[str]:
        """Sorted names, entry points included."""
        self._load_entry_points()
        return sorted(self._items)

    def in_order(self) -> list[str]:
        """Names in the order they were registered, entry points (loaded now) last."""
        self._load_entry_points()
        return list(self._items)

    def __contains__(self, name: object) -> bool:
        self._load_entry_points()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
