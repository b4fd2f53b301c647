"""mobile_ik: repeatable extended-Jacobian inverse kinematics for mobile manipulators.

The unknowns are the platform's band-limited controls over ``[0, T]`` and the arm's joint
positions (the endogenous configuration); a solution drives the tool to the target at T.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from . import persistence as _persistence

__version__ = "0.1.0"

#: Each public name and the module that defines it, imported on first use (``mi.solve``):
#: ``import mobile_ik`` and ``mobile-ik --version`` load no numerical library, and a command
#: loads only what it uses.
_HOMES = {
    "ALGORITHMS": "settings",
    "solve": "algorithms",
    "Arm": "arm",
    "solve_many": "batch",
    "FourierBasis": "controls",
    "SingularError": "engine",
    "extended_inverse": "engine",
    "extended_jacobian": "engine",
    "MobileIKError": "errors",
    "ProblemError": "errors",
    "ResultFileError": "errors",
    "URDFError": "errors",
    "UnknownNameError": "errors",
    "load_problem": "files",
    "export_motion": "export",
    "Evaluation": "kinematics",
    "IntegrationError": "kinematics",
    "Kinematics": "kinematics",
    "MobileManipulator": "manipulator",
    "simulate": "kinematics",
    "MAPS": "maps",
    "Motion": "motion",
    "NotVerifiedError": "motion",
    "AugmentingMap": "maps",
    "CouplingMap": "maps",
    "Layout": "maps",
    "make_map": "maps",
    "register_map": "maps",
    "Box": "obstacles",
    "Clearance": "obstacles",
    "Cylinder": "obstacles",
    "Disc": "obstacles",
    "Mesh": "obstacles",
    "Sphere": "obstacles",
    "register_obstacle": "obstacles",
    "PathResult": "paths",
    "PathSpec": "paths",
    "follow": "paths",
    "PLATFORMS": "platforms",
    "Platform": "platforms",
    "make_platform": "platforms",
    "register_platform": "platforms",
    "Problem": "problem",
    "ReachGrid": "reach",
    "ReachabilityMap": "reach",
    "reachability": "reach",
    "RegistryError": "registry",
    "Result": "results",
    "Search": "results",
    "SolverSettings": "settings",
    "Status": "settings",
    "trajectory": "results",
    "verify": "results",
    "verify_many": "results",
}

#: The module of each value type's file format (:mod:`mobile_ik.persistence`): the package, above
#: both the value types and the file layer, tells the one where the other is; and the module of
#: the algorithms' registry, which the settings' validation reads.
_FORMATS = {
    "result": "files.result_json",
    "path": "files.path",
    "reach": "files.reach_json",
    "rows": "files.rows",
    "algorithms": "algorithms",
}
for _kind, _module in _FORMATS.items():
    _persistence.register(_kind, f"{__name__}.{_module}")

if TYPE_CHECKING:
    from .algorithms import solve
    from .arm import Arm
    from .batch import solve_many
    from .controls import FourierBasis
    from .engine import SingularError, extended_inverse, extended_jacobian
    from .errors import MobileIKError, ProblemError, ResultFileError, UnknownNameError, URDFError
    from .export import export_motion
    from .files import load_problem
    from .kinematics import Evaluation, IntegrationError, Kinematics, simulate
    from .manipulator import MobileManipulator
    from .maps import MAPS, AugmentingMap, CouplingMap, Layout, make_map, register_map
    from .motion import Motion, NotVerifiedError
    from .obstacles import Box, Clearance, Cylinder, Disc, Mesh, Sphere, register_obstacle
    from .paths import PathResult, PathSpec, follow
    from .platforms import PLATFORMS, Platform, make_platform, register_platform
    from .problem import Problem
    from .reach import ReachabilityMap, ReachGrid, reachability
    from .registry import RegistryError
    from .results import Result, Search, trajectory, verify, verify_many
    from .settings import ALGORITHMS, SolverSettings, Status


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (PEP 562)."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


__all__ = [
    "ALGORITHMS",
    "MAPS",
    "PLATFORMS",
    "Arm",
    "AugmentingMap",
    "Box",
    "Clearance",
    "CouplingMap",
    "Cylinder",
    "Disc",
    "Evaluation",
    "FourierBasis",
    "IntegrationError",
    "Kinematics",
    "Layout",
    "Mesh",
    "MobileIKError",
    "MobileManipulator",
    "Motion",
    "NotVerifiedError",
    "PathResult",
    "PathSpec",
    "Platform",
    "Problem",
    "ProblemError",
    "ReachGrid",
    "ReachabilityMap",
    "RegistryError",
    "Result",
    "ResultFileError",
    "Search",
    "SingularError",
    "SolverSettings",
    "Sphere",
    "Status",
    "URDFError",
    "UnknownNameError",
    "export_motion",
    "extended_inverse",
    "extended_jacobian",
    "follow",
    "load_problem",
    "make_map",
    "make_platform",
    "reachability",
    "register_map",
    "register_obstacle",
    "register_platform",
    "simulate",
    "solve",
    "solve_many",
    "trajectory",
    "verify",
    "verify_many",
]
