"""Paper-style plots of a solve result (the four panels of the paper's Figs. 2 and 3).

:func:`figure` draws, for a :class:`~mobile_ik.Result`:

(a) the platform path in the plane with the start and final poses drawn as the vehicle's
    outline, the tool path ``y(t)`` (x-y projection) and the target;
(b) the task-space error ``|K(z) − y_d|`` against iterations, on a log scale;
(c) the controls ``u(t) = P(t) λ`` of the solution over ``[0, T]``;
(d) the invariants ``x_{j_i} λ^i`` of the hyperbolic map (eq. 7) against iterations, one
    line per coefficient, so that the drift of the iterates from the invariant manifold
    ``x_{j_i} λ^i = c_i`` is visible (for another registered map: ``H(z)``).

:func:`save` writes the figure as PNG, SVG or PDF, whole or not at all.

matplotlib is imported inside the functions, so ``import mobile_ik`` does not load it.
Every artist a test may look for carries a ``gid`` (see :data:`GIDS`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._io import atomic_writer
from .errors import MobileIKError
from .results import Result, rebuild, trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FORMATS", "GIDS", "PlotFormatError", "figure", "invariants", "save"]

FloatArray = NDArray[np.float64]

#: File formats :func:`save` writes, by (lower-case) extension.
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}

#: The ``gid`` of each artist :func:`figure` draws (``{i}``: control, ``{k}``: coefficient,
#: ``{r}``: row of ``H``, ``{which}``: ``start`` or ``final``).
GIDS = {
    "panels": "panel:path, panel:error, panel:controls, panel:invariants (the Axes)",
    "path": "platform-path, tool-path, target, pose:{which} (the reference point, a Line2D), "
    "outline:{which} (the body, a Polygon), wheel:{which}:{n}, arm:{which}",
    "error": "error, tolerance",
    "controls": "control:{i}",
    "invariants": "invariant:{i}:{k} (hyperbolic), invariant:{r} (another map), invariants-note",
}

#: Samples of ``[0, T]`` for the paths and the controls.
SAMPLES = 401

_PLATFORM_COLOR = "#1f4e9c"
_TOOL_COLOR = "#d2691e"
_TARGET_COLOR = "#c0143c"


class PlotFormatError(MobileIKError, ValueError):
    """A figure file name whose extension is not one of :data:`FORMATS`."""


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
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    platform, arm, basis = rebuild(result)
    fig = Figure(figsize=(11.0, 8.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    ax_path, ax_error, ax_controls, ax_inv = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]

    t, q, y = trajectory(result, int(samples), models=(platform, arm, basis))
    _path_panel(ax_path, result, platform, q, y)
    _error_panel(ax_error, result)
    _controls_panel(ax_controls, result, platform, basis, t)
    _invariants_panel(ax_inv, result, arm, basis)

    for ax, letter, gid in zip(
        (ax_path, ax_error, ax_controls, ax_inv), "abcd", ("path", "error", "controls", "invariants")
    ):
        ax.set_gid(f"panel:{gid}")
        text = ax.get_title()
        ax.set_title("")
        ax.set_title(f"({letter}) {text}", loc="left", fontsize=10.5)
        ax.grid(True, color="0.88", linewidth=0.7)
        ax.set_axisbelow(True)
    fig.suptitle(title if title is not None else _default_title(result, platform, basis), fontsize=12)
    return fig


def save(result: Result, path: str | Path, *, title: str | None = None, dpi: float = 110.0) -> Path:
    """Write :func:`figure` of a result to ``path``, whole or not at all.

    The format follows the extension (``.png``, ``.svg``, ``.pdf``); the file is written to a
    temporary file in the same folder and renamed over ``path`` (``os.replace``).

    Args:
        result: a solve result.
        path: the file to write.
        title: passed to :func:`figure`.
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
    fig = figure(result, title=title)
    with atomic_writer(path) as fh:
        fig.savefig(fh, format=fmt, dpi=dpi, metadata=_metadata(fmt))
    return path


def invariants(result: Result) -> tuple[list[str], FloatArray] | None:
    """The quantities panel (d) plots, per iterate.

    For the hyperbolic map, ``x_{j_i} λ^i_k`` for every control i and coefficient k (the
    invariant manifold of eq. 17 is ``x_{j_i} λ^i = c_i``); for another registered map,
    ``H(z)`` of the map rebuilt from ``result.problem['map']``.

    Args:
        result: a solve result.

    Returns:
        ``(keys, values)``: ``keys[c]`` is ``"i:k"`` (hyperbolic) or ``"r"`` (row of H) and
        becomes the gid ``invariant:<key>``; ``values`` has shape (iterations + 1, len(keys)).
        None when the map cannot be rebuilt (a map object that was not registered by name).
    """
    _, arm, basis = rebuild(result)
    found = _invariants(result, arm, basis)
    return None if found is None else (found[0], found[2])


# -- panel (a): paths and outlines -------------------------------------------------------------
def _path_panel(ax: Axes, result: Result, platform: Any, q: FloatArray, y: FloatArray) -> None:
    from matplotlib.patches import Polygon

    poses = _planar_poses(platform, q)
    final_pose = _planar_poses(platform, result.q_final[None, :])[0]
    ax.plot(
        poses[:, 0], poses[:, 1], color=_PLATFORM_COLOR, lw=1.8, label="platform path", gid="platform-path"
    )
    ax.plot(y[:, 0], y[:, 1], color=_TOOL_COLOR, lw=1.6, ls="--", label="tool path y(t)", gid="tool-path")
    target = np.asarray(result.problem["task"]["target"], dtype=float)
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

    size = _vehicle_size(platform, poses)
    for which, pose, qi, yi, face in (
        ("start", poses[0], q[0], y[0], "#9fb7e0"),
        ("final", final_pose, result.q_final, y[-1], "#5b80c4"),
    ):
        body, wheels = _outline(platform, pose, qi, size)
        ax.add_patch(
            Polygon(
                body,
                closed=True,
                fc=face,
                ec=_PLATFORM_COLOR,
                lw=1.0,
                alpha=0.85,
                zorder=3,
                gid=f"outline:{which}",
                label="start pose q0" if which == "start" else "final pose q(T)",
            )
        )
        for n, wheel in enumerate(wheels):
            ax.add_patch(
                Polygon(wheel, closed=True, fc="0.15", ec="none", zorder=4, gid=f"wheel:{which}:{n}")
            )
        ax.plot(
            [pose[0]], [pose[1]], ls="none", marker="o", ms=3.5, color="black", zorder=5, gid=f"pose:{which}"
        )
        ax.plot(
            [pose[0], yi[0]],
            [pose[1], yi[1]],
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


def _planar_poses(platform: Any, q: FloatArray) -> FloatArray:
    """``(x, y, heading)`` per row of ``q``: the states x, y, θ when the platform has them.

    Otherwise the platform's mount pose (the only planar pose a plugin is required to state).
    """
    state = tuple(platform.state)
    if state[:2] == ("x", "y") and "theta" in state:
        return np.column_stack([q[:, 0], q[:, 1], q[:, state.index("theta")]])
    return np.array([platform.mount_pose(qi) for qi in q], dtype=float)


def _vehicle_size(platform: Any, poses: FloatArray) -> float:
    """A characteristic length of the outline: the car's ``length``, else a share of the path."""
    if "length" in platform.values:
        return float(platform.values["length"])
    finite = poses[np.all(np.isfinite(poses[:, :2]), axis=1), :2]
    extent = float(np.ptp(finite, axis=0).max()) if len(finite) else 1.0
    return float(np.clip(0.07 * extent, 0.3, 0.8))


def _place(points: FloatArray, x: float, y: float, heading: float) -> FloatArray:
    c, s = np.cos(heading), np.sin(heading)
    return points @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def _box(x0: float, x1: float, half_width: float) -> FloatArray:
    return np.array([[x0, -half_width], [x1, -half_width], [x1, half_width], [x0, half_width]])


def _outline(
    platform: Any, pose: FloatArray, q: FloatArray, size: float
) -> tuple[FloatArray, list[FloatArray]]:
    """Body polygon and wheel polygons of the vehicle at ``pose``, in world coordinates.

    car: the reference point is the rear-axle midpoint (eq. 18: ``θ̇ = v sin φ / length``), the
    body spans the wheelbase ``length`` plus overhangs, the front wheels are steered by φ;
    unicycle: a body centred on the axle with two wheels; other platforms: a triangle pointing
    along the heading.
    """
    x, y, heading = (float(v) for v in pose)
    state = tuple(platform.state)
    if "length" in platform.values and "phi" in state:
        L = size
        half = 0.3 * L
        body = _place(_box(-0.25 * L, 1.25 * L, half), x, y, heading)
        wheel = _box(-0.14 * L, 0.14 * L, 0.05 * L)
        phi = float(q[state.index("phi")])
        wheels: list[FloatArray] = []
        for side in (-1.0, 1.0):
            axle = side * (half - 0.02 * L)
            wheels.append(_place(wheel + np.array([0.0, axle]), x, y, heading))
            wheels.append(_place(_place(wheel, L, axle, phi), x, y, heading))
        return body, wheels
    if getattr(platform, "name", "") == "unicycle" or state == ("x", "y", "theta"):
        r = 0.5 * size
        nose = np.array(
            [
                [-0.6 * r, -0.55 * r],
                [0.6 * r, -0.55 * r],
                [0.9 * r, 0.0],
                [0.6 * r, 0.55 * r],
                [-0.6 * r, 0.55 * r],
            ]
        )
        wheel = _box(-0.3 * r, 0.3 * r, 0.08 * r)
        wheels = [_place(wheel + np.array([0.0, side * 0.66 * r]), x, y, heading) for side in (-1.0, 1.0)]
        return _place(nose, x, y, heading), wheels
    r = 0.5 * size
    triangle = np.array([[r, 0.0], [-0.6 * r, -0.55 * r], [-0.6 * r, 0.55 * r]])
    return _place(triangle, x, y, heading), []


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
    tolerance = result.settings.get("tolerance")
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
def _invariants_panel(ax: Axes, result: Result, arm: Any, basis: Any) -> None:
    found = _invariants(result, arm, basis)
    if found is None:
        name = result.problem.get("map", {}).get("name", "an unregistered map")
        ax.text(
            0.5,
            0.5,
            f"the invariants of {name}\ncannot be rebuilt from the result",
            transform=ax.transAxes,
            ha="center",
            va="center",
            color="0.3",
            gid="invariants-note",
        )
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title("invariants (not available)")
        return
    keys, labels, values = found
    its = np.arange(values.shape[0])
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
    ax.set_xlim(0, max(1, values.shape[0] - 1))
    ax.legend(
        loc="best",
        fontsize=8,
        ncol=2 if len(keys) > 3 else 1,
        title="dotted: initial values c",
        title_fontsize=8,
    )


def _invariants(result: Result, arm: Any, basis: Any) -> tuple[list[str], list[str], FloatArray] | None:
    spec = dict(result.problem.get("map", {}))
    name = spec.pop("name", None)
    z = np.asarray(result.iterates, dtype=float)
    s = basis.size
    names = list(arm.joint_names)
    if name == "hyperbolic":
        joints = spec.get("joints")
        index = [names.index(j) if isinstance(j, str) else int(j) for j in (joints or range(basis.m))]
        keys, labels, columns = [], [], []
        for i, block in enumerate(basis.blocks()):
            j = index[i]
            for k in range(block.stop - block.start):
                keys.append(f"{i}:{k}")
                labels.append(f"{names[j]} λ{_sup(i + 1)}{_sub(k)}")
                columns.append(z[:, s + j] * z[:, block.start + k])
        return keys, labels, np.column_stack(columns)
    if not isinstance(name, str):
        return None
    from .maps import Layout, make_map

    try:
        hmap = make_map(name, Layout(basis, tuple(names)), **spec)
        values = np.array([np.asarray(hmap.value(zi), dtype=float) for zi in z])
    except (MobileIKError, ValueError, ArithmeticError):
        return None
    keys = [str(r) for r in range(values.shape[1])]
    return keys, [f"H{_sub(r + 1)}" for r in range(values.shape[1])], values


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
    q0 = result.problem["platform"]["q0"]
    algorithm = result.settings.get("algorithm", "")
    gamma = result.settings.get("gamma")
    how = f"{algorithm}, γ = {gamma:g}" if gamma is not None else algorithm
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
