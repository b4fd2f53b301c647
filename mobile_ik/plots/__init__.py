"""Paper-style plots of a solve result (the four panels of the paper's Figs. 2 and 3), and of
a path result.

:func:`figure` draws, for a :class:`~mobile_ik.Result`:

(a) the platform path in the plane with the platform at the start and at the end drawn by
    its plugin's visual parts flattened to the plane, the tool path ``y(t)`` (x-y projection) and the target;
    with obstacles, they, the footprint at the start and at the end, and the point of least
    clearance with its distance (:attr:`~mobile_ik.Result.clearance`);
(b) the task-space error ``|K(z) − y_d|`` against iterations, on a log scale;
(c) the controls ``u(t) = P(t) λ`` of the solution over ``[0, T]``;
(d) the invariants ``x_{j_i} λ^i`` of a map that declares them products (the hyperbolic map,
    eq. 7: :class:`~mobile_ik.maps.ProductInvariants`) against iterations, one
    line per coefficient, so that the drift of the iterates from the invariant manifold
    ``x_{j_i} λ^i = c_i`` is visible (for another map: ``H(z)``).

:func:`path_figure` draws, for a :class:`~mobile_ik.PathResult`, the task error and the
drift ``‖H(z) − c‖∞`` at every sample and, for a closed path, the gap after each lap.

:func:`reach_figure` draws, for a :class:`~mobile_ik.ReachabilityMap`, where the solves of a
grid of targets converged, their iterations and their final drift, with the platform at its start
(and the obstacles and the footprint at the start, where the problem has obstacles).

:func:`save` writes any of these figures as PNG, SVG or PDF, whole or not at all.

matplotlib is imported inside the functions, so ``import mobile_ik`` does not load it.  The
package follows the figures: ``result`` (:func:`figure`), ``path``, ``reach``, ``_writer``
(:func:`save`) and ``_common``; this module only re-exports.
Every artist a test may look for carries a ``gid`` (see :data:`GIDS`).
"""

from ._common import FORMATS, PlotFormatError
from ._writer import save
from .path import PATH_GIDS, path_figure
from .reach import REACH_GIDS, reach_figure
from .result import GIDS, SAMPLES, figure, invariants

__all__ = [
    "FORMATS",
    "GIDS",
    "PATH_GIDS",
    "REACH_GIDS",
    "SAMPLES",
    "PlotFormatError",
    "figure",
    "invariants",
    "path_figure",
    "reach_figure",
    "save",
]
