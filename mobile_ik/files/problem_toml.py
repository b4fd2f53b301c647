"""The problem file (TOML): its tables and keys, read and written from one schema.

Core classes raise :class:`~mobile_ik.errors.ProblemError` with keys relative to
themselves (``Problem.create`` names its arguments: ``"q0"``, ``"map_options.joints"``);
this module alone turns them into file keys (``"platform.q0"``, ``"map.joints"``), through
:data:`SCHEMA`, which drives both reading (:func:`problem_from_tables`) and writing
(:func:`problem_tables`).  Loading is the exact inverse of dumping: a problem written by
:func:`problem_tables` reads back equal.  A result file carries its problem as these tables
and the URDF text (:func:`problem_json`, :func:`result_problem`).
"""

from __future__ import annotations

import difflib
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._io import read_bytes
from ..arm import Arm
from ..errors import ProblemError, printable
from ..mesh_files import MAX_DIGESTS
from ..problem import Problem
from ..settings import OPTIONS, SETTINGS_FIELDS, SolverSettings
from ._common import FILE_CAPS, parse_text, unknown_key

__all__ = [
    "SCHEMA",
    "Entry",
    "file_key",
    "load_problem",
    "located",
    "problem_from_tables",
    "problem_json",
    "problem_tables",
    "read_toml",
    "result_problem",
    "settings_from_table",
]


@dataclass(frozen=True)
class Entry:
    """One key of a problem file.

    Attributes:
        table: the table (``"arm"``).
        key: the key in it (``"x0"``); empty for a table that is an array of tables
            (``[[obstacles]]``), the whole array one value.
        argument: the :meth:`Problem.create` argument it feeds (``"x0"``), or the key of one
            of its tables (``"platform_options.radius"``).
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


def _bounds(problem: Problem) -> dict[str, list[float]] | None:
    """The state bounds given with a problem, ``{state: [lower, upper]}`` (the platform's own are
    not written: they come with it)."""
    return {name: [low, high] for name, low, high in problem.bounds} or None


def _rotation(problem: Problem) -> list[list[float]] | None:
    """A pose task's orientation as written: its rotation matrix (any given form converts to it)."""
    return None if problem.orientation is None else problem.orientation.tolist()


#: The problem file's tables and keys (the ``[solver]`` table is the settings' fields).
SCHEMA: tuple[Entry, ...] = (
    Entry("platform", "name", "platform", lambda p: p.platform.name, required=True, kind="string"),
    Entry("platform", "q0", "q0", lambda p: p.q0.tolist(), required=True),
    Entry("platform", "radius", "platform_options.radius", lambda p: p.radius),
    Entry("platform", "bounds", "platform_options.bounds", _bounds),
    Entry("platform", "body", "platform_options.body", lambda p: None if p.body is None else list(p.body)),
    Entry("arm", "urdf", "urdf", lambda p: str(p.arm.path.resolve()), required=True, kind="string"),
    Entry("arm", "tip", "tip", lambda p: p.arm.tip, kind="string"),
    Entry("arm", "x0", "x0", lambda p: p.x0.tolist(), required=True),
    Entry("arm", "mount", "mount", lambda p: p.mount.tolist()),
    Entry("arm", "mount_rpy", "mount_rpy", lambda p: p.mount_rpy.tolist() if p.mount_rpy.any() else None),
    Entry("arm", "lock", "lock", lambda p: dict(p.arm.lock) or None),
    Entry("arm", "limits", "limits", lambda p: p.limits, kind="string"),
    Entry("arm", "max_acceleration", "max_acceleration", lambda p: dict(p.max_acceleration) or None),
    Entry("arm", "package_dirs", "package_dirs", lambda p: [str(d) for d in p.arm.package_dirs] or None),
    Entry("arm", "collisions", "collisions", lambda p: p.collisions),
    Entry("arm", "srdf", "srdf", lambda p: None, kind="string"),
    Entry(
        "arm",
        "disable_collisions",
        "disable_collisions",
        lambda p: [list(pair) for pair in p.disable_collisions] or None,
    ),
    Entry("controls", "horizon", "horizon", lambda p: p.basis.horizon),
    Entry("controls", "harmonics", "harmonics", lambda p: list(p.basis.harmonics), required=True),
    Entry("controls", "lambda0", "lambda0", lambda p: p.lambda0.tolist(), required=True),
    Entry("task", "target", "target", lambda p: p.target.tolist(), required=True),
    Entry("task", "quaternion", "quaternion", lambda p: None),
    Entry("task", "rpy", "rpy", lambda p: None),
    Entry("task", "rotation", "rotation", _rotation),
    Entry("map", "name", "map", lambda p: (p.map_spec or {}).get("name")),
    Entry("obstacles", "", "obstacles", lambda p: [shape.to_dict() for shape in p.obstacles] or None),
)


#: Tables whose other keys are a plugin's options, and the argument that takes them.
_OPEN_TABLES = {"platform": "platform_options", "map": "map_options"}


_TABLES = ("platform", "arm", "controls", "task", "map", "obstacles", "solver", "path")


#: Tables that are arrays of tables (``[[obstacles]]``): one entry of the schema each.
_ARRAYS = tuple(entry.table for entry in SCHEMA if not entry.key)


_REQUIRED_TABLES = tuple(dict.fromkeys(entry.table for entry in SCHEMA if entry.required))


def _where(entry: Entry) -> str:
    """The file key of an entry: ``table.key``, or the table of an array of tables."""
    return f"{entry.table}.{entry.key}" if entry.key else entry.table


_BY_ARGUMENT = {entry.argument: _where(entry) for entry in SCHEMA}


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
        raise exc.rekeyed(source=source) from None
    try:
        if urdf_text is not None:
            arguments["urdf"] = _arm(arguments, urdf_text)
        problem = Problem.create(**arguments, source=source)
    except ProblemError as exc:
        raise exc.rekeyed(file_key, source=source) from None
    try:
        settings = settings_from_table(data.get("solver", {}))
    except ProblemError as exc:
        raise exc.rekeyed(under="solver", source=source) from None
    return problem, settings


def _arm(
    arguments: dict[str, Any],
    text: str,
    mesh_dirs: list[Path] | None = None,
    digests: Mapping[str, str] | None = None,
) -> Arm:
    """The arm of a problem's arguments from the URDF text it carries (its arm keys taken out)."""
    return Arm(
        arguments["urdf"],
        arguments.pop("tip", "tool"),
        text=text,
        lock=arguments.pop("lock", None),
        package_dirs=arguments.pop("package_dirs", ()),
        mesh_dirs=mesh_dirs,
        mesh_digests=digests,
    )


_SHA256 = re.compile(r"[0-9a-f]{64}")


def _digests(value: Any) -> dict[str, str]:
    """A result's ``problem.mesh_digests``: mesh file name → SHA-256 digest (64 hex digits);
    absent in a result written before them (none then, and no mesh is vouched for)."""
    if value is None:
        return {}
    if not isinstance(value, dict) or len(value) > MAX_DIGESTS:
        raise ProblemError(
            f"must be a table of at most {MAX_DIGESTS} mesh file names and their SHA-256 digests",
            key="problem.mesh_digests",
        )
    for name, digest in value.items():
        if not isinstance(digest, str) or not _SHA256.fullmatch(digest):
            raise ProblemError(
                "must be a SHA-256 digest (64 hexadecimal digits)",
                key=f"problem.mesh_digests[{printable(repr(name), 120)}]",
                value=digest,
            )
    return dict(value)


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
    """A core error (keys relative to :meth:`Problem.create`'s arguments) in file terms; kept for
    callers, the same as ``exc.rekeyed(file_key, source=source)``."""
    return exc.rekeyed(file_key, source=source)


def settings_from_table(table: Mapping[str, Any]) -> SolverSettings:
    """:class:`SolverSettings` from a ``[solver]`` table (keys = its fields)."""

    for key, value in table.items():
        if key not in SETTINGS_FIELDS:
            error = unknown_key(str(key), sorted(SETTINGS_FIELDS), "[solver]")
            raise ProblemError(error.reason, key=key, value=value)
    return SolverSettings(**dict(table))


def _arguments(
    data: Mapping[str, Any], base: Path | None, mesh_roots: list[Path] | None = None
) -> dict[str, Any]:
    """The :meth:`Problem.create` arguments of a problem file's tables (shapes checked); a mesh
    obstacle's file must lie in one of ``mesh_roots`` (default: ``base`` and the package folders).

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
        if table in _ARRAYS:
            if not isinstance(content, list) or not all(isinstance(item, Mapping) for item in content):
                raise ProblemError(f"must be an array of tables ([[{table}]])", key=table, value=content)
        elif not isinstance(content, Mapping):
            raise ProblemError(f"must be a table ([{table}]), not a single value", key=table, value=content)
    if not data:
        raise ProblemError(f"no tables; a problem file needs [{'], ['.join(_REQUIRED_TABLES)}]")
    known = {(e.table, e.key) for e in SCHEMA}
    arguments: dict[str, Any] = {}
    for table, content in data.items():  # unknown keys first: a typo is also a missing key
        if table in _ARRAYS:  # its tables' keys are the shapes' (checked by Problem.create)
            continue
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
        where = _where(entry)
        if not entry.key:
            if entry.table in data:
                arguments[entry.argument] = data[entry.table]
            continue
        found = data.get(entry.table)
        if found is None or entry.key not in found:
            if entry.required:
                reason = f"missing table [{entry.table}]" if found is None else "missing key"
                raise ProblemError(reason, key=where)
            continue
        value = found[entry.key]
        if entry.kind == "string" and not isinstance(value, str):
            raise ProblemError("must be a string", key=where, value=value)
        argument, _, option = entry.argument.partition(".")
        if option:  # a key of an open table's options: platform_options["radius"]
            arguments.setdefault(argument, {})[option] = value
        else:
            arguments[argument] = value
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
    if "srdf" in arguments and base is not None and not Path(arguments["srdf"]).is_absolute():
        arguments["srdf"] = base / arguments["srdf"]
    if "obstacles" in arguments:
        roots = (
            mesh_roots
            if mesh_roots is not None
            else [*([base] if base else []), *arguments.get("package_dirs", [])]
        )
        arguments["obstacles"] = _mesh_files(arguments["obstacles"], base, roots)
    return arguments


def _mesh_files(tables: list[Any], base: Path | None, roots: list[Path]) -> list[Any]:
    """The obstacle tables with each mesh's ``file`` resolved (a relative name from ``base``,
    symbolic links and ``..`` included) and refused outside the folders ``roots`` (the problem
    file's folder and the package folders, the rule of the arm's meshes, :mod:`mobile_ik.viz.meshes`)."""
    out = []
    for i, table in enumerate(tables):
        name = table.get("file") if isinstance(table, Mapping) and table.get("kind") == "mesh" else None
        if not isinstance(name, str) or not name:
            out.append(table)
            continue
        path = Path(name) if base is None or Path(name).is_absolute() else base / name
        try:
            real = path.resolve()
        except (OSError, RuntimeError):
            real = path
        folders = [Path(root).resolve() for root in roots]
        if not any(real.is_relative_to(folder) for folder in folders):
            raise ProblemError(
                "is refused: a mesh must lie in the problem file's folder or a package folder "
                "(arm.package_dirs)",
                key=f"obstacles[{i}].file",
                value=name,
            )
        out.append({**table, "file": str(real)})
    return out


def problem_tables(problem: Problem) -> dict[str, Any]:
    """The problem as the tables of a problem file (URDF path absolute); the inverse of
    :func:`problem_from_tables`.  A map without a spec gives no ``[map]`` table."""
    tables: dict[str, Any] = {}
    for entry in SCHEMA:
        value = entry.dump(problem)
        if value is None:
            continue
        if entry.key:
            tables.setdefault(entry.table, {})[entry.key] = value
        else:
            tables[entry.table] = value
    tables["platform"].update(problem.platform.values)
    tables["platform"].update(problem.platform.drive)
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
    return problem_from_tables(read_toml(path), base=path.resolve().parent, source=str(path))


def read_toml(path: Path) -> dict[str, Any]:
    """The tables of a TOML problem file, read within :data:`FILE_CAPS`."""
    source = str(path)

    def error(reason: str) -> ProblemError:
        return ProblemError(reason, source=source)

    raw = read_bytes(path, FILE_CAPS["problem_bytes"], error)
    tables: dict[str, Any] = parse_text(
        raw,
        tomllib.loads,
        tomllib.TOMLDecodeError,
        lambda exc: f"not valid TOML: {exc}",
        "a problem file",
        error,
    )
    return tables


def problem_json(problem: Problem) -> dict[str, Any]:
    """The problem's tables as a result file holds them (with the URDF text)."""
    tables = problem_tables(problem)
    if problem.map_spec is None:
        tables["map"] = None
    tables["urdf_text"] = problem.arm.text
    digests = problem.arm.mesh_digests  # what a result's meshes are read again by (viz.meshes)
    if digests:
        tables["mesh_digests"] = digests
    return tables


def result_problem(
    data: Mapping[str, Any], where: str, folder: Path | None
) -> tuple[Problem, SolverSettings]:
    tables = data.get("problem")
    if not isinstance(tables, dict):
        raise ProblemError("must be the problem's tables", key="problem")
    tables = dict(tables)
    text = tables.pop("urdf_text", None)
    if not isinstance(text, str):
        raise ProblemError("must be the URDF text", key="problem.urdf_text")
    digests = _digests(tables.pop("mesh_digests", None))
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
    dirs = tables.get("arm", {}).get("package_dirs", []) if isinstance(tables.get("arm"), dict) else []
    roots = _below(folder, [Path(d) for d in dirs if isinstance(d, str)]) + ([folder] if folder else [])
    try:  # its keys are the file's already
        arguments = _arguments(tables, None, roots)
    except ProblemError as exc:
        raise exc.rekeyed(under="problem") from None
    try:
        if no_map:
            arguments["map"] = None
        mesh_dirs = _below(folder, arguments.get("package_dirs", []))
        arguments["urdf"] = _arm(arguments, text, mesh_dirs, digests)
        problem = Problem.create(**arguments, source=where)
    except ProblemError as exc:
        raise exc.rekeyed(file_key, under="problem") from None

    missing = [key for key in SETTINGS_FIELDS if key not in solver and key not in OPTIONS]
    if missing:  # a result says how it was solved, whole
        raise ProblemError("missing key", key=f"solver.{missing[0]}")
    try:
        settings = settings_from_table(solver)
    except ProblemError as exc:
        raise exc.rekeyed(under="solver") from None
    return problem, settings
