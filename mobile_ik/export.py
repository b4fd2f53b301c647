"""``mobile-ik export`` and :func:`export_motion`: the motion of a result or a path result written
as CSV, JSON or ROS 2 YAML (docs/guide/export.md), whole or not at all.

The formats are the file layer's (:mod:`mobile_ik.files.motions`: :mod:`~mobile_ik.files.motion_csv`,
:mod:`~mobile_ik.files.motion_json`, :mod:`~mobile_ik.files.ros2_yaml`); their names are
re-exported here, where they were first.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import MobileIKError, ProblemError, ResultFileError, printable
from .files.motion_csv import motion_csv
from .files.motion_json import MOTION_FORMAT, MOTIONS_FORMAT, motion_dict, motion_json
from .files.motions import FORMATS, load_motions, motion_path, save_motions
from .kinematics import IntegrationError
from .motion import MAX_SAMPLES, Motion, NotVerifiedError, motion, path_motion, path_motions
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
    "motion_json",
    "save_motions",
]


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

    motion_path(out, format)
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

    out, _ = motion_path(out, format)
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
    except (NotVerifiedError, IntegrationError) as exc:  # a motion that cannot be integrated too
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
