"""benchmarks/robustness.py: its random problems are reachable and seeded; its counts add up."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mobile_ik as mi

from .conftest import load_benchmark

SEED = 3  # six problems whose discrete solves take about 2 s together (some seeds take 30 s)
COUNT = 6


rb = load_benchmark("robustness.py", "robustness_benchmark")


@pytest.fixture(scope="module")
def cases():  # type: ignore[no-untyped-def]
    return rb.random_problems(COUNT, SEED)


def test_targets_are_the_tool_positions_of_the_hidden_configurations(cases) -> None:  # type: ignore[no-untyped-def]
    assert len(cases) == COUNT
    for case in cases:
        problem = case.problem
        _, _, ys = mi.simulate(problem, case.z_star, np.array([0.0, problem.basis.horizon]))
        np.testing.assert_allclose(problem.target, ys[-1], rtol=0.0, atol=1e-9, err_msg=case.label)
        assert np.linalg.norm(problem.target - problem.kinematics().evaluate(problem.z0).y) > 1e-3


def test_problems_follow_the_stated_distributions(cases) -> None:  # type: ignore[no-untyped-def]
    for case in cases:
        problem = case.problem
        name, arm, harmonics = case.label.split("/")
        assert name == problem.platform.name and name in ("car", "unicycle")
        assert arm in ("RTR", "RRR") and problem.arm.p == 3
        assert harmonics == str(problem.basis.harmonics) and max(problem.basis.harmonics) <= 2
        if name == "car":
            assert problem.platform.values["length"] == 1.0 and problem.q0[3] == 0.0
        assert np.all(np.abs(problem.q0[:2]) <= 10.0) and abs(problem.q0[2]) <= np.pi
        s = problem.basis.size
        for x in (problem.x0, case.z_star[s:]):
            assert np.all((np.abs(x) >= 0.3) & (np.abs(x) <= 2.0))
        assert 1.0 <= abs(problem.lambda0[0]) <= 3.0 and np.all(np.abs(problem.lambda0[1:]) <= 1.0)
        assert abs(case.z_star[0]) <= 12.0 and case.z_star.shape == problem.z0.shape


def test_the_generator_is_deterministic(cases) -> None:  # type: ignore[no-untyped-def]
    again = rb.random_problems(COUNT, SEED)
    for case, other in zip(cases, again, strict=True):
        assert case.problem == other.problem
        assert case.label == other.label
        np.testing.assert_array_equal(case.z_star, other.z_star)
    different = rb.random_problems(COUNT, SEED + 1)
    assert all(c.problem != d.problem for c, d in zip(cases, different, strict=True))


def test_a_discrete_run_counts_every_problem_once(cases) -> None:  # type: ignore[no-untyped-def]
    summaries = rb.run(cases, ["discrete"])
    assert list(summaries) == ["discrete"]
    summary = summaries["discrete"]
    assert sum(summary.counts.values()) == COUNT
    assert [o.label for o in summary.outcomes] == [c.label for c in cases]
    results = [o.result for o in summary.outcomes]
    verified = [r.verified_error for r in results if r is not None and r.converged]
    recount = sum(v is not None and v <= 1e-9 for v in verified)
    assert summary.successes == recount
    successes = [r for r, o in zip(results, summary.outcomes, strict=True) if r is not None and o.success]
    assert summary.repeatables == sum(r.final_drift <= 1e-9 for r in successes)
    assert summary.false_convergences == 0
    assert summary.successes + sum(summary.failures.values()) == COUNT
    for outcome, case in zip(summary.outcomes, cases, strict=True):
        assert outcome.result is not None and outcome.result.problem == case.problem
        assert outcome.status == outcome.result.status.value
        assert outcome.final_drift == rb.final_drift(outcome.result)
    row = rb.row(summary)
    assert row["successes"] == recount and row["problems"] == COUNT
    assert row["repeatable"] == summary.repeatables
    assert rb.table(summaries).count("\n") == 2  # header, rule, one row
    for outcome, result in zip(summary.outcomes, results, strict=True):
        assert result is not None and outcome.repeatable == result.repeatable


def test_repeated_solves_are_identical_and_timed_by_the_least(cases, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    once = rb.solve_case(cases[0], "auto")
    seconds = iter([0.004, 0.002, 0.003])  # the three runs' result.seconds, in order
    real_solve = mi.solve

    def timed(*args, **kwargs):  # type: ignore[no-untyped-def]
        return dataclasses.replace(real_solve(*args, **kwargs), seconds=next(seconds))

    monkeypatch.setattr(mi, "solve", timed)
    thrice = rb.solve_case(cases[0], "auto", repeat=3)
    assert thrice.seconds == 0.002
    assert (thrice.status, thrice.iterations, thrice.verified_error) == (
        once.status,
        once.iterations,
        once.verified_error,
    )
    # a repeat that differs is reported, not averaged away
    first = real_solve(cases[0].problem, algorithm="auto")
    runs = iter([first, dataclasses.replace(first, iterations=first.iterations + 1)])
    monkeypatch.setattr(mi, "solve", lambda *a, **k: next(runs))
    with pytest.raises(RuntimeError, match="a repeated solve gave other iterates"):
        rb.solve_case(cases[0], "auto", repeat=2)


def test_unknown_algorithms_are_refused(cases) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="no-such-algorithm"):
        rb.run(cases[:1], ["no-such-algorithm"])


def test_a_refused_draw_is_redrawn_from_the_same_generator(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    draw = rb._draw
    calls = []

    def refuse_first(rng, arms):  # type: ignore[no-untyped-def]
        case = draw(rng, arms)  # consumes the generator as a real refused draw does
        calls.append(case)
        if len(calls) == 1:
            raise mi.ProblemError("refused for the test", key="x0")
        return case

    monkeypatch.setattr(rb, "_draw", refuse_first)
    (case,) = rb.random_problems(1, SEED)
    monkeypatch.undo()
    first_two = rb.random_problems(2, SEED)
    assert len(calls) == 2
    assert case.problem == first_two[1].problem and case.problem != first_two[0].problem


def test_the_fig2_size_rows_count_the_subset_only(cases) -> None:  # type: ignore[no-untyped-def]
    labels = ["car/RTR/(0, 0)", "car/RTR/(0, 0)"] + ["unicycle/RRR/(1, 1)"] * (COUNT - 2)
    labelled = [rb.Case(label, case.problem, case.z_star) for label, case in zip(labels, cases, strict=True)]
    drifts = [0.0, 0.5, 0.2, 0.3, 0.4, 0.6]
    outcomes = [
        rb.Outcome(case.label, "converged", None, 1e-12, 1e-3 * (i + 1), 5, drift, drift <= 1e-9, "")
        for i, (case, drift) in enumerate(zip(labelled, drifts, strict=True))
    ]
    (row,) = rb.fig2_rows(labelled, {"auto": rb.Summary("auto", outcomes)})
    assert row["problems"] == 2 and row["successes"] == 2 and row["repeatable"] == 1
    assert row["median_ms"] == pytest.approx(1.5) and row["median_final_drift"] == pytest.approx(0.25)
    assert rb.fig2_table([row]).count("\n") == 2
    assert rb.row(rb.Summary("auto", outcomes))["repeatable"] == 1


def test_the_full_system_newton_of_the_reference_finds_a_verified_root_on_the_level(cases) -> None:  # type: ignore[no-untyped-def]
    """reference's second descent: Newton on F(z) = (H − c, K − y_d) from random on-level joints
    returns, where it finds one, a root on the start's level to 1e-9 that verifies to 1e-9."""
    found = 0
    for index, case in enumerate(cases):
        z = rb.full_newton(case, 48, index)
        if z is None:
            continue
        found += 1
        problem = case.problem
        assert np.abs(problem.map.value(z) - problem.map.value(problem.z0)).max() <= 1e-9
        s = problem.basis.size
        result = mi.solve(problem.replace(lambda0=z[:s], x0=z[s:]), algorithm="newton")
        assert result.converged and mi.verify(result).verified_error <= 1e-9
    assert found >= 1


def test_the_reference_is_cached_for_its_problems_only(cases, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A reference is written whole to its cache, read back where the problems and starts are the
    same, and recomputed where the problems differ (their fingerprint)."""
    cache = tmp_path / "reference" / "r.json"
    known = rb.reference(cases[:3], 4, 4, cache)
    assert cache.is_file() and not cache.with_suffix(".tmp").exists()
    stored = rb.json.loads(cache.read_text())
    assert stored["known"] == known and stored["fingerprint"] == rb.fingerprint(cases[:3])
    stored["known"] = [not k for k in known]  # a read reference is the file's, not recomputed
    cache.write_text(rb.json.dumps(stored))
    assert rb.reference(cases[:3], 4, 4, cache) == [not k for k in known]
    assert rb.fingerprint(cases[:2]) != rb.fingerprint(cases[:3])
    assert rb.reference(cases[:2], 4, 4, cache) == known[:2]  # other problems: computed again
