"""The four panels of the paper's Figs. 2 and 3 for a solve result (:func:`figure`) and the
invariants panel (d) plots (:func:`invariants`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..collisions import joints_along
from ..kinematics import simulate
from ..maps import ProductInvariants
from ..obstacles import FOOTPRINT, Clearance, centres, signed_distances
from ..results import Result
from ._common import (
    _PLATFORM_COLOR,
    _TARGET_COLOR,
    _TOOL_COLOR,
    _footprint,
    _label_panels,
    _mark,
    _new_figure,
    _note_panel,
    _obstacles,
    _platform_at,
    _sub,
    _sup,
    _vec,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FloatArray = NDArray[np.float64]


#: The ``gid`` of each artist :func:`figure` draws (``{i}``: control, ``{k}``: coefficient,
#: ``{r}``: row of ``H``, ``{which}``: ``start`` or ``final``).
GIDS = {
    "panels": "panel:path, panel:error, panel:controls, panel:invariants (the Axes)",
    "path": "platform-path, tool-path, target, pose:{which} (the arm base, a Line2D), "
    "part:{which}:{name} (each visual part of the platform flattened to the plane, a Polygon), arm:{which}",
    "obstacles": "obstacle:{k} (obstacle k: a Circle or a Rectangle), footprint:{which} (the footprint "
    "about the reference point, a Circle), clearance (the footprint's centre at the least clearance, a "
    "Line2D), clearance-footprint (the footprint there, a Circle), clearance-label (its distance, a Text); "
    "with obstacles only, the clearance where the result has one",
    "error": "error, tolerance",
    "controls": "control:{i}",
    "invariants": "invariant:{i}:{k} (hyperbolic), invariant:{r} (another map), invariants-note",
    "clearance": "panel:clearance (a fifth panel, where the problem checks whole-body collisions), "
    "body-clearance:{body} (a body's least distance over time: footprint, platform or a link, a Line2D)",
}


#: Samples of ``[0, T]`` for the paths and the controls.
SAMPLES = 401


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
    bodies = problem.collides
    fig = _new_figure(11.0, 12.4 if bodies else 8.6)
    if bodies:  # a fifth panel below the four: the clearance of each body over time
        grid = fig.add_gridspec(3, 2, height_ratios=(1.0, 1.0, 0.8))
        axes = np.array([[fig.add_subplot(grid[i, j]) for j in range(2)] for i in range(2)])
    else:
        axes = fig.subplots(2, 2)
    ax_path, ax_error, ax_controls, ax_inv = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]

    t, q, y = simulate(problem, result.z, int(samples))
    _path_panel(ax_path, result, q, y)
    _error_panel(ax_error, result)
    _controls_panel(ax_controls, result, platform, basis, t)
    _invariants_panel(ax_inv, result)
    panels, gids = [ax_path, ax_error, ax_controls, ax_inv], ["path", "error", "controls", "invariants"]
    if bodies:
        ax_bodies = fig.add_subplot(grid[2, :])
        _bodies_panel(ax_bodies, result, t, q)
        panels.append(ax_bodies)
        gids.append("clearance")

    _label_panels(panels, gids)
    fig.suptitle(title if title is not None else _default_title(result, platform, basis), fontsize=12)
    return fig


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


def _path_panel(ax: Axes, result: Result, q: FloatArray, y: FloatArray) -> None:
    """The mount path, the tool path, the target, the platform at ``q0`` and ``q(T)`` and, with
    obstacles, they, the footprint at ``q0`` and ``q(T)`` and the point of least clearance."""
    problem = result.problem
    platform = problem.platform
    if problem.obstacles:
        _obstacles(ax, problem, "obstacle:")
        _clearance(ax, problem, result.clearance)
    poses = np.array([platform.mount_pose(qi) for qi in q], dtype=float)
    ax.plot(
        poses[:, 0], poses[:, 1], color=_PLATFORM_COLOR, lw=1.8, label="platform path", gid="platform-path"
    )
    ax.plot(y[:, 0], y[:, 1], color=_TOOL_COLOR, lw=1.6, ls="--", label="tool path y(t)", gid="tool-path")
    target = problem.target
    _mark(ax, target[:2], "*", 14, _TARGET_COLOR, gid="target", label=f"target y_d = {_vec(target)}")
    for which, qi, yi, alpha in (("start", q[0], y[0], 0.55), ("final", result.q_final, y[-1], 0.9)):
        label = "start pose q0" if which == "start" else "final pose q(T)"
        _platform_at(ax, platform, qi, lw=0.8, alpha=alpha, gid=f"part:{which}:", label=label)
        if problem.obstacles:
            footprint = f"footprint (radius {problem.footprint:g})" if which == "start" else None
            _footprint(ax, problem, qi, gid=f"footprint:{which}", label=footprint, alpha=alpha)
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
    many = len(ax.get_legend_handles_labels()[1]) > 8  # obstacles add three entries: two columns
    ax.legend(
        loc="best", fontsize=7.5 if many else 8.5, framealpha=0.75 if many else 0.9, ncols=2 if many else 1
    )


def _clearance(ax: Axes, problem: Any, clearance: Clearance | None) -> None:
    """The footprint where it comes nearest an obstacle, its centre marked and its distance written
    (negative: how deep it enters)."""
    if clearance is None:
        return
    from matplotlib.patches import Circle

    colour = "#1a7f37" if clearance.clear else _TARGET_COLOR
    x, y = clearance.point
    ax.add_patch(
        Circle((x, y), problem.footprint, fill=False, ec=colour, lw=1.0, zorder=5, gid="clearance-footprint")
    )
    _mark(ax, (x, y), "X", 8, colour, gid="clearance", label=f"least clearance, t = {clearance.time:.3g}")
    ax.annotate(
        f"{clearance.distance:.3g} m",
        (x, y),
        xytext=(6, 6),
        textcoords="offset points",
        fontsize=8.5,
        color=colour,
        zorder=7,
        gid="clearance-label",
    )


def _bodies_panel(ax: Axes, result: Result, t: FloatArray, q: FloatArray) -> None:
    """Each body's least distance to the obstacles and to the bodies it is checked against, over
    ``[0, T]`` (the footprint's from its floor sections), zero marked."""
    problem = result.problem
    series = problem.collision_scene.series(q, joints_along(problem.x0, result.x, t))
    if any(shape.floor() is not None for shape in problem.obstacles):
        series = {
            FOOTPRINT: signed_distances(problem.obstacles, centres(problem.platform, q)).min(axis=1)
            - problem.footprint,
            **series,
        }
    for name, distance in series.items():
        ax.plot(t, distance, lw=1.1, label=name, gid=f"body-clearance:{name}")
    ax.axhline(0.0, color=_TARGET_COLOR, lw=0.8, ls="--")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("least distance [m]")
    ax.set_title("clearance of each body over the motion")
    ax.legend(loc="upper right", fontsize=8, ncol=min(4, max(1, len(series))))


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


def _default_title(result: Result, platform: Any, basis: Any) -> str:
    q0 = result.problem.q0
    gamma = result.settings.gamma
    how = result.settings.algorithm + ("" if gamma is None else f", γ = {gamma:g}")
    return (
        f"{platform.name} + arm, q0 = {_vec(q0)}, s = {_vec(basis.harmonics, '{:d}')} ({how})\n"
        f"{result.status.value} in {result.iterations} iterations, error {result.error:.5g}"
    )
