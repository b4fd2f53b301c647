"""What every chunk of a batch is, wherever it runs: the inputs cut into chunks of items
(a base problem's number and an input's arrays), one item solved into the payload a worker
sends back, and the warning and error of a lost worker.  Shared by :mod:`.local` and
:mod:`.cluster`."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..algorithms import solve
from ..errors import MobileIKError
from ..problem import Problem
from ..results import Result, verify_many
from ..settings import SolverSettings
from ._continuation import BLOCK, solve_block

FloatArray = NDArray[np.float64]

#: ``progress(done, total)``: inputs solved so far, after each chunk.
BatchProgress = Callable[[int, int], None]

#: Chunks per worker a batch is cut into (enough to balance the load, few enough that the
#: per-task overhead stays small), and the largest chunk.
CHUNKS_PER_WORKER = 4
MAX_CHUNK = 64

_RESULT_FIELDS = tuple(f.name for f in fields(Result) if f.name not in ("problem", "settings"))


class WorkerLostWarning(UserWarning):
    """A worker process died mid-batch; the chunk it was solving is being retried."""


class WorkerLostError(MobileIKError):
    """A chunk of a batch killed its worker process twice.

    Attributes:
        inputs: the input numbers (0-based, input order) that have no result.
        results: every result in input order, None for the lost inputs.
    """

    def __init__(self, inputs: list[int], results: list[Result | None]) -> None:
        self.inputs = inputs
        self.results = results
        kept = len(results) - len(inputs)
        super().__init__(
            f"a worker process died twice while solving inputs {_ranges(inputs)} (retried once); "
            f"the other {kept} results are in the error's .results"
        )


#: ``each(index, result)``: called with each result in input order, as soon as it and every one
#: before it are solved.
BatchEach = Callable[[int, Result], None]


class _Sink:
    """Where the chunks of a batch end up, wherever they ran: their results in input order, the
    caller's ``progress`` told after each chunk, and ``each`` handed every result as soon as it
    and all before it are in (records stream in input order)."""

    def __init__(
        self,
        problems: Sequence[Problem],
        settings: SolverSettings,
        progress: BatchProgress | None,
        each: BatchEach | None,
    ) -> None:
        self.problems, self.settings, self.progress, self.each = problems, settings, progress, each
        self.results: list[Result | None] = [None] * len(problems)
        self.done = 0
        self.handed = 0  # the results handed to ``each`` so far: a prefix in input order

    def add(self, start: int, results: Sequence[Result]) -> None:
        """Results of the consecutive inputs from ``start`` on."""
        self.results[start : start + len(results)] = results
        self._after(len(results))

    def chunk(self, chunk: Sequence[_Item], payloads: Sequence[_Payload]) -> None:
        """A chunk's payloads (from a worker)."""
        for item, payload in zip(chunk, payloads):
            i = item[1]
            self.results[i] = Result(**payload, problem=self.problems[i], settings=self.settings)
        self._after(len(payloads))

    def _after(self, count: int) -> None:
        self.done += count
        if self.progress is not None:
            self.progress(self.done, len(self.results))
        if self.each is not None:
            while self.handed < len(self.results) and self.results[self.handed] is not None:
                self.each(self.handed, self.results[self.handed])  # type: ignore[arg-type]
                self.handed += 1


#: One input: the number of its base and its arrays (q0, x0, lambda0, target).
_Item = tuple[int, int, FloatArray, FloatArray, FloatArray, FloatArray]

#: What a worker sends back for one input: the fields of its result but the problem and settings.
_Payload = dict[str, Any]


def _structure(problem: Problem) -> tuple[Any, ...]:
    """What problems of one base share: :meth:`Problem.structure`, and where they came from."""
    return (*problem.structure(), str(problem.arm.path), problem.source)


def _solve_chunk(
    bases: Sequence[Problem], items: Sequence[_Item], settings: SolverSettings, check: bool, continued: bool
) -> list[_Payload]:
    """The payloads of a chunk's items, in its order (:func:`_solved`)."""
    problems = [_problem(bases[item[0]], item) for item in items]
    results = _solved(problems, _inputs_of(items), settings, check, continued)
    return [{name: getattr(r, name) for name in _RESULT_FIELDS} for r in results]


def _solved(
    problems: Sequence[Problem], inputs: Sequence[int], settings: SolverSettings, check: bool, continued: bool
) -> list[Result]:
    """The results of consecutive inputs (numbers ``inputs``), in their order: each solved on its
    own, or (``continued``) their blocks by continuation (:mod:`._continuation`; whole blocks:
    see :func:`_chunks`); re-checked together by :func:`mobile_ik.verify_many` where ``check``."""
    if continued:
        results = []
        for block in _blocks(inputs):
            results += solve_block(problems[block], inputs[block], settings)
    else:
        results = [solve(p, settings) for p in problems]
    return verify_many(results) if check else results


def _problem(base: Problem, item: _Item) -> Problem:
    _, _, q0, x0, lambda0, target = item
    return base.replace(q0=q0, x0=x0, lambda0=lambda0, target=target)


def _blocks(inputs: Sequence[int]) -> list[slice]:
    """The positions of each continuation block among consecutive ``inputs``: a block is the
    inputs ``BLOCK·j`` … ``BLOCK·(j + 1) − 1``."""
    out: list[slice] = []
    start = 0
    for k in range(1, len(inputs) + 1):
        if k == len(inputs) or inputs[k] // BLOCK != inputs[start] // BLOCK:
            out.append(slice(start, k))
            start = k
    return out


def _items(problems: list[Problem]) -> tuple[list[Problem], list[_Item]]:
    index: dict[tuple[Any, ...], int] = {}
    bases: list[Problem] = []
    items: list[_Item] = []
    for i, p in enumerate(problems):
        key = _structure(p)
        if key not in index:
            index[key] = len(bases)
            bases.append(p)
        items.append((index[key], i, p.q0, p.x0, p.lambda0, p.target))
    return bases, items


def _chunks(
    items: list[_Item], workers: int, largest: int = MAX_CHUNK, continued: bool = False
) -> list[list[_Item]]:
    """``items`` cut into chunks for ``workers``: about :data:`CHUNKS_PER_WORKER` each, at most
    ``largest`` items; whole continuation blocks where ``continued`` (a chunk is then a whole
    number of blocks, at least one)."""
    size = max(1, min(largest, math.ceil(len(items) / (workers * CHUNKS_PER_WORKER))))
    if continued:
        size = BLOCK * max(1, size // BLOCK)
    return [items[i : i + size] for i in range(0, len(items), size)]


def _ranges(inputs: Sequence[int]) -> str:
    """``[0, 1, 2, 5]`` → ``"0–2, 5"``."""
    spans: list[list[int]] = []
    for i in sorted(inputs):
        if spans and spans[-1][1] == i - 1:
            spans[-1][1] = i
        else:
            spans.append([i, i])
    return ", ".join(str(a) if a == b else f"{a}–{b}" for a, b in spans)


def _inputs_of(chunk: Sequence[_Item]) -> list[int]:
    return [item[1] for item in chunk]
