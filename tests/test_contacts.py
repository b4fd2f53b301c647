"""The whole-body penalty's compiled contact work (:mod:`mobile_ik._contacts`, docs/design.md
§1.11): GJK distances of primitives against coal and closed forms, the separating-axis depth,
the compiled placement against Pinocchio's, and the compiled penalty against coal's path and
central differences."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

import mobile_ik as mi
from mobile_ik import _contacts
from mobile_ik.collisions import _witness, primitive

from .test_collisions import problem


def shape(rng: np.random.Generator, kind: int) -> object:
    if kind == _contacts.SPHERE:
        return coal.Sphere(rng.uniform(0.05, 0.5))
    if kind == _contacts.CAPSULE:
        return coal.Capsule(rng.uniform(0.05, 0.3), rng.uniform(0.1, 1.0))
    if kind == _contacts.BOX:
        return coal.Box(*rng.uniform(0.05, 1.0, 3))
    return coal.Cylinder(rng.uniform(0.05, 0.5), rng.uniform(0.1, 1.0))


def placement(rng: np.random.Generator) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = pin.exp3(rng.normal(size=3))
    out[:3, 3] = rng.uniform(-1.0, 1.0, 3)
    return out


def compiled(g1: object, m1: np.ndarray, g2: object, m2: np.ndarray) -> tuple[int, np.ndarray]:
    out = np.empty(10)
    status = _contacts.distance(
        np.array(primitive(g1)),
        np.ascontiguousarray(m1[:3, :3]),
        np.ascontiguousarray(m1[:3, 3]),
        np.array(primitive(g2)),
        np.ascontiguousarray(m2[:3, :3]),
        np.ascontiguousarray(m2[:3, 3]),
        out,
    )
    return status, out


def support(g: object, m: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The shape's point farthest along the world direction ``u`` (numpy, written apart from the
    compiled one): a ball and a capsule their core's plus the radius."""
    R, t = m[:3, :3], m[:3, 3]
    local = R.T @ u
    if isinstance(g, coal.Box):
        point = np.where(local >= 0, 1.0, -1.0) * g.halfSide
    elif isinstance(g, coal.Sphere):
        point = g.radius * local / np.linalg.norm(local)
    elif isinstance(g, coal.Capsule):
        point = np.array([0.0, 0.0, math.copysign(g.halfLength, local[2])])
        point = point + g.radius * local / np.linalg.norm(local)
    else:
        rho = math.hypot(local[0], local[1])
        rim = (g.radius / rho) * local[:2] if rho > 0 else np.zeros(2)
        point = np.array([rim[0], rim[1], math.copysign(g.halfLength, local[2])])
    return np.asarray(R @ point + t)


def gap_along(g1: object, m1: np.ndarray, g2: object, m2: np.ndarray, n: np.ndarray) -> float:
    """``min over B of n·b − max over A of n·a``: a lower bound of the distance of apart shapes."""
    return float(n @ support(g2, m2, -n) - n @ support(g1, m1, n))


@pytest.mark.parametrize("first", range(4))
def test_gjk_distances_and_witnesses_are_coals(first: int) -> None:
    """Every primitive against every other, 250 random placements each: where apart, the
    compiled distance is proven to 1e-9 (the gap along its normal, a lower bound, is within
    1e-9 of it), it is coal's (tolerance 1e-10) to 1e-9 but where coal's lies below that proven
    bound (a few cylinder pairs, by up to 3e-9), the witness points lie on the normal's line at
    that distance, and GJK converged on all but a few (handed to coal)."""
    rng = np.random.default_rng(100 + first)
    apart = unconverged = below = 0
    for second in range(4):
        for _ in range(250):
            g1, g2 = shape(rng, first), shape(rng, second)
            m1, m2 = placement(rng), placement(rng)
            status, out = compiled(g1, m1, g2, m2)
            if status == _contacts.UNCONVERGED:
                unconverged += 1
                continue
            if status != _contacts.APART:
                continue
            apart += 1
            lower = gap_along(g1, m1, g2, m2, out[7:10])
            assert lower - 1e-12 <= out[0] <= lower + 1e-9
            expected = _witness(g1, m1, g2, m2)[0]
            coal_below = expected < lower - 1e-10
            assert abs(out[0] - expected) < (3e-9 if coal_below else 1e-9)
            below += coal_below
            np.testing.assert_allclose(out[4:7] - out[1:4], out[0] * out[7:10], atol=1e-9)
            assert abs(np.linalg.norm(out[7:10]) - 1.0) < 1e-12
    assert apart > 700 and unconverged <= 5 and below <= 5


def test_overlapping_polytopes_and_a_ball_in_a_cylinder_get_the_exact_depth() -> None:
    """The separating axes' depth of overlapping cores: two boxes and a ball in a box as coal's
    EPA gives it (to 1e-9); a ball's centre in a cylinder as the closed form (coal's EPA is off
    there by up to 0.2 m on some of these, so the closed form is the reference)."""
    rng = np.random.default_rng(7)
    checked = 0
    for kinds in ((_contacts.BOX, _contacts.BOX), (_contacts.SPHERE, _contacts.BOX)):
        for _ in range(400):
            g1, g2 = shape(rng, kinds[0]), shape(rng, kinds[1])
            m1, m2 = placement(rng), placement(rng)
            status, out = compiled(g1, m1, g2, m2)
            if status == _contacts.AXES:
                assert abs(out[0] - _witness(g1, m1, g2, m2)[0]) < 1e-9
                checked += 1
    for _ in range(400):
        ball, cylinder = coal.Sphere(rng.uniform(0.05, 0.5)), shape(rng, _contacts.CYLINDER)
        m1, m2 = placement(rng), placement(rng)
        status, out = compiled(ball, m1, cylinder, m2)
        if status != _contacts.AXES:
            continue
        local = m2[:3, :3].T @ (m1[:3, 3] - m2[:3, 3])
        radial = math.hypot(local[0], local[1]) - cylinder.radius  # type: ignore[attr-defined]
        axial = abs(local[2]) - cylinder.halfLength  # type: ignore[attr-defined]
        assert abs(out[0] - (max(radial, axial) - ball.radius)) < 1e-12
        checked += 1
    assert checked > 50


def test_the_compiled_placement_is_pinocchios() -> None:
    p = problem([mi.Sphere((5.0, 5.0, 1.0), 0.2)])
    scene = p.collision_scene
    assert scene.compiled is not None
    rng = np.random.default_rng(3)
    qs, xs = rng.uniform(-2.0, 2.0, (20, 3)), rng.uniform(-2.0, 2.0, (20, 3))
    np.testing.assert_allclose(scene.placements(qs, xs), scene._pinocchio_placements(qs, xs), atol=1e-12)


#: A ball the links enter and a table top the tool's ball enters (no two faces parallel at a
#: contact, where the distance has a kink, and no overlapping cores of a cylinder, whose depth
#: is a lower bound: docs/design.md §1.11).
SCENE = [mi.Sphere((1.0, 0.1, 1.2), 0.4), mi.Box((1.2, -0.6, 1.83), (2.2, 0.6, 1.87))]


def penalised_start() -> tuple[mi.Problem, np.ndarray]:
    p = problem(SCENE)
    z = p.z0.copy()
    z[0] = 1.5
    return p, z


def test_the_compiled_penalty_is_coals_path() -> None:
    """The penalty and its gradient by the compiled contact work equal those by coal and
    Pinocchio (the path a scene with other shapes takes), at a motion in contact with the table
    and the ball: to 1e-9 and 1e-7."""
    p, z = penalised_start()
    kin = p.kinematics(avoid=True)
    bodies = kin.bodies
    value, gradient = bodies(kin, z)
    assert value > 1e-4
    scene = p.collision_scene
    saved = scene.compiled
    try:
        scene.compiled = None
        reference, reference_gradient = bodies(kin, z)
    finally:
        scene.compiled = saved
    assert abs(value - reference) < 1e-9
    np.testing.assert_allclose(gradient, reference_gradient, rtol=1e-7, atol=1e-9)


def test_the_compiled_penalty_gradient_against_central_differences() -> None:
    p, z = penalised_start()
    kin = p.kinematics(avoid=True)
    evaluation = kin.evaluate(z)
    assert evaluation.penalty > 1e-3
    h = 1e-6
    differences = [
        (kin.evaluate(z + h * e).penalty - kin.evaluate(z - h * e).penalty) / (2 * h) for e in np.eye(z.size)
    ]
    np.testing.assert_allclose(evaluation.penalty_gradient, differences, rtol=1e-6, atol=1e-9)


#: Motions of :data:`SCENE`'s problem and of a UR5-like clear one: the controls and joints of z0
#: moved by these (seeded) amounts.
MOTIONS = 6


@pytest.mark.parametrize("per_body", [False, True])
def test_the_compiled_clearance_is_coals(per_body: bool) -> None:
    """The clearance by the compiled contacts (:func:`mobile_ik._contacts.least`, the solver's
    check) equals coal's alone (the re-check's), body by body, on clear and colliding motions of
    a scene with a ball, a table top and a cylinder leg: the distance to 1e-9 m, the same body,
    obstacle and other body (the instant may be a neighbour of coal's where the least is flat)."""
    p = problem([*SCENE, mi.Cylinder((2.5, 0.8), 0.05, 1.0)])
    scene = p.collision_scene
    rng = np.random.default_rng(5)
    times = np.linspace(0.0, 1.0, 1001)
    kin = p.kinematics()
    compared = colliding = 0
    for _ in range(MOTIONS):
        z = p.z0 + rng.normal(scale=0.5, size=p.z0.size)
        qs = kin.sample(z[: p.basis.size], times)
        xs = mi.collisions.joints_along(p.x0, z[p.basis.size :], times)
        by_coal = scene.clearances(times, qs, xs, per_body=per_body)
        compiled_ = scene.clearances(times, qs, xs, per_body=per_body, compiled=True)
        assert by_coal.keys() == compiled_.keys()
        for key, expected in by_coal.items():
            got = compiled_[key]
            assert abs(got.distance - expected.distance) < 1e-9, key
            assert (got.body, got.obstacle, got.other) == (expected.body, expected.obstacle, expected.other)
            assert abs(got.time - expected.time) <= 0.002
            compared += 1
            colliding += expected.distance < 0
    assert compared >= MOTIONS and colliding >= 1  # both kinds of motion were compared


def test_nearer_than_answers_as_the_least_distance_does() -> None:
    """:meth:`CollisionScene.nearer_than` (the obstacle-free answer's quick check) is None exactly
    where coal's least distance is at least the threshold, else a clearance below it."""
    p = problem(SCENE)
    scene = p.collision_scene
    rng = np.random.default_rng(8)
    times = np.linspace(0.0, 1.0, 1001)
    kin = p.kinematics()
    for _ in range(MOTIONS):
        z = p.z0 + rng.normal(scale=0.5, size=p.z0.size)
        qs = kin.sample(z[: p.basis.size], times)
        xs = mi.collisions.joints_along(p.x0, z[p.basis.size :], times)
        least = scene.nearest(times, qs, xs)
        assert least is not None
        for threshold in (least.distance - 1e-6, least.distance + 1e-6):
            found = scene.nearer_than(times, qs, xs, threshold)
            if threshold <= least.distance:
                assert found is None
            else:
                assert found is not None and found.distance < threshold
