"""The batch file ``mobile-ik batch`` writes: lean records (:data:`BATCH_FORMAT`) or whole results.

A lean file is JSON Lines: a first line, the header, holds what every input shares — the format,
the problem (as a result file holds it, with its own target and start), the solver settings and
the number of inputs — and each next line an input's :class:`~mobile_ik.batch.record.BatchRecord`:
``input``, its ``target`` and start ``q0``, ``status``, ``converged``, ``iterations``, the
errors and verified errors, ``lambda``, ``x``, ``q_final``, ``final_drift``,
``manifold_drift``, ``repeatable``, ``found_by``, ``search`` (with ``origin``: the input a
continued answer was continued from), ``limits``, ``clearance``, ``verified_clearance``,
``seconds`` and ``message`` (``converged``, ``repeatable`` and ``found_by`` are written for
readers and recomputed on load).  A full file (``--full``, and every batch file written before
lean records) is a whole result (``mobile_ik.result/2``) a line.  :func:`load_batch` reads both.

As Parquet (``--out *.parquet``) a lean file is a row per record, its columns the record's keys
flattened (:func:`~mobile_ik.files.rows.flat_record`), the header in the table's metadata
(key :data:`HEADER_KEY`); a full Parquet file (``--full``) is a whole result a row, flattened
the same way, without a header.  :func:`load_batch` reads both back (with the ``parquet``
extra, pyarrow, imported only then), unflattening each row (:func:`_unflatten`).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

from .._io import read_bytes
from ..batch.record import BatchRecord
from ..errors import ProblemError, ResultFileError, printable
from ..problem import Problem
from ..results import Search
from ..settings import SolverSettings, Status
from ..validate import whole_number
from ._common import FILE_CAPS, Reader, finite_or_none, known_keys, parse_text
from .problem_toml import problem_json, result_problem
from .result_json import RESULT_FORMAT, _search, _violations, clearance_from_dict, result_from_dict
from .rows import unflat_record

__all__ = [
    "BATCH_FORMAT",
    "HEADER_KEY",
    "RECORD_KEYS",
    "batch_header",
    "batch_lines",
    "load_batch",
    "record_from_dict",
    "record_to_dict",
]

#: The format of a lean batch file's header.
BATCH_FORMAT = "mobile_ik.batch/1"
#: The Parquet metadata key of a lean table's header.
HEADER_KEY = b"mobile_ik.batch"

#: The keys of a lean record; any other is refused.
RECORD_KEYS = (
    *("input", "target", "q0", "status", "converged", "iterations", "error", "verified_error"),
    *("position_error", "orientation_error", "verified_position_error", "verified_orientation_error"),
    *("lambda", "x", "q_final", "final_drift", "manifold_drift", "repeatable", "found_by", "search"),
    *("limits", "clearance", "verified_clearance", "seconds", "message"),
)
_HEADER_KEYS = ("format", "inputs", "problem", "solver")
#: A record's search, as :func:`dataclasses.asdict` writes it (its fields are plain values).
_SEARCH_FIELDS = tuple(f.name for f in dataclasses.fields(Search))


def batch_header(problem: Problem, settings: SolverSettings, inputs: int) -> dict[str, Any]:
    """The header of a lean file of ``inputs`` records of ``problem`` (any input's) and ``settings``."""
    return {
        "format": BATCH_FORMAT,
        "inputs": inputs,
        "problem": problem_json(problem),
        "solver": settings.to_dict(),
    }


def record_to_dict(record: BatchRecord) -> dict[str, Any]:
    """A lean record as JSON-ready dict (non-finite numbers as None)."""
    search = record.search
    out = {
        "input": record.input,
        "target": record.problem.target.tolist(),
        "q0": record.problem.q0.tolist(),
        "status": record.status.value,
        "converged": record.converged,
        "iterations": record.iterations,
        "error": record.error,
        "verified_error": record.verified_error,
        "position_error": record.position_error,
        "orientation_error": record.orientation_error,
        "verified_position_error": record.verified_position_error,
        "verified_orientation_error": record.verified_orientation_error,
        "lambda": record.lam.tolist(),
        "x": record.x.tolist(),
        "q_final": record.q_final.tolist(),
        "final_drift": record.final_drift,
        "manifold_drift": record.manifold_drift,
        "repeatable": record.repeatable,
        "found_by": record.found_by,
        "search": None if search is None else {name: getattr(search, name) for name in _SEARCH_FIELDS},
        "limits": [violation.to_dict() for violation in record.limits],
        "clearance": None if record.clearance is None else record.clearance.to_dict(),
        "verified_clearance": None
        if record.verified_clearance is None
        else record.verified_clearance.to_dict(),
        "seconds": record.seconds,
        "message": record.message,
    }
    return finite_or_none(out)  # type: ignore[no-any-return]


def batch_lines(
    records: Iterable[BatchRecord], problem: Problem, settings: SolverSettings, inputs: int
) -> Iterator[str]:
    """A lean file's lines (each ending in a newline): the header, then each record as it comes."""
    yield json.dumps(batch_header(problem, settings, inputs), allow_nan=False) + "\n"
    for record in records:
        yield json.dumps(record_to_dict(record), allow_nan=False) + "\n"


def record_from_dict(data: Any, problem: Problem, settings: SolverSettings) -> BatchRecord:
    """A lean record read back, every field checked; ``problem``: the header's (the record's
    own target and start replace its).

    Raises:
        ProblemError: naming the key and what is wrong.
    """
    if not isinstance(data, dict):
        raise ProblemError("must be a table (a lean batch record)", key="record")
    known_keys(data, RECORD_KEYS)
    reader = Reader(data)
    s, p = problem.basis.size, problem.arm.p
    own = problem.replace(target=reader.finite("target", 3), q0=reader.finite("q0", problem.platform.n))
    return BatchRecord(
        input=whole_number(data.get("input"), "input", minimum=0),
        status=Status(reader.choice("status", [m.value for m in Status])),
        iterations=reader.count("iterations"),
        error=reader.real("error"),
        verified_error=reader.optional_real("verified_error"),
        position_error=reader.real("position_error"),
        orientation_error=reader.optional_real("orientation_error"),
        verified_position_error=reader.optional_real("verified_position_error"),
        verified_orientation_error=reader.optional_real("verified_orientation_error"),
        lam=reader.finite("lambda", s),
        x=reader.finite("x", p),
        q_final=reader.finite("q_final", problem.platform.n),
        final_drift=reader.real("final_drift"),
        manifold_drift=reader.real("manifold_drift"),
        limits=_violations(data.get("limits", []), own),
        search=_search(data.get("search")),
        clearance=clearance_from_dict(data.get("clearance"), own),
        verified_clearance=clearance_from_dict(data.get("verified_clearance"), own, "verified_clearance"),
        seconds=reader.real("seconds"),
        message=reader.text("message"),
        problem=own,
        settings=settings,
    )


def header_from_dict(data: Any, where: str, folder: Path | None) -> tuple[Problem, SolverSettings, int]:
    """A lean file's header read back: its problem, settings and number of inputs.

    Raises:
        ProblemError: naming the key and what is wrong.
    """
    if not isinstance(data, dict) or data.get("format") != BATCH_FORMAT:
        raise ProblemError(f"must be a header of format '{BATCH_FORMAT}'", key="format")
    known_keys(data, _HEADER_KEYS)
    problem, settings = result_problem(data, where, folder)
    return problem, settings, whole_number(data.get("inputs"), "inputs", minimum=0)


def load_batch(path: str | Path) -> list[BatchRecord]:
    """The records of a batch file in JSON Lines, lean (:data:`BATCH_FORMAT`) or full (a
    ``mobile_ik.result/2`` a line: ``--full``, and files written before lean records), or of a
    ``.parquet`` table ``mobile-ik batch --out *.parquet`` wrote, lean (the header in the
    table's metadata, :data:`HEADER_KEY`) or full (``--full``); a Parquet file needs the
    ``parquet`` extra (pyarrow).  Either way the same records, field by field.

    Raises:
        ResultFileError: one line naming the file, the line (a Parquet file: the row, 1-based),
            the key and what is wrong.
    """
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        return _load_parquet(path)
    lines = _lines(path)
    folder = path.resolve().parent
    if not lines:
        raise ResultFileError(f"{path}: an empty batch file")
    first = lines[0][1]
    if isinstance(first, dict) and first.get("format") == RESULT_FORMAT:
        return [BatchRecord.of(_full(data, path, n, folder), i) for i, (n, data) in enumerate(lines)]
    try:
        problem, settings, inputs = header_from_dict(first, str(path), folder)
    except ProblemError as exc:
        raise _error(path, 1, exc) from None
    records = []
    for n, data in lines[1:]:
        try:
            records.append(record_from_dict(data, problem, settings))
        except ProblemError as exc:
            raise _error(path, n, exc) from None
    if len(records) != inputs:
        raise ResultFileError(
            f"{path}: the header says {inputs} inputs; the file holds {len(records)} records"
        )
    return records


def _full(data: Any, path: Path, line: int, folder: Path, where: str = "line") -> Any:
    return result_from_dict(data, source=f"{path}, {where} {line}", folder=folder)


#: Lean keys never text: a text column of one is the writer's JSON text of mixed values.
_NOT_TEXT = frozenset(RECORD_KEYS) - {"status", "message", "found_by"}


def _load_parquet(path: Path) -> list[BatchRecord]:
    """The records of a lean or full Parquet batch table (:func:`load_batch`)."""
    rows, header = _parquet_rows(path)
    folder = path.resolve().parent
    if header is None:  # --full: a whole result a row
        results = [_full(unflat_record(row), path, n, folder, "row") for n, row in enumerate(rows, start=1)]
        return [BatchRecord.of(result, i) for i, result in enumerate(results)]
    try:
        problem, settings, inputs = header_from_dict(header, str(path), folder)
    except ProblemError as exc:
        raise _error(path, 0, exc, "metadata") from None
    records = []
    for n, row in enumerate(rows, start=1):
        try:
            records.append(record_from_dict(unflat_record(_json_columns(row)), problem, settings))
        except ProblemError as exc:
            raise _error(path, n, exc, "row") from None
    if len(records) != inputs:
        raise ResultFileError(f"{path}: the header says {inputs} inputs; the table holds {len(records)} rows")
    return records


def _parquet_rows(path: Path) -> tuple[list[dict[str, Any]], Any]:
    """A Parquet table's rows (flat dicts) and its lean header (None: a full table)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:  # named as the module, for the CLI's line about the extra
        raise ModuleNotFoundError(
            f'{path}: reading a Parquet batch file needs the "parquet" extra (pyarrow): '
            'pip install "mobile-ik[parquet]"',
            name="pyarrow",
        ) from exc

    def error(reason: str) -> ResultFileError:
        return ResultFileError(f"{path}: {reason}")

    raw = read_bytes(path, FILE_CAPS["batch_bytes"], error)
    try:
        table = pq.read_table(pa.BufferReader(raw))
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise error(f"is not a Parquet table ({printable(' '.join(str(exc).split()), 200)})") from None
    metadata = table.schema.metadata or {}
    if HEADER_KEY not in metadata:
        rows = table.to_pylist()
        if not rows or rows[0].get("format") != RESULT_FORMAT:  # neither lean nor full
            key = HEADER_KEY.decode()
            raise error(f"key '{key}': missing from the table's metadata (a lean batch table's header)")
        return rows, None
    try:
        header = json.loads(metadata[HEADER_KEY])
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise error(f"key '{HEADER_KEY.decode()}' in the table's metadata is not JSON ({exc})") from None
    return table.to_pylist(), header


def _json_columns(row: dict[str, Any]) -> dict[str, Any]:
    """A lean row with the writer's JSON text (a column of mixed values) decoded."""
    out = dict(row)
    for key, value in row.items():
        if key in _NOT_TEXT and isinstance(value, str):
            try:
                out[key] = json.loads(value)
            except json.JSONDecodeError:
                raise ProblemError("must not be text", key=key, value=value) from None
    return out


def _lines(path: Path) -> list[tuple[int, Any]]:
    """The JSON value of each non-blank line with its line number (1-based)."""

    def error(reason: str) -> ResultFileError:
        return ResultFileError(f"{path}: {reason}")

    raw = read_bytes(path, FILE_CAPS["batch_bytes"], error)
    out = []
    for n, line in enumerate(raw.split(b"\n"), start=1):
        if line.strip():
            why = partial(_not_json, n)
            out.append((n, parse_text(line, json.loads, json.JSONDecodeError, why, "a batch file", error)))
    return out


def _not_json(line: int, exc: ValueError) -> str:
    return f"line {line} is not JSON ({exc})"


def _error(path: Path, line: int, exc: ProblemError, where: str = "line") -> ResultFileError:
    value = "" if exc.value is None else f", value {exc.value!r}"
    place = "the table's metadata" if where == "metadata" else f"{where} {line}"
    return ResultFileError(f"{path}, {place}: key '{exc.key}'{value}: {exc.reason}")
