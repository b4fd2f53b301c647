"""Exceptions: one base class, specific subclasses that carry what went wrong and where."""

from __future__ import annotations

import unicodedata
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = [
    "MESSAGE_VALUE_LIMIT",
    "MobileIKError",
    "ProblemError",
    "ResultFileError",
    "URDFError",
    "UnknownNameError",
    "printable",
    "quoted",
    "rekeying",
]

#: Values quoted in messages are shortened to about this many characters.
MESSAGE_VALUE_LIMIT = 120

_SHORT_ESCAPES = {"\n": "\\n", "\t": "\\t", "\r": "\\r"}


def printable(text: object, limit: int | None = None) -> str:
    """``text`` safe to print on a terminal as one line: control and bidirectional characters escaped.

    A newline and a tab become ``\\n`` and ``\\t`` (a name holding one printed no forged
    line); escape sequences (ESC, BEL, …), other C0/C1 controls, line separators and format
    characters such as U+202E (right-to-left override) become ``\\x1b``-style escapes; with
    ``limit``, the text is shortened to about ``limit`` characters with an ellipsis in the middle.
    """
    out = []
    for ch in str(text):
        category = unicodedata.category(ch)
        if ch in _SHORT_ESCAPES:
            out.append(_SHORT_ESCAPES[ch])
        elif category in ("Cc", "Cf", "Zl", "Zp"):
            code = ord(ch)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")
        else:
            out.append(ch)
    clean = "".join(out)
    if limit is not None and len(clean) > limit:
        half = max(limit // 2 - 2, 1)
        clean = f"{clean[:half]} … {clean[-half:]}"
    return clean


def quoted(name: object) -> str:
    """A name (of a joint, a frame, a link) for a message: in single quotes, printable, shortened."""
    return f"'{printable(name, MESSAGE_VALUE_LIMIT)}'"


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
                f"value {_shortened_repr(self.value)}" if self.value is not None else "",
            )
            if part
        )
        text = f"{where}: {self.reason}" if where else self.reason
        return printable(text)

    def rekeyed(
        self, key: str | Callable[[str], str] | None = None, *, under: str = "", source: str = ""
    ) -> ProblemError:
        """A copy of the same class that points elsewhere: the one way an error's key or source changes.

        Core classes raise keys relative to themselves (``"length"``, ``"harmonics[1]"``); each
        layer that assembled them says where they sit, and re-raises the copy ``from None``.
        The steps apply in this order:

        Args:
            key: the new key, or a function of the old one (the file layer's ``file_key``, applied
                to a non-empty key only); None keeps the key.
            under: a prefix: ``"length"`` under ``"platform_options"`` becomes
                ``"platform_options.length"``, and an empty key becomes ``under`` itself.
            source: the file the definition came from; empty keeps the current one.

        :func:`rekeying` does the same for every ProblemError raised in a block.
        """
        new = self.key if key is None else key if isinstance(key, str) else key(self.key) if self.key else ""
        if under:
            new = f"{under}.{new}" if new else under
        copy = type(self).__new__(type(self))
        ProblemError.__init__(copy, self.reason, key=new, value=self.value, source=source or self.source)
        return copy


@contextmanager
def rekeying(
    key: str | Callable[[str], str] | None = None, *, under: str = "", source: str = ""
) -> Iterator[None]:
    """Re-raise every :class:`ProblemError` of the block as :meth:`ProblemError.rekeyed` with
    these arguments (``from None``: the message says it all), e.g.
    ``with rekeying(under="platform_options"): make_platform(name, **options)``."""
    try:
        yield
    except ProblemError as exc:
        raise exc.rekeyed(key, under=under, source=source) from None


class URDFError(ProblemError):
    """A URDF file is missing, invalid, or lacks the requested frame or joint."""


class UnknownNameError(ProblemError, KeyError):
    """A platform or map name is not registered."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self._message()


class ResultFileError(MobileIKError, ValueError):
    """A file is not a mobile_ik result, or cannot be re-checked."""


def _shortened_repr(value: Any) -> str:
    """``repr(value)`` cut to :data:`MESSAGE_VALUE_LIMIT` without building a huge string first."""
    if isinstance(value, (list, tuple)) and len(value) > 16:
        head = ", ".join(_shortened_repr(v) for v in value[:6])
        return printable(f"[{head}, … ({len(value)} entries)]", MESSAGE_VALUE_LIMIT)
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"<an integer of about {int(value.bit_length() * 0.30103)} digits>"
    if isinstance(value, str) and len(value) > 4 * MESSAGE_VALUE_LIMIT:
        value = value[: 2 * MESSAGE_VALUE_LIMIT] + value[-2 * MESSAGE_VALUE_LIMIT :]
    return printable(repr(value), MESSAGE_VALUE_LIMIT)
