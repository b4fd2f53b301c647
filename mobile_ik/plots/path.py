"""The figure of a path result: the task error and the drift at every sample, and the gap after
each lap of a closed path (:func:`path_figure`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..paths import PathResult
from ._common import (
    _PLATFORM_COLOR,
    _TARGET_COLOR,
    _TOOL_COLOR,
    _label_panels,
    _new_figure,
    _note_panel,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


#: The ``gid`` of each artist :func:`path_figure` draws (``{l}``: lap, from 1).
PATH_GIDS = {
    "panels": "panel:path-error, panel:drift, panel:gaps (the Axes)",
    "path-error": "path-error (a Line2D: sample, error), tolerance",
    "drift": "drift (a Line2D: sample, ‖H(z) − c‖∞), repeatable (the 1e-9 line)",
    "laps": "lap:error:{l}, lap:drift:{l} (a vertical line at the sample ending lap l)",
    "gaps": "lap-gap:{l} (a bar: height ‖z after lap l − z at the start‖∞), gaps-note (open path)",
}


def path_figure(result: PathResult, *, title: str | None = None) -> Figure:
    """The task error and the drift at every sample of a path and, if it is closed, the gap per lap.

    Panels: (a) ``|K(z) − y_d|`` per sample (log scale) with the solver tolerance; (b) the
    drift ``‖H(z) − c‖∞`` from the first point's invariant level ``c`` per sample (log
    scale; a repeatable inverse stays below 1e-9); (c) the gap ``‖z − z(start)‖∞`` after
    each lap (bars, log scale), which a non-repeatable inverse grows lap after lap.  Lap
    ends are marked in (a) and (b).

    Args:
        result: a path result (from :func:`mobile_ik.follow` or :meth:`mobile_ik.PathResult.load`).
        title: the figure title; default: the algorithm, the path and how it ended.

    Returns:
        A :class:`matplotlib.figure.Figure` (not registered with pyplot) with an Agg canvas;
        its Axes and artists carry the gids listed in :data:`PATH_GIDS`.
    """
    fig = _new_figure(9.0, 9.0)
    ax_error, ax_drift, ax_gaps = fig.subplots(3, 1)
    samples = np.arange(len(result.statuses))
    errors = np.asarray(result.errors, dtype=float)
    ax_error.semilogy(
        samples, errors, color="black", lw=1.3, marker=".", ms=3, label="|K(z) − y_d|", gid="path-error"
    )
    tolerance = result.settings.tolerance
    ax_error.axhline(
        tolerance, color=_TARGET_COLOR, lw=1.0, ls="--", label=f"tolerance {tolerance:g}", gid="tolerance"
    )
    ax_error.set_ylabel("task-space error")
    ax_error.set_title(f"task-space error per sample (max {result.max_error:.3g})")
    drift = np.asarray(result.drift, dtype=float)
    ax_drift.semilogy(
        samples, drift, color=_PLATFORM_COLOR, lw=1.3, marker=".", ms=3, label="‖H(z) − c‖∞", gid="drift"
    )
    ax_drift.axhline(1e-9, color="0.4", lw=0.9, ls=":", label="repeatable (1e-9)", gid="repeatable")
    ax_drift.set_ylabel("drift from c = H(z0)")
    ax_drift.set_title(f"drift from the first point's invariant level (max {float(np.max(drift)):.3g})")
    for ax, panel in ((ax_error, "error"), (ax_drift, "drift")):
        if result.closed:
            for lap in range(1, result.laps + 1):
                ax.axvline(lap * result.samples, color="0.6", lw=0.8, ls="-.", gid=f"lap:{panel}:{lap}")
        ax.set_xlabel("sample")
        ax.set_xlim(0, max(1, len(samples) - 1))
        ax.legend(loc="best", fontsize=8.5)
    _gaps_panel(ax_gaps, result)
    _label_panels((ax_error, ax_drift, ax_gaps), ("path-error", "drift", "gaps"))
    if title is None:
        gap = "" if result.gap is None else f", gap {result.gap:.3g}"
        title = (
            f"{result.algorithm}: {result.status.value}, {result.samples} samples per lap × "
            f"{result.laps} lap{'s' if result.laps > 1 else ''}{gap}"
        )
    fig.suptitle(title, fontsize=12)
    return fig


def _gaps_panel(ax: Axes, result: PathResult) -> None:
    if not result.closed:
        _note_panel(ax, "an open path: no gap", "gaps-note", "gap per lap (not available)")
        return
    gaps = np.asarray(result.lap_gaps, dtype=float)
    laps = np.arange(1, gaps.size + 1)
    bars = ax.bar(laps, np.maximum(gaps, 1e-300), color=_TOOL_COLOR, width=0.6, log=True)
    for lap, bar, gap in zip(laps, bars.patches, gaps):
        bar.set_gid(f"lap-gap:{lap}")
        ax.annotate(
            f"{gap:.3g}",
            (bar.get_x() + bar.get_width() / 2, bar.get_height()),
            ha="center",
            va="bottom",
            fontsize=8.5,
        )
    finite = gaps[gaps > 0]
    if finite.size:
        ax.set_ylim(float(finite.min()) / 10.0, float(finite.max()) * 10.0)
    ax.set_xticks(laps)
    ax.set_xlabel("lap")
    ax.set_ylabel("‖z − z(start)‖∞")
    ax.set_title("gap to the start after each lap")
