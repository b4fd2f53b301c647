"""Shared fixtures: the RTR arm, the paper's problems and the examples' results, a headless browser,
helpers to write problem files."""

from __future__ import annotations

import importlib.util
import math
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi

ROOT = Path(__file__).resolve().parents[1]
RTR = ROOT / "urdf" / "rtr.urdf"
EXAMPLES = ROOT / "examples"
X0 = [math.pi / 2, 0.5, math.pi / 2]


@pytest.fixture(scope="session")
def rtr() -> mi.Arm:
    return mi.Arm(RTR, "tool")


@pytest.fixture(scope="session")
def fig2() -> tuple[mi.Problem, mi.SolverSettings]:
    return mi.load_problem(EXAMPLES / "paper_fig2.toml")


@pytest.fixture(scope="session")
def fig3() -> tuple[mi.Problem, mi.SolverSettings]:
    return mi.load_problem(EXAMPLES / "paper_fig3.toml")


@pytest.fixture(scope="session")
def fig2_result(fig2: tuple[mi.Problem, mi.SolverSettings]) -> mi.Result:
    return mi.verify(mi.solve(*fig2))


@pytest.fixture(scope="session")
def fig3_result(fig3: tuple[mi.Problem, mi.SolverSettings]) -> mi.Result:
    return mi.verify(mi.solve(*fig3))


@pytest.fixture(scope="session")
def unicycle_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "unicycle_rtr.toml"))


@pytest.fixture(scope="session")
def rrr_result() -> mi.Result:
    return mi.solve(*mi.load_problem(EXAMPLES / "rrr_car.toml"))


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """Headless Chromium driven by selenium (the viz tests that play a page)."""
    from .viz_helpers import CHROMEDRIVER, CHROMIUM, CHROMIUM_FLAGS, HAVE_BROWSER

    if not HAVE_BROWSER:
        pytest.fail("chromium and chromium-driver are required in CI")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="mobile_ik-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in [*CHROMIUM_FLAGS, f"--user-data-dir={profile}"]:
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_script_timeout(20)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def car_problem(harmonics=(1, 1), lam=None, q0=(-9.0, 3.0, 0.0, 0.0), **kw) -> mi.Problem:
    s = sum(1 + 2 * h for h in harmonics)
    if lam is None:
        lam = np.linspace(0.7, -0.2, s)
    return mi.Problem.create(
        platform="car",
        q0=q0,
        urdf=kw.pop("urdf", RTR),
        x0=kw.pop("x0", X0),
        harmonics=harmonics,
        lambda0=lam,
        target=[0.0, 0.0, 1.0],
        **kw,
    )


def toml_text(**tables: dict | list[dict]) -> str:
    """A problem file from tables (values as TOML literals via repr of lists/numbers/strings;
    a dict value an inline table, a list of tables an array of tables ``[[name]]``)."""

    def lit(v: object) -> str:
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {lit(x)}" for k, x in v.items()) + " }"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(lit(x) for x in v) + "]"
        if isinstance(v, float) and math.isnan(v):
            return "nan"
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)

    out = []
    for name, table in tables.items():
        for header, content in (
            [(f"[[{name}]]", t) for t in table] if isinstance(table, list) else [(f"[{name}]", table)]
        ):
            out.append(header)
            out += [f"{k} = {lit(v)}" for k, v in content.items()]
            out.append("")
    return "\n".join(out)


def paper_tables(**changes: dict) -> dict[str, dict]:
    """The Fig. 2 problem as tables, URDF path absolute, with per-table changes merged in."""
    tables = {
        "platform": {"name": "car", "q0": [-9.0, 0.0, 0.0, 0.0]},
        "arm": {"urdf": str(RTR), "tip": "tool", "x0": X0},
        "controls": {"horizon": 1.0, "harmonics": [0, 0], "lambda0": [1.0, -0.1]},
        "task": {"target": [0.0, 0.0, 1.0]},
        "map": {"name": "hyperbolic", "joints": [0, 1]},
        "solver": {"algorithm": "discrete", "gamma": 0.4, "tolerance": 1e-10, "max_iterations": 1000},
    }
    for table, values in changes.items():
        if values is None:
            tables.pop(table)
        else:
            tables.setdefault(table, {}).update(values)
    return tables


def without_module(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """Make ``import name`` (and its submodules) fail for the rest of the test."""
    for loaded in [m for m in sys.modules if m == name or m.startswith(f"{name}.")]:
        monkeypatch.delitem(sys.modules, loaded)
    monkeypatch.setitem(sys.modules, name, None)


def forbid(monkeypatch: pytest.MonkeyPatch, target: str, what: str) -> None:
    """Replace the callable at ``target`` by one that fails the test, saying ``what`` happened."""

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError(what)

    monkeypatch.setattr(target, refuse)


def load_benchmark(file: str, name: str) -> ModuleType:
    """``benchmarks/<file>`` imported by path as module ``name`` (benchmarks/ is not a package),
    once per process."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / file)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module
