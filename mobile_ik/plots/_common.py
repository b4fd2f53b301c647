"""What the figures share: the file formats, the colours, a figure not registered with pyplot,
the platform at its start, labels and notes (matplotlib imported on use)."""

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


def _start_pose(ax: Axes, problem: Any, panel: str) -> None:
    """The platform at ``q0`` flattened to the plane, and the arm base."""
    q0 = problem.q0
    _platform_at(
        ax, problem.platform, q0, lw=0.9, alpha=0.8, gid=f"start:{panel}:part:", label="start pose q0"
    )
    base = problem.manipulator.base_transform(q0)[:2, 3]
    ax.plot(
        [base[0]], [base[1]], ls="none", marker="o", ms=4, color="black", zorder=5, gid=f"start:{panel}:base"
    )
    ax.legend(loc="upper right", fontsize=8)
