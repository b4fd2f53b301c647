"""The text a command prints: the summary of a result, of a path result, of a batch and of a
reachability map, and the self-overwriting progress line of a solve on a terminal."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import printable

if TYPE_CHECKING:
    import numpy as np

    from ..obstacles import Clearance
    from ..paths import PathResult
    from ..results import Result


def _fmt(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.10g}" for v in values) + "]"


def _summary(result: Result) -> str:
    verified = "not run" if result.verified_error is None else f"{result.verified_error:.6g}"
    lines = [
        f"status:         {result.status.value} ({printable(result.message)})",
        f"iterations:     {result.iterations}",
        f"error:          {result.error:.6g}",
        f"verified error: {verified}  (SciPy DOP853, rtol = atol = 1e-13)",
        *_pose_lines(result),
        f"lambda:         {_fmt(result.lam)}",
        f"x:              {_fmt(result.x)}",
        f"q(T):           {_fmt(result.q_final)}",
        f"final drift:    {result.final_drift:.6g}  (|H(z) - H(z0)| at the solution: "
        f"{'repeatable' if result.repeatable else 'not repeatable'})",
        f"manifold drift: {result.manifold_drift:.6g}  (max |H(z) - H(z0)| over the iterates)",
        *_limit_lines(result),
        *_clearance_lines(result),
        f"solve time:     {result.seconds:.4f} s",
    ]
    lines += [f"note:           {printable(event)}" for event in result.events[:5]]
    if len(result.events) > 5:
        lines.append(f"note:           … and {len(result.events) - 5} more events")
    return "\n".join(lines)


def _pose_lines(result: Result) -> list[str]:
    """The position and orientation errors of a pose task, each with its re-check."""
    if result.orientation_error is None:
        return []

    def checked(value: float | None) -> str:
        return "" if value is None else f"  (verified {value:.6g})"

    return [
        f"position:       {result.position_error:.6g} m{checked(result.verified_position_error)}",
        f"orientation:    {result.orientation_error:.6g} rad{checked(result.verified_orientation_error)}",
    ]


def _limit_lines(result: Result) -> list[str]:
    """What is outside the joint limits or the platform's state bounds (limits = ignore: nothing)."""
    mode = result.limits_mode
    if mode == "ignore":
        return [f"limits:         not checked (limits = {mode})"]
    if not result.limits:
        return [f"limits:         all within (limits = {mode})"]
    return [f"limits:         {printable(str(violation))}" for violation in result.limits]


def _clearance_lines(result: Result) -> list[str]:
    """Where the problem has obstacles: the footprint's clearance over the motion, and its
    re-check by verification (nothing without obstacles)."""
    shapes = result.problem.obstacles
    if not shapes:
        return []

    def line(found: Clearance | None, missing: str) -> str:
        if found is None:
            return missing
        return f"{printable(found.describe(shapes))}  ({found.samples} samples)"

    return [
        f"obstacles:      {len(shapes)} (footprint radius {result.problem.footprint:g} m)",
        f"clearance:      {line(result.clearance, 'not computed')}",
        f"verified:       {line(result.verified_clearance, 'not run')}",
    ]


class ProgressLine:
    """Iteration and error on one self-overwriting line, once a solve has run ``delay`` seconds.

    Only for a terminal: :meth:`for_stream` gives None for a pipe or a file, so JSON on
    stdout and logs on stderr never mix with it.
    """

    def __init__(
        self,
        stream: TextIO,
        *,
        delay: float = 1.0,
        interval: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream
        self.delay = delay
        self.interval = interval
        self.clock = clock
        self.start = clock()
        self.last = -float("inf")
        self.shown = False

    @classmethod
    def for_stream(cls, stream: TextIO) -> ProgressLine | None:
        """A progress line on ``stream`` if it is a terminal, else None."""
        return cls(stream) if stream.isatty() else None

    def __call__(self, iteration: int, error: float) -> None:
        self.show(lambda: f"iteration {iteration:6d}  error {error:.3e}")

    def samples(self, done: int, total: int) -> None:
        """Path following's progress (:data:`mobile_ik.paths.PathProgress`)."""
        self.show(lambda: f"sample {done:5d} of {total}")

    def show(self, text: Callable[[], str]) -> None:
        """Overwrite the line with ``text()`` (made only when it is shown)."""
        now = self.clock()
        if now - self.start < self.delay or now - self.last < self.interval:
            return
        self.last = now
        self.shown = True
        self.stream.write(f"\r{text()}")
        self.stream.flush()

    def close(self) -> None:
        """Erase the line if anything was shown."""
        if self.shown:
            self.stream.write("\r" + " " * 40 + "\r")
            self.stream.flush()


def _path_summary(result: PathResult) -> str:
    import numpy as np

    from ..results import Status

    count = len(result.statuses)
    failed = [k for k, s in enumerate(result.statuses) if s is not Status.CONVERGED]
    how = (
        "every sample converged"
        if not failed
        else f"first at sample {failed[0]}; {len(failed)} of {count} samples did not converge"
    )
    shape = f"{result.samples} per lap, {result.laps} lap{'s' if result.laps > 1 else ''}, {count} solves"
    gap = "open path" if result.gap is None else f"{result.gap:.6g}  (max |z(end) - z(start)|)"
    lap_gaps = "[" + ", ".join(f"{g:.6g}" for g in result.lap_gaps) + "]"
    lines = [
        f"status:     {result.status.value} ({how})",
        f"algorithm:  {printable(result.algorithm)}",
        f"samples:    {shape}{', closed' if result.closed else ''}",
        f"gap:        {gap}",
        f"lap gaps:   {lap_gaps if result.closed else 'open path'}  (after each lap, from the start)",
        f"max error:  {result.max_error:.6g}",
        f"max drift:  {float(np.max(result.drift)):.6g}  (max |H(z) - c|, c = H(z0))",
        f"solve time: {result.seconds:.4f} s",
    ]
    return "\n".join(lines)


def _reach_summary(found: Any) -> str:
    from collections import Counter

    count = found.success.size
    converged, repeatable = int(found.success.sum()), int(found.repeatable.sum())
    failures = Counter(str(s) for s, ok in zip(found.status.ravel(), found.success.ravel()) if not ok)
    lines = [
        f"grid:       {found.grid.nx} × {found.grid.ny} targets at z = {found.z:g} "
        f"(x {found.grid.x0:g} to {found.grid.x1:g}, y {found.grid.y0:g} to {found.grid.y1:g})",
        f"algorithm:  {printable(found.algorithm)}",
        f"converged:  {converged} of {count} ({100 * converged / count:.1f} %), {repeatable} repeatable",
        f"wall time:  {found.seconds:.3g} s",
    ]
    if failures:
        lines.append("failures:   " + ", ".join(f"{k} {n}" for k, n in failures.most_common()))
    return "\n".join(lines)


def _batch_summary(results: list[Result], wall: float, *, verified: bool = True) -> str:
    from collections import Counter

    import numpy as np

    count = len(results)
    converged = sum(r.converged for r in results)
    median = float(np.median([r.seconds for r in results])) * 1e3
    failures = Counter(r.status.value for r in results if not r.converged)
    lines = [
        f"batch: {converged} of {count} inputs converged ({100 * converged / count:.1f} %)",
        f"median solve time: {median:.3g} ms; wall time {wall:.3g} s ({count / wall:.4g} solves/s)",
        "every result re-checked by an independent integration"
        if verified
        else "results not re-checked (--no-verify): their verified errors are null",
    ]
    repeatable = sum(r.converged and r.repeatable for r in results)
    continued = sum(r.search is not None and r.search.origin is not None for r in results)
    lines.append(
        f"repeatable: {repeatable}; found by continuation from a neighbour on the start's level: {continued}"
    )
    if failures:
        lines.append("failures by status: " + ", ".join(f"{k} {n}" for k, n in failures.most_common()))
    return "\n".join(lines)
