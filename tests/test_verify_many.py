"""mobile_ik.verify_many (mobile_ik.results): the one-by-one verify of many results at once.

Every record of a mixed batch — car and unicycle, position and pose tasks, obstacles, limits
checked and enforced, records whose re-check refutes their claim, records that cannot be
integrated — verifies as :func:`mobile_ik.verify` verifies it alone: errors to 1e-12 (they
agree to about 1e-15), the same statuses, limits and clearance.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import files
from mobile_ik.results import VERIFY_CHUNK, _groups, verification_agrees

from .conftest import EXAMPLES

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
#: verify_many's errors against verify's (they take the same steps; the stack reorders sums)
AGREEMENT = 1e-12


def perturbed(result: mi.Result, rng: np.random.Generator, size: float) -> mi.Result:
    """``result`` at a nearby configuration, its claims kept (verify re-judges them)."""
    lam = result.lam + size * rng.standard_normal(result.lam.shape)
    x = result.x + size * rng.standard_normal(result.x.shape)
    return dataclasses.replace(result, lam=lam, x=x, verified_error=None)


def steering_bounded(result: mi.Result, steering: float, limits: str) -> mi.Result:
    """A car result re-read with ``|φ| ≤ steering`` and ``[arm] limits``, claiming convergence."""
    tables = files.problem_tables(result.problem)
    tables["platform"]["max_steering"] = steering
    tables["arm"]["limits"] = limits
    problem, _ = files.problem_from_tables(tables, base=None, source="t")
    return dataclasses.replace(result, problem=problem, limits_mode=limits, status=mi.Status.CONVERGED)


def disc_on_the_way(result: mi.Result) -> mi.Result:
    """A result with a clear motion re-read with one more disc where its platform is halfway."""
    _, qs, _ = mi.trajectory(result, 3)
    tables = files.problem_tables(result.problem)
    disc = {"kind": "disc", "center": [float(qs[1, 0]), float(qs[1, 1])], "radius": 0.3}
    tables["obstacles"] = [*tables.get("obstacles", []), disc]
    problem, _ = files.problem_from_tables(tables, base=None, source="t")
    return dataclasses.replace(result, problem=problem, status=mi.Status.CONVERGED)


def assert_agrees(many: mi.Result, one: mi.Result) -> None:
    """``many`` is ``one`` to :data:`AGREEMENT` in the errors, equal in what they decide."""
    for name in ("verified_error", "verified_position_error", "verified_orientation_error"):
        a, b = getattr(many, name), getattr(one, name)
        if b is None or math.isnan(b):
            assert a is b or (a is not None and math.isnan(a)), name
        else:
            assert abs(a - b) <= AGREEMENT, (name, a, b)
    assert many.status is one.status and many.message == one.message
    assert [v.kind for v in many.limits] == [v.kind for v in one.limits]
    assert [v.name for v in many.limits] == [v.name for v in one.limits]
    for a, b in zip(many.limits, one.limits):
        assert abs(a.value - b.value) <= AGREEMENT and a.time == pytest.approx(b.time, abs=1e-12)
    if one.verified_clearance is None:
        assert many.verified_clearance is None
    else:
        assert many.verified_clearance is not None
        assert abs(many.verified_clearance.distance - one.verified_clearance.distance) <= AGREEMENT
        assert many.verified_clearance.time == one.verified_clearance.time
        assert many.verified_clearance.clear is one.verified_clearance.clear
    # and nothing else of the record changed
    assert dataclasses.replace(many, **_verified_fields(one)) == one


def _verified_fields(result: mi.Result) -> dict[str, Any]:
    names = ("status", "message", "limits", "verified_clearance", "verified_error")
    names += ("verified_position_error", "verified_orientation_error")
    return {name: getattr(result, name) for name in names}


@pytest.fixture(scope="module")
def mixed() -> list[mi.Result]:
    """The examples' results (car, unicycle, pose tasks, obstacles), each with three nearby
    records, the obstacles' with a disc on its way, and Fig. 3's under a steering bound it
    leaves, checked and enforced."""
    rng = np.random.default_rng(2027)
    out = []
    for name in ("paper_fig2", "rrr_car", "unicycle_rtr", "ur5_car_pose", "panda_unicycle_pose", "obstacles"):
        problem, settings = mi.load_problem(EXAMPLES / f"{name}.toml")
        result = mi.solve(problem, settings)
        out += [result, *(perturbed(result, rng, size) for size in (1e-9, 1e-4, 1e-2))]
    blocked = disc_on_the_way(out[-4])
    out += [blocked, perturbed(blocked, rng, 1e-6)]
    fig3 = mi.solve(*mi.load_problem(EXAMPLES / "paper_fig3.toml"))
    for limits in ("enforce", "check"):
        bounded = steering_bounded(fig3, 0.01, limits)
        out += [bounded, perturbed(bounded, rng, 1e-6)]
    return out


def test_verify_many_agrees_with_verify_on_a_mixed_batch(mixed: list[mi.Result]) -> None:
    ones = [mi.verify(result) for result in mixed]
    many = mi.verify_many(mixed)
    assert len(many) == len(mixed)
    for a, b in zip(many, ones):
        assert_agrees(a, b)
    worst = max(abs(a.verified_error - b.verified_error) for a, b in zip(many, ones))
    assert worst <= 1e-13  # in fact about 1e-15: the same steps, sums in another order
    # the batch covers what it claims: both platforms, pose tasks, a clearance, both refutations
    statuses = {r.status for r in many}
    assert {mi.Status.CONVERGED, mi.Status.STATE_BOUND, mi.Status.BLOCKED} <= statuses
    assert any(r.verified_orientation_error is not None for r in many)
    assert {r.problem.platform.name for r in many} == {"car", "unicycle"}
    assert max(len(g) for g in _groups(mixed)) >= 4  # stacked, not one by one


def test_verify_many_agrees_on_the_robustness_problems() -> None:
    """The benchmark's generator (benchmarks/robustness.py): 24 problems, each solved by the
    pseudo-inverse and at three nearby configurations, verified at once and one by one."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        from robustness import random_problems
    finally:
        sys.path.remove(str(BENCHMARKS))
    rng = np.random.default_rng(11)
    records = []
    for case in random_problems(24, 2026):
        result = mi.solve(case.problem, algorithm="pseudoinverse")
        records += [result, *(perturbed(result, rng, size) for size in (1e-8, 1e-3, 1e-1))]
    many = mi.verify_many(records)
    for a, record in zip(many, records):
        assert_agrees(a, mi.verify(record))
    solved = [r for r in many[::4] if r.converged]
    assert len(solved) >= 20 and all(r.verified_error <= 1e-9 for r in solved)  # the solves verify


def test_a_record_that_cannot_be_integrated_is_nan_and_leaves_the_others_alone(
    mixed: list[mi.Result],
) -> None:
    good = mixed[:4]  # Fig. 2 and three nearby records: one group
    blown = dataclasses.replace(good[0], lam=np.full_like(good[0].lam, 1e300))  # finite, overflows
    nan = dataclasses.replace(good[1], lam=np.full_like(good[1].lam, np.nan))
    batch = [good[0], blown, good[1], nan, good[2], good[3]]
    assert len(_groups(batch)) == 2  # the blown record is stacked with the good ones
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        many = mi.verify_many(batch)
        alone = [mi.verify(r) for r in batch]
    for k in (1, 3):
        assert math.isnan(many[k].verified_error) and math.isnan(many[k].verified_position_error)
        assert_agrees(many[k], alone[k])
        assert not verification_agrees(many[k])
    for k in (0, 2, 4, 5):
        assert_agrees(many[k], alone[k])
        assert math.isfinite(many[k].verified_error) and many[k].verified_error < 0.1
    # the good records verify exactly as in a batch without the bad ones
    clean = mi.verify_many([good[0], good[1], good[2], good[3]])
    assert [many[0], many[2], many[4], many[5]] == clean


def test_a_record_verifies_to_the_same_bits_in_any_batch(mixed: list[mi.Result]) -> None:
    """Whatever else is in its stack (a batch split otherwise across workers): the same result."""
    whole = mi.verify_many(mixed)
    alone = [mi.verify_many([record])[0] for record in mixed]
    halves = mi.verify_many(mixed[::2]) + mi.verify_many(mixed[1::2])
    assert whole == alone and whole[::2] + whole[1::2] == halves


def test_a_platform_whose_fields_take_one_state_is_verified_one_by_one(mixed: list[mi.Result]) -> None:
    """A plugin that overrides ``G`` with a one-state function is taken not to broadcast
    (``G_broadcasts`` false) and its records are verified by verify itself."""
    car = mixed[0].problem.platform

    class OneState(type(car)):  # type: ignore[misc]
        def G(self, q):  # type: ignore[no-untyped-def]
            if np.ndim(q) != 1:
                raise AssertionError("asked for a stack")
            return super().G(q)

    assert type(car).G_broadcasts and not OneState.G_broadcasts
    platform = OneState(**car.values)
    platform.name = car.name
    records = []
    for result in mixed[:4]:
        problem = dataclasses.replace(result.problem, platform=platform)
        records.append(dataclasses.replace(result, problem=problem))
    many = mi.verify_many(records)
    for a, record in zip(many, records):
        assert a == mi.verify(record)


def test_batches_larger_than_a_chunk_and_the_order_of_records(mixed: list[mi.Result]) -> None:
    rng = np.random.default_rng(5)
    base = mixed[4]  # rrr_car
    records = [perturbed(base, rng, 1e-3) for _ in range(VERIFY_CHUNK + 3)]
    records.insert(7, mixed[8])  # a unicycle among them
    many = mi.verify_many(records)
    for k in (0, 7, VERIFY_CHUNK - 1, VERIFY_CHUNK, len(records) - 1):
        assert_agrees(many[k], mi.verify(records[k]))
    assert many[7].problem is records[7].problem and mi.verify_many([]) == []


def test_a_stack_of_states_gives_each_states_fields(mixed: list[mi.Result]) -> None:
    rng = np.random.default_rng(3)
    for name in ("car", "unicycle"):
        platform = mi.make_platform(name)
        qs = rng.uniform(-3, 3, size=(7, platform.n))
        stacked = platform.G(qs)
        assert stacked.shape == (7, platform.n, platform.m)
        for q, G in zip(qs, stacked):
            np.testing.assert_allclose(G, platform.G(q), rtol=0, atol=1e-15)
        assert platform.G(qs[0]).shape == (platform.n, platform.m)
    basis = mi.FourierBasis((2, 0, 1), 1.7)
    lams = rng.standard_normal((basis.size, 5))
    times = rng.uniform(0, 1.7, size=5)
    u = basis.controls_stacked(lams, times)
    for k in range(5):
        np.testing.assert_array_equal(u[:, k], basis.controls(lams[:, k], times[k]))


def test_fields_over_a_stack_where_numpys_printer_cannot_print_them(monkeypatch: pytest.MonkeyPatch) -> None:
    """The generated ``fields_stacked`` falls back to ``fields`` at each state (the same values)
    where SymPy's NumPy printer refuses an expression of the plugin's ``fields``."""
    from mobile_ik import _codegen

    printed = _codegen._rename

    def refuse(d: Any, expr: Any, q: str, u: str, stacked: bool = False) -> str:
        if stacked:
            raise RuntimeError("unsupported by the NumPy printer")
        return printed(d, expr, q, u, stacked)

    car = mi.make_platform("car")
    monkeypatch.setattr(_codegen, "_rename", refuse)
    namespace: dict[str, Any] = {}
    exec(compile(_codegen.generate_source(type(car)), "generated", "exec"), namespace)
    qs = np.random.default_rng(8).uniform(-3, 3, size=(6, car.n))
    stacked = np.asarray(namespace["fields_stacked"](qs.T, car.parameter_vector))
    assert stacked.shape == (car.n, car.m, 6)
    for k, q in enumerate(qs):
        np.testing.assert_array_equal(stacked[:, :, k], car.G(q))
