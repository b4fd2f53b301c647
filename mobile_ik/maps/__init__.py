"""Augmenting maps ``H`` (eqs. 5–7) and their registry.

An augmenting map is any object with

* ``value(z)``: ``H(z)``, shape ``(s + p − r,)``;
* ``jacobian(z)``: ``DH(z)``, shape ``(s + p − r, s + p)``;

so that the extended Jacobian ``[DH; J]`` is square (eq. 8).  The engine
(:mod:`mobile_ik.engine`) needs nothing else.  What more a map can do it declares by
implementing one of the capability protocols below, checked once when a solve starts (an
algorithm that needs a capability the map lacks is refused up front, naming it):

* :class:`Domain`: ``domain_error(z)`` (why ``z`` is outside the map's domain) and
  ``crossing(previous, z)`` (a step that jumped over a pole);
* :class:`StructuredSolve`: ``structured_solve(evaluation, rhs_h, rhs_task)``, the solution
  ``d`` of ``[DH; J] d = (rhs_h, rhs_task)`` by a cheaper formula (eq. 13/16);
* :class:`InvariantManifold`: ``on_manifold(level, x)``, λ on the level set ``H = level`` at
  joints ``x``, and ``reduced_matrix(evaluation)``, the matrix ``E`` of eq. (16/17);
* :class:`Projection`: ``project(z, level, branch)``, the Euclidean nearest point of the
  level set ``H = level`` (the paper's proposed remedy for the drift of eq. 19).

:class:`CouplingMap` is the base of the shipped maps and of a user's map of the same kind.

The package: ``base`` (the protocols, :class:`Layout`, the registry) and ``coupling``
(:class:`CouplingMap`); this module only re-exports.

Maps are built for a :class:`Layout` by a factory registered by name, with
:func:`register_map` or the entry-point group ``mobile_ik.maps``.  A map declares how it
was made as ``spec`` (a mapping: ``name`` plus its options), so that a problem that uses it
can be written to a file and read back; :func:`make_map` records the spec of a map it
builds when the map does not declare one.  Errors name keys relative to the ``[map]`` table
(``"joints"``, ``"eps"``, ``"name"``).
"""

from .base import (
    MAPS,
    AugmentingMap,
    Domain,
    InvariantManifold,
    Layout,
    MapFactory,
    ProductInvariants,
    Projection,
    StructuredSolve,
    check_shape,
    make_map,
    map_spec,
    register_map,
)
from .coupling import CouplingMap, coupled_joints, held_joints

__all__ = [
    "MAPS",
    "AugmentingMap",
    "CouplingMap",
    "Domain",
    "InvariantManifold",
    "Layout",
    "MapFactory",
    "ProductInvariants",
    "Projection",
    "StructuredSolve",
    "check_shape",
    "coupled_joints",
    "held_joints",
    "make_map",
    "map_spec",
    "register_map",
]
