"""The result file (JSON, :data:`RESULT_FORMAT`; ``mobile_ik.result/1`` files still load):
a :class:`~mobile_ik.Result` written whole and read back equal, every field checked.

:class:`~mobile_ik.Result`'s ``to_dict``, ``to_json``, ``save``, ``from_dict`` and ``load`` are
thin wrappers of the functions here.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from ..collisions import PLATFORM
from ..errors import ProblemError, ResultFileError
from ..limits import MODES, Violation
from ..obstacles import FOOTPRINT, Clearance
from ..problem import Problem
from ..results import Result, Search
from ..settings import MAX_STARTS, Status
from ..validate import whole_number
from ._common import Reader, finite_or_none, json_text, known_keys, read_json, write_whole
from .problem_toml import problem_json, result_problem

__all__ = [
    "RESULT_FORMAT",
    "RESULT_KEYS",
    "clearance_from_dict",
    "load_result",
    "result_from_dict",
    "result_json",
    "result_to_dict",
    "save_result",
]

#: The format tag of result files written now; ``mobile_ik.result/1`` files still load.
RESULT_FORMAT = "mobile_ik.result/2"


_READABLE_FORMATS = ("mobile_ik.result/1", RESULT_FORMAT)


def result_to_dict(result: Result) -> dict[str, Any]:
    """A JSON-ready dict of a result (format :data:`RESULT_FORMAT`)."""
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
        "clearance": None if result.clearance is None else result.clearance.to_dict(),
        "verified_clearance": None
        if result.verified_clearance is None
        else result.verified_clearance.to_dict(),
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
        "problem": problem_json(result.problem),
        "solver": result.settings.to_dict(),
    }
    return finite_or_none(out)  # type: ignore[no-any-return]


def result_json(result: Result) -> str:
    """The result as JSON text; non-finite numbers are written as ``null``."""
    return json_text(result_to_dict(result))


def save_result(result: Result, path: str | Path) -> None:
    """Write the JSON file whole or not at all (temporary file, then rename)."""
    write_whole(result_json(result), path)


def load_result(path: str | Path) -> Result:
    """Read a result file written by :func:`save_result` (or a ``mobile_ik.result/1`` file)."""
    path = Path(path)
    data = read_json(path)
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
        known_keys(data, RESULT_KEYS)
        problem, settings = result_problem(data, where, folder)
        reader = Reader(data)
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
            # results written before obstacles: none to clear
            clearance=clearance_from_dict(data.get("clearance"), problem),
            verified_clearance=clearance_from_dict(
                data.get("verified_clearance"), problem, "verified_clearance"
            ),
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
    *("limits", "search", "clearance", "verified_clearance", "seconds", "message", "events", "lambda"),
    *("x", "q_final", "manifold_drift"),
    *("final_drift", "repeatable", "error_history", "drift_history", "iterates", "iterate_index"),
    *("problem", "solver"),
)


def _search(value: Any) -> Search | None:
    """A result's ``search`` entry, checked: None, or what the level search did."""

    if value is None:
        return None
    names = {f.name for f in dataclasses.fields(Search)}
    # results written before batches continued answers have no origin
    if not isinstance(value, dict) or not names - {"origin"} <= set(value) <= names:
        keys = ", ".join(f.name for f in dataclasses.fields(Search))
        raise ProblemError(f"must be null or a table with the keys {keys}", key="search")
    reader = Reader(value)
    numbers = [
        whole_number(value[key], f"search.{key}", minimum=0, at_most=MAX_STARTS)
        for key in ("starts", "solutions", "budget")
    ]
    origin = value.get("origin")
    if origin is not None:
        origin = whole_number(origin, "search.origin", minimum=0)
    if not isinstance(value["reason"], str) or len(value["reason"]) > 1000:
        raise ProblemError("must be a line of text", key="search.reason")
    distance = reader.optional_real("distance")
    if distance is not None and not (math.isfinite(distance) and distance >= 0.0):
        raise ProblemError("must be null or a number ≥ 0", key="search.distance", value=distance)
    return Search(numbers[0], numbers[1], numbers[2], distance, value["reason"], origin)


#: The most instants a clearance may say it checked (the solver's and verify's samples are far fewer).
MAX_CLEARANCE_SAMPLES = 10**7


def clearance_from_dict(value: Any, problem: Problem, key: str = "clearance") -> Clearance | None:
    """A result's ``clearance`` (or ``verified_clearance``) entry, checked: None, or the table of
    :meth:`Clearance.to_dict <mobile_ik.Clearance.to_dict>` for an obstacle of ``problem`` at a
    time within its horizon (a null distance reads as NaN, as it was written).

    Raises:
        ProblemError: naming ``key.field`` and its value.
    """
    if value is None:
        return None
    fields = [f.name for f in dataclasses.fields(Clearance)]
    required = [name for name in fields if name not in ("body", "other")]  # without them: the footprint's
    if not isinstance(value, dict) or not set(required) <= set(value) or not set(value) <= set(fields):
        reason = f"must be null or a table with the keys {', '.join(required)}"
        raise ProblemError(reason, key=key, value=value)
    count = len(problem.obstacles)
    if not count and not problem.collides:
        raise ProblemError("must be null: the problem has no obstacles", key=key, value=value)
    reader = Reader(value)
    try:
        distance = reader.real("distance")
        time = reader.real("time")
        point = reader.finite("point", 2)
    except ProblemError as exc:
        raise exc.rekeyed(under=key) from None
    horizon = problem.basis.horizon
    if not 0.0 <= time <= horizon:
        raise ProblemError(f"must be a time in [0, {horizon:g}] s", key=f"{key}.time", value=value["time"])
    body, other = value.get("body", FOOTPRINT), value.get("other")
    names = {FOOTPRINT, PLATFORM, *(f.name for f in problem.arm.model.frames)}
    for name, where in ((body, "body"), (other, "other")):
        if not (name is None and where == "other") and name not in names:
            raise ProblemError("must name a body of the robot", key=f"{key}.{where}", value=name)
    lowest = -1 if other is not None else 0
    obstacle = whole_number(
        value["obstacle"], f"{key}.obstacle", minimum=lowest, at_most=max(count - 1, lowest)
    )
    samples = whole_number(value["samples"], f"{key}.samples", minimum=1, at_most=MAX_CLEARANCE_SAMPLES)
    return Clearance(distance, obstacle, time, (float(point[0]), float(point[1])), samples, body, other)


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
        reader = Reader(item)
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
