"""Band-limited controls: the paper's coefficient order."""

from __future__ import annotations

import numpy as np
import pytest

import mobile_ik as mi


def test_coefficient_order_and_blocks() -> None:
    basis = mi.FourierBasis((2, 0, 1), horizon=2.0)
    assert basis.size == 5 + 1 + 3
    assert basis.blocks() == [slice(0, 5), slice(5, 6), slice(6, 9)]
    t = 0.3
    w = 2 * np.pi / 2.0
    row = basis.row(t)
    np.testing.assert_allclose(
        row[:5], [1, np.sin(w * t), np.cos(w * t), np.sin(2 * w * t), np.cos(2 * w * t)]
    )
    np.testing.assert_allclose(row[5:], [1, 1, np.sin(w * t), np.cos(w * t)])
    lam = np.arange(1.0, 10.0)
    u = basis.controls(lam, t)
    np.testing.assert_allclose(u, [row[:5] @ lam[:5], lam[5], row[6:] @ lam[6:]])


def test_invalid_harmonics_and_horizon() -> None:
    with pytest.raises(mi.ProblemError, match="whole number ≥ 0") as info:
        mi.FourierBasis((1, -1))
    assert info.value.key == "harmonics[1]"  # relative to the controls, not a file key
    for bad in (0.0, True, "1", 10**400):
        with pytest.raises(mi.ProblemError) as info:
            mi.FourierBasis((1,), horizon=bad)  # type: ignore[arg-type]
        assert info.value.key == "horizon"


@pytest.mark.parametrize("harmonics", [(0, 0), (1, 2), (3, 0, 2), (20, 20)])
def test_the_row_and_the_controls_are_the_closed_form(harmonics: tuple[int, ...]) -> None:
    """``row(t)`` is ``[1, sin ωt, cos ωt, sin 2ωt, …]`` per control, exactly (the same
    operations), and ``controls(λ, t)`` is ``P(t) λ`` to rounding."""
    basis = mi.FourierBasis(harmonics, 1.7)
    lam = np.random.default_rng(3).normal(size=basis.size)
    for t in np.linspace(0.0, 1.7, 11):
        expected: list[float] = []
        for h in harmonics:
            expected.append(1.0)
            for j in range(1, h + 1):
                expected += [np.sin(j * basis.omega * t), np.cos(j * basis.omega * t)]
        np.testing.assert_array_equal(basis.row(t), expected)
        np.testing.assert_allclose(basis.controls(lam, t), basis.matrix(t) @ lam, rtol=0, atol=1e-13)
    times = np.linspace(0.0, 1.7, 5)
    np.testing.assert_array_equal(basis.controls(lam, times), [basis.controls(lam, t) for t in times])
