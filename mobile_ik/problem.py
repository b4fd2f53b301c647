"""Problems (platform, arm, controls, task, map) and solver settings; TOML problem files."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .arm import Arm
from .controls import FourierBasis
from .errors import ProblemError, UnknownNameError
from .kinematics import DEFAULT_ATOL, DEFAULT_RTOL, Kinematics
from .maps import MAPS, AugmentingMap, Layout, check_shape, make_map
from .platforms import Platform, make_platform

__all__ = ["ALGORITHMS", "Problem", "SolverSettings", "load_problem"]

FloatArray = NDArray[np.float64]

#: Names of the algorithms :func:`mobile_ik.solve` runs.
ALGORITHMS = ("discrete", "continuous", "reduced")


def _vector(value: Any, key: str, length: int | None = None, what: str = "") -> FloatArray:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ProblemError("must be a list of numbers", key=key, value=value)
    items = list(value)
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float, np.integer, np.floating)):
            raise ProblemError("must be a list of numbers", key=key, value=value)
    arr = np.asarray(items, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ProblemError("must be finite numbers", key=key, value=value)
    if length is not None and arr.size != length:
        raise ProblemError(f"needs {length} entries{what}, got {arr.size}", key=key, value=value)
    return arr


def _number(value: Any, key: str, *, positive: bool = False, whole: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError("must be a number", key=key, value=value)
    if not math.isfinite(value):
        raise ProblemError("must be finite", key=key, value=value)
    if positive and value <= 0:
        raise ProblemError("must be > 0", key=key, value=value)
    if whole and (not isinstance(value, int) or value < 1):
        raise ProblemError("must be a whole number ≥ 1", key=key, value=value)
    return value


@dataclass(frozen=True)
class SolverSettings:
    """How to solve: algorithm, gain, stopping rule, integrator accuracy.

    Attributes:
        algorithm: ``"discrete"``, ``"continuous"`` or ``"reduced"``.
        gamma: the gain γ > 0 of eqs. (15), (19).
        tolerance: stop when ``|K(z) − y_d| < tolerance`` (Euclidean norm).
        max_iterations: bound on the iterations (steps of the continuous integrator).
        rtol: relative local-error tolerance of the platform integrator.
        atol: absolute local-error tolerance of the platform integrator.
    """

    algorithm: str = "discrete"
    gamma: float = 0.4
    tolerance: float = 1e-10
    max_iterations: int = 1000
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise ProblemError(
                f"unknown algorithm; available: {', '.join(ALGORITHMS)}",
                key="solver.algorithm",
                value=self.algorithm,
            )
        for name in ("gamma", "tolerance", "rtol", "atol"):
            _number(getattr(self, name), f"solver.{name}", positive=True)
        _number(self.max_iterations, "solver.max_iterations", whole=True)

    def to_dict(self) -> dict[str, Any]:
        """The ``[solver]`` table."""
        return {
            "algorithm": self.algorithm,
            "gamma": self.gamma,
            "tolerance": self.tolerance,
            "max_iterations": self.max_iterations,
            "rtol": self.rtol,
            "atol": self.atol,
        }


@dataclass(frozen=True)
class Problem:
    """An inverse kinematics problem of a mobile manipulator.

    Build with :meth:`create` (validates every entry) or :func:`load_problem`.

    Attributes:
        platform: the platform plugin instance.
        arm: the onboard arm.
        basis: the control basis.
        q0: initial platform state.
        x0: initial joint positions.
        lambda0: initial control coefficients.
        target: desired tool position ``y_d`` (world frame).
        mount: arm base offset in the platform mount frame.
        map: the augmenting map (an object with ``value`` and ``jacobian``).
        map_spec: name and options of the map when it came from the registry.
        source: where the problem was read from.
    """

    platform: Platform
    arm: Arm
    basis: FourierBasis
    q0: FloatArray
    x0: FloatArray
    lambda0: FloatArray
    target: FloatArray
    mount: FloatArray
    map: AugmentingMap
    map_spec: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<python>"

    @classmethod
    def create(
        cls,
        *,
        platform: Platform | str,
        q0: Sequence[float],
        urdf: str | Path | Arm,
        tip: str = "tool",
        x0: Sequence[float],
        harmonics: Sequence[int],
        lambda0: Sequence[float],
        target: Sequence[float],
        horizon: float = 1.0,
        mount: Sequence[float] = (0.0, 0.0, 0.0),
        map: AugmentingMap | str = "hyperbolic",
        map_options: Mapping[str, Any] | None = None,
        platform_options: Mapping[str, float] | None = None,
        source: str = "<python>",
    ) -> Problem:
        """Validate and assemble a problem.

        Raises:
            ProblemError: naming the offending key and value.
        """
        if isinstance(platform, str):
            plat = make_platform(platform, **dict(platform_options or {}))
        else:
            plat = platform
        arm = urdf if isinstance(urdf, Arm) else Arm(urdf, tip)
        basis = FourierBasis(tuple(harmonics), horizon)
        if basis.m != plat.m:
            raise ProblemError(
                f"platform '{plat.name}' has {plat.m} controls {plat.controls}; "
                "give one harmonics entry per control",
                key="controls.harmonics",
                value=list(harmonics),
            )
        q0_ = _vector(q0, "platform.q0", plat.n, f" (states {', '.join(plat.state)})")
        x0_ = _vector(x0, "arm.x0", arm.p, f" (joints {', '.join(arm.joint_names)})")
        lam_ = _vector(lambda0, "controls.lambda0", basis.size, f" for harmonics {list(basis.harmonics)}")
        target_ = _vector(target, "task.target", 3)
        mount_ = _vector(mount, "arm.mount", 3, " (dx, dy, dz)")
        layout = Layout(basis, tuple(arm.joint_names))
        if isinstance(map, str):
            spec: dict[str, Any] = {"name": map, **dict(map_options or {})}
            hmap = make_map(map, layout, **dict(map_options or {}))
        else:
            name = getattr(map, "name", None) or type(map).__name__
            spec = {"name": name, **dict(map_options or {})} if name in MAPS else {}
            check_shape(map, layout)
            hmap = map
        z0 = np.concatenate([lam_, x0_])
        domain_error = getattr(hmap, "domain_error", None)
        reason = domain_error(z0) if domain_error is not None else None
        if reason:
            raise ProblemError(
                f"the initial configuration is outside the map's domain: {reason}",
                key="arm.x0",
                value=x0_.tolist(),
            )
        return cls(plat, arm, basis, q0_, x0_, lam_, target_, mount_, hmap, spec, source)

    @property
    def layout(self) -> Layout:
        """Shape of ``z``."""
        return Layout(self.basis, tuple(self.arm.joint_names))

    @property
    def z0(self) -> FloatArray:
        """The initial endogenous configuration ``(λ0, x0)``."""
        return np.concatenate([self.lambda0, self.x0])

    def kinematics(self, *, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL) -> Kinematics:
        """The kinematics of this problem at the given integrator accuracy."""
        return Kinematics(
            self.platform, self.arm, self.basis, self.q0, mount=self.mount.tolist(), rtol=rtol, atol=atol
        )

    def to_dict(self) -> dict[str, Any]:
        """The problem as the tables of a problem file (URDF path absolute)."""
        return {
            "platform": {"name": self.platform.name, "q0": self.q0.tolist(), **self.platform.values},
            "arm": {
                "urdf": str(self.arm.path.resolve()),
                "tip": self.arm.tip,
                "x0": self.x0.tolist(),
                "mount": self.mount.tolist(),
            },
            "controls": {
                "horizon": self.basis.horizon,
                "harmonics": list(self.basis.harmonics),
                "lambda0": self.lambda0.tolist(),
            },
            "task": {"target": self.target.tolist()},
            "map": dict(self.map_spec),
        }


_TABLES = {
    "platform": {"name", "q0"},
    "arm": {"urdf", "tip", "x0", "mount"},
    "controls": {"horizon", "harmonics", "lambda0"},
    "task": {"target"},
    "map": {"name"},
    "solver": {"algorithm", "gamma", "tolerance", "max_iterations", "rtol", "atol"},
}
_REQUIRED = {
    "platform": ("name", "q0"),
    "arm": ("urdf", "x0"),
    "controls": ("harmonics", "lambda0"),
    "task": ("target",),
}


def problem_from_dict(data: Mapping[str, Any], *, base: Path, source: str) -> tuple[Problem, SolverSettings]:
    """Build a problem and settings from the tables of a problem file.

    ``base`` is the folder that relative paths resolve against.  Platform and map
    tables take plugin-specific keys besides those listed in the README.
    """
    try:
        for table in data:
            if table not in _TABLES:
                raise ProblemError(f"unknown table; tables: {', '.join(_TABLES)}", key=table, value=None)
            if not isinstance(data[table], Mapping):
                raise ProblemError("must be a table", key=table, value=data[table])
        for table, keys in _REQUIRED.items():
            if table not in data:
                raise ProblemError(f"missing table [{table}]", key=table)
            for key in keys:
                if key not in data[table]:
                    raise ProblemError("missing key", key=f"{table}.{key}")
        for table in ("arm", "controls", "task", "solver"):
            for key in data.get(table, {}):
                if key not in _TABLES[table]:
                    raise ProblemError(
                        f"unknown key; [{table}] takes {', '.join(sorted(_TABLES[table]))}",
                        key=f"{table}.{key}",
                        value=data[table][key],
                    )
        plat = dict(data["platform"])
        name = plat.pop("name")
        if not isinstance(name, str):
            raise ProblemError("must be a string", key="platform.name", value=name)
        q0 = plat.pop("q0")
        try:
            platform = make_platform(name, **plat)
        except UnknownNameError as exc:
            raise exc.located(source, "platform.name") from None
        except ProblemError as exc:
            raise exc.located(source, "platform") from None
        arm_t = data["arm"]
        urdf = arm_t["urdf"]
        if not isinstance(urdf, str):
            raise ProblemError("must be a path", key="arm.urdf", value=urdf)
        tip = arm_t.get("tip", "tool")
        if not isinstance(tip, str):
            raise ProblemError("must be a frame name", key="arm.tip", value=tip)
        urdf_path = Path(urdf) if Path(urdf).is_absolute() else (base / urdf)
        ctl = data["controls"]
        harmonics = ctl["harmonics"]
        if not isinstance(harmonics, list):
            raise ProblemError("must be a list of whole numbers", key="controls.harmonics", value=harmonics)
        horizon = _number(ctl.get("horizon", 1.0), "controls.horizon", positive=True)
        map_t = dict(data.get("map", {"name": "hyperbolic"}))
        map_name = map_t.pop("name", "hyperbolic")
        if not isinstance(map_name, str):
            raise ProblemError("must be a string", key="map.name", value=map_name)
        try:
            basis = FourierBasis(tuple(harmonics), horizon)
        except ProblemError as exc:
            raise exc.located(source, "controls") from None
        problem = Problem.create(
            platform=platform,
            q0=q0,
            urdf=urdf_path,
            tip=tip,
            x0=arm_t["x0"],
            harmonics=basis.harmonics,
            horizon=basis.horizon,
            lambda0=ctl["lambda0"],
            target=data["task"]["target"],
            mount=arm_t.get("mount", (0.0, 0.0, 0.0)),
            map=map_name,
            map_options=map_t,
            source=source,
        )
        settings = SolverSettings(**dict(data.get("solver", {})))
    except ProblemError as exc:
        raise exc.located(source) from None
    return problem, settings


def load_problem(path: str | Path) -> tuple[Problem, SolverSettings]:
    """Read a TOML problem file (format in the README).

    Raises:
        ProblemError: naming the file, the key and the value at fault.
    """
    path = Path(path)
    source = str(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ProblemError("problem file not found", source=source) from None
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"not valid TOML: {exc}", source=source) from None
    except OSError as exc:
        raise ProblemError(f"cannot read: {exc.strerror}", source=source) from None
    return problem_from_dict(data, base=path.resolve().parent, source=source)
