"""The reachability map's JSON (:data:`REACH_FORMAT`), which ``mobile-ik reach --out *.json``
writes: the grid, the start, the counts and the ``ny × nx`` arrays.

:meth:`mobile_ik.ReachabilityMap.to_dict` is a thin wrapper of :func:`reach_to_dict`.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..reach import ReachabilityMap

__all__ = ["REACH_FORMAT", "reach_json", "reach_to_dict"]

FloatArray = NDArray[np.float64]

#: The ``format`` of :func:`reach_to_dict`.
REACH_FORMAT = "mobile_ik.reach/1"


def reach_to_dict(found: ReachabilityMap) -> dict[str, Any]:
    """A JSON-ready dict (format :data:`REACH_FORMAT`): the grid, the start, the counts and
    the ``ny × nx`` arrays as nested lists (rows: ``y``); non-finite numbers as None."""

    def finite(values: FloatArray) -> list[list[float | None]]:
        return [[float(v) if math.isfinite(v) else None for v in row] for row in values.tolist()]

    return {
        "format": REACH_FORMAT,
        "grid": found.grid.text,
        "xs": found.xs.tolist(),
        "ys": found.ys.tolist(),
        "z": found.z,
        "algorithm": found.algorithm,
        "start": {"q0": found.problem.q0.tolist(), "x0": found.problem.x0.tolist()},
        "points": int(found.success.size),
        "converged": int(found.success.sum()),
        "repeatable_count": int(found.repeatable.sum()),
        "success": found.success.tolist(),
        "repeatable": found.repeatable.tolist(),
        "iterations": found.iterations.tolist(),
        "error": finite(found.error),
        "final_drift": finite(found.final_drift),
        "status": found.status.tolist(),
        "seconds": found.seconds,
        "source": found.problem.source,
    }


def reach_json(found: ReachabilityMap) -> str:
    """The map as one line of JSON text."""
    return json.dumps(reach_to_dict(found), allow_nan=False)
