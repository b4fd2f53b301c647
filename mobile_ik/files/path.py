"""The path files: a problem file's ``[path]`` table (TOML) and the path result file (JSON,
:data:`PATH_FORMAT`), and :func:`load_any_result`, which tells a path result file from a
result file by its ``format``.

:class:`~mobile_ik.PathResult`'s ``to_dict``, ``to_json``, ``save`` and ``load`` are thin
wrappers of the functions here.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ProblemError, ResultFileError
from ..paths import MAX_PATH_SAMPLES, PATH_KINDS, PathResult, PathSpec
from ..problem import Problem
from ..results import Result
from ..settings import SolverSettings, Status
from ..validate import flag, whole_number
from ._common import Reader, finite_or_none, json_text, known_keys, read_json, write_whole
from .problem_toml import problem_from_tables, problem_json, read_toml, result_problem
from .result_json import result_from_dict

__all__ = [
    "PATH_FORMAT",
    "PATH_KEYS",
    "PATH_RESULT_KEYS",
    "load_any_result",
    "load_path_problem",
    "load_path_result",
    "path_from_table",
    "path_result_from_dict",
    "path_result_json",
    "path_result_to_dict",
    "save_path_result",
]

#: The format tag of path result files (:class:`mobile_ik.PathResult`).
PATH_FORMAT = "mobile_ik.path/1"


#: The keys of a ``[path]`` table besides ``kind``, by kind (see :class:`mobile_ik.PathSpec`).
PATH_KEYS: dict[str, tuple[str, ...]] = {
    "circle": ("center", "radius", "normal", "samples", "laps"),
    "points": ("points", "closed"),
}


#: The keys of a path result file; any other key is refused.
PATH_RESULT_KEYS = (
    *("format", "status", "algorithm", "samples", "laps", "closed", "gap", "lap_gaps", "max_error"),
    *("seconds", "configurations", "targets", "errors", "drift", "statuses", "problem", "solver"),
)


def path_from_table(table: Any, problem: Problem, *, source: str = "") -> PathSpec:
    """A :class:`~mobile_ik.PathSpec` from a ``[path]`` table; a circle's ``center`` defaults
    to the problem's target.

    Raises:
        ProblemError: naming the source, the key (``path.radius``) and the value.
    """

    def error(reason: str, key: str, value: Any = None) -> ProblemError:
        return ProblemError(reason, key=f"path.{key}" if key else "path", value=value, source=source)

    if not isinstance(table, Mapping):
        raise error(
            f"must be a table [path] with a kind ({', '.join(PATH_KINDS)}), not a single value", "", table
        )
    if "kind" not in table:
        raise error(f"missing key (one of {', '.join(PATH_KINDS)})", "kind")
    kind = table["kind"]
    if not isinstance(kind, str) or kind not in PATH_KEYS:
        raise error(f"unknown kind; kinds: {', '.join(PATH_KINDS)}", "kind", kind)
    for key, value in table.items():
        if key == "kind" or key in PATH_KEYS[kind]:
            continue
        takes = ", ".join(PATH_KEYS[kind])
        others = [other for other, keys in PATH_KEYS.items() if key in keys]
        reason = f"a key of kind '{others[0]}'" if others else "unknown key"
        raise error(f"{reason}; kind '{kind}' takes {takes}", str(key), value)
    required = "radius" if kind == "circle" else "points"
    if required not in table:
        raise error(f"missing key (a path of kind '{kind}' needs it)", required)
    arguments = {key: value for key, value in table.items() if key != "kind"}
    if kind == "circle":
        arguments.setdefault("center", problem.target.tolist())
    try:
        return PathSpec(kind, **arguments)
    except ProblemError as exc:
        raise exc.rekeyed(under="path", source=source) from None


def load_path_problem(path: str | Path) -> tuple[Problem, SolverSettings, PathSpec]:
    """Read a TOML problem file that has a ``[path]`` table (for :func:`mobile_ik.follow`).

    Raises:
        ProblemError: naming the file, the key and the value at fault (a missing ``[path]``
            table too).
    """
    path = Path(path)
    source = str(path)
    data = read_toml(path)
    if "path" not in data:
        inside = [t for t, content in data.items() if isinstance(content, Mapping) and "path" in content]
        if inside:  # ``path = …`` written below another table's header belongs to that table
            raise ProblemError(
                f"must be a table [path], not a key of [{inside[0]}]",
                key=f"{inside[0]}.path",
                value=data[inside[0]]["path"],
                source=source,
            )
        raise ProblemError("missing table [path] (the path to follow)", key="path", source=source)
    problem, settings = problem_from_tables(data, base=path.resolve().parent, source=source)
    return problem, settings, path_from_table(data["path"], problem, source=source)


def path_result_to_dict(result: PathResult) -> dict[str, Any]:
    """A JSON-ready dict of a path result (format :data:`PATH_FORMAT`)."""
    out = {
        "format": PATH_FORMAT,
        "status": result.status.value,
        "algorithm": result.algorithm,
        "samples": result.samples,
        "laps": result.laps,
        "closed": result.closed,
        "gap": result.gap,
        "lap_gaps": result.lap_gaps.tolist(),
        "max_error": result.max_error,
        "seconds": result.seconds,
        "configurations": result.configurations.tolist(),
        "targets": result.targets.tolist(),
        "errors": result.errors.tolist(),
        "drift": result.drift.tolist(),
        "statuses": [status.value for status in result.statuses],
        "problem": problem_json(result.problem),
        "solver": result.settings.to_dict(),
    }
    return finite_or_none(out)  # type: ignore[no-any-return]


def path_result_json(result: PathResult) -> str:
    """The path result as JSON text; non-finite numbers are written as ``null``."""
    return json_text(path_result_to_dict(result))


def save_path_result(result: PathResult, path: str | Path) -> None:
    """Write the path JSON file whole or not at all (temporary file, then rename)."""
    write_whole(path_result_json(result), path)


def load_path_result(path: str | Path) -> PathResult:
    """Read a path result file written by :func:`save_path_result`."""
    path = Path(path)
    return path_result_from_dict(read_json(path), source=str(path), folder=path.resolve().parent)


def load_any_result(path: str | Path) -> Result | PathResult:
    """Read a result file or a path result file, by its ``format``."""
    path = Path(path)
    data = read_json(path)
    folder = path.resolve().parent
    if isinstance(data, dict) and data.get("format") == PATH_FORMAT:
        return path_result_from_dict(data, source=str(path), folder=folder)
    return result_from_dict(data, source=str(path), folder=folder)


def path_result_from_dict(data: Any, *, source: str = "", folder: Path | None = None) -> PathResult:
    """Rebuild a path result from :func:`path_result_to_dict` output, checking every field
    (``gap`` and ``lap_gaps`` must be those of the configurations); ``folder`` as for
    :func:`result_from_dict`.

    Raises:
        ResultFileError: one line naming the source, the key and what is wrong.
    """

    where = source or "input"
    if not isinstance(data, dict) or data.get("format") != PATH_FORMAT:
        raise ResultFileError(f"{where}: not a mobile_ik path result (no format '{PATH_FORMAT}')")
    try:
        known_keys(data, PATH_RESULT_KEYS)
        problem, settings = result_problem(data, where, folder)
        reader = Reader(data)
        configurations = reader.matrix("configurations", problem.layout.dim)
        k = configurations.shape[0]
        targets = reader.matrix("targets", 3)
        errors = reader.array("errors", reader.get("errors"), allow_null=True)
        drift = reader.array("drift", reader.get("drift"), allow_null=True)
        for key, array in (("targets", targets), ("errors", errors), ("drift", drift)):
            if array.shape[0] != k:
                raise ProblemError(f"needs one entry per configuration ({k}), got {array.shape[0]}", key=key)
        statuses = reader.get("statuses")
        if not isinstance(statuses, list) or len(statuses) != k:
            raise ProblemError(f"must be a list of {k} statuses", key="statuses")
        values = [m.value for m in Status]
        for i, status in enumerate(statuses):
            if status not in values:
                raise ProblemError(f"must be one of {', '.join(values)}", key=f"statuses[{i}]", value=status)
        samples, laps = (_path_count(reader, key, MAX_PATH_SAMPLES) for key in ("samples", "laps"))
        if samples * laps > MAX_PATH_SAMPLES:
            raise ProblemError(f"samples · laps must be at most {MAX_PATH_SAMPLES}", key="laps", value=laps)
        closed = flag(reader.get("closed"), "closed")
        if reader.get("algorithm") != settings.algorithm:
            raise ProblemError(f"must be the solver's, '{settings.algorithm}'", key="algorithm")
        try:
            result = PathResult(
                targets=targets,
                configurations=configurations,
                errors=errors,
                drift=drift,
                statuses=tuple(Status(s) for s in statuses),
                results=(),
                samples=samples,
                laps=laps,
                closed=closed,
                seconds=reader.real("seconds"),
                problem=problem,
                settings=settings,
            )
        except ValueError as exc:
            raise ProblemError(str(exc), key="configurations") from None
        _check_gaps(reader, result)
        if reader.choice("status", values) != result.status.value:
            raise ProblemError(f"must be '{result.status.value}' for these statuses", key="status")
    except ProblemError as exc:
        value = "" if exc.value is None else f", value {exc.value!r}"
        raise ResultFileError(f"{where}: key '{exc.key}'{value}: {exc.reason}") from None
    return result


def _path_count(reader: Reader, key: str, limit: int) -> int:
    return whole_number(reader.get(key), key, minimum=1, at_most=limit)


def _check_gaps(reader: Reader, result: PathResult) -> None:
    """The stored ``gap`` and ``lap_gaps`` are the configurations' (as saved, exactly)."""
    gaps = reader.array("lap_gaps", reader.get("lap_gaps"), allow_null=False)
    if not np.array_equal(gaps, result.lap_gaps):
        raise ProblemError("does not match the configurations", key="lap_gaps")
    gap = reader.get("gap")
    if result.gap is None and gap is not None:
        raise ProblemError("must be null for an open path", key="gap", value=gap)
    if result.gap is not None and reader.real("gap") != result.gap:
        raise ProblemError("does not match the configurations", key="gap", value=gap)
