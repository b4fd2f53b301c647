"""Band-limited controls ``u(t) = P(t) λ`` (§3 of the paper)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from .validate import harmonics as valid_harmonics
from .validate import number

__all__ = ["FourierBasis"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FourierBasis:
    """Truncated Fourier series per control over the horizon ``[0, T]``.

    Control i has ``1 + 2 s_i`` coefficients in the paper's order
    ``λ^i = (λ0, λ1, λ2, …)`` multiplying ``[1, sin ωt, cos ωt, sin 2ωt, cos 2ωt, …]``,
    ``ω = 2π/T``; ``λ = (λ^1, …, λ^m)`` has ``s = Σ(1 + 2 s_i)`` entries.

    Args:
        harmonics: ``s_i`` for each control.
        horizon: ``T`` in seconds.
    """

    harmonics: tuple[int, ...]
    horizon: float = 1.0
    _offsets: tuple[int, ...] = field(init=False, repr=False, compare=False)
    _frequencies: FloatArray = field(init=False, repr=False, compare=False)
    _sine: NDArray[np.bool_] = field(init=False, repr=False, compare=False)
    _owner: NDArray[np.intp] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        harmonics = valid_harmonics(self.harmonics)
        horizon = number(self.horizon, "horizon", positive=True)
        object.__setattr__(self, "harmonics", harmonics)
        object.__setattr__(self, "horizon", horizon)
        sizes = [1 + 2 * h for h in self.harmonics]
        object.__setattr__(self, "_offsets", tuple(int(o) for o in np.cumsum([0, *sizes])))
        # per coefficient: its frequency j ω (0 for a constant) and whether it multiplies a sine
        # (the row is where(sine, sin(j ω t), cos(j ω t)), cos(0) = 1 exactly), and its control
        multiples: list[float] = []
        sine: list[bool] = []
        for h in self.harmonics:
            multiples.append(0.0)
            sine.append(False)
            for j in range(1, h + 1):
                multiples += [j, j]
                sine += [True, False]
        object.__setattr__(self, "_frequencies", np.array(multiples) * self.omega)
        object.__setattr__(self, "_sine", np.array(sine, dtype=bool))
        object.__setattr__(self, "_owner", np.repeat(np.arange(len(sizes)), sizes))

    @property
    def m(self) -> int:
        """Number of controls."""
        return len(self.harmonics)

    @property
    def size(self) -> int:
        """``s``, the number of coefficients."""
        return self._offsets[-1]

    @property
    def omega(self) -> float:
        """``ω = 2π / T``."""
        return 2.0 * np.pi / self.horizon

    def block(self, i: int) -> slice:
        """Slice of ``λ`` holding the coefficients ``λ^i`` of control i."""
        return slice(self._offsets[i], self._offsets[i + 1])

    def blocks(self) -> list[slice]:
        """All control blocks, in order."""
        return [self.block(i) for i in range(self.m)]

    def row(self, t: float) -> FloatArray:
        """The stacked basis values ``[P_{s_1}(t), …, P_{s_m}(t)]``, shape (s,)."""
        phase = self._frequencies * t
        return np.where(self._sine, np.sin(phase), np.cos(phase))

    def matrix(self, t: float) -> FloatArray:
        """The block-diagonal ``P(t)``, shape (m, s)."""
        row = self.row(t)
        P = np.zeros((self.m, self.size))
        for i in range(self.m):
            b = self.block(i)
            P[i, b] = row[b]
        return P

    def controls(self, lam: Sequence[float] | FloatArray, t: float | FloatArray) -> FloatArray:
        """``u(t) = P(t) λ``; shape (m,) for scalar t, (len(t), m) for an array of times."""
        lam = np.asarray(lam, dtype=float)
        if np.ndim(t) == 0:
            return self._sums(self.row(float(t)) * lam)
        return np.array([self._sums(self.row(float(ti)) * lam) for ti in np.asarray(t)])

    def controls_stacked(self, lams: FloatArray, times: FloatArray) -> FloatArray:
        """``u_k = P(t_k) λ_k`` for many coefficient vectors, one a column of ``lams`` (s, M),
        each at its own time ``times[k]`` (M,): shape (m, M), a column a vector, by NumPy.

        The values of :meth:`controls` (the same products, summed in the same order, entry by
        entry; each harmonic's sine and cosine computed once for all the controls that have it).
        """
        frequencies, rows = self._stacked_rows
        phase = frequencies[:, None] * np.asarray(times, dtype=float)
        table = np.concatenate([np.ones((1, phase.shape[1])), np.sin(phase), np.cos(phase)])
        terms = table[rows] * lams
        out = np.empty((self.m, phase.shape[1]))
        for i, block in enumerate(self.blocks()):
            out[i] = terms[block.start]
            for c in range(block.start + 1, block.stop):
                out[i] += terms[c]
        return out

    @cached_property
    def _stacked_rows(self) -> tuple[FloatArray, NDArray[np.intp]]:
        """:meth:`controls_stacked`'s table: the distinct frequencies ``j ω`` (j ≥ 1), and per
        coefficient its row of ``[1, sin(j ω t)…, cos(j ω t)…]``."""
        frequencies = np.unique(self._frequencies[self._frequencies > 0])
        at = np.searchsorted(frequencies, self._frequencies)
        rows = np.where(self._frequencies == 0, 0, np.where(self._sine, 1 + at, 1 + frequencies.size + at))
        return frequencies, rows.astype(np.intp)

    def _sums(self, terms: FloatArray) -> FloatArray:
        """The sum of ``terms`` over each control's coefficients, shape (m,)."""
        return np.bincount(self._owner, terms, minlength=self.m).astype(float)
