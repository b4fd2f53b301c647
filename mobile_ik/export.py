"""Motion files: a :class:`~mobile_ik.motion.Motion` as CSV, JSON or ROS 2 YAML, written whole or
not at all, and the ``mobile-ik export`` command.

CSV: comment lines starting with ``#`` (the format, the problem, the sampling, the time law and
duration, how each group of columns was computed, the units, the groups, the check), then one
header row of column names, then one row a sample::

    t, <state names>, <control names>, <joint names>,
    tool_x, tool_y, tool_z, tool_qx, tool_qy, tool_qz, tool_qw,
    s, state_rate.<state>…, joint_rate.<joint>…, joint_acceleration.<joint>…,
    twist.forward, twist.lateral, twist.yaw_rate, wheel.<name>…

The header is RFC 4180 CSV: a name holding a comma or a quote is quoted; a name holding a
control or line-breaking character is refused (it could forge a row).

JSON, format ``mobile_ik.motion/1``: the same names as keys, grouped so that no two collide::

    {"format": "mobile_ik.motion/1", "problem": ..., "samples": N, "horizon": T,
     "duration": D, "time_law": ..., "fitted": ..., "interpolation": ..., "units": {...},
     "error": ..., "columns": [...], "t": [...], "s": [...],
     "states": {"<name>": [...]}, "controls": {...}, "joints": {...}, "tool": {"tool_x": [...]},
     "state_rates": {...}, "joint_rates": {...}, "joint_accelerations": {...},
     "twist": {...}, "wheels": {...}}

A file written before time laws (no ``duration``, no rate groups) still loads: its motion has
the path's own timing and no rates (None).  A path result gives one motion per sample: CSV rows
with a leading ``sample`` column (the path sample's index), JSON format ``mobile_ik.motions/1``
with a list ``motions`` of the above; at most :data:`~mobile_ik.motion.MAX_SAMPLES` rows in
all.  ROS 2 YAML (``.yaml``) is :mod:`mobile_ik.ros2`'s.  Numbers are written with ``repr``
(read back bit for bit).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer
from .errors import MobileIKError, ProblemError, ResultFileError, printable
from .kinematics import VERIFY_TOLERANCE
from .motion import (
    CHECK_TOLERANCE,
    INTERPOLATION,
    MAX_SAMPLES,
    TOOL_COLUMNS,
    TWIST_COLUMNS,
    Motion,
    NotVerifiedError,
    motion,
    path_motion,
    path_motions,
)
from .timing import TIME_LAWS
from .timing import duration as checked_duration
from .timing import time_law as check_time_law
from .validate import whole_number

__all__ = [
    "FORMATS",
    "MOTIONS_FORMAT",
    "MOTION_FORMAT",
    "export_file",
    "export_motion",
    "load_motions",
    "motion_csv",
    "motion_dict",
    "save_motions",
]

FloatArray = NDArray[np.float64]

MOTION_FORMAT = "mobile_ik.motion/1"
MOTIONS_FORMAT = "mobile_ik.motions/1"
#: The formats ``mobile-ik export --format`` writes, and the suffixes each takes.
FORMATS = {"csv": (".csv",), "json": (".json",), "ros2-yaml": (".yaml", ".yml")}

UNITS = {
    "t": "s",
    "s": "s, path time",
    "states": "the platform's (m for positions, rad for angles)",
    "controls": "the platform's (per second: m/s, rad/s)",
    "joints": "rad (revolute) or m (prismatic)",
    "tool position": "m, world frame",
    "tool orientation": "unit quaternion (x, y, z, w), world frame",
    "state_rates": "the states' per second",
    "joint_rates": "rad/s or m/s",
    "joint_accelerations": "rad/s^2 or m/s^2",
    "twist": "m/s, m/s, rad/s: the platform pose's velocity in its own axes",
    "wheels": "the platform's (rad/s for a wheel's rotation, m/s for a speed, rad for an angle)",
}

#: The groups of rate columns after the tool's: (JSON key, Motion attribute, CSV prefix).
_RATE_GROUPS = (
    ("state_rates", "state_rates", "state_rate."),
    ("joint_rates", "joint_rates", "joint_rate."),
    ("joint_accelerations", "joint_accelerations", "joint_acceleration."),
    ("twist", "twist", "twist."),
    ("wheels", "wheels", "wheel."),
)


def _group_names(motion: Motion, attribute: str) -> tuple[str, ...]:
    """The column names of a rate group (the states', the joints', the twist's, the wheels')."""
    if attribute == "state_rates":
        return motion.state_names
    if attribute == "twist":
        return TWIST_COLUMNS
    return motion.wheel_names if attribute == "wheels" else motion.joint_names


def _timed(motion: Motion) -> bool:
    """Whether the motion carries its path times and rates (every motion this version makes)."""
    return all(getattr(motion, attribute) is not None for _, attribute, _ in _RATE_GROUPS) and (
        motion.s is not None
    )


def _header(motion: Motion, samples: int, paths: int | None) -> list[str]:
    first = "mobile_ik motion, format " + (MOTION_FORMAT if paths is None else MOTIONS_FORMAT)
    lines = [
        first,
        "problem: " + printable(motion.source),
        f"samples: {samples} evenly spaced times on [0, D], D = {motion.duration!r} s"
        + ("" if paths is None else f"; {paths} path samples (column 'sample'), each from t = 0"),
        f"duration: {motion.duration!r}",
        f"path horizon: {motion.horizon!r}",
        f"time law: {motion.time_law} ({TIME_LAWS.get(motion.time_law, '')})",
        "fitted: " + (printable(motion.fitted) or "no (the duration was given)"),
        "q(t): platform states, independent integration (SciPy DOP853, rtol = atol = "
        f"{VERIFY_TOLERANCE:g}) of q' = G(q) u, at the path times s(t)",
        "u(t): controls u = P(s) lambda ds/dt (the Fourier basis, scaled by the time law)",
        f"x(t): arm joints, {motion.interpolation}; x0 at t = 0, the solution at t = D",
        "tool: Pinocchio's forward kinematics at each sample's q and x",
        "rates: state rates G(q) u; joint rates and accelerations from the time law; twist from the "
        "pose Jacobian; wheels the platform's",
        "units: " + "; ".join(f"{k} {v}" for k, v in UNITS.items()),
        "groups: " + ", ".join(f"{name} {width}" for name, width in _widths(motion)),
        f"task error at T: {motion.error!r} (checked <= {CHECK_TOLERANCE:g} unless exported unchecked)",
    ]
    return ["# " + line for line in lines]


def _widths(motion: Motion) -> list[tuple[str, int]]:
    """The column groups and their widths, in the CSV's order."""
    out = [
        ("t", 1),
        ("states", len(motion.state_names)),
        ("controls", len(motion.control_names)),
        ("joints", len(motion.joint_names)),
        ("tool", len(TOOL_COLUMNS)),
    ]
    if _timed(motion):
        out.append(("s", 1))
        out += [(key, len(_group_names(motion, attribute))) for key, attribute, _ in _RATE_GROUPS]
    return out


def _table(motion: Motion) -> FloatArray:
    """Every column of the CSV, in its order."""
    if not _timed(motion) or motion.s is None:
        return motion.table()
    rates = [getattr(motion, attribute) for _, attribute, _ in _RATE_GROUPS]
    return np.column_stack([motion.table(), motion.s, *rates])


def _row(values: FloatArray) -> str:
    return ",".join(repr(float(v)) for v in values)


def motion_csv(motions: Motion | Sequence[Motion]) -> str:
    """CSV text of a motion, or of a path's motions (a leading ``sample`` column).

    Raises:
        MobileIKError: a column name holding a control or line-breaking character.
    """
    many = not isinstance(motions, Motion)
    items: list[Motion] = [motions] if isinstance(motions, Motion) else list(motions)
    first = items[0]
    out = io.StringIO()
    for line in _header(first, first.samples, len(items) if many else None):
        out.write(line + "\n")
    names = (["sample"] if many else []) + _csv_names(first)
    for name in names:
        if printable(name) != name:
            raise MobileIKError(f"the column name '{printable(name)}' holds a control character")
    csv.writer(out, lineterminator="\n").writerow(names)
    for k, item in enumerate(items):
        prefix = f"{k}," if many else ""
        for row in _table(item):
            out.write(prefix + _row(row) + "\n")
    return out.getvalue()


def _csv_names(motion: Motion) -> list[str]:
    """The column names, a name that two groups share qualified by its group (``joint.x``); the
    rate groups always by theirs (``state_rate.x``)."""
    groups = (
        ("", ("t",)),
        ("state.", motion.state_names),
        ("control.", motion.control_names),
        ("joint.", motion.joint_names),
        ("", TOOL_COLUMNS),
    )
    names = [n for _, group in groups for n in group]
    out = [f"{prefix}{n}" if names.count(n) > 1 else n for prefix, group in groups for n in group]
    if _timed(motion):
        out.append("s")
        for _, attribute, prefix in _RATE_GROUPS:
            out += [prefix + n for n in _group_names(motion, attribute)]
    return out


def motion_dict(motion: Motion) -> dict[str, Any]:
    """A JSON-ready dict of a motion (format :data:`MOTION_FORMAT`)."""
    data: dict[str, Any] = {
        "format": MOTION_FORMAT,
        "problem": motion.source,
        "samples": motion.samples,
        "horizon": motion.horizon,
        "duration": motion.duration,
        "time_law": motion.time_law,
        "fitted": motion.fitted,
        "interpolation": motion.interpolation,
        "units": UNITS,
        "error": motion.error,
        "columns": _csv_names(motion),
        "t": motion.t.tolist(),
        "states": {n: motion.q[:, i].tolist() for i, n in enumerate(motion.state_names)},
        "controls": {n: motion.u[:, i].tolist() for i, n in enumerate(motion.control_names)},
        "joints": {n: motion.x[:, i].tolist() for i, n in enumerate(motion.joint_names)},
        "tool": {
            n: column.tolist()
            for n, column in zip(TOOL_COLUMNS, np.column_stack([motion.position, motion.quaternion]).T)
        },
    }
    if _timed(motion):
        assert motion.s is not None
        data["s"] = motion.s.tolist()
        for key, attribute, _ in _RATE_GROUPS:
            array = getattr(motion, attribute)
            data[key] = {n: array[:, i].tolist() for i, n in enumerate(_group_names(motion, attribute))}
    return data


def motion_json(motions: Motion | Sequence[Motion]) -> str:
    """JSON text of a motion (``mobile_ik.motion/1``) or of a path's (``mobile_ik.motions/1``)."""
    if isinstance(motions, Motion):
        data: dict[str, Any] = motion_dict(motions)
    else:
        data = {"format": MOTIONS_FORMAT, "motions": [motion_dict(m) for m in motions]}
    return json.dumps(data, allow_nan=False) + "\n"


def save_motions(motions: Motion | Sequence[Motion], path: str | Path, *, format: str | None = None) -> None:
    """Write a motion (or a path's motions) as CSV, JSON or ROS 2 YAML (``format``, default by
    the suffix), whole or not at all.

    Raises:
        MobileIKError: a suffix that is not the format's, a name that cannot be written, or a
            path that cannot be written (one line naming it); nothing is written.
    """
    path, kind = _motion_path(path, format)
    try:
        if kind == "ros2-yaml":
            from .ros2 import ros2_yaml

            if not isinstance(motions, Motion):
                raise ValueError("ROS 2 YAML holds one motion; export a path result with --duration")
            text = ros2_yaml(motions)
        else:
            text = motion_csv(motions) if kind == "csv" else motion_json(motions)
    except (ValueError, MobileIKError) as exc:  # a non-finite number in an unchecked motion
        raise MobileIKError(f"{printable(path)}: cannot write the motion: {exc}") from None
    try:
        with atomic_writer(path) as fh:
            fh.write(text.encode("utf-8"))
    except OSError as exc:
        raise MobileIKError(f"{printable(path)}: cannot write the motion: {exc.strerror}") from None


def _motion_path(path: str | Path, format: str | None) -> tuple[Path, str]:
    """``path`` and its format: ``format`` (its suffix checked) or the suffix's; one-line errors."""
    path = Path(path)
    suffix = path.suffix.lower()
    if format is not None and format not in FORMATS:
        raise MobileIKError(f"--format '{printable(format)}': must be one of {', '.join(FORMATS)}")
    kind = format or next((name for name, ends in FORMATS.items() if suffix in ends), None)
    if kind is None or suffix not in FORMATS[kind]:
        ends = " or ".join(FORMATS[kind]) if kind else ".csv, .json or .yaml"
        raise MobileIKError(
            f"{printable(path)}: a motion file ends in {ends}, not '{printable(path.suffix)}'"
        )
    return path, kind


def export_motion(
    result: Any,
    out: str | Path,
    samples: int = 101,
    *,
    check: bool = True,
    duration: float | None = None,
    time_law: str | None = None,
    fit_limits: bool = False,
    format: str | None = None,
) -> Motion | list[Motion]:
    """Write the motion of a :class:`~mobile_ik.Result` or a :class:`~mobile_ik.PathResult` to
    ``out`` (CSV, JSON or ROS 2 YAML by ``format`` or the suffix), whole or not at all.

    A result gives its motion (:meth:`Result.motion`; ``time_law`` default ``"linear"``).  A path
    result gives, with ``duration`` or ``fit_limits``, one motion over all its samples
    (:func:`mobile_ik.motion.path_motion`; ``time_law`` default ``"rest"``), and otherwise one
    motion per sample, at most :data:`MAX_SAMPLES` rows in all.

    Returns:
        What was written.

    Raises:
        ProblemError: bad ``samples``, ``duration``, ``time_law``, limits (key named).
        NotVerifiedError: ``check`` and the result does not verify.
        MobileIKError: a bad ``out`` or ``format``; nothing is written.
    """
    from .results import Result

    _motion_path(out, format)
    written: Motion | list[Motion]
    if isinstance(result, Result):
        law = "linear" if time_law is None else time_law
        written = motion(result, samples, check=check, duration=duration, time_law=law, fit_limits=fit_limits)
    elif duration is not None or fit_limits:
        law = "rest" if time_law is None else time_law
        written = path_motion(
            result, samples, check=check, duration=duration, time_law=law, fit_limits=fit_limits
        )
    else:
        written = path_motions(result, samples, check=check, time_law=time_law or "linear")
    save_motions(written, out, format=format)
    return written


def export_file(
    file: str | Path,
    out: str | Path,
    *,
    samples: int = 101,
    check: bool = True,
    duration: float | None = None,
    time_law: str | None = None,
    fit_limits: bool = False,
    format: str | None = None,
) -> str:
    """``mobile-ik export``: the motion of a result or path result file written to ``out``.

    Returns:
        One line saying what was written.

    Raises:
        MobileIKError: bad options or ``out``, an unreadable result, or (with ``check``) one
            that does not verify: one line naming the file, option or value; nothing written.
    """
    from .files import load_any_result
    from .results import Result

    out, _ = _motion_path(out, format)
    whole_number(samples, "--samples", minimum=2, at_most=MAX_SAMPLES)
    if duration is not None:  # the options first: a bad one is refused before the file is read
        checked_duration(duration, "--duration")
    if time_law is not None:
        check_time_law(time_law, "--time-law")
    if fit_limits and duration is not None:
        raise ProblemError("give --duration or --fit-limits, not both", key="--duration", value=duration)
    if not out.resolve().parent.is_dir():
        raise MobileIKError(f"{printable(out)}: cannot write the motion: its folder does not exist")
    result = load_any_result(file)
    try:
        written = export_motion(
            result,
            out,
            samples,
            check=check,
            duration=duration,
            time_law=time_law,
            fit_limits=fit_limits,
            format=format,
        )
    except NotVerifiedError as exc:
        raise ResultFileError(f"{printable(file)}: {exc}") from None
    except ProblemError as exc:  # an option's name, or a key of the result's problem
        raise exc.rekeyed(lambda key: _OPTIONS.get(key, key), source=str(file)) from None
    if isinstance(written, Motion):
        what = "1 motion" if isinstance(result, Result) else "1 motion over all path samples"
        timing = f"{written.time_law}, {written.duration:.6g} s"
        fitted = f", fitted to {written.fitted}" if written.fitted else ""
        return f"wrote {printable(out)}: {what} of {samples} samples ({timing}{fitted})"
    return f"wrote {printable(out)}: {len(written)} motions (one per path sample) of {samples} samples"


#: The command-line options of :func:`export_file`'s keyword arguments (for messages).
_OPTIONS = {
    "samples": "--samples",
    "duration": "--duration",
    "time_law": "--time-law",
    "fit_limits": "--fit-limits",
}


def load_motions(path: str | Path) -> Motion | list[Motion]:
    """Read a motion file written by :func:`save_motions` (CSV or JSON, by the suffix).

    Raises:
        ResultFileError: one line naming the file and what is wrong.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{printable(path)}: cannot read the motion file: {exc}") from None
    try:
        if path.suffix.lower() == ".csv":
            return _from_csv(text)
        data = json.loads(text)
        if isinstance(data, dict) and data.get("format") == MOTIONS_FORMAT:
            return [_from_dict(item) for item in data["motions"]]
        return _from_dict(data)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ResultFileError(f"{printable(path)}: not a mobile_ik motion file ({printable(exc)})") from None


def _from_dict(data: dict[str, Any]) -> Motion:
    if data.get("format") != MOTION_FORMAT:
        raise ValueError(f"no format '{MOTION_FORMAT}'")
    samples = len(data["t"])

    def group(key: str) -> tuple[tuple[str, ...], FloatArray]:
        names = tuple(data[key])
        columns = [np.asarray(data[key][n], dtype=float) for n in names]
        return names, np.column_stack(columns) if columns else np.zeros((samples, 0))

    states, q = group("states")
    controls, u = group("controls")
    joints, x = group("joints")
    _, tool = group("tool")
    rates: dict[str, Any] = {}
    if "duration" in data:  # written with a time law: its path times and rates
        rates = {attribute: group(key)[1] for key, attribute, _ in _RATE_GROUPS}
        rates.update(
            s=np.asarray(data["s"], dtype=float),
            wheel_names=tuple(data["wheels"]),
            time_law=str(data["time_law"]),
            path_horizon=float(data["horizon"]),
            fitted=str(data["fitted"]),
        )
    return Motion(
        t=np.asarray(data["t"], dtype=float),
        q=q,
        u=u,
        x=x,
        position=tool[:, :3].copy(),
        quaternion=tool[:, 3:].copy(),
        state_names=states,
        control_names=controls,
        joint_names=joints,
        error=float(data["error"]),
        source=str(data["problem"]),
        interpolation=str(data["interpolation"]),
        **rates,
    )


#: The prefix of a CSV group's names: always for the rate groups, where two groups share a name
#: for the others.
_PREFIXES = {"states": "state.", "controls": "control.", "joints": "joint."}
_PREFIXES.update({key: prefix for key, _, prefix in _RATE_GROUPS})


def _from_csv(text: str) -> Motion | list[Motion]:
    lines = text.splitlines()
    comments = [line[2:] for line in lines if line.startswith("#")]
    meta = {k: v for k, _, v in (line.partition(": ") for line in comments)}
    widths = [(part.rsplit(" ", 1)[0], int(part.split()[-1])) for part in meta["groups"].split(", ")]
    rows = [line for line in lines if line and not line.startswith("#")]
    names, body = next(csv.reader(rows[:1])), rows[1:]
    table = np.array([[float(v) for v in row.split(",")] for row in body], dtype=float).reshape(len(body), -1)
    many = names[0] == "sample"
    if many:
        names, index, table = names[1:], table[:, 0].astype(int), table[:, 1:]
    edges = dict(zip([w[0] for w in widths], np.cumsum([0, *[w[1] for w in widths]])[:-1]))
    total = sum(w for _, w in widths)
    if total != len(names) or table.shape[1] != len(names):
        raise ValueError("the columns do not match the header's groups")
    span = {name: (int(edges[name]), int(edges[name]) + width) for name, width in widths}

    def names_of(group: str) -> tuple[str, ...]:
        low, high = span[group]
        prefix = _PREFIXES.get(group, "")
        return tuple(n.removeprefix(prefix) if prefix else n for n in names[low:high])

    def one(part: FloatArray) -> Motion:
        def cols(group: str) -> FloatArray:
            low, high = span[group]
            return part[:, low:high].copy()

        rates: dict[str, Any] = {}
        if "s" in span:
            rates = {attribute: cols(key) for key, attribute, _ in _RATE_GROUPS}
            rates.update(
                s=cols("s")[:, 0].copy(),
                wheel_names=names_of("wheels"),
                time_law=meta["time law"].split(" ", 1)[0],
                path_horizon=float(meta["path horizon"]),
                fitted="" if meta["fitted"].startswith("no (") else meta["fitted"],
            )
        return Motion(
            t=cols("t")[:, 0].copy(),
            q=cols("states"),
            u=cols("controls"),
            x=cols("joints"),
            position=cols("tool")[:, :3].copy(),
            quaternion=cols("tool")[:, 3:].copy(),
            state_names=names_of("states"),
            control_names=names_of("controls"),
            joint_names=names_of("joints"),
            error=float(meta["task error at T"].split()[0]),
            source=meta["problem"],
            interpolation=meta["x(t)"].split(", ", 1)[1].rsplit("; x0 at", 1)[0] or INTERPOLATION,
            **rates,
        )

    if not many:
        return one(table)
    return [one(table[index == k]) for k in range(int(index.max()) + 1)]
