"""What the figures share: the file formats, the colours, a figure not registered with pyplot,
the platform at its start, the obstacles and the footprint, labels and notes (matplotlib
imported on use)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..errors import MobileIKError
from ..visuals import footprints

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


#: File formats :func:`save` writes, by (lower-case) extension.
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


_PLATFORM_COLOR = "#1f4e9c"


_TOOL_COLOR = "#d2691e"


_TARGET_COLOR = "#c0143c"


_OBSTACLE_COLOR = "#a05050"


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


_SUP = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def _sup(n: int) -> str:
    return str(n).translate(_SUP)


def _sub(n: int) -> str:
    return str(n).translate(_SUB)


def _vec(values: Any, fmt: str = "{:g}") -> str:
    return "(" + ", ".join(fmt.format(v) for v in values) + ")"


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


def _platform_at(ax: Axes, platform: Any, q: Any, *, lw: float, alpha: float, gid: str, label: str) -> None:
    """The platform's visual parts at state ``q`` flattened to the plane: a polygon each, its gid
    ``gid`` + the part's name, the first one labelled ``label``."""
    from matplotlib.patches import Polygon

    for n, (part, outline) in enumerate(footprints(platform, q)):
        ax.add_patch(
            Polygon(
                outline,
                closed=True,
                fc=part.colour[:3],
                ec=_PLATFORM_COLOR,
                lw=lw,
                alpha=alpha,
                zorder=3 + n / 100,
                gid=f"{gid}{part.name}",
                label=label if n == 0 else None,
            )
        )


def _mark(ax: Axes, xy: Any, marker: str, size: float, color: Any, *, gid: str, label: str) -> None:
    """One point drawn as ``marker`` with a white edge, above the paths."""
    ax.plot(
        [xy[0]],
        [xy[1]],
        ls="none",
        marker=marker,
        ms=size,
        color=color,
        mec="white",
        mew=0.6,
        zorder=6,
        gid=gid,
        label=label,
    )


def _obstacles(ax: Axes, problem: Any, gid: str) -> None:
    """The problem's obstacles seen from above, as their kinds outline them
    (:meth:`~mobile_ik.obstacles.ObstacleKind.outline`): a Circle, a Rectangle or a Polygon,
    obstacle ``k``'s gid ``gid`` + ``k``, the first one labelled."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    for k, shape in enumerate(problem.obstacles):
        style: dict[str, Any] = {
            "fc": _OBSTACLE_COLOR,
            "ec": "#6e2c2c",
            "lw": 0.9,
            "alpha": 0.45,
            "zorder": 2,
            "gid": f"{gid}{k}",
            "label": "obstacles" if k == 0 else None,
        }
        outline = shape.outline()
        if outline.shape == "circle":
            ax.add_patch(Circle(tuple(outline.points[0]), outline.radius, **style))
        elif outline.shape == "rectangle":
            (x0, y0), (x1, y1) = outline.points
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, **style))
        else:
            ax.add_patch(Polygon(outline.points, closed=True, **style))


def _footprint(ax: Axes, problem: Any, q: Any, *, gid: str, label: str | None, alpha: float = 0.9) -> None:
    """The footprint (a circle of radius ``problem.footprint``) about the reference point at ``q``."""
    from matplotlib.patches import Circle

    x, y, _ = problem.platform.mount_pose(q)
    ax.add_patch(
        Circle(
            (float(x), float(y)),
            problem.footprint,
            fill=False,
            ec=_PLATFORM_COLOR,
            lw=0.9,
            ls="--",
            alpha=alpha,
            zorder=4,
            gid=gid,
            label=label,
        )
    )


def _start_pose(ax: Axes, problem: Any, panel: str) -> None:
    """The platform at ``q0`` flattened to the plane, and the arm base; with obstacles, they and
    the footprint at ``q0``."""
    q0 = problem.q0
    if problem.obstacles:
        _obstacles(ax, problem, f"obstacle:{panel}:")
        _footprint(ax, problem, q0, gid=f"start:{panel}:footprint", label="footprint")
    _platform_at(
        ax, problem.platform, q0, lw=0.9, alpha=0.8, gid=f"start:{panel}:part:", label="start pose q0"
    )
    base = problem.manipulator.base_transform(q0)[:2, 3]
    ax.plot(
        [base[0]], [base[1]], ls="none", marker="o", ms=4, color="black", zorder=5, gid=f"start:{panel}:base"
    )
    ax.legend(loc="upper right", fontsize=8)
