"""Augmenting maps and the engine: eq. (14) for every shipped map (DH against differences:
test_derivatives)."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.engine import direction
from mobile_ik.maps import Projection, StructuredSolve

from .conftest import car_problem

SHIPPED = [("hyperbolic", {}), ("hyperbolic-eps", {"eps": 0.2}), ("hyperbolic", {"joints": [2, 0]})]


def _evaluations(name: str, options: dict):
    rng = np.random.default_rng(11)
    for harmonics in [(0, 0), (1, 1), (2, 0)]:
        s = sum(1 + 2 * h for h in harmonics)
        problem = car_problem(harmonics=harmonics, lam=rng.uniform(-1, 1, s), map=name, map_options=options)
        kin = problem.kinematics()
        for _ in range(3):
            z = problem.z0 + np.concatenate([np.zeros(s), rng.uniform(-0.3, 0.3, 3)])
            yield problem.map, kin.evaluate(z)


@pytest.mark.parametrize(("name", "options"), SHIPPED)
def test_extended_inverse_is_a_right_inverse_on_the_level_set(name: str, options: dict) -> None:
    for hmap, ev in _evaluations(name, options):
        inverse = np.column_stack([mi.extended_inverse(hmap, ev, e) for e in np.eye(3)])
        np.testing.assert_allclose(ev.J @ inverse, np.eye(3), atol=1e-10)
        np.testing.assert_allclose(hmap.jacobian(ev.z) @ inverse, 0.0, atol=1e-10)


@pytest.mark.parametrize(("name", "options"), SHIPPED)
def test_structured_solve_agrees_with_the_generic_engine(name: str, options: dict) -> None:
    rng = np.random.default_rng(5)
    for hmap, ev in _evaluations(name, options):
        assert isinstance(hmap, StructuredSolve)
        jbar = mi.extended_jacobian(hmap, ev)
        for e in np.eye(3):
            np.testing.assert_allclose(
                direction(hmap, ev, e), mi.extended_inverse(hmap, ev, e), rtol=1e-9, atol=1e-10
            )
        # with a right-hand side in the H rows too (Newton's step): J̄ d = (a, b)
        a, b = rng.normal(size=ev.z.size - 3), rng.normal(size=3)
        d = hmap.structured_solve(ev, a, b)
        np.testing.assert_allclose(jbar @ d, np.concatenate([a, b]), rtol=0, atol=1e-9)


def test_eq19_is_the_discrete_extended_jacobian_step() -> None:
    """The discrete algorithm's step with the hyperbolic map is the paper's eq. (19), in closed form."""
    for hmap, ev in _evaluations("hyperbolic", {}):
        e = ev.y - np.array([0.0, 0.0, 1.0])
        s, j = hmap.layout.s, np.array(hmap.joints)
        lam, x = ev.z[:s], ev.z[s:]
        x_new = x - 0.3 * np.linalg.solve(hmap.reduced_matrix(ev), e)
        control = np.repeat(np.arange(len(j)), [b.stop - b.start for b in hmap.layout.basis.blocks()])
        lam_new = lam * (2.0 - x_new[j] / x[j])[control]
        step = ev.z - 0.3 * direction(hmap, ev, e)
        np.testing.assert_allclose(step, np.concatenate([lam_new, x_new]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_projection_is_the_nearest_point_of_the_level_set(seed: int) -> None:
    """On the manifold to 1e-12, and no point of the level set on that branch is nearer (brute force)."""
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(seed)
    problem = car_problem(harmonics=(1, 0), lam=rng.uniform(-1, 1, 4), x0=rng.uniform(0.3, 2, 3) * [1, -1, 1])
    hmap = problem.map
    assert isinstance(hmap, Projection)
    level = hmap.value(problem.z0)
    z = problem.z0 + rng.normal(scale=0.3, size=problem.z0.size)
    z[problem.basis.size :] = np.abs(z[problem.basis.size :]) * np.sign(problem.x0)  # same branch
    projected = hmap.project(z, level, problem.z0)
    np.testing.assert_allclose(hmap.value(projected), level, rtol=0, atol=1e-12)
    s = problem.basis.size
    for i, block in enumerate(problem.basis.blocks()):
        j = s + hmap.joints[i]
        b, a, c = z[block], z[j], level[block]

        def distance(x: float, b=b, a=a, c=c) -> float:
            return float(np.sum((c / x - b) ** 2) + (x - a) ** 2)

        sign = np.sign(problem.z0[j])
        grid = sign * np.geomspace(1e-3, 1e2, 20001)
        start = grid[int(np.argmin([distance(x) for x in grid]))]
        bracket = sorted([start / 1.01, start * 1.01])
        best = minimize_scalar(distance, bounds=bracket, method="bounded", options={"xatol": 1e-12})
        assert np.sign(projected[j]) == sign
        assert distance(projected[j]) <= best.fun + 1e-12
        assert projected[j] == pytest.approx(best.x, abs=1e-6)


class HoldExtraJoint:
    """A user map: hyperbolic on joints 0, 1 plus x3 held fixed; DH is generic."""

    def __init__(self, layout: mi.Layout) -> None:
        self.s = layout.s
        self.blocks = layout.basis.blocks()

    def value(self, z):
        lam, x = z[: self.s], z[self.s :]
        return np.concatenate([x[i] * lam[b] for i, b in enumerate(self.blocks)])

    def jacobian(self, z):
        lam, x = z[: self.s], z[self.s :]
        out = np.zeros((self.s, z.size))
        for i, b in enumerate(self.blocks):
            idx = np.arange(b.start, b.stop)
            out[idx, idx] = x[i]
            out[idx, self.s + i] = lam[b]
        return out


def test_engine_runs_a_user_object_without_knowing_it() -> None:
    problem = car_problem(harmonics=(0, 0), lam=[1.0, -0.1], q0=(-9.0, 0.0, 0.0, 0.0))
    user = HoldExtraJoint(problem.layout)
    custom = car_problem(harmonics=(0, 0), lam=[1.0, -0.1], q0=(-9.0, 0.0, 0.0, 0.0), map=user)
    ev = custom.kinematics().evaluate(custom.z0)
    e = np.array([0.3, -0.2, 0.1])
    np.testing.assert_allclose(direction(user, ev, e), direction(problem.map, ev, e), rtol=1e-9, atol=1e-12)
    result = mi.solve(custom, algorithm="discrete", gamma=0.4)
    reference = mi.solve(problem, algorithm="discrete", gamma=0.4)
    assert result.status is mi.Status.CONVERGED
    assert result.iterations == reference.iterations
    np.testing.assert_allclose(result.x, reference.x, atol=1e-8)


def test_map_of_wrong_shape_is_refused() -> None:
    class Bad:
        def value(self, z):
            return z[:1]

        def jacobian(self, z):
            return np.ones((1, z.size))

    with pytest.raises(mi.ProblemError, match="shape"):
        car_problem(map=Bad())


def test_hyperbolic_needs_p_equal_r_and_distinct_joints() -> None:
    with pytest.raises(mi.ProblemError, match="own joint"):
        car_problem(map="hyperbolic", map_options={"joints": [1, 1]})
    with pytest.raises(mi.ProblemError, match="one joint per control"):
        car_problem(map="hyperbolic", map_options={"joints": [0]})
    with pytest.raises(mi.ProblemError, match="reached w"):
        car_problem(x0=[0.0, 0.5, 1.0])


def _ur5_problem(seed: int = 4, **map_options) -> mi.Problem:
    """The UR5-class arm (p = 6) on the car, a position task (r = 3): three joints are held."""
    from .conftest import ROOT

    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-2, 2, 6)
    x0[:2] = np.sign(x0[:2]) * rng.uniform(0.4, 1.5, 2)
    return mi.Problem.create(
        platform="car",
        q0=[1.0, -2.0, 0.3, 0.0],
        urdf=ROOT / "urdf" / "ur5.urdf",
        x0=x0,
        harmonics=[1, 0],
        lambda0=[1.5, 0.2, -0.3, 0.4],
        target=[0.0, 0.0, 1.0],
        mount=[0.0, 0.0, 0.3],
        map_options=map_options,
    )


@pytest.mark.parametrize("options", [{}, {"hold": ["elbow", "wrist_3", "wrist_1"]}])
def test_a_redundant_arm_holds_joints_and_the_engine_agrees(options: dict) -> None:
    problem = _ur5_problem(**options)
    hmap = problem.map
    held = [problem.arm.joint_names.index(j) for j in options.get("hold", ["wrist_1", "wrist_2", "wrist_3"])]
    assert sorted(hmap.held) == sorted(held)
    s = problem.basis.size
    np.testing.assert_array_equal(hmap.value(problem.z0)[s:], problem.x0[list(hmap.held)])
    rng = np.random.default_rng(2)
    kin = problem.kinematics()
    for _ in range(3):
        z = problem.z0 + rng.normal(scale=0.2, size=problem.z0.size)
        ev = kin.evaluate(z)
        jbar = mi.extended_jacobian(hmap, ev)
        assert jbar.shape == (s + 6, s + 6)
        a, b = rng.normal(size=s + 3), rng.normal(size=3)
        np.testing.assert_allclose(jbar @ hmap.structured_solve(ev, a, b), np.concatenate([a, b]), atol=1e-9)
        h = 1e-6
        fd = np.column_stack(
            [(hmap.value(z + h * e) - hmap.value(z - h * e)) / (2 * h) for e in np.eye(z.size)]
        )
        np.testing.assert_allclose(hmap.jacobian(z), fd, atol=1e-8)
        projected = hmap.project(z, hmap.value(problem.z0), problem.z0)
        np.testing.assert_allclose(hmap.value(projected), hmap.value(problem.z0), atol=1e-12)
    assert hmap.spec == {"name": "hyperbolic", **({"hold": options["hold"]} if options else {})}


def test_a_redundant_arm_solves_repeatably_with_the_default_map() -> None:
    problem = _ur5_problem()
    z_star = problem.z0 + np.r_[0.5, 0.1, 0.0, 0.2, -0.3, 0.4, 0.0, 0.0, 0.0, 0.0]
    reachable = problem.replace(target=problem.kinematics().evaluate(z_star).y)
    held = list(problem.map.held)
    r = mi.verify(mi.solve(reachable))
    assert r.status is mi.Status.CONVERGED and r.verified_error < 1e-9
    assert r.repeatable and r.message.startswith("newton")
    # on the initial manifold the held joints kept their start values
    np.testing.assert_allclose(r.x[held], problem.x0[held], rtol=0, atol=1e-9)
    reduced = mi.verify(mi.solve(reachable, algorithm="reduced", gamma=0.5))
    assert reduced.converged and reduced.verified_error < 1e-9
    np.testing.assert_array_equal(reduced.x[held], problem.x0[held])


def test_domain_and_crossing_checks_name_the_joint_and_agree_with_numpy() -> None:
    problem = car_problem(harmonics=(1, 0), lam=[0.7, 0.1, -0.1, -0.2])
    hmap, s = problem.map, problem.basis.size
    z = problem.z0.copy()
    assert hmap.domain_error(z) is None
    names = problem.arm.joint_names
    for bad in (0.0, -0.0, np.nan, np.inf):
        moved = z.copy()
        moved[s + hmap.joints[1]] = bad
        assert f"'{names[hmap.joints[1]]}' reached w(x) = 0" in hmap.domain_error(moved)
    assert hmap.crossing(z, z) is None
    flipped = z.copy()
    flipped[s + hmap.joints[0]] *= -1.0
    assert f"'{names[hmap.joints[0]]}' crossed w(x) = 0" in hmap.crossing(z, flipped)
    # the product of two tiny weights of one sign underflows to 0: no crossing
    tiny, tinier = z.copy(), z.copy()
    tiny[s + hmap.joints[0]], tinier[s + hmap.joints[0]] = 1e-200, 2e-200
    assert hmap.crossing(tiny, tinier) is None
    # the hyperbolic map's w' = 1 is shared, so it is read-only
    slopes = hmap.weight_derivative(z[s:])
    np.testing.assert_array_equal(slopes, np.ones(2))
    assert not slopes.flags.writeable


class _RowByRow(mi.maps.CouplingMap):
    """A user's coupling map that gives only ``weight`` (its ``weights`` the base's loop)."""

    def weight(self, x):
        return np.tanh(x[self._joints])

    def weight_derivative(self, x):
        return 1.0 - np.tanh(x[self._joints]) ** 2


@pytest.mark.parametrize(("name", "options"), [*SHIPPED, ("user", {})])
def test_many_points_put_on_a_level_at_once_are_those_put_row_by_row(name: str, options: dict) -> None:
    """``on_manifold_rows`` gives ``on_manifold``'s coefficients bit for bit, and its domain test is
    ``domain_error``'s, on rows at and beside the poles (the level search's design of starts)."""
    rng = np.random.default_rng(5)
    problem = car_problem(harmonics=(1, 0), lam=[0.7, 0.1, -0.1, -0.2])
    layout = problem.map.layout
    hmap = _RowByRow(layout) if name == "user" else mi.make_map(name, layout, **options)
    s = problem.basis.size
    level = hmap.value(problem.z0)
    xs = rng.uniform(-4.0, 4.0, (40, 3))
    xs[:6, hmap.joints[0]] = [0.0, -0.0, np.inf, np.nan, 1e-300, -1e-200]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lam, inside = hmap.on_manifold_rows(level, xs)
        one_by_one = np.array([hmap.on_manifold(level, x) for x in xs])
    assert lam.shape == (40, s) and lam.tobytes() == one_by_one.tobytes()
    expected = [hmap.domain_error(np.concatenate([np.zeros(s), x])) is None for x in xs]
    assert inside.tolist() == expected and not all(expected[:4]) and all(expected[6:])


@pytest.mark.parametrize(("name", "options"), [*SHIPPED, ("user", {})])
def test_the_free_step_is_the_structured_solves_free_entries(name: str, options: dict) -> None:
    """``free_step`` gives the free joints' entries of ``structured_solve(ev, 0, −e)`` bit for bit
    (the level search's Newton step), on an arm with every joint free and on one holding joints."""
    for hmap, ev in _evaluations("hyperbolic" if name == "user" else name, options):
        if name == "user":
            hmap = _RowByRow(hmap.layout)
        free = hmap.layout.s + np.array(hmap.free_joints)
        expected = hmap.structured_solve(ev, np.zeros(hmap.layout.s), -ev.e)[free]
        assert hmap.free_step(ev).tobytes() == expected.tobytes()
    problem = _ur5_problem()
    hmap, s = problem.map, problem.basis.size
    ev = problem.kinematics().evaluate(problem.z0 + np.random.default_rng(4).normal(scale=0.2, size=s + 6))
    expected = hmap.structured_solve(ev, np.zeros(s + 3), -ev.e)[s + np.array(hmap.free_joints)]
    assert hmap.free_step(ev).shape == (3,) and hmap.free_step(ev).tobytes() == expected.tobytes()


@pytest.mark.parametrize(("name", "options"), SHIPPED)
def test_the_weights_tests_are_the_domain_and_crossing_checks(name: str, options: dict) -> None:
    """``inside`` and ``crossed`` on the weights agree with ``domain_error`` and ``crossing``."""
    problem = car_problem(harmonics=(1, 0), lam=[0.7, 0.1, -0.1, -0.2], map=name, map_options=options)
    hmap, s = problem.map, problem.basis.size
    j = hmap.joints[0]
    z = problem.z0.copy()
    for value in [1.5, -1.5, 0.0, -0.0, np.inf, np.nan, 1e-300, -1e-300]:
        other = z.copy()
        other[s + j] = value
        with np.errstate(invalid="ignore", over="ignore"):
            w, w_other = hmap.weight(z[s:]), hmap.weight(other[s:])
            assert hmap.inside(w_other) == (hmap.domain_error(other) is None)
            assert (hmap.crossed(w, w_other) is None) == (hmap.crossing(z, other) is None)
