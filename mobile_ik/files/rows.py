"""The batch rows: the targets and starts files ``mobile-ik batch`` reads (CSV or ``.npy``,
bounded by :data:`MAX_ROWS` and :data:`MAX_ROWS_BYTES`) and the results it writes (JSON lines,
or one Parquet table)."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._io import atomic_writer, read_bytes
from ..errors import ProblemError

__all__ = [
    "MAX_ROWS",
    "MAX_ROWS_BYTES",
    "flat_record",
    "jsonl_text",
    "read_rows",
    "unflat_record",
    "write_parquet",
]

FloatArray = NDArray[np.float64]

#: Rows a targets or starts file may hold, and the bytes it may have: both are checked before
#: the file is parsed whole (the size before it is read; the rows as they are parsed, 8 bytes
#: a number kept), so that a file of millions of rows is refused in bounded memory.  128 MiB
#: holds a million rows of full-precision numbers in a CSV file, or of 16 columns in a .npy.
MAX_ROWS = 1_000_000

MAX_ROWS_BYTES = 128 << 20


def read_rows(path: str | os.PathLike[str], columns: Sequence[str]) -> FloatArray:
    """A (k, len(columns)) array of finite numbers from a ``.csv`` or ``.npy`` file, k ≥ 1.

    A CSV file has one row per line, comma-separated; blank lines and lines starting with
    ``#`` are skipped, and a first line of names (``x,y,z``) is a header; a UTF-8 byte-order
    mark is skipped, and a quote left open is refused.  A ``.npy`` file holds a 2-D array of
    real numbers (or a 1-D one: a single row).  The file must be a regular file of at most
    :data:`MAX_ROWS_BYTES` bytes and :data:`MAX_ROWS` rows.

    Raises:
        ProblemError: naming the file, the row and column (key) and the value at fault.
    """
    shown = os.fspath(path)
    suffix = os.path.splitext(shown)[1].lower()
    if suffix not in (".csv", ".npy"):
        raise ProblemError("must be a .csv or .npy file", source=shown)

    def error(reason: str) -> ProblemError:
        return ProblemError(reason, source=shown)

    data = read_bytes(shown, MAX_ROWS_BYTES, error)
    rows = _npy_rows(data, shown, len(columns)) if suffix == ".npy" else _csv_rows(data, shown, columns)
    if rows.shape[0] == 0:
        raise ProblemError(
            f"has no rows; needs rows of {len(columns)} numbers ({', '.join(columns)})", source=shown
        )
    bad = np.argwhere(~np.isfinite(rows))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise ProblemError(
            "must be a finite number",
            key=f"row {i + 1}, column {columns[j]}",
            value=float(rows[i, j]),
            source=shown,
        )
    return rows


def _csv_rows(data: bytes, path: str, columns: Sequence[str]) -> FloatArray:
    """The rows of a CSV file's bytes, converted as they are parsed (at most :data:`MAX_ROWS`)."""
    import csv
    import io
    from array import array

    width = len(columns)
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark is not part of the first cell
    except UnicodeDecodeError:
        raise ProblemError("cannot read it as CSV: not UTF-8 text", source=path) from None
    del data
    lines = (
        line for line in io.StringIO(text, newline="") if line.strip() and not line.lstrip().startswith("#")
    )
    values = array("d")
    count = 0
    try:
        for number, cells in enumerate(csv.reader(lines, strict=True)):
            if number == 0 and len(cells) == width and all(_number(cell) is None for cell in cells):
                continue  # a header
            count += 1
            if count > MAX_ROWS:
                raise ProblemError(
                    f"has more than {MAX_ROWS} rows; at most {MAX_ROWS} are accepted", source=path
                )
            if len(cells) != width:
                raise _width_error(cells, count, columns, path)
            for j, cell in enumerate(cells):
                value = _number(cell)
                if value is None:
                    raise ProblemError(
                        "must be a number",
                        key=f"row {count}, column {columns[j]}",
                        value=cell.strip(),
                        source=path,
                    )
                values.append(value)
    except csv.Error as exc:
        raise ProblemError(f"cannot read it as CSV: {exc}", source=path) from None
    return np.frombuffer(values, dtype=float).reshape(count, width).copy()


def _number(text: str) -> float | None:
    """The number a CSV cell holds, or None: Python's ``float`` syntax without its digit
    separators (``float("7_0")`` is 70; a cell ``7_0`` is a typo, not seventy)."""
    if "_" in text:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def _width_error(cells: list[str], row: int, columns: Sequence[str], path: str) -> ProblemError:
    """The error of a row of ``len(cells)`` cells, saying so when another separator would
    have made it a row of numbers or the header (``7;0;1``, tab- or space-separated)."""
    width = len(columns)
    text = ",".join(cells)
    plural = "" if len(cells) == 1 else "s"
    reason = f"has {len(cells)} column{plural}; needs {width} ({', '.join(columns)})"
    for name, separator in (("';'", ";"), ("tabs", "\t"), ("spaces", None)):
        parts = text.split(separator)
        numbers = {_number(part) is not None for part in parts}
        if (
            len(cells) == 1
            and len(parts) == width
            and (numbers == {True} or (row == 1 and numbers == {False}))
        ):
            reason += f", separated by commas (this row's are separated by {name})"
            break
    return ProblemError(reason, key=f"row {row}", value=text, source=path)


def _npy_rows(data: bytes, path: str, width: int) -> FloatArray:
    """The rows of a ``.npy`` file's bytes: real numbers only (no complex, object or bool array)."""
    import io

    _check_npy_header(data, path)
    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ProblemError(f"not a .npy array of numbers: {exc}", source=path) from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iuf":
        kind = str(getattr(arr, "dtype", type(arr).__name__))
        raise ProblemError("must hold an array of real numbers (integer or float)", source=path, value=kind)
    if arr.ndim == 1 and arr.size == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        shape = "×".join(str(n) for n in arr.shape)
        raise ProblemError(f"has shape {shape}; needs k rows of {width} columns", source=path)
    if arr.shape[0] > MAX_ROWS:
        raise ProblemError(f"has {arr.shape[0]} rows; at most {MAX_ROWS} are accepted", source=path)
    with np.errstate(over="ignore"):  # a float128 beyond a float's range: inf, refused as such
        return np.array(arr, dtype=float)


def _check_npy_header(data: bytes, path: str) -> None:
    """Refuse a ``.npy`` whose header declares more bytes of data than the file holds (cut short,
    or a shape such as 10¹² × 3 in a small file), before NumPy allocates for that shape."""
    import io

    from numpy.lib import format as npy

    stream = io.BytesIO(data)
    try:
        version = npy.read_magic(stream)
        header = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
        shape, _fortran, dtype = header(stream)
    except (OSError, ValueError, EOFError, TypeError, SyntaxError):
        return  # not an array header: np.load says what is wrong with it
    count = 1
    for n in shape:
        count *= int(n)
    shown = "×".join(str(n) for n in shape) or "()"
    needed, held = count * dtype.itemsize, len(data) - stream.tell()
    if not dtype.hasobject and held < needed:
        raise ProblemError(
            f"is cut short: its header declares shape {shown} ({needed} bytes of data), "
            f"the file holds {held}",
            source=path,
        )


#: Objects of a result record whose column is one of their fields, the rest dotted beside it:
#: ``clearance`` is the distance (null without obstacles, so that the column is there either
#: way), ``clearance.obstacle``, ``clearance.time``, … the rest.
_HEADLINES = {"clearance": "distance", "verified_clearance": "distance"}


def flat_record(record: dict[str, Any]) -> dict[str, Any]:
    """A JSON record with its nested objects flattened to dotted keys (``problem.platform.q0``,
    ``solver.algorithm``); lists (vectors, histories, iterates, events) are kept whole.  A
    clearance object is its distance under its own key (``clearance``), its other fields
    dotted (``clearance.obstacle``)."""
    out: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        headline = _HEADLINES.get(prefix)
        if headline is not None and isinstance(value, dict) and headline in value:
            out[prefix] = value[headline]
            value = {k: v for k, v in value.items() if k != headline}
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), item)
        else:
            out[prefix] = value

    walk("", record)
    return out


def unflat_record(row: dict[str, Any]) -> dict[str, Any]:
    """A table row of :func:`flat_record`'s keys as its JSON record again: dotted keys nested,
    a clearance's distance back under its own key in the clearance object.  A null under a
    dotted key is kept only inside an object the row holds (a non-null value under it): the
    other nulls are the table's, where a record had no such object (``search`` null); so are
    the null fields of the objects in a list (a list of structs has every object's fields)."""
    held: set[str] = set()
    for key, value in row.items():
        if value is not None:
            parts = key.split(".")
            held.update(".".join(parts[:i]) for i in range(1, len(parts) + (key in _HEADLINES)))
    out: dict[str, Any] = {}
    for key, value in row.items():
        *parents, leaf = key.split(".")
        if value is None and parents and ".".join(parents) not in held:
            continue
        node = out
        for part in parents:
            if not isinstance(node.get(part), dict):  # its headline (a null one) came first
                node[part] = {}
            node = node[part]
        if key in _HEADLINES and key in held:  # the headline of an object the row holds
            node.setdefault(leaf, {})[_HEADLINES[key]] = value
        elif not isinstance(node.get(leaf), dict):
            node[leaf] = _without_struct_nulls(value)
    return out


def _without_struct_nulls(value: Any) -> Any:
    """A list column's value with the null fields of its objects (the struct's, not the record's) left out."""
    if isinstance(value, list):
        return [_without_struct_nulls(item) for item in value]
    if isinstance(value, dict):
        return {k: _without_struct_nulls(v) for k, v in value.items() if v is not None}
    return value


def jsonl_text(records: Sequence[dict[str, Any]]) -> str:
    """JSON records (``Result.to_dict()``) as JSON lines, one record a line."""
    return "".join(json.dumps(record, allow_nan=False) + "\n" for record in records)


def write_parquet(
    records: Sequence[dict[str, Any]], path: str | Path, *, header: dict[str, Any] | None = None
) -> None:
    """Write JSON records (``Result.to_dict()``, or lean batch records) as one Parquet table,
    whole or not at all; ``header``: a lean batch file's header (the problem and the settings
    once), kept as JSON in the table's metadata under ``mobile_ik.batch``.

    One row per record, in order; one column per key of :func:`flat_record` (first seen
    first; a record without the key has null there): numbers, text and flags as such, ``null``
    as null, ``clearance`` and ``verified_clearance`` the distance, vectors as list columns
    (``lambda``, ``x``, ``q_final``, ``error_history``, …, ``iterates`` a list of lists).  A
    column whose values do not share one type is written as their JSON text.  Needs the
    ``parquet`` extra (pyarrow).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = [flat_record(record) for record in records]
    names = list(dict.fromkeys(name for row in rows for name in row))
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: the JSON text of each
            columns[name] = pa.array([None if v is None else json.dumps(v) for v in values], pa.string())
    table = pa.table(columns)
    if header is not None:
        table = table.replace_schema_metadata({b"mobile_ik.batch": json.dumps(header, allow_nan=False)})
    with atomic_writer(path) as fh:
        pq.write_table(table, fh)
