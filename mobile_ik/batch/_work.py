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
from ..results import Result, verify
from ..settings import SolverSettings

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


#: One input: the number of its base and its arrays (q0, x0, lambda0, target).
_Item = tuple[int, int, FloatArray, FloatArray, FloatArray, FloatArray]

#: What a worker sends back for one input: the fields of its result but the problem and settings.
_Payload = dict[str, Any]


def _structure(problem: Problem) -> tuple[Any, ...]:
    """What problems of one base share: :meth:`Problem.structure`, and where they came from."""
    return (*problem.structure(), str(problem.arm.path), problem.source)


def _solve_item(base: Problem, item: _Item, settings: SolverSettings, check: bool) -> _Payload:
    _, _, q0, x0, lambda0, target = item
    problem = base.replace(q0=q0, x0=x0, lambda0=lambda0, target=target)
    result = solve(problem, settings)
    if check:
        result = verify(result)
    return {name: getattr(result, name) for name in _RESULT_FIELDS}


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


def _chunks(items: list[_Item], workers: int, largest: int = MAX_CHUNK) -> list[list[_Item]]:
    size = max(1, min(largest, math.ceil(len(items) / (workers * CHUNKS_PER_WORKER))))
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


def _inputs_of(chunk: list[_Item]) -> list[int]:
    return [item[1] for item in chunk]
