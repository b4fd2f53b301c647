"""What the file formats share: the size limits of the files read, the bounded JSON reader,
the atomic writer of a result's text, typed access to a file's fields (:class:`Reader`) and the
error for an unknown key (the closest valid one named).  Private to :mod:`mobile_ik.files`."""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._io import atomic_writer, read_bytes
from ..errors import ProblemError, ResultFileError
from ..settings import MAX_ITERATIONS
from ..validate import MAX_VECTOR_LENGTH, is_number, is_whole_number, number, whole_number

FloatArray = NDArray[np.float64]

#: Largest files read (bytes): a problem file (1 MiB), a result or path result file (64 MiB;
#: one carries at most 100,001-entry histories, 2,048 iterates or 10,000 samples and its URDF
#: text, a few MiB for the shipped arms; JSON costs up to about 25 times its size in memory
#: once parsed).  A result larger than the read limit is not written.  A batch file is parsed a
#: line at a time: a million lean records are about a GiB.
FILE_CAPS = {"problem_bytes": 1 << 20, "result_bytes": 64 << 20, "batch_bytes": 1 << 30}


def unknown_key(key: str, known: Sequence[str], where: str = "") -> ProblemError:
    """The error for an unknown ``key``, naming the closest of ``known`` if one is close."""
    close = difflib.get_close_matches(key, known, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    takes = f"; {where} takes {', '.join(known)}" if where else ""
    return ProblemError(f"unknown key{hint}{takes}", key=key)


def known_keys(data: Mapping[str, Any], known: Sequence[str]) -> None:
    for key in data:
        if key not in known:
            raise unknown_key(str(key), known)


class Reader:
    """Typed access to a result's fields; every failure is a ProblemError naming the key."""

    def __init__(self, data: Mapping[str, Any]) -> None:
        self.data = data

    def get(self, key: str) -> Any:
        if key not in self.data:
            raise ProblemError("missing key", key=key)
        return self.data[key]

    def choice(self, key: str, options: list[str]) -> str:
        value = self.get(key)
        if value not in options:
            raise ProblemError(f"must be one of {', '.join(options)}", key=key, value=value)
        return str(value)

    def count(self, key: str) -> int:

        return whole_number(self.get(key), key, minimum=0, at_most=MAX_ITERATIONS)

    def real(self, key: str) -> float:
        value = self.get(key)
        return math.nan if value is None else number(value, key, finite=False)

    def optional_real(self, key: str) -> float | None:
        """A number, or None where the key is absent or null."""
        return None if self.data.get(key) is None else self.real(key)

    def array(self, key: str, value: Any, allow_null: bool) -> FloatArray:
        if not isinstance(value, list) or len(value) > MAX_VECTOR_LENGTH * 100:
            raise ProblemError("must be a list of numbers", key=key)
        out = np.empty(len(value))
        for i, v in enumerate(value):
            if v is None and allow_null:
                out[i] = math.nan
            elif not is_number(v):
                raise ProblemError("must be a list of numbers", key=f"{key}[{i}]", value=v)
            else:
                out[i] = number(v, f"{key}[{i}]", finite=False)
        if not allow_null and not np.isfinite(out).all():
            raise ProblemError("must be finite numbers", key=key)
        return out

    def finite(self, key: str, length: int, value: Any = None) -> FloatArray:
        out = self.array(key, self.get(key) if value is None else value, allow_null=False)
        if out.size != length:
            raise ProblemError(f"needs {length} entries for this problem, got {out.size}", key=key)
        return out

    def history(self, key: str, length: int) -> FloatArray:
        out = self.array(key, self.get(key), allow_null=True)
        if out.size != length:
            raise ProblemError(f"needs iterations + 1 = {length} entries, got {out.size}", key=key)
        return out

    def matrix(self, key: str, columns: int) -> FloatArray:
        rows = self.get(key)
        if not isinstance(rows, list) or not rows:
            raise ProblemError("must be a non-empty list of iterates", key=key)
        return np.array([self.finite(f"{key}[{i}]", columns, row) for i, row in enumerate(rows)]).reshape(
            -1, columns
        )

    def index(self, key: str, rows: int, iterations: int) -> NDArray[np.int64] | None:
        value = self.get(key)
        if not isinstance(value, list) or len(value) != rows:
            raise ProblemError(f"needs one entry per iterate ({rows})", key=key)
        if not all(map(is_whole_number, value)):
            raise ProblemError("must be whole numbers", key=key)
        index = np.asarray(value, dtype=np.int64)
        if index[0] != 0 or index[-1] != iterations or np.any(np.diff(index) <= 0):
            raise ProblemError(f"must increase from 0 to iterations = {iterations}", key=key)
        return None if rows == iterations + 1 else index

    def text(self, key: str) -> str:
        value = self.get(key)
        if not isinstance(value, str):
            raise ProblemError("must be a string", key=key, value=value)
        return value

    def texts(self, key: str) -> list[str]:
        value = self.data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ProblemError("must be a list of strings", key=key)
        return value


def finite_or_none(obj: Any) -> Any:
    """``obj`` (dicts, lists and scalars) with every non-finite float replaced by None, copied."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        if all(type(v) is float for v in obj) and math.isfinite(sum(obj)):
            return list(obj)  # all finite (where the sum overflows, they are checked one by one)
        return [finite_or_none(v) for v in obj]
    return obj


def json_text(data: dict[str, Any]) -> str:
    return json.dumps(data, indent=1, allow_nan=False)


def write_whole(text: str, path: str | Path) -> None:
    """Write a result's JSON text whole or not at all; one larger than a result file may be
    when read back (:data:`FILE_CAPS`) is not written."""
    data = text.encode()
    limit = FILE_CAPS["result_bytes"]
    if len(data) > limit:
        raise ResultFileError(
            f"{path}: the result is {len(data) >> 20} MiB of JSON, larger than a result file may be "
            f"({limit >> 20} MiB); not written"
        )
    with atomic_writer(path) as fh:
        fh.write(data)


def read_json(path: Path) -> Any:
    """A JSON file read within :data:`FILE_CAPS`; one-line :class:`ResultFileError` otherwise."""

    def error(reason: str) -> ResultFileError:
        return ResultFileError(f"{path}: {reason}")

    raw = read_bytes(path, FILE_CAPS["result_bytes"], error)
    return parse_text(
        raw,
        json.loads,
        json.JSONDecodeError,
        lambda exc: f"not a JSON result file ({exc})",
        "a result file",
        error,
    )


def parse_text(
    raw: bytes,
    parse: Callable[[str], Any],
    syntax: type[ValueError],
    syntax_reason: Callable[[ValueError], str],
    what: str,
    error: Callable[[str], Exception],
) -> Any:
    """``parse`` of the UTF-8 text ``raw``; every way it can fail is one ``error(reason)``: not
    UTF-8, a ``syntax`` error (``syntax_reason`` of it), nested too deeply, or an integer of
    more than ``sys.get_int_max_str_digits()`` digits (``what``: "a result file", …)."""
    try:
        return parse(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"not UTF-8 text (byte {exc.start})") from None
    except syntax as exc:
        raise error(syntax_reason(exc)) from None
    except RecursionError:
        raise error(f"not {what}: nested too deeply") from None
    except ValueError:  # an integer of more than sys.get_int_max_str_digits() digits
        raise error(f"not {what}: a number with thousands of digits") from None
