"""Start-up: what a solve imports, SciPy's DOP853 loaded on its own, URDF texts validated once."""

from __future__ import annotations

import gc
import importlib
import importlib.metadata
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import _scipy
from mobile_ik._compiling import lazy_numba
from mobile_ik.cli import main

from .conftest import EXAMPLES, RTR

#: The tests of the lazy cache load: they apply where this numba is one it serves.
LAZY = pytest.mark.skipif(
    not lazy_numba(importlib.metadata.version("numba")), reason="numba's cache is loaded as numba does"
)


def test_the_lazy_load_serves_the_numba_releases_it_was_checked_against() -> None:
    assert lazy_numba("0.68.1") and lazy_numba("0.68.0rc1")
    assert not lazy_numba("0.69.0") and not lazy_numba("0.59.1") and not lazy_numba("1.0")
    assert not lazy_numba("dev")


#: Modules the solve path never needs: the viewer, figures, the cluster, the progress bar,
#: code generation (a warm cache), URDF validation (a text validated before), and SciPy's
#: ``linalg`` and ``sparse`` packages (LAPACK and DOP853 are loaded without them, ``_scipy``).
NOT_ON_THE_SOLVE_PATH = (
    "scipy.integrate",
    "scipy.linalg",
    "scipy.sparse",
    "yourdfpy",
    "trimesh",
    "sympy",
    "meshcat",
    "matplotlib",
    "dask",
    "distributed",
    "tqdm",
    "mobile_ik.viz",
)


def imported_after(code: str, env: dict[str, str] | None = None) -> dict[str, bool]:
    """Run ``code`` in a fresh Python; which of :data:`NOT_ON_THE_SOLVE_PATH` and a few more
    (numpy, numba, pinocchio) it imported."""
    names = (*NOT_ON_THE_SOLVE_PATH, "numpy", "numba", "pinocchio")
    script = textwrap.dedent(code) + textwrap.dedent(
        f"""
        import json, sys
        print(json.dumps({{name: name in sys.modules for name in {names!r}}}))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=EXAMPLES.parent,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def warm() -> None:
    """Compiled kernels, generated platform code and the validated URDF text in the cache."""
    mi.verify(mi.solve(*mi.load_problem(EXAMPLES / "paper_fig2.toml")))


@pytest.mark.slow
def test_load_solve_and_verify_import_none_of_the_optional_libraries(warm: None) -> None:
    found = imported_after(
        f"""
        import mobile_ik as mi
        problem, settings = mi.load_problem({str(EXAMPLES / "paper_fig2.toml")!r})
        result = mi.solve(problem, settings)
        assert result.converged
        """
    )
    assert [name for name in NOT_ON_THE_SOLVE_PATH if found[name]] == []
    found = imported_after(
        f"""
        import mobile_ik as mi
        result = mi.verify(mi.solve(*mi.load_problem({str(EXAMPLES / "paper_fig2.toml")!r})))
        assert result.verified_error < 1e-9
        """
    )
    assert [name for name in NOT_ON_THE_SOLVE_PATH if found[name]] == []


@pytest.mark.slow
def test_the_solve_command_imports_none_of_them(warm: None) -> None:
    found = imported_after(
        f"""
        from mobile_ik.cli import main
        assert main(["solve", {str(EXAMPLES / "paper_fig2.toml")!r}, "--json"]) == 0
        """
    )
    assert [name for name in NOT_ON_THE_SOLVE_PATH if found[name]] == []


def test_import_and_version_load_no_numerical_library() -> None:
    found = imported_after(
        """
        import mobile_ik
        from mobile_ik.cli import main
        try:
            main(["--version"])
        except SystemExit as exc:
            assert exc.code == 0
        """
    )
    assert {name: found[name] for name in ("numpy", "numba", "pinocchio")} == {
        "numpy": False,
        "numba": False,
        "pinocchio": False,
    }


def test_the_public_names_resolve_to_their_modules() -> None:
    import mobile_ik.algorithms
    import mobile_ik.reach
    import mobile_ik.results

    assert mi.solve is mobile_ik.algorithms.solve
    assert mi.verify is mobile_ik.results.verify
    assert mi.reachability is mobile_ik.reach.reachability
    assert set(mi.__all__) <= set(dir(mi))
    assert sorted(mi._HOMES) == sorted(mi.__all__)  # every public name has a home, and only those
    for name in mi.__all__:
        home = importlib.import_module(f"mobile_ik.{mi._HOMES[name]}")
        assert name in home.__all__, f"{name} is not public in {home.__name__}"
        assert getattr(mi, name) is getattr(home, name)
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        _ = mi.nonexistent  # type: ignore[attr-defined]


def test_the_tableau_and_the_solver_are_scipys() -> None:
    from scipy.integrate import DOP853
    from scipy.integrate._ivp import dop853_coefficients

    for name in ("A", "B", "C", "E3", "E5", "D"):
        np.testing.assert_array_equal(
            getattr(_scipy.dop853_coefficients, name), getattr(dop853_coefficients, name)
        )
    assert _scipy.dop853_coefficients.N_STAGES == dop853_coefficients.N_STAGES
    assert _scipy.DOP853.__qualname__ == "DOP853"

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return np.array([y[1], -np.sin(y[0]) + 0.3 * np.cos(2.0 * t)])

    ours = _scipy.DOP853(rhs, 0.0, np.array([1.0, 0.0]), 5.0, rtol=1e-12, atol=1e-12)
    theirs = DOP853(rhs, 0.0, np.array([1.0, 0.0]), 5.0, rtol=1e-12, atol=1e-12)
    steps = 0
    while ours.status == "running":
        ours.step()
        theirs.step()
        steps += 1
        assert (ours.t, ours.y.tolist()) == (theirs.t, theirs.y.tolist())  # bit for bit
    assert theirs.status == ours.status == "finished"
    assert steps > 10


#: Run in a fresh Python: a command (``sys.argv[1:]``), counting what numba does meanwhile — its
#: context's set-up (``refresh``), compiler passes, LLVM bitcode parsed, and the package's
#: functions loaded from the cache — and which SciPy packages it imported.
_COUNTED = """
import json, sys
import llvmlite.binding as ll
from numba.core import base, event

counts = {"refresh": 0, "passes": 0, "bitcode": 0, "loaded": 0}
refresh, parse = base.BaseContext.refresh, ll.parse_bitcode


def counted_refresh(self):
    counts["refresh"] += 1
    return refresh(self)


def counted_parse(data):
    counts["bitcode"] += 1
    return parse(data)


class Passes(event.Listener):
    def on_start(self, _event):
        counts["passes"] += 1

    def on_end(self, _event):
        pass


base.BaseContext.refresh, ll.parse_bitcode = counted_refresh, counted_parse
event.register("numba:run_pass", Passes())
from mobile_ik import _compiling

load = _compiling._load_overload


def counted_load(cache, sig, context):
    found = load(cache, sig, context)
    counts["loaded"] += found is not None
    return found


_compiling._load_overload = counted_load
from mobile_ik.cli import main

status = main(sys.argv[1:])
counts.update(status=status, **{name: name in sys.modules for name in ("scipy.linalg", "scipy.sparse")})
print(json.dumps(counts))
"""


def _counted(*args: str) -> dict[str, Any]:
    proc = subprocess.run(
        [sys.executable, "-c", _COUNTED, *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=EXAMPLES.parent,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])  # type: ignore[no-any-return]


@pytest.mark.slow
@LAZY
def test_a_warm_batch_and_solve_load_their_compiled_code_and_compile_nothing(tmp_path: Path) -> None:
    """The package's cached functions and the platform's generated ones are loaded without a
    compilation, without numba's context set-up and without parsing any LLVM bitcode
    (docs/design.md §4.1): if the cache missed or the lazy loading regressed, a count rises."""
    text = (EXAMPLES / "paper_fig2.toml").read_text().replace('"../urdf/rtr.urdf"', repr(str(RTR)))
    problem = tmp_path / "fig2_auto.toml"
    problem.write_text(text[: text.index("[solver]")] + '[solver]\nalgorithm = "auto"\n')
    targets = tmp_path / "targets.csv"
    targets.write_text("x,y,z\n-8.7,0.2,1.2\n-8.5,0.4,1.1\n-9.1,0.0,1.3\n")
    batch = ["batch", str(problem), "--targets", str(targets), "--out", str(tmp_path / "r.jsonl")]
    batch += ["--quiet", "--workers", "1"]
    _counted(*batch)  # fills the caches
    counts = _counted(*batch)
    assert counts["status"] == 0
    assert {k: counts[k] for k in ("refresh", "passes", "bitcode")} == {
        "refresh": 0,
        "passes": 0,
        "bitcode": 0,
    }
    assert counts["loaded"] >= 10  # the continuation's, the search's and the least drift's steps
    assert not counts["scipy.linalg"] and not counts["scipy.sparse"]
    solve = _counted("solve", str(EXAMPLES / "paper_fig2.toml"), "--quiet")
    assert {k: solve[k] for k in ("refresh", "passes", "bitcode")} == {
        "refresh": 0,
        "passes": 0,
        "bitcode": 0,
    }
    assert solve["loaded"] >= 3 and not solve["scipy.linalg"] and not solve["scipy.sparse"]


#: Run in a fresh Python: LAPACK's LU solve loaded from the cache, then a function compiled now
#: that calls it (which links the loaded library's bitcode, parsed only then).
_LINKED = """
import json
import numba
import numpy as np
from mobile_ik._lapack import LAPACK, lu_solve

A = np.array([[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]])
b = np.array([1.0, -2.0, 0.5])
loaded, ok = lu_solve(LAPACK["dgesv"], A, b)
kind = type(next(iter(lu_solve.overloads.values())).library).__name__


@numba.njit
def twice(address, matrix, rhs):
    solution, ok = lu_solve(address, matrix, rhs)
    return 2.0 * solution


print(json.dumps({"kind": kind, "loaded": loaded.tolist(), "twice": twice(LAPACK["dgesv"], A, b).tolist(),
                  "numpy": np.linalg.solve(A, b).tolist(), "hits": sum(lu_solve.stats.cache_hits.values())}))
"""


@pytest.mark.slow
@LAZY
def test_a_function_compiled_later_links_a_lazily_loaded_one() -> None:
    def run() -> dict[str, Any]:
        proc = subprocess.run([sys.executable, "-c", _LINKED], capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout.splitlines()[-1])  # type: ignore[no-any-return]

    run()  # fills the cache
    out = run()
    assert out["hits"] == 1 and out["kind"] == "LazyLibrary"  # loaded, its bitcode unparsed
    np.testing.assert_allclose(out["loaded"], out["numpy"], rtol=1e-13, atol=1e-15)
    assert out["twice"] == [2.0 * v for v in out["loaded"]]  # the linked callee's very numbers


def test_lapack_and_blas_are_loaded_without_scipy_linalg_and_adopted_by_it() -> None:
    code = """
        import sys
        from mobile_ik import _scipy
        lapack, blas = _scipy.linalg_extension("cython_lapack"), _scipy.linalg_extension("cython_blas")
        assert "scipy.linalg" not in sys.modules and "scipy.sparse" not in sys.modules
        from numba.extending import get_cython_function_address as address
        from mobile_ik._lapack import LAPACK
        import scipy.linalg, scipy.linalg.cython_lapack
        assert scipy.linalg.cython_lapack is lapack and scipy.linalg.cython_blas is blas
        assert lapack.__file__.startswith(scipy.linalg.__file__.removesuffix("__init__.py"))
        assert LAPACK == {name: address("scipy.linalg.cython_lapack", name) for name in LAPACK}
        from mobile_ik._scipy_ivp import common
        from scipy.integrate._ivp import common as theirs
        import numpy as np
        structure = np.array([[1, 0], [1, 1]])
        assert [a.tolist() for a in common.find(structure)] == [a.tolist() for a in theirs.find(structure)]
        assert common.select_initial_step.__code__.co_code == theirs.select_initial_step.__code__.co_code
    """
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
def test_a_urdf_text_is_validated_once_and_a_bad_one_every_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "cache"
    monkeypatch.setenv("MOBILE_IK_CACHE_DIR", str(cache))
    renamed = tmp_path / "renamed.urdf"
    renamed.write_text(RTR.read_text().replace('name="rtr"', 'name="renamed"', 1))
    assert renamed.read_text() != RTR.read_text()
    load = """
        import mobile_ik as mi
        assert mi.Arm({!r}, "tool").joint_names == ["x1", "x2", "x3"]
        """
    assert imported_after(load.format(str(RTR)), dict(os.environ))["yourdfpy"]  # validated
    assert len(list((cache / "urdf").glob("*.passed"))) == 1
    assert not imported_after(load.format(str(RTR)), dict(os.environ))["yourdfpy"]  # known text
    assert imported_after(load.format(str(renamed)), dict(os.environ))["yourdfpy"]  # another text
    assert len(list((cache / "urdf").glob("*.passed"))) == 2

    # an empty <geometry/> fails yourdfpy while Pinocchio builds it
    broken = RTR.read_text().replace(
        "</robot>", '<link name="extra"><visual><geometry/></visual></link></robot>'
    )
    messages = []
    for _ in range(2):
        with pytest.raises(mi.URDFError) as caught:
            mi.Arm(RTR, "tool", text=broken)
        messages.append(str(caught.value))
    assert messages[0] == messages[1]
    assert "not a valid URDF" in messages[0]
    assert len(list((cache / "urdf").glob("*.passed"))) == 2  # a refused text is never recorded


def test_one_shot_commands_pause_the_collector_and_the_others_raise_its_threshold(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from mobile_ik import cli

    seen: dict[str, tuple[bool, int]] = {}

    def recorder(name: str) -> Any:
        def run(_args: object) -> int:
            seen[name] = (gc.isenabled(), gc.get_threshold()[0])
            return 0

        return run

    for name in ("list", "batch", "solve"):
        monkeypatch.setattr(cli.commands, f"_cmd_{name}", recorder(name))
    before = (gc.isenabled(), gc.get_threshold())
    assert main(["list"]) == 0
    assert main(["solve", "p.toml"]) == 0
    assert main(["batch", "p.toml", "--targets", "t.csv"]) == 0
    assert seen == {"list": (False, before[1][0]), "solve": (False, before[1][0]), "batch": (True, 50_000)}
    assert main(["solve", "p.toml", "--view"]) == 0  # a viewer serves until stopped: collected
    assert seen["solve"] == (True, 50_000)
    assert (gc.isenabled(), gc.get_threshold()) == before


def _on_a_terminal(code: str, env: dict[str, str]) -> tuple[int, str]:
    """Run ``code`` in a fresh Python whose standard error is a terminal; its status and what
    it wrote there."""
    import pty

    main_fd, child_fd = pty.openpty()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", code],
            stderr=child_fd,
            stdout=subprocess.DEVNULL,
            env=env,
            cwd=EXAMPLES.parent,
        )
        os.close(child_fd)
        chunks = []
        while True:
            try:
                chunk = os.read(main_fd, 4096)
            except OSError:  # the terminal closed: the process has ended
                break
            if not chunk:
                break
            chunks.append(chunk)
        return proc.wait(timeout=300), b"".join(chunks).decode()
    finally:
        os.close(main_fd)


@pytest.mark.slow
def test_compiling_on_a_cold_cache_says_so_in_one_line_and_a_warm_one_is_silent(tmp_path: Path) -> None:
    from mobile_ik._compiling import NOTICE

    env = dict(os.environ, MOBILE_IK_CACHE_DIR=str(tmp_path / "cache"))
    code = (
        "import numpy as np, mobile_ik as mi\n"
        f"problem, settings = mi.load_problem({str(EXAMPLES / 'paper_fig2.toml')!r})\n"
        "assert mi.verify(mi.solve(problem, settings)).verified_error < 1e-9\n"
    )
    status, cold = _on_a_terminal(code, env)
    assert status == 0, cold
    assert cold.splitlines() == [NOTICE], cold  # once, however many kernels were compiled
    status, warm = _on_a_terminal(code, env)
    assert status == 0 and warm == "", warm
