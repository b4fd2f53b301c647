"""The paper's two experiments, the three algorithms, and honest statuses."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik.settings import DEFAULT_GAMMA

from .conftest import EXAMPLES, RTR, X0, car_problem


def test_fig2_converges_in_the_papers_order_and_verifies(fig2_result: mi.Result) -> None:
    r = fig2_result
    assert r.status is mi.Status.CONVERGED
    assert r.error < 1e-10
    assert 40 <= r.iterations <= 80  # the paper reports 50
    assert r.verified_error is not None and r.verified_error < 1e-9
    assert abs(r.verified_error - r.error) < 1e-11
    # the discrete scheme (19) leaves the invariant manifold, and says so
    assert r.manifold_drift > 1.0
    assert any("crossed" in e for e in r.events)


def test_fig3_converges_in_the_papers_order_and_verifies(fig3_result: mi.Result) -> None:
    r = fig3_result
    assert r.status is mi.Status.CONVERGED
    assert r.error < 1e-10
    assert 400 <= r.iterations <= 600  # the paper reports 500
    assert r.verified_error is not None and r.verified_error < 1e-9
    assert abs(r.verified_error - r.error) < 1e-11
    assert r.error_history.size == r.iterations + 1
    assert r.iterates.shape == (r.iterations + 1, 9)


def test_reported_drift_is_the_distance_from_the_initial_manifold(fig3_result: mi.Result, fig3) -> None:
    problem, _ = fig3
    h0 = problem.map.value(problem.z0)
    drift = [np.max(np.abs(problem.map.value(z) - h0)) for z in fig3_result.iterates]
    np.testing.assert_allclose(fig3_result.drift_history, drift, rtol=1e-12, atol=0)
    assert fig3_result.manifold_drift == pytest.approx(max(drift), rel=1e-12)


@pytest.mark.parametrize("harmonics", [(0, 0), (1, 1)])
def test_reduced_stays_on_the_invariant_manifold(harmonics) -> None:
    lam = [1.0, -0.1] if harmonics == (0, 0) else [1, 1, 1, -0.1, -0.1, -0.1]
    problem = car_problem(harmonics=harmonics, lam=lam, q0=(-1.0, 0.5, 0.0, 0.0))
    r = mi.verify(mi.solve(problem, algorithm="reduced", gamma=0.5))
    assert r.status is mi.Status.CONVERGED
    assert r.iterations > 5
    assert r.verified_error < 1e-9
    h0 = problem.map.value(problem.z0)
    for z in r.iterates:
        assert np.max(np.abs(problem.map.value(z) - h0)) < 1e-12
    assert r.manifold_drift < 1e-12


def test_reduced_on_fig2_stops_at_the_pole_and_says_so(fig2) -> None:
    problem, settings = fig2
    r = mi.solve(problem, settings, algorithm="reduced")
    assert r.status is mi.Status.ZERO_JOINT
    assert "x1" in r.message
    assert r.manifold_drift < 1e-12


def test_continuous_flow_follows_the_exponential_decay() -> None:
    problem = car_problem(harmonics=(0, 0), lam=[1.0, -0.1], q0=(-1.0, 0.5, 0.0, 0.0))
    r = mi.verify(mi.solve(problem, algorithm="continuous", gamma=1.0, max_iterations=5000))
    assert r.status is mi.Status.CONVERGED
    assert r.verified_error < 1e-9
    assert r.manifold_drift < 1e-6  # repeatable up to the ODE tolerance
    # e(θ) = e(0) exp(−γθ): the task point moves on the segment from K(z0) to y_d
    kin = problem.kinematics()
    y0 = kin(problem.z0)
    for z in r.iterates[1:]:
        y = kin(z)
        d = (y - problem.target) / np.linalg.norm(y0 - problem.target)
        u = (y0 - problem.target) / np.linalg.norm(y0 - problem.target)
        np.testing.assert_allclose(d, np.dot(d, u) * u, atol=1e-6)


def test_running_out_of_iterations_keeps_the_last_iterate(fig3) -> None:
    problem, settings = fig3
    r = mi.solve(problem, settings, max_iterations=10)
    assert r.status is mi.Status.MAX_ITERATIONS
    assert r.iterations == 10
    np.testing.assert_array_equal(r.z, r.iterates[-1])
    assert np.isfinite(r.error)


def test_wild_gain_ends_with_a_status_not_an_exception(fig2) -> None:
    problem, settings = fig2
    expected = {1.0: mi.Status.ZERO_JOINT, 1.9: mi.Status.DIVERGED, 3.0: mi.Status.DIVERGED}
    for gamma, status in expected.items():
        r = mi.solve(problem, settings, gamma=gamma, max_iterations=300)
        assert r.status is status, (gamma, r.status, r.message)
        assert np.all(np.isfinite(r.z)) and np.isfinite(r.error) and r.error > 1.0
        assert (
            "reached w(x) = 0" if status is mi.Status.ZERO_JOINT else "the controls ran away"
        ) in r.message
        np.testing.assert_array_equal(r.z, r.iterates[-1])  # the last good iterate is returned


def test_singular_extended_jacobian_is_reported() -> None:
    # reach l2 + l3 cos x3 = 0 and no platform motion: ∂k/∂x1 = 0, E = D loses rank
    problem = car_problem(harmonics=(0, 0), lam=[0.0, 0.0], x0=[1.0, 0.5, 2 * np.pi / 3])
    r = mi.solve(problem, algorithm="discrete", gamma=0.5)
    assert r.status is mi.Status.SINGULAR
    assert "singular" in r.message
    np.testing.assert_array_equal(r.z, problem.z0)


def test_zero_joint_in_a_flow_is_reported() -> None:
    problem = car_problem(harmonics=(0, 0), lam=[1.0, -0.1], q0=(-9.0, 0.0, 0.0, 0.0))
    r = mi.solve(problem, algorithm="reduced", gamma=1.0, max_iterations=50)
    assert r.status in (mi.Status.ZERO_JOINT, mi.Status.SINGULAR, mi.Status.DIVERGED)
    assert np.all(np.isfinite(r.z))


@pytest.mark.parametrize("q0", [(-9.0, 0.0, 0.0), (-9.0, 3.0, 0.0)])
@pytest.mark.parametrize("harmonics", [(0, 0), (1, 1)])
def test_unicycle_with_rtr_solves(q0, harmonics) -> None:
    lam = [1.0, -0.1] if harmonics == (0, 0) else [1, 1, 1, -0.1, -0.1, -0.1]
    problem = mi.Problem.create(
        platform="unicycle",
        q0=q0,
        urdf=RTR,
        x0=X0,
        harmonics=harmonics,
        lambda0=lam,
        target=[0, 0, 1],
        map_options={"joints": [1, 0]},
    )
    r = mi.verify(mi.solve(problem, algorithm="discrete", gamma=0.7))
    assert r.status is mi.Status.CONVERGED
    assert r.iterations < 100
    assert r.verified_error < 1e-9


def test_solve_is_deterministic(fig2) -> None:
    a = mi.solve(*fig2)
    b = mi.solve(*fig2)
    np.testing.assert_array_equal(a.iterates, b.iterates)


def test_continuous_flow_on_fig2_runs_into_a_singularity_and_says_so(fig2) -> None:
    problem, settings = fig2
    r = mi.solve(problem, settings, algorithm="continuous", gamma=1.0, max_iterations=5000)
    assert r.status is mi.Status.SINGULAR
    assert "condition number" in r.message
    assert r.manifold_drift < 1e-9  # the flow itself stayed on the manifold
    ev = problem.kinematics().evaluate(r.z)
    assert np.linalg.cond(mi.extended_jacobian(problem.map, ev)) > 1e6


# -- newton, pseudoinverse, auto, projection ----------------------------------------------


def _residual_norms(problem: mi.Problem, zs: np.ndarray) -> np.ndarray:
    """‖F(z)‖ = ‖(H(z) − H(z0), K(z) − y_d)‖ recomputed for each iterate."""
    kin, h0 = problem.kinematics(), problem.map.value(problem.z0)
    return np.array(
        [np.linalg.norm(np.concatenate([problem.map.value(z) - h0, kin(z) - problem.target])) for z in zs]
    )


def test_newton_converges_quadratically_to_a_repeatable_solution_on_fig3(fig3) -> None:
    problem, _ = fig3
    r = mi.verify(mi.solve(problem, algorithm="newton"))
    assert r.status is mi.Status.CONVERGED and r.repeatable
    assert r.final_drift <= 1e-9 and r.verified_error < 1e-9
    norms = _residual_norms(problem, r.iterates)
    assert np.all(np.diff(norms) < 0)  # globalised: ‖F‖ never grows
    # the last steps are Newton's: ‖F_{k+1}‖ ≤ C ‖F_k‖² with a moderate C (quadratic, not linear)
    tail = norms[norms > 1e-13][-4:]
    assert len(tail) >= 3
    for before, after in itertools.pairwise(tail):
        assert after <= 50.0 * before**2, (before, after)
    assert tail[-1] / tail[-2] < 1e-2 and tail[-2] / tail[-3] < 0.5


def test_newton_stalls_honestly_on_fig2(fig2) -> None:
    problem, _ = fig2
    r = mi.solve(problem, algorithm="newton")
    assert r.status is mi.Status.STALLED
    assert "no solution reachable from z0" in r.message
    assert np.all(np.diff(_residual_norms(problem, r.iterates)) < 0)


@pytest.mark.slow
def test_pseudoinverse_reaches_the_target_but_drifts(fig3) -> None:
    problem, _ = fig3
    r = mi.verify(mi.solve(problem, algorithm="pseudoinverse"))
    assert r.status is mi.Status.CONVERGED and r.verified_error < 1e-9
    assert not r.repeatable and r.final_drift > 1e-3
    # damped least squares: the steps shrink to the Gauss–Newton (minimum-norm) steps
    assert r.iterations < 30


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_fig2", "paper_fig3", "unicycle_rtr", "rrr_car"])
def test_auto_reaches_every_shipped_example_and_says_how_repeatable(name: str) -> None:
    problem, _ = mi.load_problem(EXAMPLES / f"{name}.toml")
    r = mi.verify(mi.solve(problem))
    assert r.settings.algorithm == "auto"
    assert r.status is mi.Status.CONVERGED and r.verified_error < 1e-9
    assert r.repeatable == (r.final_drift <= 1e-9)
    assert ("not repeatable" in r.message) == (not r.repeatable)
    h0 = problem.map.value(problem.z0)
    assert r.final_drift == pytest.approx(np.max(np.abs(problem.map.value(r.z) - h0)), rel=1e-12, abs=1e-15)


def test_auto_on_fig2_finds_less_drift_than_the_pseudoinverse(fig2) -> None:
    problem, _ = fig2
    auto = mi.solve(problem)
    plain = mi.solve(problem, algorithm="pseudoinverse")
    assert auto.converged and plain.converged
    assert auto.final_drift < 0.1 * plain.final_drift


def _counting_evaluations(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """A one-element list that counts every evaluation of ``K`` a solve makes from now on."""
    from mobile_ik.algorithms._run import Run

    count = [0]
    evaluate = Run.evaluate

    def counted(self, z, looseness=None):  # type: ignore[no-untyped-def]
        count[0] += 1
        return evaluate(self, z, looseness)

    monkeypatch.setattr(Run, "evaluate", counted)
    return count


def test_auto_leaves_newton_at_its_first_slow_step_on_fig2(fig2, monkeypatch: pytest.MonkeyPatch) -> None:
    problem, _ = fig2
    count = _counting_evaluations(monkeypatch)
    r = mi.verify(mi.solve(problem))
    assert r.converged and r.verified_error < 1e-9 and not r.repeatable
    assert count[0] <= 30  # 53 before Newton became impatient and the search stopped earlier
    (event,) = [e for e in r.events if "newton stalled" in e]
    assert "a step decreased ‖F‖² by less than 5 %" in event
    # Newton's iterates: every step but the last decreased ‖F‖² by at least 5 %
    last = int(event.split(":")[0].split()[1]) - 1
    phi = _residual_norms(problem, r.iterates[: last + 1]) ** 2
    ratios = phi[1:] / phi[:-1]
    assert np.all(ratios[:-1] < 0.95) and 0.95 <= ratios[-1] < 1.0


@pytest.mark.parametrize(
    ("name", "most", "repeatable"),
    [("paper_fig2", 30, False), ("paper_fig3", 36, True), ("unicycle_rtr", 32, True), ("rrr_car", 10, True)],
)
def test_auto_evaluations_on_the_shipped_examples(
    name: str, most: int, repeatable: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    problem, _ = mi.load_problem(EXAMPLES / f"{name}.toml")
    count = _counting_evaluations(monkeypatch)
    r = mi.solve(problem)
    assert r.converged and r.repeatable == repeatable
    assert count[0] <= most


def test_pseudoinverse_gives_up_when_it_creeps_towards_a_singular_configuration() -> None:
    # case 11 of benchmarks/robustness.py, seed 2026 (car, RTR arm, constant controls)
    problem = mi.Problem.create(
        platform="car",
        platform_options={"length": 1.0},
        q0=[-4.14168248124011, -0.6459983142917061, -1.3417822648852442, 0.0],
        urdf=RTR,
        x0=[1.4179994920135617, -0.5837527099353084, 1.6209833351972245],
        harmonics=(0, 0),
        lambda0=[2.884331263318699, 0.7462625240831797],
        target=[-10.071247453252054, 3.616530419376678, 0.8170056012718077],
        limits="check",  # the steering bound enforced would add its penalty to the stalled error
    )
    r = mi.solve(problem, algorithm="pseudoinverse")
    assert r.status is mi.Status.STALLED
    assert "decreased by less than 1 % in 10 iterations" in r.message
    assert r.error_history[-1] > 0.99 * r.error_history[-11] and r.error_history[-1] > 1.0
    assert r.iterations <= 60  # it crept on for 440 evaluations before this rule
    # auto reaches the target from there all the same
    a = mi.verify(mi.solve(problem))
    assert a.converged and a.verified_error < 1e-9


def test_the_projection_keeps_every_iterate_on_the_initial_manifold(fig3) -> None:
    problem, settings = fig3
    r = mi.verify(mi.solve(problem, settings, projection="orthogonal"))
    assert r.status is mi.Status.CONVERGED and r.verified_error < 1e-9
    assert r.manifold_drift <= 1e-12  # every iterate, not only the last
    plain = mi.solve(problem, settings)
    assert plain.manifold_drift > 0.5


def test_options_an_algorithm_does_not_take_are_refused(fig2) -> None:
    problem, settings = fig2
    for algorithm in ("newton", "pseudoinverse", "auto"):
        with pytest.raises(mi.ProblemError, match="takes no gamma") as info:
            mi.SolverSettings(algorithm=algorithm, gamma=0.4)
        assert info.value.key == "gamma"
    with pytest.raises(mi.ProblemError, match="takes no projection"):
        mi.SolverSettings(algorithm="reduced", projection="orthogonal")
    with pytest.raises(mi.ProblemError, match="must be one of"):
        mi.SolverSettings(algorithm="discrete", projection="sideways")
    # a new algorithm drops the old one's options it does not take; given ones are checked
    assert mi.solve(problem, settings, algorithm="newton", max_iterations=2).settings.gamma is None
    with pytest.raises(mi.ProblemError, match="takes no gamma"):
        mi.solve(problem, settings, algorithm="newton", gamma=0.3)


def test_the_gain_in_use_is_gamma_or_its_default() -> None:
    """One setting, one name: ``effective_gamma``."""
    assert mi.SolverSettings(algorithm="discrete").effective_gamma == DEFAULT_GAMMA
    assert mi.SolverSettings(algorithm="discrete", gamma=0.7).effective_gamma == 0.7
    assert not hasattr(mi.SolverSettings(algorithm="reduced", gamma=0.3), "gain")


def test_a_map_without_a_capability_is_refused_up_front() -> None:
    problem = car_problem(map="hyperbolic-eps", map_options={"eps": 0.2})
    with pytest.raises(mi.ProblemError, match="project") as info:
        mi.solve(problem, algorithm="discrete", projection="orthogonal")
    assert info.value.key == "projection"

    class Plain:  # value and jacobian only
        def __init__(self, inner) -> None:
            self.inner = inner

        def value(self, z):
            return self.inner.value(z)

        def jacobian(self, z):
            return self.inner.jacobian(z)

    plain = car_problem(map=Plain(car_problem().map))
    with pytest.raises(mi.ProblemError, match="on_manifold") as info:
        mi.solve(plain, algorithm="reduced")
    assert info.value.key == "algorithm"
    # the generic engine still runs it with the algorithms that need nothing more
    assert mi.solve(plain, algorithm="newton").status in (mi.Status.CONVERGED, mi.Status.STALLED)


def test_a_given_level_is_kept_by_newton(fig3) -> None:
    problem, _ = fig3
    first = mi.solve(problem, algorithm="newton")
    moved = problem.replace(target=problem.target + [0.05, -0.05, 0.0], x0=first.x, lambda0=first.lam)
    level = problem.map.value(problem.z0)
    r = mi.solve(moved, algorithm="newton", level=level)
    assert r.converged
    np.testing.assert_allclose(moved.map.value(r.z), level, rtol=0, atol=1e-9)


def test_largest_magnitude_is_numpys_max_abs() -> None:
    from mobile_ik.algorithms import _steps
    from mobile_ik.algorithms._run import largest_magnitude

    for values in (
        [1.0, -3.0, 2.0],
        [-0.0],
        [np.inf, -np.inf],
        [1.0, np.nan, -5.0],
        [np.nan, np.inf, -np.inf],
    ):
        a = np.array(values)
        np.testing.assert_equal(largest_magnitude(a), np.abs(a).max())
        np.testing.assert_equal(_steps.largest_magnitude(a), np.abs(a).max())
    assert largest_magnitude(np.zeros(0)) == 0.0 == _steps.largest_magnitude(np.zeros(0))


def test_enforced_limits_project_like_clip() -> None:
    from mobile_ik.algorithms import _steps
    from mobile_ik.algorithms._run import Run, StopError

    problem = car_problem(harmonics=(0, 0), lam=[0.7, -0.2])
    s = problem.basis.size
    run = Run(problem, problem.kinematics(), problem.map, problem.map.value(problem.z0), None)
    lower, upper = np.full(problem.z0.size, -np.inf), np.full(problem.z0.size, np.inf)
    lower[s:], upper[s:] = problem.z0[s:] - 0.1, problem.z0[s:] + 0.1
    run.box = (lower, upper)
    inside = problem.z0 + np.r_[0.5, -0.3, 0.05, -0.1, 0.1]
    outside = problem.z0 + np.r_[0.5, -0.3, 0.2, -0.1, -0.3]
    for z in (inside, outside):
        np.testing.assert_array_equal(run.evaluate(z).z, np.clip(z, lower, upper))
    push = np.ones(inside.size)
    assert _steps.pushed_out(inside, push, *run.box_arrays()).any()  # x1 at its upper bound, pushed out
    assert not _steps.pushed_out(problem.z0, push, *run.box_arrays()).any()
    with pytest.raises(StopError, match="non-finite"):
        run.evaluate(np.r_[np.nan, problem.z0[1:]])


_NOTHING_LOADS_WHILE_TIMED = """
import sys
from numba.core.registry import CPUDispatcher
import mobile_ik as mi
from mobile_ik import algorithms

def signatures():
    return {
        f"{name}.{attr}": len(value.signatures)
        for name, module in list(sys.modules.items()) if name.startswith("mobile_ik")
        for attr, value in vars(module).items() if isinstance(value, CPUDispatcher)
    }

prepared = algorithms._prepare
def spy(algorithm, run, start):
    prepared(algorithm, run, start)
    spy.before = signatures()
algorithms._prepare = spy
for path, algorithm in [(sys.argv[1], "auto"), (sys.argv[1], "discrete"), (sys.argv[1], "newton"),
                        (sys.argv[1], "pseudoinverse"), (sys.argv[2], "auto")]:
    problem, _ = mi.load_problem(path)
    mi.solve(problem, algorithm=algorithm)
    grown = {k: v for k, v in signatures().items() if v != spy.before.get(k, 0)}
    assert not grown, (algorithm, grown)
print("ok")
"""


@pytest.mark.slow
def test_the_compiled_steps_are_loaded_before_a_solve_is_timed() -> None:
    """In a fresh process, no compiled function gains a specialisation during the timed part
    of a solve (numba's loading of one takes milliseconds: it would be in ``seconds``)."""
    import subprocess
    import sys

    done = subprocess.run(
        [
            sys.executable,
            "-c",
            _NOTHING_LOADS_WHILE_TIMED,
            str(EXAMPLES / "paper_fig2.toml"),
            str(EXAMPLES / "ur5_car_pose.toml"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


@pytest.mark.parametrize("order", ["C", "F"])
def test_the_checked_solve_leaves_its_matrix_as_it_was(order: str) -> None:
    """``solve_checked`` solves through LAPACK's LU, which factors in place: on a copy, whatever
    the matrix's memory order (a column-major matrix was once overwritten by its factors)."""
    from mobile_ik.linalg import solve_checked

    matrix = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]], order=order)
    kept = matrix.copy()
    x = solve_checked(matrix, np.array([1.0, 2.0, 3.0]), "the test matrix")
    np.testing.assert_array_equal(matrix, kept)
    np.testing.assert_allclose(kept @ x, [1.0, 2.0, 3.0], rtol=0, atol=1e-14)
    single = np.array([[2.0]])
    np.testing.assert_array_equal(solve_checked(single, np.array([3.0]), "1 × 1"), [1.5])
    np.testing.assert_array_equal(single, [[2.0]])


def test_a_runaway_solve_ends_at_the_work_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    """The integrator work is bounded: with the bound lowered to 2e6 state-steps, Fig. 3's
    discrete run at a tiny gain (it would take all its 100,000 iterations) ends ``work_bound``
    after about bound / (steps × states) evaluations: the steps it really took, at 1e-6 once
    it contracts (its error decreases at every step, docs/design.md §4.5)."""
    import mobile_ik.algorithms._run as run_module

    monkeypatch.setattr(run_module, "WORK_BOUND", 2_000_000)
    problem, settings = mi.load_problem(EXAMPLES / "paper_fig3.toml")
    result = mi.solve(problem, settings, gamma=1e-9, max_iterations=100_000)
    assert result.status is mi.Status.WORK_BOUND and not result.converged
    states = problem.platform.n * (1 + problem.basis.size)
    steps = problem.kinematics(rtol=1e-6, atol=1e-6).evaluate(problem.z0).steps
    assert result.iterations == pytest.approx(2_000_000 / (steps * states), rel=0.2)
    assert "2e+06 integrator state-steps" in result.message
    # the bound holds for every phase of auto too
    monkeypatch.setattr(run_module, "WORK_BOUND", 20_000)
    assert mi.solve(problem).status is mi.Status.WORK_BOUND


def test_an_algorithm_is_one_declaration(monkeypatch: pytest.MonkeyPatch) -> None:
    """A new algorithm is one :class:`Algorithm` registered: the settings take its name and its
    declared options (and refuse the others), ``solve`` runs its entry, and the list of
    algorithms names it last; here a copy of ``newton`` under another name, bit for bit newton."""
    from mobile_ik import algorithms
    from mobile_ik.algorithms import ALGORITHM_REGISTRY, Algorithm, newton

    copy = Algorithm("newton-copy", newton.newton, options=frozenset({"search_starts"}), bounded=True)
    monkeypatch.setitem(ALGORITHM_REGISTRY._items, copy.name, copy)
    assert algorithms.ALGORITHMS[-1] == "newton-copy" and algorithms.ALGORITHMS[0] == "auto"
    assert mi.SolverSettings(algorithm="newton-copy", search_starts=3).search_starts == 3
    with pytest.raises(
        mi.ProblemError, match=r"takes no gamma \(it is an option of discrete, continuous, reduced\)"
    ):
        mi.SolverSettings(algorithm="newton-copy", gamma=0.3)
    problem = car_problem(harmonics=(0, 0), lam=[0.7, -0.2])
    mine, theirs = mi.solve(problem, algorithm="newton-copy"), mi.solve(problem, algorithm="newton")
    assert mine.settings.algorithm == "newton-copy" and mine.status == theirs.status
    np.testing.assert_array_equal(np.r_[mine.lam, mine.x], np.r_[theirs.lam, theirs.x])
    with pytest.raises(ValueError, match="declares unknown options"):
        Algorithm("bad", newton.newton, options=frozenset({"speed"}))
    with pytest.raises(mi.RegistryError, match="already registered"):
        algorithms.register_algorithm(Algorithm("newton", newton.newton))


def test_the_stop_rule_is_the_settings_own() -> None:
    """One stop rule, ``SolverSettings.reached``: an error strictly below the tolerance (NaN
    never); every algorithm that converges ends on an iterate it accepts."""
    settings = mi.SolverSettings(tolerance=1e-6)
    assert settings.reached(np.nextafter(1e-6, 0.0)) and not settings.reached(1e-6)
    assert not settings.reached(float("nan")) and not settings.reached(float("inf"))
    problem = car_problem(harmonics=(0, 0), lam=[0.7, -0.2])
    for name in ("auto", "newton", "pseudoinverse"):
        result = mi.solve(problem, algorithm=name, tolerance=1e-6)
        assert result.converged and settings.reached(result.error), name
        assert not settings.reached(result.error_history[-2]), name  # it stopped at the first
