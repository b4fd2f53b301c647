"""The motion file as CSV: comment lines starting with ``#`` (the format, the problem, the
sampling, the time law and duration, how each group of columns was computed, the units, the
groups, the check), then one header row of column names, then one row a sample::

    t, <state names>, <control names>, <joint names>,
    tool_x, tool_y, tool_z, tool_qx, tool_qy, tool_qz, tool_qw,
    s, state_rate.<state>…, joint_rate.<joint>…, joint_acceleration.<joint>…,
    twist.forward, twist.lateral, twist.yaw_rate, wheel.<name>…

The header is RFC 4180 CSV: a name holding a comma or a quote is quoted; a name holding a
control or line-breaking character is refused (it could forge a row).  A path's motions have a
leading ``sample`` column.  A file written before time laws still loads.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MobileIKError, printable
from ..kinematics import VERIFY_TOLERANCE
from ..motion import CHECK_TOLERANCE, INTERPOLATION, TOOL_COLUMNS, Motion
from ..timing import TIME_LAWS
from .motion_json import MOTION_FORMAT, MOTIONS_FORMAT, RATE_GROUPS, UNITS, csv_names, group_names, timed

__all__ = ["motion_csv", "motion_from_csv"]

FloatArray = NDArray[np.float64]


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
    if timed(motion):
        out.append(("s", 1))
        out += [(key, len(group_names(motion, attribute))) for key, attribute, _ in RATE_GROUPS]
    return out


def _table(motion: Motion) -> FloatArray:
    """Every column of the CSV, in its order."""
    if not timed(motion) or motion.s is None:
        return motion.table()
    rates = [getattr(motion, attribute) for _, attribute, _ in RATE_GROUPS]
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
    names = (["sample"] if many else []) + csv_names(first)
    for name in names:
        if printable(name) != name:
            raise MobileIKError(f"the column name '{printable(name)}' holds a control character")
    csv.writer(out, lineterminator="\n").writerow(names)
    for k, item in enumerate(items):
        prefix = f"{k}," if many else ""
        for row in _table(item):
            out.write(prefix + _row(row) + "\n")
    return out.getvalue()


#: The prefix of a CSV group's names: always for the rate groups, where two groups share a name
#: for the others.
_PREFIXES = {"states": "state.", "controls": "control.", "joints": "joint."}
_PREFIXES.update({key: prefix for key, _, prefix in RATE_GROUPS})


def motion_from_csv(text: str) -> Motion | list[Motion]:
    """The motion (or a path's motions) of a CSV text written by :func:`motion_csv` (raises
    KeyError, ValueError, IndexError on anything else)."""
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
            rates = {attribute: cols(key) for key, attribute, _ in RATE_GROUPS}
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
