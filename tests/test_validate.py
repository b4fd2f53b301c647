"""mobile_ik.validate: the one checker of each kind of user value, its values and its refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mobile_ik.errors import ProblemError
from mobile_ik.validate import (
    MAX_VECTOR_LENGTH,
    flag,
    harmonics,
    is_finite_number,
    is_number,
    is_whole_number,
    number,
    vector,
    whole_number,
)


def refusal(call, *args, **kwargs) -> ProblemError:  # type: ignore[no-untyped-def]
    with pytest.raises(ProblemError) as raised:
        call(*args, **kwargs)
    return raised.value


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_a_finite_float_comes_back_equal(value: float) -> None:
    assert number(value, "k") == value and type(number(value, "k")) is float


def test_numbers_are_real_numbers_only() -> None:
    assert [is_number(v) for v in (1, 1.5, np.int64(3), np.float32(2.0))] == [True] * 4
    assert [is_number(v) for v in (True, np.bool_(False), "1", None, [1.0], 1j)] == [False] * 6
    assert number(np.int64(3), "k") == 3.0 and number(10**300, "k") == 1e300


@pytest.mark.parametrize(
    ("value", "options", "reason"),
    [
        (True, {}, "must be a number"),
        ("2", {}, "must be a number"),
        (math.inf, {}, "must be finite"),
        (math.nan, {}, "must be finite"),
        (10**400, {}, "must be a finite number"),
        (0.0, {"positive": True}, "must be > 0"),
        (-1e-300, {"positive": True}, "must be > 0"),
        (2.5, {"at_most": 2.0}, "must be ≤ 2"),
    ],
)
def test_number_refusals_name_the_key_and_value(value, options, reason) -> None:  # type: ignore[no-untyped-def]
    error = refusal(number, value, "solver.gamma", **options)
    assert (error.key, error.reason) == ("solver.gamma", reason)


def test_whole_numbers() -> None:
    assert whole_number(3, "k") == 3 and whole_number(np.int32(0), "k", minimum=0) == 0
    assert whole_number(10_000, "k", at_most=10_000) == 10_000
    for bad in (3.0, True, 0, 10_001):  # the message names the whole range
        error = refusal(whole_number, bad, "search_starts", at_most=10_000)
        assert (error.key, error.value, error.reason) == (
            "search_starts",
            bad,
            "must be a whole number in 1..10000",
        )
    for bad in (2.0, np.bool_(True), -1, "3"):
        assert refusal(whole_number, bad, "workers").reason == "must be a whole number ≥ 1"
    assert [is_whole_number(v) for v in (0, -3, np.int8(2))] == [True] * 3
    assert [is_whole_number(v) for v in (True, 3.0, "3", None)] == [False] * 4


def test_finite_numbers_and_numbers_that_may_be_undefined() -> None:
    assert [is_finite_number(v) for v in (0, -1.5, np.float32(2.0), 10**300)] == [True] * 4
    assert [is_finite_number(v) for v in (math.inf, math.nan, 10**400, True, "1")] == [False] * 5
    assert math.isnan(number(math.nan, "error", finite=False))
    assert number(-math.inf, "error", finite=False) == -math.inf
    assert refusal(number, 10**400, "error", finite=False).reason == "must be a finite number"


def test_flags() -> None:
    assert flag(True, "closed") is True and flag(np.bool_(False), "closed") is False
    for bad in (1, 0, "yes", None):
        error = refusal(flag, bad, "closed")
        assert (error.key, error.value, error.reason) == ("closed", bad, "must be true or false")


def test_harmonics() -> None:
    assert harmonics([2, 0, np.int64(1)]) == (2, 0, 1) and harmonics(np.array([1, 1])) == (1, 1)
    assert all(type(h) is int for h in harmonics(np.array([3])))
    assert harmonics((1, 2), controls=2, at_most=2) == (1, 2)
    cases = [
        (([],), {}, "harmonics", "at least one control is needed"),
        (("12",), {}, "harmonics", "must be a list of whole numbers"),
        ((7,), {}, "harmonics", "must be a list of whole numbers"),
        (([1, 1.0],), {}, "harmonics[1]", "must be a whole number ≥ 0"),
        (([1, -1],), {}, "harmonics[1]", "must be a whole number ≥ 0"),
        (([1, 51],), {"at_most": 50}, "harmonics[1]", "must be a whole number in 0..50"),
        (([1] * 5,), {"max_controls": 4}, "harmonics", "5 controls are too many"),
        (([1],), {"controls": 2}, "harmonics", "needs 2 entries (one per control), got 1"),
    ]
    for args, options, key, reason in cases:
        error = refusal(harmonics, *args, **options)
        assert (error.key, error.reason) == (key, reason)


def test_vectors() -> None:
    np.testing.assert_array_equal(vector([1, 2.5, np.float64(-3)], "x0", 3), [1.0, 2.5, -3.0])
    np.testing.assert_array_equal(vector(np.arange(4), "x0"), [0.0, 1.0, 2.0, 3.0])
    assert vector([], "x0").shape == (0,)
    assert (
        refusal(vector, [1.0, 2.0], "x0", 3, " (joints a, b, c)").reason
        == "needs 3 entries (joints a, b, c), got 2"
    )
    assert refusal(vector, "12", "x0").reason == "must be a list of numbers"
    assert refusal(vector, [1.0, True], "x0").reason == "must be a list of numbers"
    assert refusal(vector, np.zeros((2, 2)), "x0").reason == "must be a list of numbers"
    assert refusal(vector, [1.0, math.nan], "x0").reason == "must be finite numbers"
    assert refusal(vector, [0.0] * (MAX_VECTOR_LENGTH + 1), "x0").key == "x0"
    error = refusal(vector, [0.5, -2e9, 1.0], "lambda0", bound=1e9)
    assert (error.key, error.value, error.reason) == ("lambda0[1]", -2e9, "must be within ±1e+09")
