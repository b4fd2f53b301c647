"""Paper-style plots of a solve result (the four panels of the paper's Figs. 2 and 3), and of
a path result.

:func:`figure` draws, for a :class:`~mobile_ik.Result`:

(a) the platform path in the plane with the platform at the start and at the end drawn by
    its plugin's visual parts flattened to the plane, the tool path ``y(t)`` (x-y projection) and the target;
(b) the task-space error ``|K(z) − y_d|`` against iterations, on a log scale;
(c) the controls ``u(t) = P(t) λ`` of the solution over ``[0, T]``;
(d) the invariants ``x_{j_i} λ^i`` of a map that declares them products (the hyperbolic map,
    eq. 7: :class:`~mobile_ik.maps.ProductInvariants`) against iterations, one
    line per coefficient, so that the drift of the iterates from the invariant manifold
    ``x_{j_i} λ^i = c_i`` is visible (for another map: ``H(z)``).

:func:`path_figure` draws, for a :class:`~mobile_ik.PathResult`, the task error and the
drift ``‖H(z) − c‖∞`` at every sample and, for a closed path, the gap after each lap.

:func:`reach_figure` draws, for a :class:`~mobile_ik.ReachabilityMap`, where the solves of a
grid of targets converged, their iterations and their final drift, with the platform at its start.

:func:`save` writes any of these figures as PNG, SVG or PDF, whole or not at all.

matplotlib is imported inside the functions, so ``import mobile_ik`` does not load it.
Every artist a test may look for carries a ``gid`` (see :data:`GIDS`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer
from .errors import MobileIKError
from .kinematics import simulate
from .maps import ProductInvariants
from .paths import PathResult
from .reach import ReachabilityMap
from .results import Result
from .visuals import footprints

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "FORMATS",
    "GIDS",
    "PATH_GIDS",
    "REACH_GIDS",
    "PlotFormatError",
    "figure",
    "invariants",
    "path_figure",
    "reach_figure",
    "save",
]

FloatArray = NDArray[np.float64]

#: File formats :func:`save` writes, by (lower-case) extension.
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}

#: The ``gid`` of each artist :func:`figure` draws (``{i}``: control, ``{k}``: coefficient,
#: ``{r}``: row of ``H``, ``{which}``: ``start`` or ``final``).
GIDS = {
    "panels": "panel:path, panel:error, panel:controls, panel:invariants (the Axes)",
    "path": "platform-path, tool-path, target, pose:{which} (the arm base, a Line2D), "
    "part:{which}:{name} (each visual part of the platform flattened to the plane, a Polygon), arm:{which}",
    "error": "error, tolerance",
    "controls": "control:{i}",
    "invariants": "invariant:{i}:{k} (hyperbolic), invariant:{r} (another map), invariants-note",
}

#: The ``gid`` of each artist :func:`path_figure` draws (``{l}``: lap, from 1).
PATH_GIDS = {
    "panels": "panel:path-error, panel:drift, panel:gaps (the Axes)",
    "path-error": "path-error (a Line2D: sample, error), tolerance",
    "drift": "drift (a Line2D: sample, ‖H(z) − c‖∞), repeatable (the 1e-9 line)",
    "laps": "lap:error:{l}, lap:drift:{l} (a vertical line at the sample ending lap l)",
    "gaps": "lap-gap:{l} (a bar: height ‖z after lap l − z at the start‖∞), gaps-note (open path)",
}

#: The ``gid`` of each artist :func:`reach_figure` draws (``{panel}``: ``success``,
#: ``iterations`` or ``drift``; ``{name}``: a visual part of the platform).
REACH_GIDS = {
    "panels": "panel:success, panel:iterations, panel:drift (the Axes)",
    "maps": "reach:{panel} (a QuadMesh over the grid's cells; its array is ny × nx, rows y: "
    "success 0 not converged, 1 converged, 2 repeatable; iterations and final drift of the converged "
    "points, the others masked)",
    "start": "start:{panel}:part:{name} (the platform at q0 flattened to the plane, a Polygon), "
    "start:{panel}:base (the arm base, a Line2D)",
}

#: Samples of ``[0, T]`` for the paths and the controls.
SAMPLES = 401

_PLATFORM_COLOR = "#1f4e9c"
_TOOL_COLOR = "#d2691e"
_TARGET_COLOR = "#c0143c"


class PlotFormatError(MobileIKError, ValueError):
    """A figure file name whose extension is not one of :data:`FORMATS`."""


def _new_figure(width: float, height: float) -> Figure:
    """A constrained-layout figure of ``width`` × ``height`` inches with an Agg canvas, not
    registered with pyplot (matplotlib imported here, on use)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure(result: Result, *, title: str | None = None, samples: int = SAMPLES) -> Figure:
    """The four panels of the paper's Figs. 2 and 3 for a result.

    Paths and controls come from an independent integration (:func:`mobile_ik.trajectory`),
    the error and the invariants from the result's iterates.

    Args:
        result: a solve result (from :func:`mobile_ik.solve` or :meth:`mobile_ik.Result.load`).
        title: the figure title; default two lines: the platform, ``q0``, the harmonics and the
            algorithm, then how the solve ended.
        samples: number of evenly spaced times in ``[0, T]`` for the paths and controls.

    Returns:
        A :class:`matplotlib.figure.Figure` (not registered with pyplot) with an Agg canvas;
        its Axes and artists carry the gids listed in :data:`GIDS`.

    Raises:
        ResultFileError: the result's problem cannot be rebuilt or re-integrated.
    """
    problem = result.problem
    platform, basis = problem.platform, problem.basis
    fig = _new_figure(11.0, 8.6)
    axes = fig.subplots(2, 2)
    ax_path, ax_error, ax_controls, ax_inv = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]

    t, q, y = simulate(problem, result.z, int(samples))
    _path_panel(ax_path, result, q, y)
    _error_panel(ax_error, result)
    _controls_panel(ax_controls, result, platform, basis, t)
    _invariants_panel(ax_inv, result)

    _label_panels((ax_path, ax_error, ax_controls, ax_inv), ("path", "error", "controls", "invariants"))
    fig.suptitle(title if title is not None else _default_title(result, platform, basis), fontsize=12)
    return fig


def save(
    result: Result | PathResult | ReachabilityMap,
    path: str | Path,
    *,
    title: str | None = None,
    dpi: float = 110.0,
) -> Path:
    """Write :func:`figure` of a result (:func:`path_figure` of a path result,
    :func:`reach_figure` of a reachability map) to ``path``, whole or not at all.

    The format follows the extension (``.png``, ``.svg``, ``.pdf``); the file is written to a
    temporary file in the same folder and renamed over ``path`` (``os.replace``).

    Args:
        result: a solve result, a path result or a reachability map.
        path: the file to write.
        title: passed to the figure function.
        dpi: resolution of a PNG, in dots per inch.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        PlotFormatError: the extension is not one of :data:`FORMATS`.
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        known = ", ".join(FORMATS)
        raise PlotFormatError(f"{path}: unknown figure format '{path.suffix}' (use {known})")
    if isinstance(result, ReachabilityMap):
        fig = reach_figure(result, title=title)
    else:
        fig = (
            path_figure(result, title=title)
            if isinstance(result, PathResult)
            else figure(result, title=title)
        )
    with atomic_writer(path) as fh:
        fig.savefig(fh, format=fmt, dpi=dpi, metadata=_metadata(fmt))
    return path


def invariants(result: Result) -> tuple[list[str], FloatArray] | None:
    """The quantities panel (d) plots, per iterate.

    For the hyperbolic map, ``x_{j_i} λ^i_k`` for every control i and coefficient k (the
    invariant manifold of eq. 17 is ``x_{j_i} λ^i = c_i``); for another map, ``H(z)``.

    Args:
        result: a solve result.

    Returns:
        ``(keys, values)``: ``keys[c]`` is ``"i:k"`` (hyperbolic) or ``"r"`` (row of H) and
        becomes the gid ``invariant:<key>``; ``values`` has shape (iterations + 1, len(keys)).
        None when the result has no map (a map object that declared no spec, read back
        from a file).
    """
    found = _invariants(result)
    return None if found is None else (found[0], found[2])


# -- panel (a): paths and outlines -------------------------------------------------------------
def _path_panel(ax: Axes, result: Result, q: FloatArray, y: FloatArray) -> None:
    """The mount path, the tool path, the target, and the platform at ``q0`` and ``q(T)``."""
    from matplotlib.patches import Polygon

    problem = result.problem
    platform = problem.platform
    poses = np.array([platform.mount_pose(qi) for qi in q], dtype=float)
    ax.plot(
        poses[:, 0], poses[:, 1], color=_PLATFORM_COLOR, lw=1.8, label="platform path", gid="platform-path"
    )
    ax.plot(y[:, 0], y[:, 1], color=_TOOL_COLOR, lw=1.6, ls="--", label="tool path y(t)", gid="tool-path")
    target = problem.target
    ax.plot(
        [target[0]],
        [target[1]],
        ls="none",
        marker="*",
        ms=14,
        color=_TARGET_COLOR,
        mec="white",
        mew=0.6,
        label=f"target y_d = {_vec(target)}",
        gid="target",
        zorder=6,
    )
    for which, qi, yi, alpha in (("start", q[0], y[0], 0.55), ("final", result.q_final, y[-1], 0.9)):
        for n, (part, outline) in enumerate(footprints(platform, qi)):
            ax.add_patch(
                Polygon(
                    outline,
                    closed=True,
                    fc=part.colour[:3],
                    ec=_PLATFORM_COLOR,
                    lw=0.8,
                    alpha=alpha,
                    zorder=3 + n / 100,
                    gid=f"part:{which}:{part.name}",
                    label=("start pose q0" if which == "start" else "final pose q(T)") if n == 0 else None,
                )
            )
        base = problem.manipulator.base_transform(qi)[:2, 3]
        ax.plot(
            [base[0]], [base[1]], ls="none", marker="o", ms=3.5, color="black", zorder=5, gid=f"pose:{which}"
        )
        ax.plot(
            [base[0], yi[0]],
            [base[1], yi[1]],
            color="0.35",
            lw=1.0,
            ls=":",
            zorder=4,
            gid=f"arm:{which}",
            label="arm (x-y projection) at t = 0, T" if which == "start" else None,
        )

    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("platform and tool paths")
    ax.legend(loc="best", fontsize=8.5, framealpha=0.9)


# -- panel (b): error --------------------------------------------------------------------------
def _error_panel(ax: Axes, result: Result) -> None:
    errors = np.asarray(result.error_history, dtype=float)
    its = np.arange(errors.size)
    ax.semilogy(
        its,
        errors,
        color="black",
        lw=1.5,
        marker="." if errors.size <= 80 else None,
        ms=4,
        label="|K(z) − y_d|",
        gid="error",
    )
    tolerance = result.settings.tolerance
    if tolerance:
        ax.axhline(
            float(tolerance),
            color=_TARGET_COLOR,
            lw=1.0,
            ls="--",
            label=f"tolerance {tolerance:g}",
            gid="tolerance",
        )
    ax.set_xlabel("iteration")
    ax.set_ylabel("task-space error")
    ax.set_title(f"task-space error ({result.iterations} iterations, final {result.error:.3g})")
    ax.set_xlim(0, max(1, errors.size - 1))
    ax.legend(loc="upper right", fontsize=8.5)


# -- panel (c): controls -----------------------------------------------------------------------
def _controls_panel(ax: Axes, result: Result, platform: Any, basis: Any, t: FloatArray) -> None:
    u = basis.controls(result.lam, t)
    names = tuple(platform.controls) or tuple(f"u{i + 1}" for i in range(basis.m))
    for i in range(basis.m):
        ax.plot(t, u[:, i], lw=1.8, label=f"u{i + 1} = {names[i]}", gid=f"control:{i}")
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.set_xlim(0.0, basis.horizon)
    ax.set_xlabel("t")
    ax.set_ylabel("u(t)")
    ax.set_title(f"controls of the solution, s = {_vec(basis.harmonics, '{:d}')}")
    ax.legend(loc="best", fontsize=8.5)


# -- panel (d): invariants ---------------------------------------------------------------------
def _invariants_panel(ax: Axes, result: Result) -> None:
    found = _invariants(result)
    if found is None:
        text = "the result's map declared no spec:\nits invariants were not saved with it"
        _note_panel(ax, text, "invariants-note", "invariants (not available)")
        return
    keys, labels, values = found
    its = result.iterate_numbers
    hyperbolic = bool(keys) and ":" in keys[0]
    styles = ("-", "--", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)))
    for c, (key, label) in enumerate(zip(keys, labels)):
        # hyperbolic: colour per control, line style per coefficient (equal lines stay visible)
        i, k = (int(n) for n in key.split(":")) if hyperbolic else (c, 0)
        color = f"C{i % 10}"
        ax.plot(
            its,
            values[:, c],
            lw=1.6,
            color=color,
            ls=styles[k % len(styles)],
            label=label,
            gid=f"invariant:{key}",
        )
        ax.axhline(values[0, c], color=color, lw=0.8, ls=":", alpha=0.6)
    ax.set_xlabel("iteration")
    ax.set_ylabel(r"$x_{j_i}\,\lambda^i$" if hyperbolic else r"$H(z)$")
    drift = f", max drift {result.manifold_drift:.3g}" if np.isfinite(result.manifold_drift) else ""
    ax.set_title((r"invariants $x_{j_i}\,\lambda^i$" if hyperbolic else r"augmenting map $H(z)$") + drift)
    ax.set_xlim(0, max(1, result.iterations))
    ax.legend(
        loc="best",
        fontsize=8,
        ncol=2 if len(keys) > 3 else 1,
        title="dotted: initial values c",
        title_fontsize=8,
    )


def _invariants(result: Result) -> tuple[list[str], list[str], FloatArray] | None:
    problem = result.problem
    hmap = problem.map
    if hmap is None:
        return None
    z = np.asarray(result.iterates, dtype=float)
    basis, names = problem.basis, problem.arm.joint_names
    if isinstance(hmap, ProductInvariants):  # the map says its invariants are products
        s, blocks = basis.size, basis.blocks()
        keys, labels, columns = [], [], []
        for i, k, j in hmap.invariant_terms():
            keys.append(f"{i}:{k}")
            labels.append(f"{names[j]} λ{_sup(i + 1)}{_sub(k)}")
            columns.append(z[:, s + j] * z[:, blocks[i].start + k])
        return keys, labels, np.column_stack(columns)
    values = np.array([np.asarray(hmap.value(zi), dtype=float) for zi in z])
    keys = [str(r) for r in range(values.shape[1])]
    return keys, [f"H{_sub(r + 1)}" for r in range(values.shape[1])], values


# -- path results -----------------------------------------------------------------------------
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


# -- reachability maps ------------------------------------------------------------------------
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


def _start_pose(ax: Axes, problem: Any, panel: str) -> None:
    """The platform at ``q0`` flattened to the plane, and the arm base."""
    from matplotlib.patches import Polygon

    q0 = problem.q0
    for n, (part, outline) in enumerate(footprints(problem.platform, q0)):
        ax.add_patch(
            Polygon(
                outline,
                closed=True,
                fc=part.colour[:3],
                ec=_PLATFORM_COLOR,
                lw=0.9,
                alpha=0.8,
                zorder=3 + n / 100,
                gid=f"start:{panel}:part:{part.name}",
                label="start pose q0" if n == 0 else None,
            )
        )
    base = problem.manipulator.base_transform(q0)[:2, 3]
    ax.plot(
        [base[0]], [base[1]], ls="none", marker="o", ms=4, color="black", zorder=5, gid=f"start:{panel}:base"
    )
    ax.legend(loc="upper right", fontsize=8)


# -- text helpers ------------------------------------------------------------------------------
_SUP = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def _sup(n: int) -> str:
    return str(n).translate(_SUP)


def _sub(n: int) -> str:
    return str(n).translate(_SUB)


def _vec(values: Any, fmt: str = "{:g}") -> str:
    return "(" + ", ".join(fmt.format(v) for v in values) + ")"


def _default_title(result: Result, platform: Any, basis: Any) -> str:
    q0 = result.problem.q0
    gamma = result.settings.gamma
    how = result.settings.algorithm + ("" if gamma is None else f", γ = {gamma:g}")
    return (
        f"{platform.name} + arm, q0 = {_vec(q0)}, s = {_vec(basis.harmonics, '{:d}')} ({how})\n"
        f"{result.status.value} in {result.iterations} iterations, error {result.error:.5g}"
    )


def _metadata(fmt: str) -> dict[str, Any]:
    """File metadata without a creation date, so a figure file depends only on the result."""
    if fmt == "png":
        return {"Software": None}
    if fmt == "svg":
        return {"Date": None}
    return {"CreationDate": None}


def _note_panel(ax: Axes, text: str, gid: str, title: str) -> None:
    """A panel that says why it shows nothing."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.3", gid=gid)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title)


def _label_panels(axes: Sequence[Axes], gids: Sequence[str]) -> None:
    """Each panel's gid ``panel:<gid>``, its title led by (a), (b), …, a light grid."""
    for ax, letter, gid in zip(axes, "abcdefgh", gids):
        ax.set_gid(f"panel:{gid}")
        text = ax.get_title()
        ax.set_title("")
        ax.set_title(f"({letter}) {text}", loc="left", fontsize=10.5)
        ax.grid(True, color="0.88", linewidth=0.7)
        ax.set_axisbelow(True)
