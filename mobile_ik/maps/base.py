"""The augmenting-map protocol, its capability protocols, the :class:`Layout` a map is built for,
and the registry of map factories (:func:`register_map`, :func:`make_map`); see
:mod:`mobile_ik.maps`."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..controls import FourierBasis
from ..errors import ProblemError, UnknownNameError, printable, quoted
from ..registry import Registry

if TYPE_CHECKING:
    from ..kinematics import Evaluation

__all__ = [
    "MAPS",
    "AugmentingMap",
    "Domain",
    "InvariantManifold",
    "Layout",
    "ProductInvariants",
    "Projection",
    "StructuredSolve",
    "make_map",
    "map_spec",
    "register_map",
]

FloatArray = NDArray[np.float64]


@runtime_checkable
class AugmentingMap(Protocol):
    """What the extended-Jacobian engine needs of an augmenting map."""

    def value(self, z: FloatArray) -> FloatArray:
        """``H(z)``, shape (s + p − r,)."""
        ...

    def jacobian(self, z: FloatArray) -> FloatArray:
        """``DH(z)``, shape (s + p − r, s + p)."""
        ...


@runtime_checkable
class Domain(Protocol):
    """A map defined on part of the space only (the hyperbolic map: coupled joints ≠ 0)."""

    def domain_error(self, z: FloatArray) -> str | None:
        """Why ``z`` is outside the domain, or None."""
        ...

    def crossing(self, previous: FloatArray, z: FloatArray) -> str | None:
        """How a step from ``previous`` to ``z`` jumped over a pole, or None."""
        ...


@runtime_checkable
class StructuredSolve(Protocol):
    """A map whose extended Jacobian has a cheaper solve than an LU of ``[DH; J]``."""

    def structured_solve(self, evaluation: Evaluation, rhs_h: FloatArray, rhs_task: FloatArray) -> FloatArray:
        """``d`` with ``DH d = rhs_h`` and ``J d = rhs_task``.

        Raises:
            SingularError: where the extended Jacobian is singular.
        """
        ...


@runtime_checkable
class InvariantManifold(Protocol):
    """A map whose level sets are parametrised by the joints (the reduced algorithm, eq. 17)."""

    #: the joints that move on a level set (the others are held by it); ``r`` of them
    free_joints: Sequence[int]

    def on_manifold(self, level: FloatArray, x: FloatArray) -> FloatArray:
        """λ on the level set ``H = level`` at joints ``x``."""
        ...

    def reduced_matrix(self, evaluation: Evaluation) -> FloatArray:
        """``E`` (r × r), the Jacobian of the free joints ``↦ K(λ(x), x)`` on the level set
        through the iterate (eq. 16)."""
        ...


@runtime_checkable
class Projection(Protocol):
    """A map that can project a point onto one of its level sets (nearest point)."""

    def project(self, z: FloatArray, level: FloatArray, branch: FloatArray) -> FloatArray:
        """The Euclidean nearest point of ``{H = level}`` to ``z`` on the branch of ``branch``."""
        ...


@runtime_checkable
class ProductInvariants(Protocol):
    """A map whose control components are the products ``x_{j_i} λ^i_k`` themselves (weight
    ``w(x) = x``: the hyperbolic map, eq. 7), so that its invariants can be named by joint and
    coefficient (the figure's panel (d))."""

    def invariant_terms(self) -> Sequence[tuple[int, int, int]]:
        """``(i, k, j)`` for each product ``x_j λ^i_k`` (control i, coefficient k, joint j), in
        the order of ``λ``."""
        ...


@dataclass(frozen=True)
class Layout:
    """Shape of the endogenous configuration ``z = (λ, x)`` for which a map is built.

    Attributes:
        basis: the control basis (gives ``s`` and the control blocks of ``λ``).
        joint_names: names of the arm joints (gives ``p``).
        r: task dimension.
    """

    basis: FourierBasis
    joint_names: tuple[str, ...]
    r: int = 3

    @property
    def s(self) -> int:
        """Number of control coefficients."""
        return self.basis.size

    @property
    def p(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def dim(self) -> int:
        """``s + p``."""
        return self.s + self.p

    @property
    def m(self) -> int:
        """Number of controls."""
        return self.basis.m

    def joint_index(self, joint: int | str, key: str = "joints") -> int:
        """Index in ``x`` of a joint given by index or URDF name."""
        if isinstance(joint, str):
            if joint not in self.joint_names:
                raise ProblemError(
                    f"no joint {quoted(joint)}; joints: {', '.join(map(printable, self.joint_names))}",
                    key=key,
                    value=joint,
                )
            return self.joint_names.index(joint)
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 0 <= joint < self.p:
            raise ProblemError(f"a joint index must be in 0..{self.p - 1}", key=key, value=joint)
        return int(joint)


MapFactory = Callable[..., AugmentingMap]

#: Registry of map factories ``factory(layout, **options)`` (group ``mobile_ik.maps``).
MAPS: Registry[MapFactory] = Registry("map", "mobile_ik.maps")


def register_map(name: str, *, replace: bool = False) -> Callable[[MapFactory], MapFactory]:
    """Decorator: register a map factory (usually a class) under ``name``.

    A class registered so learns its name (``cls.name``), which its ``spec`` may use.
    """
    register = MAPS.register(name, replace=replace)

    def decorate(factory: MapFactory) -> MapFactory:
        if isinstance(factory, type) and not getattr(factory, "name", None):
            factory.name = name  # type: ignore[attr-defined]
        return register(factory)

    return decorate


def map_spec(hmap: AugmentingMap) -> dict[str, Any] | None:
    """The ``[map]`` table that rebuilds ``hmap`` (its declared ``spec``), or None."""
    spec = getattr(hmap, "spec", None)
    if spec is None:
        return None
    spec = dict(spec)
    if not isinstance(spec.get("name"), str):
        return None
    return spec


def make_map(name: str, layout: Layout, /, **options: Any) -> AugmentingMap:
    """Build the map registered as ``name`` for ``layout``.

    Raises:
        ProblemError: for an unknown name or option, or a map of the wrong shape (keys
            relative to the ``[map]`` table).
    """
    try:
        factory = MAPS.get(name)
    except UnknownNameError as exc:
        raise exc.rekeyed(under="name") from None
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):  # a builtin or C factory: let the call itself decide
        signature = None
    if signature is not None:
        accepted = [p.name for p in list(signature.parameters.values())[1:]]
        takes_any = any(p.kind is p.VAR_KEYWORD for p in signature.parameters.values())
        for key, value in options.items():
            if key not in accepted and not takes_any:
                raise ProblemError(
                    f"map '{name}' takes no option '{key}' (options: {', '.join(accepted) or 'none'})",
                    key=key,
                    value=value,
                )
    built = factory(layout, **options)
    check_shape(built, layout, name)
    if map_spec(built) is None:
        try:
            built.spec = {"name": name, **options}  # type: ignore[attr-defined]
        except AttributeError:  # a map with __slots__ or a read-only spec: it stays unsaved
            pass
    return built


def check_shape(hmap: AugmentingMap, layout: Layout, name: str = "") -> None:
    """Raise ProblemError unless ``hmap`` makes the extended Jacobian square.

    The map is probed once at ``z = (1, …, 1)``.
    """
    label = name or type(hmap).__name__
    if not isinstance(hmap, AugmentingMap):
        raise ProblemError(f"map '{label}' lacks value(z) and jacobian(z)", key="name", value=label)
    rows = layout.dim - layout.r
    probe = np.ones(layout.dim)
    value = np.asarray(hmap.value(probe))
    jac = np.asarray(hmap.jacobian(probe))
    if value.shape != (rows,) or jac.shape != (rows, layout.dim):
        raise ProblemError(
            f"map '{label}' gives H of shape {value.shape} and DH of shape {jac.shape}; "
            f"s + p = {layout.dim} and r = {layout.r} need ({rows},) and ({rows}, {layout.dim})",
            key="name",
            value=label,
        )
