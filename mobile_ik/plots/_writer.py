"""The figure files: :func:`save` writes a result's, a path result's or a reachability map's
figure as PNG, SVG or PDF, whole or not at all."""

from __future__ import annotations

from pathlib import Path

from .._io import atomic_writer
from ..paths import PathResult
from ..reach import ReachabilityMap
from ..results import Result
from ._common import (
    FORMATS,
    PlotFormatError,
    _metadata,
)
from .path import path_figure
from .reach import reach_figure
from .result import figure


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
