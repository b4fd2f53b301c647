"""Results of a solve: a typed object, a self-contained JSON file, and independent re-checks."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from ._io import atomic_writer
from .errors import ResultFileError

if TYPE_CHECKING:
    from .arm import Arm
    from .controls import FourierBasis
    from .platforms import Platform

__all__ = ["VERIFY_TOLERANCE", "Result", "Status", "trajectory", "verify"]

FloatArray = NDArray[np.float64]

#: rtol = atol of the independent re-integration by :func:`verify` (SciPy DOP853).
VERIFY_TOLERANCE = 1e-13

FORMAT = "mobile_ik.result/1"


class Status(StrEnum):
    """How a solve ended."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    SINGULAR = "singular"
    ZERO_JOINT = "zero_joint"
    DIVERGED = "diverged"


@dataclass(frozen=True)
class Result:
    """The outcome of :func:`mobile_ik.solve`; the fields of the last good iterate.

    Attributes:
        status: how the solve ended.
        iterations: iterations done (accepted steps of the continuous algorithm).
        error: ``|K(z) − y_d|`` at the returned iterate, by the solver's integrator.
        error_history: the error at every iterate, the initial one first.
        lam: control coefficients λ.
        x: joint positions.
        q_final: platform state ``q(T)``.
        manifold_drift: max over iterates of ``‖H(z) − H(z0)‖∞``.
        drift_history: ``‖H(z) − H(z0)‖∞`` at every iterate.
        iterates: every iterate ``z = (λ, x)``, shape (iterations + 1, s + p).
        message: one line on how it ended.
        events: notable events on the way (a discrete step jumping over a pole of the map).
        seconds: wall time of the solve.
        problem: the problem tables (as in a problem file) and the URDF text.
        settings: the solver settings.
        verified_error: the error re-checked by :func:`verify`, when it ran.
    """

    status: Status
    iterations: int
    error: float
    error_history: FloatArray
    lam: FloatArray
    x: FloatArray
    q_final: FloatArray
    manifold_drift: float
    drift_history: FloatArray
    iterates: FloatArray
    message: str
    events: tuple[str, ...]
    seconds: float
    problem: dict[str, Any] = field(repr=False)
    settings: dict[str, Any] = field(repr=False)
    verified_error: float | None = None

    @property
    def converged(self) -> bool:
        """Whether the tolerance was reached."""
        return self.status is Status.CONVERGED

    @property
    def z(self) -> FloatArray:
        """The returned endogenous configuration ``(λ, x)``."""
        return np.concatenate([self.lam, self.x])

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (format ``mobile_ik.result/1``)."""
        return {
            "format": FORMAT,
            "status": self.status.value,
            "converged": self.converged,
            "iterations": self.iterations,
            "error": self.error,
            "verified_error": self.verified_error,
            "seconds": self.seconds,
            "message": self.message,
            "events": list(self.events),
            "lambda": self.lam.tolist(),
            "x": self.x.tolist(),
            "q_final": self.q_final.tolist(),
            "manifold_drift": self.manifold_drift,
            "error_history": self.error_history.tolist(),
            "drift_history": self.drift_history.tolist(),
            "iterates": self.iterates.tolist(),
            "problem": self.problem,
            "solver": self.settings,
        }

    def to_json(self) -> str:
        """The result as JSON text; non-finite numbers are written as ``null``."""
        return json.dumps(_finite_or_none(self.to_dict()), indent=1, allow_nan=False)

    def save(self, path: str | Path) -> None:
        """Write the JSON file whole or not at all (temporary file, then rename)."""
        with atomic_writer(path) as fh:
            fh.write(self.to_json().encode())

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "") -> Result:
        """Rebuild a result from :meth:`to_dict` output."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ResultFileError(f"{source or 'input'}: not a mobile_ik result (no format '{FORMAT}')")
        try:
            return cls(
                status=Status(data["status"]),
                iterations=int(data["iterations"]),
                error=_float(data["error"]),
                error_history=np.array([_float(v) for v in data["error_history"]]),
                lam=np.array(data["lambda"], dtype=float),
                x=np.array(data["x"], dtype=float),
                q_final=np.array(data["q_final"], dtype=float),
                manifold_drift=_float(data["manifold_drift"]),
                drift_history=np.array([_float(v) for v in data["drift_history"]]),
                iterates=np.array(data["iterates"], dtype=float),
                message=str(data["message"]),
                events=tuple(str(e) for e in data.get("events", ())),
                seconds=float(data["seconds"]),
                problem=dict(data["problem"]),
                settings=dict(data["solver"]),
                verified_error=None if data.get("verified_error") is None else float(data["verified_error"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ResultFileError(f"{source or 'input'}: malformed result ({exc!r})") from None

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result file written by :meth:`save`."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise ResultFileError(f"{path}: file not found") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ResultFileError(f"{path}: not a JSON result file ({exc})") from None
        return cls.from_dict(data, source=str(path))


def _float(value: Any) -> float:
    return float("nan") if value is None else float(value)


def _finite_or_none(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_or_none(v) for v in obj]
    return obj


def rebuild(result: Result) -> tuple[Platform, Arm, FourierBasis]:
    """Platform, arm and control basis of a result (the URDF from the text it carries).

    Raises:
        ResultFileError: the result's problem lacks a table or key.
        UnknownNameError: its platform plugin is not installed.
    """
    from .arm import Arm
    from .controls import FourierBasis
    from .platforms import make_platform

    prob = result.problem
    try:
        plat_t = dict(prob["platform"])
        name = plat_t.pop("name")
        plat_t.pop("q0")
        platform = make_platform(name, **plat_t)
        arm = Arm(prob["arm"]["urdf"], prob["arm"]["tip"], text=prob.get("urdf_text"))
        ctl = prob["controls"]
        basis = FourierBasis(tuple(ctl["harmonics"]), ctl["horizon"])
    except KeyError as exc:
        raise ResultFileError(f"the result's problem lacks {exc}") from None
    return platform, arm, basis


def trajectory(
    result: Result,
    times: FloatArray | int = 101,
    *,
    tolerance: float = VERIFY_TOLERANCE,
    models: tuple[Platform, Arm, FourierBasis] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Platform and tool trajectories of a result, for plots and playback.

    Integrates ``q̇ = G(q) P(t) λ`` with SciPy's DOP853 (not the solver's kernel).

    Args:
        result: a result.
        times: sample times in ``[0, T]``, or their number (evenly spaced).
        tolerance: rtol = atol of the integration.
        models: the result's ``(platform, arm, basis)`` from :func:`rebuild`, when the
            caller already has them (otherwise they are rebuilt from the result).

    Returns:
        ``(t, q(t), y(t))`` with shapes (k,), (k, n), (k, 3).
    """
    from .arm import mount_transform

    platform, arm, basis = models if models is not None else rebuild(result)
    prob = result.problem
    q0 = np.asarray(prob["platform"]["q0"], dtype=float)
    mount = np.asarray(prob["arm"].get("mount", (0.0, 0.0, 0.0)), dtype=float)
    t = np.linspace(0.0, basis.horizon, times) if isinstance(times, int) else np.asarray(times, dtype=float)
    lam = result.lam

    def rhs(time: float, q: FloatArray) -> FloatArray:
        return platform.G(q) @ (basis.matrix(time) @ lam)

    sol = solve_ivp(rhs, (0.0, basis.horizon), q0, method="DOP853", t_eval=t, rtol=tolerance, atol=tolerance)
    if not sol.success:
        raise ResultFileError(f"re-integration failed: {sol.message}")
    qs = sol.y.T
    local = arm.position(result.x)
    ys = np.array([mount_transform(platform.mount_pose(q), mount, local) for q in qs])
    return sol.t, qs, ys


def verified_error(result: Result, *, tolerance: float = VERIFY_TOLERANCE) -> tuple[float, FloatArray]:
    """``|K(z) − y_d|`` and ``q(T)`` re-integrated independently (SciPy DOP853)."""
    basis_T = float(result.problem["controls"]["horizon"])
    _, qs, ys = trajectory(result, np.array([0.0, basis_T]), tolerance=tolerance)
    target = np.asarray(result.problem["task"]["target"], dtype=float)
    return float(np.linalg.norm(ys[-1] - target)), qs[-1]


def verify(result: Result, *, tolerance: float = VERIFY_TOLERANCE) -> Result:
    """Re-check a result by an independent integration; return it with ``verified_error`` set.

    The platform is re-integrated with SciPy's DOP853 at ``rtol = atol = tolerance``
    from the plain-Python vector fields, and the tool placed by Pinocchio's forward
    kinematics: no part of the solver's compiled kernel is used.
    """
    from dataclasses import replace

    if not (np.all(np.isfinite(result.lam)) and np.all(np.isfinite(result.x))):
        return replace(result, verified_error=float("nan"))
    err, _ = verified_error(result, tolerance=tolerance)
    return replace(result, verified_error=err)
