"""``_lapack``: the compiled calls of SciPy's LAPACK routines give what SciPy's wrappers give,
bit for bit (the module's claim, on which every iterate's bits rest)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import lapack

from mobile_ik._lapack import CHECKED_LU, LAPACK, checked_lu_solve, cholesky_solve, lu_solve

SIZES = (1, 2, 3, 6, 13)


def systems(seed: int, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """General square systems of size ``n``: random, ill-conditioned, and a transposed layout."""
    rng = np.random.default_rng(seed)
    out = []
    for scale in (1.0, 1e-6, 1e6):
        a = rng.standard_normal((n, n)) * scale
        out.append((a, rng.standard_normal(n)))
    graded = rng.standard_normal((n, n)) @ np.diag(np.logspace(0, -10, n))
    out.append((graded, rng.standard_normal(n)))
    out.append((np.asfortranarray(rng.standard_normal((n, n))), rng.standard_normal(n)))
    return out


@pytest.mark.parametrize("n", SIZES)
def test_lu_solve_is_dgesv(n: int) -> None:
    for a, b in systems(n, n):
        before = a.copy()
        solution, ok = lu_solve(LAPACK["dgesv"], a, b)
        _, _, expected, info = lapack.dgesv(a, b)
        assert ok == (info == 0)
        np.testing.assert_array_equal(solution, expected)
        np.testing.assert_array_equal(a, before)  # the matrix is left as it was


@pytest.mark.parametrize("n", SIZES)
def test_cholesky_solve_is_dposv(n: int) -> None:
    for a, b in systems(100 + n, n):
        spd = a @ a.T + n * np.eye(n)
        solution, ok = cholesky_solve(LAPACK["dposv"], spd, b)
        _, expected, info = lapack.dposv(spd, b, lower=0)
        assert ok and info == 0
        np.testing.assert_array_equal(solution, expected)


def test_cholesky_solve_refuses_what_dposv_refuses() -> None:
    indefinite = np.diag([1.0, -1.0, 2.0])
    _, ok = cholesky_solve(LAPACK["dposv"], indefinite, np.ones(3))
    assert not ok
    assert lapack.dposv(indefinite, np.ones(3), lower=0)[2] > 0


@pytest.mark.parametrize("n", SIZES)
def test_checked_lu_solve_is_dgetrf_dgecon_dgetrs(n: int) -> None:
    for a, b in systems(200 + n, n):
        before = a.copy()
        solution, rcond = checked_lu_solve(*CHECKED_LU, a, b)
        lu, pivots, info = lapack.dgetrf(a)
        assert info == 0
        expected_rcond, info = lapack.dgecon(lu, lapack.dlange("1", a), norm="1")
        assert info == 0
        expected, info = lapack.dgetrs(lu, pivots, b)
        assert info == 0
        assert rcond == expected_rcond
        np.testing.assert_array_equal(solution, expected)
        np.testing.assert_array_equal(a, before)


def test_checked_lu_solve_of_an_exactly_singular_or_non_finite_matrix() -> None:
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert lapack.dgetrf(singular)[2] > 0
    assert checked_lu_solve(*CHECKED_LU, singular, np.ones(2))[1] == 0.0
    nan = np.array([[1.0, np.nan], [0.0, 1.0]])
    assert np.isnan(checked_lu_solve(*CHECKED_LU, nan, np.ones(2))[1])
