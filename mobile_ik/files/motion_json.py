"""The motion file as JSON (``mobile_ik.motion/1``; a path's motions ``mobile_ik.motions/1``) and
the column groups every motion format shares (docs/guide/export.md).

A file written before time laws (no ``duration``, no rate groups) still loads: its motion has
the path's own timing and no rates (None).  Numbers are written with ``repr`` (read back bit for
bit).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..motion import TOOL_COLUMNS, TWIST_COLUMNS, Motion

__all__ = [
    "MOTIONS_FORMAT",
    "MOTION_FORMAT",
    "RATE_GROUPS",
    "UNITS",
    "csv_names",
    "motion_dict",
    "motion_from_dict",
    "motion_json",
]

FloatArray = NDArray[np.float64]

MOTION_FORMAT = "mobile_ik.motion/1"
MOTIONS_FORMAT = "mobile_ik.motions/1"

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
RATE_GROUPS = (
    ("state_rates", "state_rates", "state_rate."),
    ("joint_rates", "joint_rates", "joint_rate."),
    ("joint_accelerations", "joint_accelerations", "joint_acceleration."),
    ("twist", "twist", "twist."),
    ("wheels", "wheels", "wheel."),
)


def group_names(motion: Motion, attribute: str) -> tuple[str, ...]:
    """The column names of a rate group (the states', the joints', the twist's, the wheels')."""
    if attribute == "state_rates":
        return motion.state_names
    if attribute == "twist":
        return TWIST_COLUMNS
    return motion.wheel_names if attribute == "wheels" else motion.joint_names


def timed(motion: Motion) -> bool:
    """Whether the motion carries its path times and rates (every motion this version makes)."""
    return all(getattr(motion, attribute) is not None for _, attribute, _ in RATE_GROUPS) and (
        motion.s is not None
    )


def csv_names(motion: Motion) -> list[str]:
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
    if timed(motion):
        out.append("s")
        for _, attribute, prefix in RATE_GROUPS:
            out += [prefix + n for n in group_names(motion, attribute)]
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
        "columns": csv_names(motion),
        "t": motion.t.tolist(),
        "states": {n: motion.q[:, i].tolist() for i, n in enumerate(motion.state_names)},
        "controls": {n: motion.u[:, i].tolist() for i, n in enumerate(motion.control_names)},
        "joints": {n: motion.x[:, i].tolist() for i, n in enumerate(motion.joint_names)},
        "tool": {
            n: column.tolist()
            for n, column in zip(TOOL_COLUMNS, np.column_stack([motion.position, motion.quaternion]).T)
        },
    }
    if timed(motion):
        assert motion.s is not None
        data["s"] = motion.s.tolist()
        for key, attribute, _ in RATE_GROUPS:
            array = getattr(motion, attribute)
            data[key] = {n: array[:, i].tolist() for i, n in enumerate(group_names(motion, attribute))}
    return data


def motion_json(motions: Motion | Sequence[Motion]) -> str:
    """JSON text of a motion (``mobile_ik.motion/1``) or of a path's (``mobile_ik.motions/1``)."""
    if isinstance(motions, Motion):
        data: dict[str, Any] = motion_dict(motions)
    else:
        data = {"format": MOTIONS_FORMAT, "motions": [motion_dict(m) for m in motions]}
    return json.dumps(data, allow_nan=False) + "\n"


def motion_from_dict(data: dict[str, Any]) -> Motion:
    """The motion of a JSON object written by :func:`motion_dict` (raises KeyError, TypeError,
    ValueError on anything else)."""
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
        rates = {attribute: group(key)[1] for key, attribute, _ in RATE_GROUPS}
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
