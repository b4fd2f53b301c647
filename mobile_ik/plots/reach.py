"""The figure of a reachability map: where the solves of a grid of targets converged, their
iterations and final drift, with the platform at its start (:func:`reach_figure`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..reach import ReachabilityMap
from ._common import (
    _label_panels,
    _new_figure,
    _start_pose,
    _vec,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = NDArray[np.float64]


#: The ``gid`` of each artist :func:`reach_figure` draws (``{panel}``: ``success``,
#: ``iterations`` or ``drift``; ``{name}``: a visual part of the platform).
REACH_GIDS = {
    "panels": "panel:success, panel:iterations, panel:drift (the Axes)",
    "maps": "reach:{panel} (a QuadMesh over the grid's cells; its array is ny × nx, rows y: "
    "success 0 not converged, 1 converged, 2 repeatable; iterations and final drift of the converged "
    "points, the others masked)",
    "start": "start:{panel}:part:{name} (the platform at q0 flattened to the plane, a Polygon), "
    "start:{panel}:base (the arm base, a Line2D)",
    "obstacles": "obstacle:{panel}:{k} (obstacle k: a Circle or a Rectangle), start:{panel}:footprint "
    "(the footprint at q0, a Circle), with obstacles only",
}


_REACH_COLORS = ("#d9d9d9", "#9ecae1", "#08519c")  # not converged, converged, repeatable


_FAILED_COLOR = "#eeeeee"


def reach_figure(reach: ReachabilityMap, *, title: str | None = None) -> Figure:
    """Where the solves of a grid converged, in how many iterations, and how repeatably.

    Panels over the grid's cells (x right, y up, world frame), each with the platform at its
    start ``q0`` drawn by its plugin's visual parts flattened to the plane: (a) the outcome:
    not converged, converged, converged and repeatable (``final_drift ≤ 1e-9``); (b) the
    iterations and (c) the final drift ``‖H(z) − H(z0)‖∞`` (log scale) of the points that
    converged, the others light grey.

    Args:
        reach: a reachability map (from :func:`mobile_ik.reachability`).
        title: the figure title; default: the platform, the start, the algorithm and the counts.

    Returns:
        A :class:`matplotlib.figure.Figure` (not registered with pyplot) with an Agg canvas;
        its Axes and artists carry the gids listed in :data:`REACH_GIDS`.
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm

    fig = _new_figure(15.0, 5.4)
    ax_success, ax_iterations, ax_drift = fig.subplots(1, 3)
    xe, ye = _cell_edges(reach.xs), _cell_edges(reach.ys)
    outcome = reach.success.astype(int) + reach.repeatable.astype(int)
    cmap = ListedColormap(_REACH_COLORS)
    mesh = ax_success.pcolormesh(
        xe, ye, outcome, cmap=cmap, norm=BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N), gid="reach:success"
    )
    bar = fig.colorbar(mesh, ax=ax_success, ticks=[0, 1, 2], shrink=0.85)
    bar.ax.set_yticklabels(["not converged", "converged", "repeatable"])
    converged, repeatable = int(reach.success.sum()), int(reach.repeatable.sum())
    ax_success.set_title(f"outcome: {converged} of {reach.success.size} converged, {repeatable} repeatable")

    failed = ~reach.success
    iterations = np.ma.masked_array(reach.iterations.astype(float), mask=failed)
    mesh = ax_iterations.pcolormesh(xe, ye, iterations, cmap=_with_bad("viridis"), gid="reach:iterations")
    fig.colorbar(mesh, ax=ax_iterations, shrink=0.85, label="iterations")
    ax_iterations.set_title("iterations (converged points)")

    drift = np.ma.masked_array(
        np.maximum(reach.final_drift, 1e-16), mask=failed | ~np.isfinite(reach.final_drift)
    )
    shown = drift.compressed()
    norm = (
        LogNorm(float(shown.min()), max(float(shown.max()), float(shown.min()) * 10.0))
        if shown.size
        else None
    )
    mesh = ax_drift.pcolormesh(xe, ye, drift, cmap=_with_bad("magma_r"), norm=norm, gid="reach:drift")
    fig.colorbar(mesh, ax=ax_drift, shrink=0.85, label="‖H(z) − H(z0)‖∞")
    ax_drift.set_title("final drift (converged points; repeatable ≤ 1e-9)")

    panels = (ax_success, ax_iterations, ax_drift)
    for ax, panel in zip(panels, ("success", "iterations", "drift")):
        _start_pose(ax, reach.problem, panel)
        ax.set_xlabel("target x")
        ax.set_ylabel("target y")
        ax.set_aspect("equal", adjustable="datalim")
    _label_panels(panels, ("success", "iterations", "drift"))
    if title is None:
        problem = reach.problem
        title = (
            f"{problem.platform.name} + arm from q0 = {_vec(problem.q0)}, targets at z = {reach.z:g} "
            f"({reach.algorithm}): {converged} of {reach.success.size} converged, {repeatable} repeatable"
        )
    fig.suptitle(title, fontsize=12)
    return fig


def _cell_edges(centres: FloatArray) -> FloatArray:
    """Edges of the cells around evenly spaced ``centres`` (one centre: a unit-wide cell)."""
    step = float(centres[1] - centres[0]) if centres.size > 1 else 1.0
    return np.append(centres - step / 2.0, centres[-1] + step / 2.0)


def _with_bad(name: str) -> Any:
    """The colormap ``name`` drawing masked cells (the points that did not converge) light grey."""
    from matplotlib import colormaps

    return colormaps[name].with_extremes(bad=_FAILED_COLOR)
