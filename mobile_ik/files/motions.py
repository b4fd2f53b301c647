"""A motion file by its suffix or format: CSV (:mod:`.motion_csv`), JSON (:mod:`.motion_json`) or
ROS 2 YAML (:mod:`.ros2_yaml`), written whole or not at all, read back (CSV, JSON)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from .._io import atomic_writer
from ..errors import MobileIKError, ResultFileError, printable
from ..motion import Motion
from .motion_csv import motion_csv, motion_from_csv
from .motion_json import MOTIONS_FORMAT, motion_from_dict, motion_json

__all__ = ["FORMATS", "load_motions", "motion_path", "save_motions"]

#: The formats ``mobile-ik export --format`` writes, and the suffixes each takes.
FORMATS = {"csv": (".csv",), "json": (".json",), "ros2-yaml": (".yaml", ".yml")}


def save_motions(motions: Motion | Sequence[Motion], path: str | Path, *, format: str | None = None) -> None:
    """Write a motion (or a path's motions) as CSV, JSON or ROS 2 YAML (``format``, default by
    the suffix), whole or not at all.

    Raises:
        MobileIKError: a suffix that is not the format's, a name that cannot be written, or a
            path that cannot be written (one line naming it); nothing is written.
    """
    path, kind = motion_path(path, format)
    try:
        if kind == "ros2-yaml":
            from .ros2_yaml import ros2_yaml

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


def motion_path(path: str | Path, format: str | None) -> tuple[Path, str]:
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
            return motion_from_csv(text)
        data = json.loads(text)
        if isinstance(data, dict) and data.get("format") == MOTIONS_FORMAT:
            return [motion_from_dict(item) for item in data["motions"]]
        return motion_from_dict(data)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ResultFileError(f"{printable(path)}: not a mobile_ik motion file ({printable(exc)})") from None
