"""What an algorithm declares, and the registry of algorithms.

An algorithm is an open set, like the platforms and the maps (:mod:`mobile_ik.registry`): its
module declares one :class:`Algorithm` — its name, the options of
:data:`mobile_ik.settings.OPTIONS` it takes, its entry ``run(state, settings)`` and what it can
do — and :func:`register_algorithm` adds it to :data:`ALGORITHM_REGISTRY` (a third-party
package may instead name it in the entry-point group ``mobile_ik.algorithms``).  Everything that
lists the algorithms reads the registry: the settings' validation (:mod:`mobile_ik.settings`,
through :mod:`mobile_ik.persistence`), :data:`mobile_ik.ALGORITHMS`, :func:`mobile_ik.solve`,
the benchmarks' choices, and the documentation's tables (checked by ``tests/test_docs.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from ..kinematics import Evaluation
from ..registry import Registry
from ..settings import OPTIONS, SolverSettings, Status
from ._run import Run

__all__ = ["ALGORITHM_REGISTRY", "Algorithm", "register_algorithm"]


@dataclass(frozen=True)
class Algorithm:
    """One algorithm, as its module declares it.

    Attributes:
        name: its ``[solver] algorithm`` name.
        run: its entry, ``run(state, settings) -> (status, message)``.
        options: the options of :data:`mobile_ik.settings.OPTIONS` it takes (the others are
            refused by :class:`~mobile_ik.SolverSettings`).
        needs: map capabilities (protocols of :mod:`mobile_ik.maps`) it requires.
        flow: a pole of the map stops it (it cannot jump over one).
        uses_map: it steps by the map (iterates must stay in the map's domain).
        bounded: it can keep its iterates within the joint limits (``[arm] limits =
            "enforce"``, its default); the others only check them.
        avoids: it keeps the motion clear of the obstacles (and, under ``limits = "enforce"``,
            within the platform's state bounds) by the penalty integral (docs/design.md §1.11);
            the others only check the motion, and their solve ends ``blocked`` where it is not.
        prepare: ``prepare(state, start)``, called with the start's evaluation before the solve
            is timed: one discarded step of the compiled linear algebra the algorithm calls,
            so that numba's loading of it (tens of milliseconds, once per process and kind of
            problem) is not in :attr:`mobile_ik.Result.seconds`.
        forcing: how the integration tolerance of its evaluations follows the task error
            (:mod:`._accuracy`, docs/design.md §4.5): ``"guarded"`` (it accepts a step only
            where its merit decreases: the forcing term ``min(η_max, ‖e‖)``, Newton's order
            kept), ``"unguarded"`` (a fixed-gain scheme: ``η_max`` while it contracts); None:
            every evaluation at the solve's tolerance.
    """

    name: str
    run: Callable[[Run, SolverSettings], tuple[Status, str]]
    options: frozenset[str] = frozenset()
    needs: tuple[type, ...] = ()
    flow: bool = False
    uses_map: bool = True
    bounded: bool = False
    avoids: bool = False
    prepare: Callable[[Run, Evaluation], None] | None = Run.prepare_extended_solve
    forcing: Literal["guarded", "unguarded"] | None = "guarded"

    def __post_init__(self) -> None:
        unknown = sorted(set(self.options) - set(OPTIONS))
        if unknown:
            raise ValueError(
                f"algorithm '{self.name}' declares unknown options {unknown}; options: {', '.join(OPTIONS)}"
            )
        object.__setattr__(self, "options", frozenset(self.options))


def _adopt(name: str, algorithm: Algorithm) -> Algorithm:
    """An entry point's object: an :class:`Algorithm` of the entry point's name."""
    if not isinstance(algorithm, Algorithm) or algorithm.name != name:
        raise TypeError(f"entry point '{name}' must name an Algorithm called '{name}'")
    return algorithm


#: The algorithms :func:`mobile_ik.solve` runs, by name, in the order registered (the default,
#: ``auto``, first); entry-point group ``mobile_ik.algorithms``.
ALGORITHM_REGISTRY: Registry[Algorithm] = Registry("algorithm", "mobile_ik.algorithms", adopt=_adopt)


def register_algorithm(algorithm: Algorithm, *, replace: bool = False) -> Algorithm:
    """Register ``algorithm`` under its name and return it.

    Raises:
        RegistryError: the name is taken by another algorithm and ``replace`` is false.
    """
    ALGORITHM_REGISTRY.add(algorithm.name, algorithm, replace=replace)
    return algorithm
