"""Exceptions: one base class, specific subclasses that carry what went wrong and where."""

from __future__ import annotations

from typing import Any


class MobileIKError(Exception):
    """Base class of every error raised by mobile_ik."""


class ProblemError(MobileIKError, ValueError):
    """A problem definition is invalid.

    Attributes:
        source: the file (or ``"<python>"``) the definition came from.
        key: dotted key of the offending entry, e.g. ``"platform.q0"``.
        value: the offending value.
        reason: what is wrong with it.
    """

    def __init__(self, reason: str, *, key: str = "", value: Any = None, source: str = "") -> None:
        self.source = source
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(self._message())

    def _message(self) -> str:
        where = ", ".join(
            part
            for part in (
                self.source,
                f"key '{self.key}'" if self.key else "",
                f"value {self.value!r}" if self.value is not None else "",
            )
            if part
        )
        return f"{where}: {self.reason}" if where else self.reason

    def located(self, source: str, prefix: str = "") -> ProblemError:
        """Return a copy that names ``source`` and prefixes the key with ``prefix``."""
        key = f"{prefix}.{self.key}" if prefix and self.key else (self.key or prefix)
        return ProblemError(self.reason, key=key, value=self.value, source=source or self.source)


class URDFError(ProblemError):
    """A URDF file is missing, invalid, or lacks the requested frame or joint."""


class UnknownNameError(ProblemError, KeyError):
    """A platform or map name is not registered."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self._message()


class ResultFileError(MobileIKError, ValueError):
    """A file is not a mobile_ik result, or cannot be re-checked."""
