"""The search of the start's invariant level (mobile_ik.algorithms.level_search): solutions on the
level, verified; the nearest returned; deterministic across processes; an honest report where the
level has no solution; its budget as a setting."""

from __future__ import annotations

import hashlib
import importlib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import cli

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import robustness

ROOT = Path(__file__).resolve().parent.parent
level_search = importlib.import_module("mobile_ik.algorithms.level_search")
design = importlib.import_module("mobile_ik.algorithms._design")


@pytest.fixture(scope="module")
def cases() -> list[robustness.Case]:
    return robustness.random_problems(12, 2026)


def drift(problem: mi.Problem, z: np.ndarray) -> float:
    """``‖H(z) − H(z0)‖∞``, from the map directly."""
    assert problem.map is not None
    return float(np.max(np.abs(problem.map.value(z) - problem.map.value(problem.z0))))


def metric(problem: mi.Problem, z: np.ndarray) -> float:
    """The documented distance from z0, written out here: RMS joint change plus RMS control
    change relative to the start's RMS control (at least 1)."""
    s = problem.basis.size
    lam0, x0 = problem.z0[:s], problem.z0[s:]
    sigma = max(1.0, math.sqrt(float(np.mean(lam0**2))))
    return math.sqrt(float(np.mean((z[s:] - x0) ** 2)) + float(np.mean((z[:s] - lam0) ** 2)) / sigma**2)


def test_every_solution_the_search_returns_lies_on_the_level_and_verifies(cases) -> None:
    found = 0
    for case in cases:
        result = mi.solve(case.problem, algorithm="level-search")
        assert result.search is not None and result.search.starts >= 1
        if not result.converged:
            assert result.status is mi.Status.STALLED and result.search.solutions == 0
            starts = result.search.starts
            assert result.message.startswith(f"no solution on the start's level found in {starts} starts")
            continue
        found += 1
        assert drift(case.problem, result.z) <= 1e-9 and result.repeatable
        checked = mi.verify(result)
        assert result.error < 1e-10 and checked.verified_error <= 1e-9
        assert result.search.distance == pytest.approx(metric(case.problem, result.z), rel=1e-12)
    assert found >= 6  # most of these problems have a solution on the level


def test_auto_returns_the_search_solution_where_newton_from_z0_stalls(cases) -> None:
    searched = unsearched = 0
    for case in cases:
        result = mi.solve(case.problem)
        if result.status is mi.Status.STATE_BOUND:  # reached, but the car steers beyond its bound
            assert [v.name for v in result.limits if v.kind == "state"] == ["phi"]
            continue
        assert result.converged and mi.verify(result).verified_error <= 1e-9
        assert result.search is not None  # every auto result says how hard it looked
        if result.search.starts == 0:  # Newton from z0 or the least-drift search was repeatable
            assert result.repeatable and result.search.reason.endswith(": no search")
            assert result.search.distance == pytest.approx(metric(case.problem, result.z), rel=1e-12)
            unsearched += 1
            continue
        # the search ran where auto's Newton from z0 gave up (it is impatient: a patient Newton may
        # still creep to a root), first from where it stopped
        assert any("a search of the start's level, from where it stopped" in e for e in result.events)
        if result.search.solutions:
            searched += 1
            assert result.repeatable and drift(case.problem, result.z) <= 1e-9
            assert "on the start's level" in result.message
            assert any("level search" in event for event in result.events)
        else:
            assert not result.repeatable or result.final_drift <= 1e-9
            assert "no solution on the start's level found" in result.message
    assert searched >= 3 and unsearched >= 1  # both kinds of answer occur


@pytest.mark.slow
def test_auto_reaches_a_target_on_another_arm_branch_from_other_joints() -> None:
    """Real arms seed 7, problem 31 (the Panda on a unicycle): the target lies on another branch of
    the arm than x0's (joint 1 at -1.13 against 1.13), so the pseudo-inverse from z0, from where
    Newton stopped and from the search's closest point stalls at task error 0.26; auto reaches it
    from the first of its other joint starts, and the answer verifies."""
    import real_arms

    case = real_arms.random_problems(32, 7)[31]
    assert case.label == "unicycle/Panda/(0, 0)"
    assert not mi.solve(case.problem, algorithm="pseudoinverse").converged
    result = mi.solve(case.problem)
    assert result.converged and mi.verify(result).verified_error <= 1e-9
    joints = [e for e in result.events if "pseudo-inverse from other joints" in e]
    assert len(joints) == 1 and "pseudo-inverse from other joints (1)" in joints[0]
    assert result.z[case.problem.basis.size] < 0.0 < case.problem.x0[0]  # on joint 1's other side
    again = mi.solve(case.problem)  # the starts are fixed by the problem: the same iterates
    assert np.array_equal(again.iterates, result.iterates)


def test_the_default_budget_doubles_where_the_design_spans_more_than_four_joints() -> None:
    """The Panda's pose example designs over six joints: 64 starts by default (its level holds no
    solution the search finds, so it spends them: 64 of the design, x0 and the least-drift
    points), 32 where ``search_starts`` says so; Fig. 2's three joints keep 32."""
    problem, settings = mi.load_problem(ROOT / "examples" / "panda_unicycle_pose.toml")
    assert len(problem.map.free_joints) == 6 > level_search.WIDE_DESIGN
    wide = mi.solve(problem, settings)
    assert wide.search.budget == level_search.WIDE_STARTS == 64
    assert wide.search.solutions == 0 and wide.search.starts == 66
    narrow = mi.solve(problem, settings, search_starts=32)
    assert narrow.search.budget == 32 and narrow.search.starts == 34
    assert wide.final_drift <= narrow.final_drift  # the longer search's answer is no worse
    fig2 = mi.load_problem(ROOT / "examples" / "paper_fig2.toml")[0]
    assert mi.solve(fig2).search.budget == level_search.DEFAULT_STARTS == 32


def test_the_nearest_of_the_solutions_found_is_returned(monkeypatch) -> None:
    """On a problem where the search finds several level-set solutions, each re-checked by Newton
    on the level and by verify, the one nearest to z0 by the documented metric is returned (the
    roots whose motion leaves a state bound, the car's steering, are refused and left out)."""
    paths: list[list] = []
    original = level_search._descend

    def recording(run, settings, level, start):
        usable, path, deferred = original(run, settings, level, start)
        if path is not None and not run.outside(path[-1]):
            paths.append(path)
        return usable, path, deferred

    monkeypatch.setattr(level_search, "_descend", recording)
    for case in robustness.random_problems(18, 2026):  # the first with two: the 18th
        paths.clear()
        result = mi.solve(case.problem, algorithm="level-search", search_starts=64)
        roots = [path[-1].z for path in paths]
        distinct = [z for i, z in enumerate(roots) if all(np.abs(z - w).max() > 1e-4 for w in roots[:i])]
        if len(distinct) < 2:
            continue
        for z in distinct:  # each is a solution on the level, checked independently
            assert drift(case.problem, z) <= 1e-9
            s = case.problem.basis.size
            start = case.problem.replace(lambda0=z[:s], x0=z[s:])
            again = mi.solve(start, algorithm="newton", level=case.problem.map.value(case.problem.z0))
            assert again.converged and again.iterations <= 1
        nearest = min(distinct, key=lambda z: metric(case.problem, z))
        np.testing.assert_allclose(result.z, nearest, atol=1e-9)
        assert result.search.solutions == len(distinct)
        return
    pytest.fail("no problem with two level-set solutions among the cases")


@pytest.mark.slow
def test_the_search_gives_the_same_answer_in_another_process(cases) -> None:
    case = next(c for c in cases if mi.solve(c.problem).search is not None)
    index = cases.index(case)

    def digest(result: mi.Result) -> str:
        return hashlib.sha256(result.iterates.tobytes() + result.z.tobytes()).hexdigest()

    here = digest(mi.solve(case.problem))
    code = (
        "import sys, hashlib; sys.path.insert(0, 'benchmarks'); import robustness, mobile_ik as mi; "
        f"r = mi.solve(robustness.random_problems(12, 2026)[{index}].problem); "
        "print(hashlib.sha256(r.iterates.tobytes() + r.z.tobytes()).hexdigest())"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == here


def stuck_problem() -> mi.Problem:
    """A car whose speed coefficient starts at 0: on the start's level (x_j λ_v = 0) it cannot
    move, so a target 20 m away has no solution there; off the level it is reachable."""
    problem, _ = mi.load_problem(ROOT / "examples" / "paper_fig2.toml")
    return problem.replace(lambda0=[0.0, -0.1], target=[11.0, 0.0, 1.0])


def test_a_level_without_solutions_is_reported_and_not_repeatable() -> None:
    problem = stuck_problem()
    result = mi.solve(problem)
    assert result.converged and mi.verify(result).verified_error <= 1e-9
    assert not result.repeatable and result.final_drift > 1e-3
    search = result.search
    assert search is not None and (search.solutions, search.distance) == (0, None)
    # the design's budget, then the least-drift points put on the level (one usable here)
    assert search.budget == mi.algorithms.DEFAULT_STARTS and search.starts == search.budget + 1
    assert search.reason == f"no solution on the start's level found in {search.starts} starts"
    assert result.message.endswith(search.reason)
    alone = mi.solve(problem, algorithm="level-search", search_starts=5)
    assert alone.status is mi.Status.STALLED and alone.search.starts == 5
    assert alone.message == "no solution on the start's level found in 5 starts"
    assert drift(problem, alone.z) <= 1e-9  # the returned iterate is z0, on the level


def test_the_search_and_its_report_survive_a_result_file(tmp_path) -> None:
    result = mi.solve(stuck_problem(), search_starts=3)
    path = tmp_path / "r.json"
    result.save(path)
    back = mi.Result.load(path)
    assert back.search == result.search and back.settings.search_starts == 3


@pytest.mark.parametrize("value", [0, -1, 1.5, 10_001, "8", True])
def test_a_bad_search_budget_is_refused(value) -> None:
    with pytest.raises(mi.ProblemError) as raised:
        mi.SolverSettings(search_starts=value)
    assert raised.value.key == "search_starts"


def test_the_search_budget_belongs_to_the_searching_algorithms() -> None:
    with pytest.raises(mi.ProblemError, match="takes no search_starts"):
        mi.SolverSettings(algorithm="newton", search_starts=8)
    assert mi.SolverSettings(search_starts=8).with_changes(algorithm="newton").search_starts is None


BAD_BUDGETS = [("0", "value 0"), ("10001", "value 10001"), ("2.5", "value 2.5"), ('"many"', "value 'many'")]


@pytest.mark.parametrize(("value", "shown"), BAD_BUDGETS)
def test_the_command_line_refuses_a_bad_budget_in_one_line(tmp_path, capsys, value, shown) -> None:
    text = (ROOT / "examples" / "paper_fig2.toml").read_text()
    text = text.replace('algorithm = "discrete"\ngamma = 0.4', f"search_starts = {value}")
    text = text.replace('"../urdf/rtr.urdf"', f'"{ROOT / "urdf" / "rtr.urdf"}"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out = tmp_path / "r.json"
    assert cli.main(["solve", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and "'solver.search_starts'" in err and shown in err
    assert not out.exists()


def test_enforced_limits_hold_at_the_search_solution() -> None:
    problem, _ = mi.load_problem(ROOT / "examples" / "paper_fig3.toml")
    result = mi.solve(problem)
    assert result.search is not None and result.repeatable
    lower, upper = problem.arm.lower, problem.arm.upper
    assert np.all(lower <= result.x) and np.all(result.x <= upper)
    assert result.limits == ()


def test_the_halton_points_are_scipys() -> None:
    """``_design.halton`` is SciPy's unscrambled Halton sequence, point for point, from any start
    (it is computed here to spare the solve process the import of ``scipy.stats``)."""
    from scipy.stats import qmc

    for dims in (1, 3, 6):
        expected = qmc.Halton(d=dims, scramble=False).random(300)
        np.testing.assert_allclose(design.halton(0, 300, dims), expected, rtol=0, atol=1e-15)
        np.testing.assert_allclose(design.halton(37, 100, dims), expected[37:137], rtol=0, atol=1e-15)


def test_design_ranges_follow_the_joint_kinds_and_limits() -> None:
    problem, _ = mi.load_problem(ROOT / "examples" / "paper_fig2.toml")
    lower, upper = design.design_ranges(problem, None)
    # RTR: x1 and x3 revolute, x2 prismatic; URDF limits ±100 are wider than the ranges
    np.testing.assert_array_equal(design.prismatic(problem), [False, True, False])
    np.testing.assert_allclose(lower, [-math.pi, -2.0, -math.pi])
    np.testing.assert_allclose(upper, [math.pi, 2.0, math.pi])
    s = problem.basis.size
    box = (np.full(s + 3, -np.inf), np.full(s + 3, np.inf))
    box[0][s + 1], box[1][s + 1] = 0.3, 0.8
    lower, upper = design.design_ranges(problem, (box[0][s:], box[1][s:]))
    assert (lower[1], upper[1]) == (0.3, 0.8)


def test_the_coupled_joints_are_designed_evenly_in_log_x_on_each_side_of_their_pole() -> None:
    """A coupled joint's range is ``COUPLED_REACH`` times another's, and ``toward_poles`` spreads
    the design over it evenly in ``log |x|`` from ``POLE_FLOOR`` outwards on each side of 0
    (``u < ½`` negative), or over a range on one side of 0 alone."""
    problem, _ = mi.load_problem(ROOT / "examples" / "paper_fig2.toml")
    lower, upper = design.design_ranges(problem, None, coupled=[0, 1])
    reach = design.COUPLED_REACH
    np.testing.assert_allclose(lower, [-reach * math.pi, -reach * 2.0, -math.pi])
    np.testing.assert_allclose(upper, [reach * math.pi, reach * 2.0, math.pi])
    floor = design.POLE_FLOOR
    u = np.array([0.0, 0.25, 0.5, 0.75, 0.999999])
    x = design.toward_poles(u, -4.0, 9.0)
    np.testing.assert_allclose(x[[0, 2, 4]], [-4.0, floor, 9.0], rtol=1e-4)
    np.testing.assert_allclose(x[[1, 3]], [-math.sqrt(floor * 4.0), math.sqrt(floor * 9.0)])
    one_sided = design.toward_poles(u, 0.5, 8.0)
    np.testing.assert_allclose(one_sided[[0, 2]], [0.5, 2.0])
    assert np.all(design.toward_poles(u, -8.0, 0.0) < 0.0)


def test_a_share_of_the_points_puts_the_coupled_joints_toward_their_poles() -> None:
    """``coupled_design`` takes ``toward_poles`` where the further coordinate is below
    ``POLE_SHARE`` and the range evenly elsewhere; in the search's design that is a quarter of
    the points, spread from the first 64 on."""
    u = np.array([0.1, 0.3, 0.6, 0.9])
    choice = np.array([0.0, 0.9, design.POLE_SHARE - 1e-9, design.POLE_SHARE])
    x = design.coupled_design(u, choice, -6.0, 6.0)
    near = choice < design.POLE_SHARE
    np.testing.assert_allclose(x[near], design.toward_poles(u, -6.0, 6.0)[near])
    np.testing.assert_allclose(x[~near], -6.0 + 12.0 * u[~near])
    for dims in (2, 7):
        share = np.mean(design.design(1, 64, dims + 1)[:, -1] < design.POLE_SHARE)
        assert abs(share - design.POLE_SHARE) < 0.05


def test_under_enforced_limits_no_search_solution_leaves_a_state_bound() -> None:
    """Fig. 3's level-set solutions steer beyond 0.1 rad: with ``|φ| ≤ 0.1`` enforced they are
    refused and the report says so; with 0.3 the returned one stays inside, checked densely."""
    from mobile_ik import files

    def bounded(steering: float) -> mi.Problem:
        problem, _ = mi.load_problem(ROOT / "examples" / "paper_fig3.toml")
        tables = files.problem_tables(problem)
        tables["platform"]["max_steering"] = steering
        tables["arm"]["limits"] = "enforce"
        return files.problem_from_tables(tables, base=None, source="t")[0]

    refused = mi.solve(bounded(0.1), algorithm="level-search")
    assert refused.status is mi.Status.STALLED and refused.search.solutions == 0
    assert refused.search.reason.endswith("found whose motion enters an obstacle or leaves a state bound)")
    kept = mi.solve(bounded(0.3), algorithm="level-search")
    assert kept.converged and kept.repeatable and kept.limits == ()
    _, qs, _ = mi.simulate(kept.problem, kept.z, 1001)
    assert np.abs(qs[:, 3]).max() <= 0.3


def test_the_search_serves_pose_tasks_on_real_arms() -> None:
    """The real-arm benchmark's Panda pose problems 7 and 13 (fingers locked, a held joint,
    limits enforced): Newton from z0 stalls and the search finds the level's solution."""
    import real_arms

    cases = real_arms.random_problems(14, 2026)
    for case in (cases[7], cases[13]):
        problem = case.problem
        assert problem.task.r == 6 and problem.arm.p == 7
        assert not mi.solve(problem, algorithm="newton").converged
        result = mi.verify(mi.solve(problem))
        assert result.converged and result.repeatable and result.search.solutions >= 1
        assert drift(problem, result.z) <= 1e-9
        assert result.verified_position_error <= 1e-9 and result.verified_orientation_error <= 1e-9
        assert np.all(problem.arm.lower <= result.x) and np.all(result.x <= problem.arm.upper)


class _Tanh(mi.maps.CouplingMap):
    """A user's coupling map with a crossing test of its own (so not a plain one)."""

    def weight(self, x):
        return np.tanh(x[self._joints])

    def weight_derivative(self, x):
        return 1.0 - np.tanh(x[self._joints]) ** 2

    def crossing(self, previous, z):
        return super().crossing(previous, z)


@pytest.mark.parametrize("name", ["hyperbolic", "hyperbolic-eps", "user"])
def test_a_trial_point_is_the_point_put_on_the_level_and_checked(name: str) -> None:
    """``Level.trial`` of a plain coupling map gives ``Level.point`` of the moved joints bit for
    bit, and refuses exactly the points ``Level.usable`` refuses (across a pole, at a pole, a
    control above the bound, not finite), for a map of the base class's checks and a user's."""
    level_module = importlib.import_module("mobile_ik.algorithms._level")
    run_module = importlib.import_module("mobile_ik.algorithms._run")
    problem = mi.Problem.create(
        platform="car",
        q0=(-9.0, 3.0, 0.0, 0.0),
        urdf=ROOT / "urdf" / "rtr.urdf",
        x0=[0.8, -0.5, 1.1],
        harmonics=(1, 0),
        lambda0=[0.7, 0.1, -0.1, -0.2],
        target=[0.0, 0.0, 1.0],
        map="hyperbolic" if name == "user" else name,
    )
    hmap = _Tanh(problem.map.layout) if name == "user" else problem.map
    kin = problem.kinematics()
    run = run_module.Run(problem, kin, hmap, hmap.value(problem.z0), None)
    level = level_module.Level(run)
    assert (level.rows is None) == (name == "user")
    z = problem.z0
    rng = np.random.default_rng(3)
    steps = [rng.normal(scale=scale, size=3) for scale in (0.1, 1.0, 3.0) for _ in range(20)]
    steps += [np.array([-0.8, 0.0, 0.0]), np.array([-0.8 + 1e-3, 0, 0]), np.array([np.nan, 0, 0])]
    steps += [np.array([-0.79, 0.0, 0.0]), np.array([-0.795, 0.0, 0.0]), np.array([np.inf, 0, 0])]
    with level_module.quiet():
        weights = level.weights(z)
        refused = 0
        for d in steps:
            moved = level.trial(z, weights, d)
            x = z[problem.basis.size :] + d
            point = level.point(x)
            if moved is None:
                refused += 1
                assert not level.usable(point, z)
                continue
            assert level.usable(point, z) and moved[0].tobytes() == point.tobytes()
            if level.rows is not None:
                assert moved[1].tobytes() == hmap.weight(x).tobytes()
    assert 2 <= refused < len(steps)


# -- the compiled descent (mobile_ik.algorithms._descent, _chain) ----------------------------

chain = importlib.import_module("mobile_ik.algorithms._chain")
descent = importlib.import_module("mobile_ik.algorithms._descent")

ARMS = [
    ("rtr.urdf", {}, (0.0, 0.0, 0.0)),
    ("rrr.urdf", {}, (0.1, -0.2, 0.3)),
    ("ur5.urdf", {}, (0.0, 0.0, 0.0)),
    ("panda.urdf", {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}, (0.0, 0.4, 0.0)),
    ("gen3.urdf", {}, (0.0, 0.0, 0.0)),
]


@pytest.mark.parametrize(("urdf", "lock", "rpy"), ARMS)
def test_the_compiled_chain_places_the_arm_as_pinocchio(urdf, lock, rpy) -> None:
    """The compiled chain's tip orientation, position and 6 × p Jacobian equal
    MobileManipulator.arm_frame's (Pinocchio's) to 1e-14 at random joints, mount turned or not,
    continuous joints (Gen3) beyond ±π included."""
    arm = mi.Arm(ROOT / "urdf" / urdf, "tool", lock=lock)
    manipulator = mi.MobileManipulator(mi.make_platform("unicycle"), arm, (0.1, 0.0, 0.4), rpy)
    parts = chain.chain_of(manipulator)
    assert parts is not None
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = rng.uniform(-4.0, 4.0, arm.p)
        R0, p0, J0 = manipulator.arm_frame(x)
        R, p, J = np.empty((3, 3)), np.empty(3), np.empty((6, arm.p))
        chain.chain_frame(x, *parts, R, p, J)
        np.testing.assert_allclose(R, R0, atol=1e-14, rtol=0)
        np.testing.assert_allclose(p, p0, atol=1e-14, rtol=0)
        np.testing.assert_allclose(J, J0, atol=1e-14, rtol=0)


def test_the_compiled_descent_gives_the_python_descents_answers(cases, monkeypatch) -> None:
    """On benchmark problems, level-search with the compiled descent and with the Python one
    (descent_of giving None) return the same answer: the same status, repeatable on the same
    problems, the same solution to 1e-9, the same starts tried; and each solution lies on the level
    to 1e-9 and verifies."""
    compiled = [mi.solve(case.problem, algorithm="level-search", search_starts=8) for case in cases[:8]]
    monkeypatch.setattr(level_search, "descent_of", lambda *args: None)
    python = [mi.solve(case.problem, algorithm="level-search", search_starts=8) for case in cases[:8]]
    found = 0
    for case, a, b in zip(cases, compiled, python):
        assert a.status == b.status and a.repeatable == b.repeatable
        assert a.search.starts == b.search.starts and a.search.solutions == b.search.solutions
        np.testing.assert_allclose(a.z, b.z, atol=1e-9, rtol=0)
        if a.converged:
            found += 1
            assert drift(case.problem, a.z) <= 1e-9
            assert mi.verify(a).verified_error <= 1e-9
    assert found >= 2


def test_the_compiled_descent_serves_position_tasks_on_hyperbolic_maps(cases) -> None:
    """descent_of serves the benchmark's problems (a position task, the hyperbolic map, a chain
    of revolute and prismatic joints) and no map whose weight is not the polynomial it gives."""
    problem = cases[0].problem
    hmap = problem.map
    assert hmap.weight_polynomial() == (0.0, 1.0, 0.0)

    class Shifted(type(hmap)):  # the weight changed, the polynomial not: refused
        def weight(self, x):
            return super().weight(x) + 1.0

    shifted = Shifted.__new__(Shifted)
    shifted.__dict__.update(hmap.__dict__)
    assert descent._polynomial(shifted, problem.arm.p) is None
    assert descent._polynomial(hmap, problem.arm.p) is not None
    assert chain.chain_of(problem.manipulator) is not None


def test_the_compiled_pose_error_and_its_jacobian_are_pinocchios() -> None:
    """_se3.log6_jacobian gives Pinocchio's log6 and Jlog6 to 1e-10 at random rigid motions of
    angles up to π (the axis near π is ill-conditioned in either), and at a small angle its Jlog6
    agrees with a central difference of log6."""
    import pinocchio as pin

    se3 = importlib.import_module("mobile_ik.algorithms._se3")
    rng = np.random.default_rng(4)
    e, J = np.empty(6), np.empty((6, 6))
    for angle in np.linspace(0.05, math.pi - 1e-4, 40):
        axis = rng.normal(size=3)
        motion = pin.SE3(pin.exp3(axis / np.linalg.norm(axis) * angle), rng.normal(size=3))
        se3.log6_jacobian(motion.rotation.copy(), motion.translation.copy(), e, J)
        np.testing.assert_allclose(e, pin.log6(motion).vector, atol=1e-10, rtol=0)
        np.testing.assert_allclose(J, pin.Jlog6(motion), atol=1e-10, rtol=0)
    motion = pin.SE3(pin.exp3(np.array([2e-4, -1e-4, 1.5e-4])), np.array([0.4, -1.0, 0.6]))
    se3.log6_jacobian(motion.rotation.copy(), motion.translation.copy(), e, J)
    h, difference = 1e-7, np.empty((6, 6))
    for i in range(6):
        step = np.zeros(6)
        step[i] = h
        ahead = pin.log6(motion * pin.exp6(pin.Motion(step))).vector
        behind = pin.log6(motion * pin.exp6(pin.Motion(-step))).vector
        difference[:, i] = (ahead - behind) / (2 * h)
    np.testing.assert_allclose(J, difference, atol=1e-8, rtol=0)


def test_the_compiled_descent_gives_the_python_answers_on_real_arms(monkeypatch) -> None:
    """On pose problems of the real arms (UR5, the Panda with one joint held, Gen3), level-search
    with the compiled descent and with the Python one return the same status, repeatability and
    solution (to 1e-8; a continuous joint's angle modulo 2π, the same configuration: the two
    descents round differently, and one ended a turn away on the Gen3's continuous joint_3); each
    solution lies on the level to 1e-9 and verifies."""
    import real_arms

    cases = real_arms.random_problems(9, 2026)
    compiled = [mi.solve(case.problem, algorithm="level-search", search_starts=8) for case in cases]
    monkeypatch.setattr(level_search, "descent_of", lambda *args: None)
    python = [mi.solve(case.problem, algorithm="level-search", search_starts=8) for case in cases]
    found = 0
    for case, a, b in zip(cases, compiled, python):
        assert a.status == b.status and a.repeatable == b.repeatable
        turning = np.concatenate([np.zeros(case.problem.basis.size, dtype=bool), case.problem.arm.continuous])
        gap = a.z - b.z
        gap[turning] = np.remainder(gap[turning] + np.pi, 2 * np.pi) - np.pi
        np.testing.assert_allclose(gap, 0.0, atol=1e-8, rtol=0)
        np.testing.assert_allclose(a.q_final, b.q_final, atol=1e-8, rtol=0)
        if a.converged:
            found += 1
            assert drift(case.problem, a.z) <= 1e-9
            assert mi.verify(a).verified_error <= 1e-9
    assert found >= 3
