"""mobile_ik.engine: the generic extended-Jacobian solve, the choice of solver, singularity."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.engine import extended_jacobian, extended_solve, solver_for

from .conftest import car_problem


class Plain:
    """The hyperbolic map's value and Jacobian only: no capability, so the engine's generic LU."""

    def __init__(self, hmap: mi.AugmentingMap) -> None:
        self.hmap = hmap

    def value(self, z: np.ndarray) -> np.ndarray:
        return self.hmap.value(z)

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        return self.hmap.jacobian(z)


def evaluations():  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(4)
    for harmonics in [(0, 0), (1, 2)]:
        s = sum(1 + 2 * h for h in harmonics)
        problem = car_problem(harmonics=harmonics, lam=rng.uniform(-1, 1, s))
        kin = problem.kinematics()
        for _ in range(3):
            z = problem.z0 + np.concatenate([np.zeros(s), rng.uniform(-0.3, 0.3, 3)])
            yield problem.map, kin.evaluate(z), rng


def test_the_generic_solve_equals_the_structured_one_and_solves_the_system() -> None:
    for hmap, ev, rng in evaluations():
        plain = Plain(hmap)
        assert solver_for(hmap) == hmap.structured_solve  # decided once, by the capability
        assert solver_for(plain) is not hmap.structured_solve
        rows = ev.z.size - ev.e.size
        rhs_h, rhs_task = rng.normal(size=rows), rng.normal(size=ev.e.size)
        d = extended_solve(plain, ev, rhs_h, rhs_task)
        jbar = extended_jacobian(plain, ev)
        assert jbar.shape == (ev.z.size, ev.z.size)
        np.testing.assert_allclose(jbar @ d, np.concatenate([rhs_h, rhs_task]), rtol=0, atol=1e-10)
        np.testing.assert_allclose(d, extended_solve(hmap, ev, rhs_h, rhs_task), rtol=1e-8, atol=1e-10)


def test_a_singular_extended_jacobian_is_an_error_naming_it() -> None:
    hmap, ev, _ = next(evaluations())

    class Flat(Plain):
        def jacobian(self, z: np.ndarray) -> np.ndarray:
            return np.zeros_like(self.hmap.jacobian(z))  # DH = 0: J̄ has zero rows

    with pytest.raises(mi.SingularError, match="the extended Jacobian"):
        extended_solve(Flat(hmap), ev, np.zeros(ev.z.size - 3), ev.e)
    with pytest.raises(mi.SingularError):
        mi.extended_inverse(Flat(hmap), ev, ev.e)
