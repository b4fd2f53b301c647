"""Motion files: a :class:`~mobile_ik.motion.Motion` as CSV or JSON, written whole or not at all,
and the ``mobile-ik export`` command.

CSV: comment lines starting with ``#`` (the format, the problem, the sampling, how each group of
columns was computed, the units, the check), then one header row of column names, then one row
a sample::

    t, <state names>, <control names>, <joint names>,
    tool_x, tool_y, tool_z, tool_qx, tool_qy, tool_qz, tool_qw

JSON, format ``mobile_ik.motion/1``: the same names as keys, grouped so that no two collide::

    {"format": "mobile_ik.motion/1", "problem": ..., "samples": N, "horizon": T,
     "interpolation": ..., "units": {...}, "error": ..., "columns": [...], "t": [...],
     "states": {"<name>": [...]}, "controls": {...}, "joints": {...}, "tool": {"tool_x": [...]}}

A path result gives one motion per sample: CSV rows with a leading ``sample`` column (the path
sample's index), JSON format ``mobile_ik.motions/1`` with a list ``motions`` of the above.
Numbers are written with ``repr`` (read back bit for bit).
"""

from __future__ import annotations

import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer
from .errors import MobileIKError, ResultFileError, printable
from .kinematics import VERIFY_TOLERANCE, IntegrationError
from .motion import CHECK_TOLERANCE, MAX_SAMPLES, TOOL_COLUMNS, Motion, NotVerifiedError, motion, path_motions
from .validate import whole_number

__all__ = [
    "MOTIONS_FORMAT",
    "MOTION_FORMAT",
    "export_file",
    "load_motions",
    "motion_csv",
    "motion_dict",
    "save_motions",
]

FloatArray = NDArray[np.float64]

MOTION_FORMAT = "mobile_ik.motion/1"
MOTIONS_FORMAT = "mobile_ik.motions/1"
#: Output suffixes and their writers.
SUFFIXES = (".csv", ".json")

UNITS = {
    "t": "s",
    "states": "the platform's (m for positions, rad for angles)",
    "controls": "the platform's (per second: m/s, rad/s)",
    "joints": "rad (revolute) or m (prismatic)",
    "tool position": "m, world frame",
    "tool orientation": "unit quaternion (x, y, z, w), world frame",
}


def _header(motion: Motion, samples: int, paths: int | None) -> list[str]:
    first = "mobile_ik motion, format " + (MOTION_FORMAT if paths is None else MOTIONS_FORMAT)
    lines = [
        first,
        "problem: " + printable(motion.source).replace("\n", "\\n"),
        f"samples: {samples} evenly spaced times on [0, T], T = {motion.horizon!r} s"
        + ("" if paths is None else f"; {paths} path samples (column 'sample'), each from t = 0"),
        "q(t): platform states, independent integration (SciPy DOP853, rtol = atol = "
        f"{VERIFY_TOLERANCE:g}) of q' = G(q) u",
        "u(t): controls u = P(t) lambda (the Fourier basis)",
        f"x(t): arm joints, {motion.interpolation}; x0 at t = 0, the solution at t = T",
        "tool: Pinocchio's forward kinematics at each sample's q and x",
        "units: " + "; ".join(f"{k} {v}" for k, v in UNITS.items()),
        f"groups: t 1, states {len(motion.state_names)}, controls {len(motion.control_names)}, "
        f"joints {len(motion.joint_names)}, tool {len(TOOL_COLUMNS)}",
        f"task error at T: {motion.error!r} (checked <= {CHECK_TOLERANCE:g} unless exported unchecked)",
    ]
    return ["# " + line for line in lines]


def _row(values: FloatArray) -> str:
    return ",".join(repr(float(v)) for v in values)


def motion_csv(motions: Motion | Sequence[Motion]) -> str:
    """CSV text of a motion, or of a path's motions (a leading ``sample`` column)."""
    many = not isinstance(motions, Motion)
    items: list[Motion] = [motions] if isinstance(motions, Motion) else list(motions)
    first = items[0]
    out = io.StringIO()
    for line in _header(first, first.samples, len(items) if many else None):
        out.write(line + "\n")
    out.write(",".join((["sample"] if many else []) + _csv_names(first)) + "\n")
    for k, item in enumerate(items):
        prefix = f"{k}," if many else ""
        for row in item.table():
            out.write(prefix + _row(row) + "\n")
    return out.getvalue()


def _csv_names(motion: Motion) -> list[str]:
    """The column names, a name that two groups share qualified by its group (``joint.x``)."""
    groups = (
        ("", ("t",)),
        ("state.", motion.state_names),
        ("control.", motion.control_names),
        ("joint.", motion.joint_names),
        ("", TOOL_COLUMNS),
    )
    names = [n for _, group in groups for n in group]
    return [f"{prefix}{n}" if names.count(n) > 1 else n for prefix, group in groups for n in group]


def motion_dict(motion: Motion) -> dict[str, Any]:
    """A JSON-ready dict of a motion (format :data:`MOTION_FORMAT`)."""
    return {
        "format": MOTION_FORMAT,
        "problem": motion.source,
        "samples": motion.samples,
        "horizon": motion.horizon,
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


def motion_json(motions: Motion | Sequence[Motion]) -> str:
    """JSON text of a motion (``mobile_ik.motion/1``) or of a path's (``mobile_ik.motions/1``)."""
    if isinstance(motions, Motion):
        data: dict[str, Any] = motion_dict(motions)
    else:
        data = {"format": MOTIONS_FORMAT, "motions": [motion_dict(m) for m in motions]}
    return json.dumps(data, allow_nan=False) + "\n"


def save_motions(motions: Motion | Sequence[Motion], path: str | Path) -> None:
    """Write a motion (or a path's motions) as CSV or JSON by the suffix, whole or not at all.

    Raises:
        MobileIKError: a suffix other than ``.csv`` or ``.json``, or a path that cannot be
            written (one line naming it); nothing is written.
    """
    path = _motion_path(path)
    try:
        text = motion_csv(motions) if path.suffix.lower() == ".csv" else motion_json(motions)
    except ValueError as exc:  # a non-finite number in an unchecked motion
        raise MobileIKError(f"{printable(path)}: cannot write the motion: {exc}") from None
    try:
        with atomic_writer(path) as fh:
            fh.write(text.encode("utf-8"))
    except OSError as exc:
        raise MobileIKError(f"{printable(path)}: cannot write the motion: {exc.strerror}") from None


def _motion_path(path: str | Path) -> Path:
    """``path`` as a Path if it ends in .csv or .json; a one-line error otherwise."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise MobileIKError(
            f"{printable(path)}: a motion file ends in .csv or .json, not '{printable(path.suffix)}'"
        )
    return path


def export_file(file: str | Path, out: str | Path, *, samples: int = 101, check: bool = True) -> str:
    """``mobile-ik export``: the motion of a result or path result file written to ``out``.

    Returns:
        One line saying what was written.

    Raises:
        MobileIKError: bad ``samples`` or ``out``, an unreadable result, or (with ``check``)
            one that does not verify: one line naming the file, key or value; nothing written.
    """
    from .files import load_any_result
    from .results import Result

    out = _motion_path(out)
    whole_number(samples, "--samples", minimum=2, at_most=MAX_SAMPLES)
    if not out.resolve().parent.is_dir():
        raise MobileIKError(f"{printable(out)}: cannot write the motion: its folder does not exist")
    result = load_any_result(file)
    try:
        motions: Motion | list[Motion] = (
            motion(result, samples, check=check)
            if isinstance(result, Result)
            else path_motions(result, samples, check=check)
        )
    except (NotVerifiedError, IntegrationError) as exc:  # a motion that cannot be integrated too
        raise ResultFileError(f"{printable(file)}: {exc}") from None
    save_motions(motions, out)
    what = "1 motion" if isinstance(motions, Motion) else f"{len(motions)} motions (one per path sample)"
    return f"wrote {printable(out)}: {what} of {samples} samples"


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

    def group(key: str) -> tuple[tuple[str, ...], FloatArray]:
        names = tuple(data[key])
        columns = [np.asarray(data[key][n], dtype=float) for n in names]
        return names, np.column_stack(columns) if columns else np.zeros((len(data["t"]), 0))

    states, q = group("states")
    controls, u = group("controls")
    joints, x = group("joints")
    _, tool = group("tool")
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
    )


def _from_csv(text: str) -> Motion | list[Motion]:
    comments = [line[2:] for line in text.splitlines() if line.startswith("#")]
    meta = {k: v for k, _, v in (line.partition(": ") for line in comments)}
    counts = [int(part.split()[-1]) for part in meta["groups"].split(", ")]
    rows = [line for line in text.splitlines() if line and not line.startswith("#")]
    names, body = rows[0].split(","), rows[1:]
    table = np.array([[float(v) for v in row.split(",")] for row in body], dtype=float)
    many = names[0] == "sample"
    if many:
        names, index, table = names[1:], table[:, 0].astype(int), table[:, 1:]
    edges = np.cumsum([0, *counts])
    if edges[-1] != len(names) or table.shape[1] != len(names):
        raise ValueError("the columns do not match the header's groups")
    plain = [n.split(".", 1)[1] if n.startswith(("state.", "control.", "joint.")) else n for n in names]

    def one(part: FloatArray) -> Motion:
        cols = [part[:, edges[i] : edges[i + 1]] for i in range(5)]
        return Motion(
            t=cols[0][:, 0].copy(),
            q=cols[1].copy(),
            u=cols[2].copy(),
            x=cols[3].copy(),
            position=cols[4][:, :3].copy(),
            quaternion=cols[4][:, 3:].copy(),
            state_names=tuple(plain[edges[1] : edges[2]]),
            control_names=tuple(plain[edges[2] : edges[3]]),
            joint_names=tuple(plain[edges[3] : edges[4]]),
            error=float(meta["task error at T"].split()[0]),
            source=meta["problem"],
            interpolation=meta["x(t)"].split(", ", 1)[1].rsplit("; x0 at", 1)[0],
        )

    if not many:
        return one(table)
    return [one(table[index == k]) for k in range(int(index.max()) + 1)]
