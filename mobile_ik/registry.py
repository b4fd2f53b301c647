"""Name registries filled by a decorator and, lazily, by an entry-point group.

The idiom is xarray's backends: passing an object is the primary API; a name resolves
through the registry, whose entry points are loaded once, on first use, with a warning
(never a crash) for a broken third-party plugin.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from importlib.metadata import entry_points
from typing import Generic, TypeVar

from .errors import UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """Objects registered by name, for one kind of plugin.

    Args:
        kind: what the registry holds, for messages (``"platform"``).
        group: entry-point group searched on first lookup (``"mobile_ik.platforms"``).
    """

    def __init__(self, kind: str, group: str) -> None:
        self.kind = kind
        self.group = group
        self._items: dict[str, T] = {}
        self._loaded = False

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator registering its argument under ``name``."""

        def decorate(obj: T) -> T:
            self.add(name, obj)
            return obj

        return decorate

    def add(self, name: str, obj: T) -> None:
        """Register ``obj`` under ``name``; re-registering the same object is allowed."""
        current = self._items.get(name)
        if current is not None and current is not obj:
            warnings.warn(
                f"{self.kind} '{name}' registered again; the newer definition wins",
                stacklevel=3,
            )
        self._items[name] = obj

    def _load_entry_points(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for ep in entry_points(group=self.group):
            if ep.name in self._items:
                continue
            try:
                obj = ep.load()
            except Exception as exc:  # a broken third-party plugin must not break the rest
                warnings.warn(
                    f"could not load {self.kind} plugin '{ep.name}' ({ep.value}): {exc}",
                    RuntimeWarning,
                    stacklevel=3,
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

    def __contains__(self, name: object) -> bool:
        self._load_entry_points()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
