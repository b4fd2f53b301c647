"""The file layer: TOML problem files and JSON result files, read and written from one schema.

Core classes raise :class:`~mobile_ik.errors.ProblemError` with keys relative to
themselves (``Problem.create`` names its arguments: ``"q0"``, ``"map_options.joints"``);
this module alone turns them into file keys (``"platform.q0"``, ``"map.joints"``), through
:data:`SCHEMA`, which drives both reading (:func:`problem_from_tables`) and writing
(:func:`problem_tables`).  Loading is the exact inverse of dumping: a problem written by
:func:`problem_tables` reads back equal, and so does a result.

Limits (:data:`FILE_LIMITS`, :data:`mobile_ik.problem.LIMITS`,
:data:`mobile_ik.settings.MAX_ITERATIONS`) are checked on every load, so that no file
makes a command allocate or run without bound.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer, read_bytes
from .arm import Arm
from .errors import ProblemError, ResultFileError
from .limits import MODES, Violation
from .paths import MAX_PATH_SAMPLES, PATH_KINDS, PathResult, PathSpec
from .problem import Problem
from .results import Result, Search
from .settings import MAX_ITERATIONS, MAX_STARTS, OPTIONS, SETTINGS_FIELDS, SolverSettings, Status
from .validate import MAX_VECTOR_LENGTH

__all__ = [
    "FILE_LIMITS",
    "PATH_FORMAT",
    "PATH_KEYS",
    "RESULT_FORMAT",
    "SCHEMA",
    "load_any_result",
    "load_path_problem",
    "load_path_result",
    "load_problem",
    "load_result",
    "located",
    "path_from_table",
    "path_result_from_dict",
    "path_result_json",
    "path_result_to_dict",
    "problem_from_tables",
    "problem_tables",
    "result_from_dict",
    "result_to_dict",
    "save_path_result",
    "save_result",
    "settings_from_table",
]

FloatArray = NDArray[np.float64]

#: The format tag of result files written now; ``mobile_ik.result/1`` files still load.
RESULT_FORMAT = "mobile_ik.result/2"
_READABLE_FORMATS = ("mobile_ik.result/1", RESULT_FORMAT)
#: The format tag of path result files (:class:`mobile_ik.PathResult`).
PATH_FORMAT = "mobile_ik.path/1"

#: Largest files read (bytes): a problem file (1 MiB), a result or path result file (64 MiB;
#: one carries at most 100,001-entry histories, 2,048 iterates or 10,000 samples and its URDF
#: text, a few MiB for the shipped arms; JSON costs up to about 25 times its size in memory
#: once parsed).  A result larger than the read limit is not written.
FILE_LIMITS = {"problem_bytes": 1 << 20, "result_bytes": 64 << 20}


@dataclass(frozen=True)
class Entry:
    """One key of a problem file.

    Attributes:
        table: the table (``"arm"``).
        key: the key in it (``"x0"``).
        argument: the :meth:`Problem.create` argument it feeds (``"x0"``).
        dump: the value written for a problem.
        required: whether a problem file must give it.
        kind: ``"string"`` for keys that must be strings (checked before building).
    """

    table: str
    key: str
    argument: str
    dump: Callable[[Problem], Any]
    required: bool = False
    kind: str = ""


def _rotation(problem: Problem) -> list[list[float]] | None:
    """A pose task's orientation as written: its rotation matrix (any given form converts to it)."""
    return None if problem.orientation is None else problem.orientation.tolist()


#: The problem file's tables and keys (the ``[solver]`` table is the settings' fields).
SCHEMA: tuple[Entry, ...] = (
    Entry("platform", "name", "platform", lambda p: p.platform.name, required=True, kind="string"),
    Entry("platform", "q0", "q0", lambda p: p.q0.tolist(), required=True),
    Entry("arm", "urdf", "urdf", lambda p: str(p.arm.path.resolve()), required=True, kind="string"),
    Entry("arm", "tip", "tip", lambda p: p.arm.tip, kind="string"),
    Entry("arm", "x0", "x0", lambda p: p.x0.tolist(), required=True),
    Entry("arm", "mount", "mount", lambda p: p.mount.tolist()),
    Entry("arm", "mount_rpy", "mount_rpy", lambda p: p.mount_rpy.tolist() if p.mount_rpy.any() else None),
    Entry("arm", "lock", "lock", lambda p: dict(p.arm.lock) or None),
    Entry("arm", "limits", "limits", lambda p: p.limits, kind="string"),
    Entry("arm", "package_dirs", "package_dirs", lambda p: [str(d) for d in p.arm.package_dirs] or None),
    Entry("controls", "horizon", "horizon", lambda p: p.basis.horizon),
    Entry("controls", "harmonics", "harmonics", lambda p: list(p.basis.harmonics), required=True),
    Entry("controls", "lambda0", "lambda0", lambda p: p.lambda0.tolist(), required=True),
    Entry("task", "target", "target", lambda p: p.target.tolist(), required=True),
    Entry("task", "quaternion", "quaternion", lambda p: None),
    Entry("task", "rpy", "rpy", lambda p: None),
    Entry("task", "rotation", "rotation", _rotation),
    Entry("map", "name", "map", lambda p: (p.map_spec or {}).get("name")),
)
#: Tables whose other keys are a plugin's options, and the argument that takes them.
_OPEN_TABLES = {"platform": "platform_options", "map": "map_options"}
_TABLES = ("platform", "arm", "controls", "task", "map", "solver", "path")
_REQUIRED_TABLES = tuple(dict.fromkeys(entry.table for entry in SCHEMA if entry.required))
_BY_ARGUMENT = {entry.argument: f"{entry.table}.{entry.key}" for entry in SCHEMA}


def file_key(key: str) -> str:
    """The file key of a :meth:`Problem.create` or settings error key."""
    head, sep, rest = key.partition(".")
    if head in ("platform_options", "map_options"):
        return f"{head.removesuffix('_options')}.{rest}"
    base = head.split("[", 1)[0]
    if base in _BY_ARGUMENT:
        return _BY_ARGUMENT[base] + head[len(base) :] + (sep + rest if sep else "")

    if base in SETTINGS_FIELDS:
        return f"solver.{key}"
    return key


def _located(exc: ProblemError, source: str, prefix: str = "") -> ProblemError:
    key = file_key(exc.key) if exc.key else ""
    key = f"{prefix}.{key}" if prefix and key else (key or prefix)
    return exc.with_key(key).located(source)


# -- problems -----------------------------------------------------------------------------


def problem_from_tables(
    data: Mapping[str, Any], *, base: Path | None, source: str, urdf_text: str | None = None
) -> tuple[Problem, SolverSettings]:
    """Build a problem and settings from the tables of a problem file.

    A ``[path]`` table is ignored here (:func:`load_path_problem` reads it).

    Args:
        data: the tables.
        base: the folder relative URDF paths resolve against (None: paths are absolute).
        source: the file name, for messages.
        urdf_text: the URDF itself (a result carries it); otherwise the file is read.

    Raises:
        ProblemError: naming the source, the file key and the value.
    """

    if isinstance(data, Mapping) and "path" in data:  # read by load_path_problem alone
        data = {table: content for table, content in data.items() if table != "path"}
    try:  # its keys are the file's already
        arguments = _arguments(data, base)
    except ProblemError as exc:
        raise exc.located(source) from None
    try:
        if urdf_text is not None:
            arguments["urdf"] = _arm(arguments, urdf_text)
        problem = Problem.create(**arguments, source=source)
    except ProblemError as exc:
        raise _located(exc, source) from None
    try:
        settings = settings_from_table(data.get("solver", {}))
    except ProblemError as exc:
        raise exc.with_key(f"solver.{exc.key}").located(source) from None
    return problem, settings


def _arm(arguments: dict[str, Any], text: str, mesh_dirs: list[Path] | None = None) -> Arm:
    """The arm of a problem's arguments from the URDF text it carries (its arm keys taken out)."""
    return Arm(
        arguments["urdf"],
        arguments.pop("tip", "tool"),
        text=text,
        lock=arguments.pop("lock", None),
        package_dirs=arguments.pop("package_dirs", ()),
        mesh_dirs=mesh_dirs,
    )


def _below(folder: Path | None, dirs: list[Path]) -> list[Path]:
    """The folders of ``dirs`` (a relative one taken from ``folder``) that lie below ``folder``:
    those a result file's meshes may be read from (none without a folder)."""
    if folder is None:
        return []
    out = []
    for name in dirs:
        try:
            root = folder.resolve()
            real = (root / name).resolve()
        except (OSError, RuntimeError):  # a loop of symbolic links
            continue
        if real.is_relative_to(root):
            out.append(real)
    return out


def located(exc: ProblemError, source: str = "") -> ProblemError:
    """A core error (keys relative to :meth:`Problem.create`'s arguments) in file terms."""
    return _located(exc, source or exc.source)


def settings_from_table(table: Mapping[str, Any]) -> SolverSettings:
    """:class:`SolverSettings` from a ``[solver]`` table (keys = its fields)."""

    for key, value in table.items():
        if key not in SETTINGS_FIELDS:
            error = unknown_key(str(key), sorted(SETTINGS_FIELDS), "[solver]")
            raise ProblemError(error.reason, key=key, value=value)
    return SolverSettings(**dict(table))


def _arguments(data: Mapping[str, Any], base: Path | None) -> dict[str, Any]:
    """The :meth:`Problem.create` arguments of a problem file's tables (shapes checked).

    Raises:
        ProblemError: keyed as in the file (``"arm.urdf"``), not by argument.
    """
    if not isinstance(data, Mapping):
        raise ProblemError("must be a table of tables", value=type(data).__name__)
    for table, content in data.items():
        if table not in _TABLES:
            close = difflib.get_close_matches(str(table), _TABLES, n=1)
            hint = f" (did you mean [{close[0]}]?)" if close else ""
            raise ProblemError(f"unknown table{hint}; tables: {', '.join(_TABLES)}", key=str(table))
        if not isinstance(content, Mapping):
            raise ProblemError(f"must be a table ([{table}]), not a single value", key=table, value=content)
    if not data:
        raise ProblemError(f"no tables; a problem file needs [{'], ['.join(_REQUIRED_TABLES)}]")
    known = {(e.table, e.key) for e in SCHEMA}
    arguments: dict[str, Any] = {}
    for table, content in data.items():  # unknown keys first: a typo is also a missing key
        extra = {k: v for k, v in content.items() if (table, k) not in known}
        if table in _OPEN_TABLES:
            arguments[_OPEN_TABLES[table]] = extra
        elif table != "solver" and extra:
            key, value = next(iter(extra.items()))
            takes = [e.key for e in SCHEMA if e.table == table]
            close = difflib.get_close_matches(str(key), takes, n=1)
            missing = f" '{table}.{close[0]}' is missing" if close and close[0] not in content else ""
            hint = f" (did you mean '{close[0]}'?{missing})" if close else ""
            reason = f"unknown key{hint}; [{table}] takes {', '.join(takes)}"
            raise ProblemError(reason, key=f"{table}.{key}", value=value)
    for entry in SCHEMA:
        where = f"{entry.table}.{entry.key}"
        found = data.get(entry.table)
        if found is None or entry.key not in found:
            if entry.required:
                reason = f"missing table [{entry.table}]" if found is None else "missing key"
                raise ProblemError(reason, key=where)
            continue
        value = found[entry.key]
        if entry.kind == "string" and not isinstance(value, str):
            raise ProblemError("must be a string", key=where, value=value)
        arguments[entry.argument] = value
    urdf = Path(arguments["urdf"])
    if base is not None and not urdf.is_absolute():
        urdf = base / urdf
    arguments["urdf"] = urdf
    if "package_dirs" in arguments:  # relative folders resolve like the URDF
        dirs = arguments["package_dirs"]
        if isinstance(dirs, (str, bytes)) or not isinstance(dirs, list) or len(dirs) > 100:
            raise ProblemError("must be a list of folder names", key="arm.package_dirs", value=dirs)
        for i, folder in enumerate(dirs):
            if not isinstance(folder, str) or not folder:
                raise ProblemError("must be a folder name", key=f"arm.package_dirs[{i}]", value=folder)
        arguments["package_dirs"] = [
            base / folder if base is not None and not Path(folder).is_absolute() else Path(folder)
            for folder in dirs
        ]
    return arguments


def problem_tables(problem: Problem) -> dict[str, Any]:
    """The problem as the tables of a problem file (URDF path absolute); the inverse of
    :func:`problem_from_tables`.  A map without a spec gives no ``[map]`` table."""
    tables: dict[str, dict[str, Any]] = {}
    for entry in SCHEMA:
        value = entry.dump(problem)
        if value is not None:
            tables.setdefault(entry.table, {})[entry.key] = value
    tables["platform"].update(problem.platform.values)
    spec = problem.map_spec
    if spec is not None:
        tables["map"].update({k: v for k, v in spec.items() if k != "name"})
    return tables


def load_problem(path: str | Path) -> tuple[Problem, SolverSettings]:
    """Read a TOML problem file (format in the README); a ``[path]`` table is ignored.

    Raises:
        ProblemError: naming the file, the key and the value at fault.
    """
    path = Path(path)
    return problem_from_tables(_read_toml(path), base=path.resolve().parent, source=str(path))


def _read_toml(path: Path) -> dict[str, Any]:
    """The tables of a TOML problem file, read within :data:`FILE_LIMITS`."""
    source = str(path)

    def error(reason: str) -> ProblemError:
        return ProblemError(reason, source=source)

    raw = read_bytes(path, FILE_LIMITS["problem_bytes"], error)
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"not valid TOML: {exc}") from None
    except RecursionError:
        raise error("not a problem file: nested too deeply") from None
    except ValueError:  # an integer of more than sys.get_int_max_str_digits() digits
        raise error("not a problem file: a number with thousands of digits") from None


# -- results ------------------------------------------------------------------------------


def result_to_dict(result: Result) -> dict[str, Any]:
    """A JSON-ready dict of a result (format :data:`RESULT_FORMAT`)."""
    problem = problem_tables(result.problem)
    if result.problem.map_spec is None:
        problem["map"] = None
    problem["urdf_text"] = result.problem.arm.text
    out = {
        "format": RESULT_FORMAT,
        "status": result.status.value,
        "converged": result.converged,
        "iterations": result.iterations,
        "error": result.error,
        "verified_error": result.verified_error,
        "position_error": result.position_error,
        "orientation_error": result.orientation_error,
        "verified_position_error": result.verified_position_error,
        "verified_orientation_error": result.verified_orientation_error,
        "limits_mode": result.limits_mode,
        "limits": [violation.to_dict() for violation in result.limits],
        "search": None if result.search is None else dataclasses.asdict(result.search),
        "seconds": result.seconds,
        "message": result.message,
        "events": list(result.events),
        "lambda": result.lam.tolist(),
        "x": result.x.tolist(),
        "q_final": result.q_final.tolist(),
        "manifold_drift": result.manifold_drift,
        "final_drift": result.final_drift,
        "repeatable": result.repeatable,
        "error_history": result.error_history.tolist(),
        "drift_history": result.drift_history.tolist(),
        "iterates": result.iterates.tolist(),
        "iterate_index": result.iterate_numbers.tolist(),
        "problem": problem,
        "solver": result.settings.to_dict(),
    }
    return _finite_or_none(out)  # type: ignore[no-any-return]


def result_json(result: Result) -> str:
    """The result as JSON text; non-finite numbers are written as ``null``."""
    return _json_text(result_to_dict(result))


def save_result(result: Result, path: str | Path) -> None:
    """Write the JSON file whole or not at all (temporary file, then rename)."""
    _write_whole(result_json(result), path)


def _json_text(data: dict[str, Any]) -> str:
    return json.dumps(data, indent=1, allow_nan=False)


def _write_whole(text: str, path: str | Path) -> None:
    """Write a result's JSON text whole or not at all; one larger than a result file may be
    when read back (:data:`FILE_LIMITS`) is not written."""
    data = text.encode()
    limit = FILE_LIMITS["result_bytes"]
    if len(data) > limit:
        raise ResultFileError(
            f"{path}: the result is {len(data) >> 20} MiB of JSON, larger than a result file may be "
            f"({limit >> 20} MiB); not written"
        )
    with atomic_writer(path) as fh:
        fh.write(data)


def load_result(path: str | Path) -> Result:
    """Read a result file written by :func:`save_result` (or a ``mobile_ik.result/1`` file)."""
    path = Path(path)
    data = _read_json(path)
    return result_from_dict(data, source=str(path), folder=path.resolve().parent)


def result_from_dict(data: Any, *, source: str = "", folder: Path | None = None) -> Result:
    """Rebuild a result from :func:`result_to_dict` output, checking every field.

    ``folder`` is the result file's: the result's package folders below it are read meshes
    from (:attr:`Arm.mesh_dirs <mobile_ik.Arm.mesh_dirs>`); without it, none are.

    Raises:
        ResultFileError: one line naming the source, the key and what is wrong.
    """

    where = source or "input"
    if not isinstance(data, dict) or data.get("format") not in _READABLE_FORMATS:
        raise ResultFileError(f"{where}: not a mobile_ik result (no format '{RESULT_FORMAT}')")
    try:
        _known_keys(data, RESULT_KEYS)
        problem, settings = _result_problem(data, where, folder)
        reader = _Reader(data)
        s, p = problem.basis.size, problem.arm.p
        status = reader.choice("status", [m.value for m in Status])
        iterations = reader.count("iterations")
        kept = reader.matrix("iterates", s + p)
        index = reader.index("iterate_index", kept.shape[0], iterations) if "iterate_index" in data else None
        if index is None and kept.shape[0] != iterations + 1:
            raise ProblemError(f"needs iterations + 1 = {iterations + 1} rows", key="iterates")
        result = Result(
            status=Status(status),
            iterations=iterations,
            error=reader.real("error"),
            error_history=reader.history("error_history", iterations + 1),
            lam=reader.finite("lambda", s),
            x=reader.finite("x", p),
            q_final=reader.finite("q_final", problem.platform.n),
            manifold_drift=reader.real("manifold_drift"),
            drift_history=reader.history("drift_history", iterations + 1),
            iterates=kept,
            message=reader.text("message"),
            events=tuple(reader.texts("events")),
            seconds=reader.real("seconds"),
            problem=problem,
            settings=settings,
            verified_error=reader.optional_real("verified_error"),
            iterate_index=index,
            # results written before pose tasks: the error of a position task is its position error
            position_error=reader.real("position_error" if "position_error" in data else "error"),
            orientation_error=reader.optional_real("orientation_error"),
            verified_position_error=reader.optional_real("verified_position_error"),
            verified_orientation_error=reader.optional_real("verified_orientation_error"),
            # results written before limits were checked: the paper's algorithms' default
            limits=_violations(data.get("limits", []), problem),
            limits_mode=reader.choice("limits_mode", list(MODES)) if "limits_mode" in data else "check",
            # results written before the level search: none ran
            search=_search(data.get("search")),
        )
        if (result.orientation_error is None) != (problem.orientation is None):
            what = "a pose task needs" if problem.orientation is not None else "a position task has no"
            raise ProblemError(f"{what} an orientation error", key="orientation_error")
    except ProblemError as exc:
        value = "" if exc.value is None else f", value {exc.value!r}"
        raise ResultFileError(f"{where}: key '{exc.key}'{value}: {exc.reason}") from None
    return result


#: The keys of a result file (``converged``, ``final_drift`` and ``repeatable`` are written
#: for its readers and recomputed when it loads); any other key is refused.
RESULT_KEYS = (
    *("format", "status", "converged", "iterations", "error", "verified_error", "position_error"),
    *("orientation_error", "verified_position_error", "verified_orientation_error", "limits_mode"),
    *("limits", "search", "seconds", "message", "events", "lambda", "x", "q_final", "manifold_drift"),
    *("final_drift", "repeatable", "error_history", "drift_history", "iterates", "iterate_index"),
    *("problem", "solver"),
)
#: The keys of a path result file; any other key is refused.
PATH_RESULT_KEYS = (
    *("format", "status", "algorithm", "samples", "laps", "closed", "gap", "lap_gaps", "max_error"),
    *("seconds", "configurations", "targets", "errors", "drift", "statuses", "problem", "solver"),
)


def unknown_key(key: str, known: Sequence[str], where: str = "") -> ProblemError:
    """The error for an unknown ``key``, naming the closest of ``known`` if one is close."""
    close = difflib.get_close_matches(key, known, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    takes = f"; {where} takes {', '.join(known)}" if where else ""
    return ProblemError(f"unknown key{hint}{takes}", key=key)


def _known_keys(data: Mapping[str, Any], known: Sequence[str]) -> None:
    for key in data:
        if key not in known:
            raise unknown_key(str(key), known)


def _result_problem(
    data: Mapping[str, Any], where: str, folder: Path | None
) -> tuple[Problem, SolverSettings]:
    tables = data.get("problem")
    if not isinstance(tables, dict):
        raise ProblemError("must be the problem's tables", key="problem")
    tables = dict(tables)
    text = tables.pop("urdf_text", None)
    if not isinstance(text, str):
        raise ProblemError("must be the URDF text", key="problem.urdf_text")
    if "path" in tables:  # a result holds one problem, not the path it may have been a sample of
        raise ProblemError("unknown table in a result's problem", key="problem.path")
    if tables.get("map") in (None, {}):  # a map that declared no spec
        tables.pop("map", None)
        no_map = True
    else:
        no_map = False
    solver = data.get("solver")
    if not isinstance(solver, dict):
        raise ProblemError("must be the solver table", key="solver")
    try:  # its keys are the file's already
        arguments = _arguments(tables, None)
    except ProblemError as exc:
        raise exc.located("", "problem") from None
    try:
        if no_map:
            arguments["map"] = None
        mesh_dirs = _below(folder, arguments.get("package_dirs", []))
        arguments["urdf"] = _arm(arguments, text, mesh_dirs)
        problem = Problem.create(**arguments, source=where)
    except ProblemError as exc:
        raise _located(exc, "", "problem") from None

    missing = [key for key in SETTINGS_FIELDS if key not in solver and key not in OPTIONS]
    if missing:  # a result says how it was solved, whole
        raise ProblemError("missing key", key=f"solver.{missing[0]}")
    try:
        settings = settings_from_table(solver)
    except ProblemError as exc:
        raise exc.with_key(f"solver.{exc.key}") from None
    return problem, settings


def _search(value: Any) -> Search | None:
    """A result's ``search`` entry, checked: None, or what the level search did."""

    if value is None:
        return None
    if not isinstance(value, dict) or set(value) != {f.name for f in dataclasses.fields(Search)}:
        keys = ", ".join(f.name for f in dataclasses.fields(Search))
        raise ProblemError(f"must be null or a table with the keys {keys}", key="search")
    reader = _Reader(value)
    numbers = []
    for key in ("starts", "solutions", "budget"):
        number = value[key]
        if isinstance(number, bool) or not isinstance(number, int) or not 0 <= number <= MAX_STARTS:
            raise ProblemError(
                f"must be a whole number in 0..{MAX_STARTS}", key=f"search.{key}", value=number
            )
        numbers.append(number)
    if not isinstance(value["reason"], str) or len(value["reason"]) > 1000:
        raise ProblemError("must be a line of text", key="search.reason")
    distance = reader.optional_real("distance")
    if distance is not None and not (math.isfinite(distance) and distance >= 0.0):
        raise ProblemError("must be null or a number ≥ 0", key="search.distance", value=distance)
    return Search(numbers[0], numbers[1], numbers[2], distance, value["reason"])


def _violations(value: Any, problem: Problem) -> tuple[Violation, ...]:
    """A result's ``limits`` entry, checked: a list of violations of the problem's joints and states."""
    if not isinstance(value, list) or len(value) > problem.arm.p + problem.platform.n:
        raise ProblemError("must be a list of violations, one per joint or state at most", key="limits")
    out = []
    for i, item in enumerate(value):
        key = f"limits[{i}]"
        if not isinstance(item, dict) or item.get("kind") not in ("joint", "state"):
            raise ProblemError("must be a table with kind 'joint' or 'state'", key=key, value=item)
        names = problem.arm.joint_names if item["kind"] == "joint" else list(problem.platform.state)
        if item.get("name") not in names:
            raise ProblemError(
                f"names no {item['kind']} of the problem", key=f"{key}.name", value=item.get("name")
            )
        reader = _Reader(item)
        time = reader.optional_real("time")
        out.append(
            Violation(
                item["kind"],
                item["name"],
                reader.real("value"),
                reader.real("lower"),
                reader.real("upper"),
                time,
            )
        )
    return tuple(out)


class _Reader:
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

        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_ITERATIONS:
            raise ProblemError(f"must be a whole number in 0..{MAX_ITERATIONS}", key=key, value=value)
        return value

    def real(self, key: str) -> float:
        value = self.get(key)
        if value is None:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ProblemError("must be a number", key=key, value=value)
        try:
            return float(value)
        except OverflowError:
            raise ProblemError("must be a finite number", key=key, value=value) from None

    def optional_real(self, key: str) -> float | None:
        """A number, or None where the key is absent or null."""
        return None if self.data.get(key) is None else self.real(key)

    def _array(self, key: str, value: Any, allow_null: bool) -> FloatArray:
        if not isinstance(value, list) or len(value) > MAX_VECTOR_LENGTH * 100:
            raise ProblemError("must be a list of numbers", key=key)
        out = np.empty(len(value))
        for i, v in enumerate(value):
            if v is None and allow_null:
                out[i] = math.nan
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ProblemError("must be a list of numbers", key=f"{key}[{i}]", value=v)
            else:
                try:
                    out[i] = float(v)
                except OverflowError:
                    raise ProblemError("must be a finite number", key=f"{key}[{i}]", value=v) from None
        if not allow_null and not np.isfinite(out).all():
            raise ProblemError("must be finite numbers", key=key)
        return out

    def finite(self, key: str, length: int, value: Any = None) -> FloatArray:
        out = self._array(key, self.get(key) if value is None else value, allow_null=False)
        if out.size != length:
            raise ProblemError(f"needs {length} entries for this problem, got {out.size}", key=key)
        return out

    def history(self, key: str, length: int) -> FloatArray:
        out = self._array(key, self.get(key), allow_null=True)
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
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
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


def _finite_or_none(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    return obj


# -- paths --------------------------------------------------------------------------------

#: The keys of a ``[path]`` table besides ``kind``, by kind (see :class:`mobile_ik.PathSpec`).
PATH_KEYS: dict[str, tuple[str, ...]] = {
    "circle": ("center", "radius", "normal", "samples", "laps"),
    "points": ("points", "closed"),
}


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
        raise exc.with_key(f"path.{exc.key}").located(source) from None


def load_path_problem(path: str | Path) -> tuple[Problem, SolverSettings, PathSpec]:
    """Read a TOML problem file that has a ``[path]`` table (for :func:`mobile_ik.follow`).

    Raises:
        ProblemError: naming the file, the key and the value at fault (a missing ``[path]``
            table too).
    """
    path = Path(path)
    source = str(path)
    data = _read_toml(path)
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


def _problem_json(problem: Problem) -> dict[str, Any]:
    """The problem's tables as a result file holds them (with the URDF text)."""
    tables = problem_tables(problem)
    if problem.map_spec is None:
        tables["map"] = None
    tables["urdf_text"] = problem.arm.text
    return tables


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
        "problem": _problem_json(result.problem),
        "solver": result.settings.to_dict(),
    }
    return _finite_or_none(out)  # type: ignore[no-any-return]


def path_result_json(result: PathResult) -> str:
    """The path result as JSON text; non-finite numbers are written as ``null``."""
    return _json_text(path_result_to_dict(result))


def save_path_result(result: PathResult, path: str | Path) -> None:
    """Write the path JSON file whole or not at all (temporary file, then rename)."""
    _write_whole(path_result_json(result), path)


def _read_json(path: Path) -> Any:
    """A JSON file read within :data:`FILE_LIMITS`; one-line :class:`ResultFileError` otherwise."""

    def error(reason: str) -> ResultFileError:
        return ResultFileError(f"{path}: {reason}")

    raw = read_bytes(path, FILE_LIMITS["result_bytes"], error)
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise error(f"not a JSON result file ({exc})") from None
    except RecursionError:
        raise error("not a result file: nested too deeply") from None
    except ValueError:  # an integer of more than sys.get_int_max_str_digits() digits
        raise error("not a result file: a number with thousands of digits") from None


def load_path_result(path: str | Path) -> PathResult:
    """Read a path result file written by :func:`save_path_result`."""
    path = Path(path)
    return path_result_from_dict(_read_json(path), source=str(path), folder=path.resolve().parent)


def load_any_result(path: str | Path) -> Result | PathResult:
    """Read a result file or a path result file, by its ``format``."""
    path = Path(path)
    data = _read_json(path)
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
        _known_keys(data, PATH_RESULT_KEYS)
        problem, settings = _result_problem(data, where, folder)
        reader = _Reader(data)
        configurations = reader.matrix("configurations", problem.layout.dim)
        k = configurations.shape[0]
        targets = reader.matrix("targets", 3)
        errors = reader._array("errors", reader.get("errors"), allow_null=True)
        drift = reader._array("drift", reader.get("drift"), allow_null=True)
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
        closed = reader.get("closed")
        if not isinstance(closed, bool):
            raise ProblemError("must be true or false", key="closed", value=closed)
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


def _path_count(reader: _Reader, key: str, limit: int) -> int:
    value = reader.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= limit:
        raise ProblemError(f"must be a whole number in 1..{limit}", key=key, value=value)
    return value


def _check_gaps(reader: _Reader, result: PathResult) -> None:
    """The stored ``gap`` and ``lap_gaps`` are the configurations' (as saved, exactly)."""
    gaps = reader._array("lap_gaps", reader.get("lap_gaps"), allow_null=False)
    if not np.array_equal(gaps, result.lap_gaps):
        raise ProblemError("does not match the configurations", key="lap_gaps")
    gap = reader.get("gap")
    if result.gap is None and gap is not None:
        raise ProblemError("must be null for an open path", key="gap", value=gap)
    if result.gap is not None and reader.real("gap") != result.gap:
        raise ProblemError("does not match the configurations", key="gap", value=gap)
