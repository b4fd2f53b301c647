"""numba's cache of the package's compiled functions is stamped with every compiled source
(:func:`mobile_ik._compiling.stamp`): editing a callee's file recompiles its callers in others."""

from __future__ import annotations

import importlib
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import pytest
from numba.core.caching import NullCache

from mobile_ik import _compiling

#: A line of a package file that defines a compiled function, overload or intrinsic.
_COMPILED = re.compile(
    r"^\s*@(numba\.)?(njit|cfunc|intrinsic|overload)\b|numba\.(njit|cfunc)\(", re.MULTILINE
)


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(_compiling.PACKAGE).with_suffix("").parts)


def test_the_stamped_modules_are_every_package_module_that_defines_compiled_code() -> None:
    found = sorted(
        _module_name(path)
        for path in _compiling.PACKAGE.rglob("*.py")
        if "__pycache__" not in path.parts and _COMPILED.search(path.read_text(encoding="utf-8"))
    )
    assert found == sorted(_compiling.COMPILED_MODULES)


@pytest.mark.parametrize("name", _compiling.COMPILED_MODULES)
def test_every_cached_function_of_a_compiled_module_carries_the_stamp(name: str) -> None:
    module = importlib.import_module(f"mobile_ik.{name}")
    dispatchers = [
        value
        for value in vars(module).values()
        if isinstance(value, numba.core.dispatcher.Dispatcher) and value.__module__ == module.__name__
    ]
    for dispatcher in dispatchers:
        cache = dispatcher._cache
        assert not isinstance(cache, NullCache), dispatcher
        locator = cache._impl.locator
        assert type(locator).__name__.startswith("Stamped"), (dispatcher, locator)
        assert cache._cache_file._source_stamp[1] == _compiling.stamp()
        assert Path(cache.cache_path).resolve().is_relative_to(_compiling.PACKAGE)


def test_the_stamp_changes_with_any_one_compiled_source(tmp_path: Path, monkeypatch) -> None:
    assert re.fullmatch(r"[0-9a-f]{64}", _compiling.stamp())
    assert _compiling.stamp() == _compiling.stamp()  # read once a process
    shutil.copytree(_compiling.PACKAGE, tmp_path / "mobile_ik", ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_compiling, "PACKAGE", tmp_path / "mobile_ik")
    fresh = _compiling.stamp.__wrapped__
    seen = {fresh()}
    assert seen == {_compiling.stamp()}  # the copy's sources are the package's
    for name in _compiling.COMPILED_MODULES:
        path = (tmp_path / "mobile_ik").joinpath(*name.split(".")).with_suffix(".py")
        path.write_text(path.read_text(encoding="utf-8") + "# edited\n", encoding="utf-8")
        seen.add(fresh())
    assert len(seen) == 1 + len(_compiling.COMPILED_MODULES)
    (tmp_path / "mobile_ik" / "engine.py").write_text("# not compiled\n", encoding="utf-8")
    assert fresh() in seen  # another module is no part of it


#: Run in a copy of the package: the damped least-squares step of ``_steps`` (whose solve is
#: ``_lapack.cholesky_solve``, another file) at a fixed point, and the caller's cache counts.
_STEP = """\
import json
import numpy as np
from mobile_ik._lapack import LAPACK
from mobile_ik.algorithms import _steps

J = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, 3.0]])
e = np.array([0.3, -0.2])
inf = np.full(3, np.inf)
d = _steps.damped_least_squares(LAPACK["dposv"], J @ J.T, J, e, np.zeros(3), -inf, inf, 0.1, 1e9)[0]
stats = _steps.damped_least_squares.stats
hits, misses = sum(stats.cache_hits.values()), sum(stats.cache_misses.values())
print(json.dumps({"d": d.tolist(), "hits": hits, "misses": misses}))
"""


@pytest.mark.slow
def test_editing_a_callee_in_another_file_recompiles_its_cached_caller(tmp_path: Path) -> None:
    package = tmp_path / "mobile_ik"
    shutil.copytree(_compiling.PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(tmp_path), MOBILE_IK_CACHE_DIR=str(tmp_path / "cache"))

    def step() -> dict[str, object]:
        proc = subprocess.run(
            [sys.executable, "-c", textwrap.dedent(_STEP)],
            capture_output=True,
            text=True,
            timeout=600,
            env=env,
            cwd=tmp_path,
        )
        assert proc.returncode == 0, proc.stderr
        out: dict[str, object] = json.loads(proc.stdout.splitlines()[-1])
        return out

    cold, warm = step(), step()
    assert cold["misses"] == 1 and warm == {**cold, "hits": 1, "misses": 0}  # the cache works
    lapack = package / "_lapack.py"
    source = lapack.read_text(encoding="utf-8")
    # the line of cholesky_solve that solves into ``solution``; the edit doubles what it returns
    solved = "dtype=np.uint8), n, one, factor, n, solution, n, info))\n"
    assert source.count(solved) == 1
    lapack.write_text(source.replace(solved, solved + "    solution *= 2.0\n"), encoding="utf-8")
    edited = step()
    assert edited["hits"] == 0 and edited["misses"] == 1
    # d = −Jᵀ (J Jᵀ + μ I)⁻¹ e: the doubled solve doubles the step (the caller holds the new callee)
    assert edited["d"] == pytest.approx([2.0 * v for v in cold["d"]], rel=1e-12)  # type: ignore[attr-defined]
