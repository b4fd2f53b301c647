"""Obstacles and state bounds over the whole motion (docs/design.md §1.11): the shapes' distances,
the penalty integral and its derivative, solutions that keep clear, checked independently, and
the statuses of motions that cannot."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.obstacles import MARGIN, clearance, signed_distances

RTR = str(Path(__file__).resolve().parents[1] / "urdf" / "rtr.urdf")


def unicycle(obstacles: list[mi.Disc | mi.Box], **changes: object) -> mi.Problem:
    """The RTR arm on a unicycle at the origin, the target 7 m ahead (beyond ``obstacles``)."""
    arguments: dict[str, object] = dict(
        platform="unicycle",
        q0=[0.0, 0.0, 0.0],
        urdf=RTR,
        x0=[0.3, 0.5, 0.3],
        harmonics=[1, 1],
        lambda0=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        target=[7.0, 0.3, 0.6],
        obstacles=obstacles,
        platform_options={"radius": 0.4},
    )
    arguments.update(changes)
    return mi.Problem.create(**arguments)  # type: ignore[arg-type]


def test_signed_distances_are_those_of_the_closed_forms() -> None:
    disc, box = mi.Disc((1.0, 2.0), 0.5), mi.Box((0.0, 0.0), (2.0, 1.0))
    points = np.array([[1.0, 2.0], [4.0, 6.0], [1.0, 0.5], [3.0, 2.0], [1.0, -0.25], [1.9, 0.5]])
    d = signed_distances([disc, box], points)
    np.testing.assert_allclose(
        d[:, 0],
        [-0.5, 5.0 - 0.5, 1.5 - 0.5, math.hypot(2.0, 0.0) - 0.5, 2.25 - 0.5, math.hypot(0.9, 1.5) - 0.5],
        rtol=0,
        atol=1e-15,
    )
    np.testing.assert_allclose(
        d[:, 1], [1.0, math.hypot(2.0, 5.0), -0.5, math.hypot(1.0, 1.0), 0.25, -0.1], rtol=0, atol=1e-15
    )


def test_the_penalty_integral_and_its_gradient_against_quadrature_and_differences() -> None:
    """ξ(T) against the trapezoidal rule over 40,001 samples of the independent integration,
    ∂ξ/∂z against central differences; the enforced bound on θ counts too."""
    problem = unicycle(
        [mi.Disc((3.0, 0.3), 0.6), mi.Box((4.5, -1.0), (5.5, 0.2))],
        lambda0=[1.5, 0.2, 0.1, 0.3, -0.2, 0.1],
        target=[3.0, 1.0, 1.0],
        horizon=4.0,
        platform_options={"radius": 0.4, "bounds": {"theta": [-0.3, 0.3]}},
    )
    kin = problem.kinematics(avoid=True, bounded=True)
    z = problem.z0
    ev = kin.evaluate(z)
    t = np.linspace(0.0, 4.0, 40_001)
    _, qs, _ = mi.simulate(problem, z, t)
    depth = np.maximum(0.0, problem.footprint + MARGIN - signed_distances(problem.obstacles, qs[:, :2]))
    margin = 1e-3 * 0.6
    excess = np.maximum(0.0, qs[:, 2] - (0.3 - margin)) + np.maximum(0.0, -0.3 + margin - qs[:, 2])
    rate = (depth**2).sum(axis=1) + excess**2
    reference = float(np.sum((rate[1:] + rate[:-1]) / 2.0 * np.diff(t)))
    assert reference > 0.5 and ev.penalty == pytest.approx(reference, rel=1e-6)
    step, differences = 1e-6, np.zeros(z.size)
    for i in range(z.size):
        dz = np.zeros(z.size)
        dz[i] = step
        differences[i] = (kin.evaluate(z + dz).penalty - kin.evaluate(z - dz).penalty) / (2 * step)
    assert ev.penalty_gradient is not None
    np.testing.assert_allclose(
        ev.penalty_gradient, differences, rtol=0, atol=1e-4 * np.abs(differences).max()
    )
    assert np.all(ev.penalty_gradient[problem.basis.size :] == 0.0)  # the joints do not move the platform


def test_a_penalty_that_stays_zero_changes_no_bit_of_the_evaluation() -> None:
    problem = unicycle([mi.Disc((3.0, 5.0), 0.5)])
    z = problem.z0
    plain, penalised = problem.kinematics().evaluate(z), problem.kinematics(avoid=True).evaluate(z)
    assert penalised.penalty == 0.0 and penalised.steps == plain.steps
    for name in ("y", "e", "J", "q_final", "S"):
        np.testing.assert_array_equal(getattr(penalised, name), getattr(plain, name))


@pytest.mark.parametrize("algorithm", ["auto", "pseudoinverse"])
def test_a_disc_across_the_route_is_avoided_and_the_independent_check_agrees(algorithm: str) -> None:
    problem = unicycle([mi.Disc((3.5, 0.1), 0.7)])
    straight = mi.solve(replace(problem, obstacles=()), algorithm=algorithm)
    _, qs, _ = mi.simulate(problem, straight.z, 1001)
    assert clearance(problem.obstacles, 0.4, np.linspace(0, 1, 1001), qs[:, :2]).distance < -0.3
    result = mi.verify(mi.solve(problem, algorithm=algorithm))
    assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9
    assert result.clearance is not None and result.verified_clearance is not None
    assert result.verified_clearance.samples == 2001 and result.clearance.samples == 1001
    assert 0.0 <= result.verified_clearance.distance <= MARGIN + 0.05
    assert result.verified_clearance.distance == pytest.approx(result.clearance.distance, abs=1e-3)
    assert result.verified_clearance.obstacle == 0


def test_a_wall_across_the_route_blocks_and_names_itself() -> None:
    """Behind a wall the target cannot be reached clear: auto ends blocked naming the box;
    newton, which does not avoid, reaches it through the wall and is blocked as well."""
    wall = mi.Box((3.0, -30.0), (3.4, 30.0))
    problem = unicycle([mi.Disc((0.0, 9.0), 0.5), wall], target=[5.0, 0.0, 0.6])
    for algorithm in ("auto", "newton"):
        result = mi.verify(mi.solve(problem, algorithm=algorithm))
        assert result.status is mi.Status.BLOCKED and not result.converged, algorithm
        assert "obstacle 1 (box [3, 3.4] × [-30, 30])" in result.message
        assert result.verified_clearance is not None and result.verified_clearance.distance < 0
        assert result.verified_clearance.obstacle == 1


def test_verify_refutes_a_claimed_clear_motion() -> None:
    problem = unicycle([mi.Box((3.0, -30.0), (3.4, 30.0))], target=[5.0, 0.0, 0.6])
    claimed = replace(mi.solve(problem, algorithm="newton"), status=mi.Status.CONVERGED)
    checked = mi.verify(claimed)
    assert checked.status is mi.Status.BLOCKED and "enters obstacle 0" in checked.message


def test_a_start_inside_an_obstacle_is_refused_naming_it() -> None:
    with pytest.raises(mi.ProblemError) as caught:
        unicycle([mi.Disc((5.0, 5.0), 1.0), mi.Disc((0.5, 0.0), 0.3)])
    error = caught.value
    assert error.key == "q0" and "inside obstacle 1 (disc at (0.5, 0) of radius 0.3) by 0.2 m" in str(error)


@pytest.mark.parametrize(
    ("obstacles", "key", "reason"),
    [
        ([{"kind": "disc", "center": [0, 5], "radius": -1.0}], "obstacles[0].radius", "must be > 0"),
        ([{"kind": "disc", "center": [0, 5], "radius": math.inf}], "obstacles[0].radius", "must be finite"),
        ([{"kind": "box", "min": [1, 1], "max": [2, 1]}], "obstacles[0].max", "must exceed min"),
        ([{"kind": "cone"}], "obstacles[0].kind", "must be one of box, cylinder, disc, mesh, sphere"),
        ([mi.Disc((0, 5), 1.0)] * 1001, "obstacles", "at most 1000"),
    ],
)
def test_bad_obstacles_are_named(obstacles: list[object], key: str, reason: str) -> None:
    with pytest.raises(mi.ProblemError) as caught:
        unicycle(obstacles)  # type: ignore[arg-type]
    assert caught.value.key == key and reason in str(caught.value)


def test_an_enforced_steering_bound_is_kept_over_the_motion() -> None:
    """Fig. 3's solution steers to 0.193 rad; with |φ| ≤ 0.15 enforced, auto keeps it within
    (checked at 1,001 instants of the independent integration) by the margin of its penalty,
    where checked only it does not."""
    problem, _ = mi.load_problem(Path(__file__).resolve().parents[1] / "examples" / "paper_fig3.toml")
    from mobile_ik import files

    tables = files.problem_tables(problem)
    tables["platform"]["max_steering"] = 0.15
    for mode in ("check", "enforce"):
        tables["arm"]["limits"] = mode
        bounded, _ = files.problem_from_tables(tables, base=None, source="t")
        result = mi.verify(mi.solve(bounded))
        _, qs, _ = mi.simulate(bounded, result.z, 1001)
        steering = np.abs(qs[:, 3]).max()
        assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9, mode
        if mode == "check":
            assert steering > 0.19 and [v.name for v in result.limits] == ["phi"]
        else:
            assert 0.149 < steering <= 0.15 - 1e-3 * 0.3 and result.limits == ()


def test_the_command_line_verify_refutes_a_file_claiming_a_clear_motion(tmp_path: Path) -> None:
    from mobile_ik import cli

    problem = unicycle([mi.Box((3.0, -30.0), (3.4, 30.0))], target=[5.0, 0.0, 0.6])
    claimed = replace(mi.solve(problem, algorithm="newton"), status=mi.Status.CONVERGED)
    claimed.save(tmp_path / "r.json")
    assert cli.main(["verify", str(tmp_path / "r.json")]) == 1
    honest = mi.solve(problem, algorithm="newton")
    assert honest.status is mi.Status.BLOCKED
    honest.save(tmp_path / "h.json")
    assert cli.main(["verify", str(tmp_path / "h.json")]) == 1  # truthful, but no solution (issue 30)


def test_where_every_pseudo_inverse_stalls_inside_auto_tries_other_controls() -> None:
    """Problem 16 of benchmarks/obstacles.py (seed 2026): from z0, from where Newton stopped and
    from the search's closest point the pseudo-inverse stalls with the car steering beyond its
    bound; from the first other controls of the Halton design it reaches the target clear."""
    problem = mi.Problem.create(
        platform="car",
        q0=[8.01150482355186, 3.1773446408172106, 0.870891836988636, 0.0],
        urdf=RTR,
        x0=[-1.249609248229363, -1.886538113717335, 1.4104166733987684],
        harmonics=[1, 1],
        lambda0=[
            -2.398365397483575,
            -0.13197205892932296,
            -0.8658087564311221,
            0.8477380429558004,
            -0.26603835050702873,
            0.6754145926081303,
        ],
        target=[4.017107328858479, -4.207583204957869, -0.12754988498077657],
        obstacles=[
            mi.Disc((6.36010618120713, -0.3585808221156037), 0.8976875141508315),
            mi.Disc((6.8871725732855555, 1.5315991426935909), 0.975164107225433),
        ],
        platform_options={"radius": 0.4},
    )
    result = mi.verify(mi.solve(problem))
    assert result.status is mi.Status.CONVERGED and result.verified_error < 1e-9
    assert result.verified_clearance is not None and result.verified_clearance.distance >= 0.0
    assert result.limits == ()  # the steering within its bound, checked at 1,001 instants
    assert any("pseudo-inverse from other controls (1)" in event for event in result.events)


def test_a_reach_map_sees_the_obstacles() -> None:
    """Targets behind a wall are blocked, those before it reached clear (a map of 2 × 2 targets)."""
    problem = unicycle([mi.Box((3.0, -30.0), (3.4, 30.0))], target=[1.5, 0.0, 0.6])
    reach = mi.reachability(problem, "1.5:5.5:2, -0.5:0.5:2, 0.6", workers=1)
    before, behind = reach.status[:, 0], reach.status[:, 1]  # x = 1.5 and x = 5.5
    assert reach.status.shape == (2, 2) and list(before) == ["converged"] * 2, reach.status
    assert list(behind) == ["blocked"] * 2
