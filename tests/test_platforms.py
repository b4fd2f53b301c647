"""Platform plugins: vector fields, the generated kernels and their cache, registry (A = ∂(G u)/∂q
against finite differences: test_derivatives)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import types
from pathlib import Path

import numba
import numpy as np
import pytest

import mobile_ik as mi
from mobile_ik import _calls, platforms
from mobile_ik._rhs import call_rhs


@numba.njit
def _call_mount(address, q, prm, out):  # type: ignore[no-untyped-def]
    _calls.call_mount(address, q, prm, out)


@pytest.mark.parametrize("name", ["car", "unicycle"])
def test_the_compiled_mount_is_the_pose_and_its_jacobian(name: str) -> None:
    """``Platform.mount`` writes ``mount_pose(q)`` then ``mount_pose_jacobian(q)`` row by row; the
    module unrolled for a basis carries the same one (``kernels_for``)."""
    plat = mi.make_platform(name, **({"length": 0.7} if name == "car" else {}))
    rng = np.random.default_rng(11)
    out, unrolled = np.empty(3 + 3 * plat.n), np.empty(3 + 3 * plat.n)
    rhs, mount = plat.kernels_for((1, 0))
    assert rhs.address == plat.rhs_for((1, 0)).address and mount.address != plat.mount.address
    for _ in range(10):
        q = rng.uniform(-3, 3, plat.n)
        _call_mount(plat.mount.address, q, plat.parameter_vector, out)
        np.testing.assert_array_equal(out[:3], plat.mount_pose(q))
        np.testing.assert_array_equal(out[3:].reshape(3, plat.n), plat.mount_pose_jacobian(q))
        _call_mount(mount.address, q, plat.parameter_vector, unrolled)
        np.testing.assert_array_equal(unrolled, out)


@numba.njit
def _call(address, t, y, prm, dy, work):  # type: ignore[no-untyped-def]
    call_rhs(address, t, y, prm, dy, work)


def _rhs_parameters(plat: mi.Platform, basis: mi.FourierBasis, lam: np.ndarray) -> np.ndarray:
    """``prm_all`` as the generated right-hand sides read it (see mobile_ik.platforms)."""
    return np.concatenate([[basis.omega, basis.size, *basis.harmonics], plat.parameter_vector, lam])


@pytest.mark.parametrize("name", ["car", "unicycle"])
@pytest.mark.parametrize("harmonics", [(0, 0), (1, 1), (2, 0), (0, 3)])
def test_the_compiled_rhs_is_eq4_in_numpy(name: str, harmonics: tuple[int, int]) -> None:
    """``q' = G(q) P(t) λ`` and ``S' = A S + G P`` against the plain-Python fields, for the
    generic right-hand side and the one unrolled for the harmonics (equal bit for bit)."""
    plat, basis = mi.make_platform(name), mi.FourierBasis(harmonics)
    n, s = plat.n, basis.size
    rng = np.random.default_rng(3)
    lam = rng.normal(size=s)
    prm = _rhs_parameters(plat, basis, lam)
    work = np.empty(s + plat.m + n * plat.m + n * n)
    generic, unrolled = plat.rhs.address, plat.rhs_for(harmonics).address
    for _ in range(20):
        t, y = rng.uniform(0, 1), rng.normal(size=n + n * s)
        q, S = y[:n], y[n:].reshape(n, s)
        P = basis.matrix(t)
        u = P @ lam
        expected = np.concatenate([plat.G(q) @ u, (plat.A(q, u) @ S + plat.G(q) @ P).ravel()])
        dy, dy_unrolled = np.empty_like(y), np.empty_like(y)
        _call(generic, t, y, prm, dy, work)
        _call(unrolled, t, y, prm, dy_unrolled, work)
        np.testing.assert_allclose(dy, expected, rtol=1e-13, atol=1e-13)
        np.testing.assert_array_equal(dy_unrolled, dy)


@pytest.mark.parametrize("name", ["car", "unicycle"])
@pytest.mark.parametrize("harmonics", [(0, 0), (1, 1), (0, 3), (platforms.MAX_UNROLLED // 2, 0)])
def test_the_states_only_rhs_is_the_rhs_without_the_sensitivity(
    name: str, harmonics: tuple[int, int]
) -> None:
    """``rhs_states_for``: ``q' = G(q) P(t) λ`` of a state ``q`` alone, as the full right-hand side's
    first ``n`` entries (unrolled, or the generic module's beyond ``MAX_UNROLLED``); NaN for
    parameters of other harmonics."""
    plat, basis = mi.make_platform(name), mi.FourierBasis(harmonics)
    n, s = plat.n, basis.size
    rng = np.random.default_rng(5)
    lam = rng.normal(size=s)
    prm = _rhs_parameters(plat, basis, lam)
    work = np.empty(s + plat.m + n * plat.m + n * n)
    states, full = plat.rhs_states_for(harmonics), plat.kernels_for(harmonics)[0]
    long = s > platforms.MAX_UNROLLED
    assert (states is plat._generated.rhs_states) == long
    for _ in range(10):
        t, y = rng.uniform(0, 1), rng.normal(size=n + n * s)
        dy, dq = np.empty_like(y), np.full(n + 1, 7.0)
        _call(full.address, t, y, prm, dy, work)
        _call(states.address, t, y[:n].copy(), prm, dq, work)
        np.testing.assert_allclose(dq[:n], dy[:n], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(dq[:n], plat.G(y[:n]) @ basis.matrix(t) @ lam, rtol=1e-13, atol=1e-13)
        assert dq[n] == 7.0  # nothing written past q'
    if not long:
        other = (harmonics[0] + 1, harmonics[1])
        dq = np.zeros(n)
        _call(plat.rhs_states_for(other).address, 0.2, np.ones(n), prm, dq, work)
        assert np.isnan(dq).all()


def test_the_kernel_cache_key_covers_the_generator(tmp_path: Path, monkeypatch) -> None:
    """A changed generator (``mobile_ik._codegen``'s text) gives another cache key, so a module
    written by an older generator (intact, but without what the new one prints) is never loaded."""
    car = type(mi.make_platform("car"))
    key = platforms._class_fingerprint(car)
    assert key is not None and platforms._class_fingerprint(car) == key
    edited = tmp_path / "_codegen.py"
    edited.write_text(Path(platforms._codegen.__file__).read_text() + "\n# one more line\n")
    monkeypatch.setattr(platforms, "_codegen", types.SimpleNamespace(__file__=str(edited)))
    platforms._generator_key.cache_clear()
    try:
        assert platforms._class_fingerprint(car) not in (None, key)
    finally:
        monkeypatch.undo()
        platforms._generator_key.cache_clear()
    assert platforms._class_fingerprint(car) == key


def test_an_unrolled_rhs_refuses_other_harmonics_and_long_bases_stay_generic() -> None:
    car = mi.make_platform("car")
    basis = mi.FourierBasis((2, 1))
    prm = _rhs_parameters(car, basis, np.ones(basis.size))
    y = np.ones(car.n + car.n * basis.size)
    for other in [(1, 2), (2, 0), (3, 1)]:  # the same s, another split; a longer or shorter s
        dy = np.zeros_like(y)
        _call(car.rhs_for(other).address, 0.2, y, prm, dy, np.empty(64))
        assert np.isnan(dy[: car.n]).all() and not dy[car.n :].any()  # q' only: S may be shorter
    long = (platforms.MAX_UNROLLED // 2, 0)  # s = MAX_UNROLLED + 2
    assert car.rhs_for(long) is car.rhs
    with pytest.raises(ValueError, match=r"needs 2 entries \(one per control\), got 1"):
        car.rhs_for((1,))
    with pytest.raises(ValueError, match="whole number ≥ 0"):
        car.rhs_for((1, -1))


def test_car_fields_are_eq18_with_length() -> None:
    car = mi.make_platform("car", length=2.0)
    q = np.array([0.1, 0.2, 0.3, 0.4])
    expected = np.array(
        [
            [np.cos(0.3) * np.cos(0.4), 0],
            [np.sin(0.3) * np.cos(0.4), 0],
            [np.sin(0.4) / 2.0, 0],
            [0, 1],
        ]
    )
    np.testing.assert_allclose(car.G(q), expected, atol=1e-15)


def test_shipped_platforms_come_through_the_entry_point_group() -> None:
    from importlib.metadata import entry_points

    eps = {ep.name: ep for ep in entry_points(group="mobile_ik.platforms")}
    assert {"car", "unicycle"} <= set(eps)
    assert mi.PLATFORMS.get("car") is eps["car"].load()
    assert mi.PLATFORMS.get("car").__module__ == "mobile_ik_plugins.car"


def test_unknown_platform_and_parameter() -> None:
    with pytest.raises(mi.UnknownNameError, match=r"available: .*car.*unicycle"):
        mi.make_platform("tank")
    with pytest.raises(mi.ProblemError, match="parameters: length"):
        mi.make_platform("car", width=1.0)


@pytest.mark.parametrize("value", [True, "1", None, [1.0]])
def test_a_parameter_must_be_a_number_not_a_bool_or_a_string(value) -> None:
    with pytest.raises(mi.ProblemError, match="must be a number") as info:
        mi.make_platform("car", length=value)
    assert info.value.key == "length"  # relative to the [platform] table
    assert "platform 'car'" in str(info.value)


def test_parameter_keys_are_relative_to_the_platform_table() -> None:
    with pytest.raises(mi.ProblemError) as info:
        mi.make_platform("car", width=1.0)
    assert info.value.key == "width"
    with pytest.raises(mi.ProblemError) as info:
        mi.make_platform("car", length=float("nan"))
    assert info.value.key == "length"
    assert mi.make_platform("car", length=2).values["length"] == 2.0  # an int is a number


PLUGIN_WITH_HELPER = """
import sympy as sp

from mobile_ik import Platform


def turn_rate():
    return {rate}


class HelperUnicycle(Platform):
    state = ("x", "y", "theta")
    controls = ("v", "omega")

    def fields(self, q, p):
        return [[sp.cos(q[2]), 0], [sp.sin(q[2]), 0], [0, turn_rate()]]

    def pose(self, q, p):
        return q[0], q[1], q[2]
"""


def _import_plugin(folder: Path, text: str, name: str = "helper_plugin_mod") -> type[mi.Platform]:
    path = folder / f"{name}.py"
    path.write_text(text)
    sys.modules.pop(name, None)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == name)


@pytest.fixture()
def kernel_cache(tmp_path: Path, monkeypatch) -> Path:
    cache = tmp_path / "cache"
    monkeypatch.setenv("MOBILE_IK_CACHE_DIR", str(cache))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    yield cache
    sys.modules.pop("helper_plugin_mod", None)


@pytest.mark.slow
def test_a_changed_module_level_helper_regenerates_the_kernel(tmp_path: Path, kernel_cache: Path) -> None:
    q = np.array([0.0, 0.0, 0.3])
    first = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="1"))()
    assert first.G(q)[2, 1] == 1.0
    second = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="2.5"))()  # the class is unchanged
    assert second.G(q)[2, 1] == 2.5
    assert len(list(kernel_cache.glob("helperunicycle_*.py"))) == 2


def test_a_corrupted_or_edited_kernel_file_is_regenerated(tmp_path: Path, kernel_cache: Path) -> None:
    q = np.array([0.0, 0.0, 0.3])
    cls = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="1"))
    cls().G(q)
    (path,) = kernel_cache.glob("helperunicycle_*.py")
    first, _, rest = path.read_text().partition("\n")
    assert first.startswith("# mobile_ik kernel; sha256 of the lines below: ")
    path.write_text(first + "\n" + rest.replace("return [[", "return [[2 * ", 1))  # edited by hand
    platforms._MODULES.pop(cls)
    np.testing.assert_array_equal(cls().G(q)[:, 0], [np.cos(0.3), np.sin(0.3), 0.0])
    assert path.read_text().partition("\n")[2] == rest  # written anew
    path.write_text(rest[: len(rest) // 2])  # truncated
    platforms._MODULES.pop(cls)
    assert cls().G(q)[2, 1] == 1.0


@pytest.mark.slow
def test_a_cache_hit_does_not_import_sympy(tmp_path: Path) -> None:
    env = dict(os.environ, MOBILE_IK_CACHE_DIR=str(tmp_path / "cache"))
    code = (
        "import sys, numpy as np, mobile_ik as mi\n"
        "mi.make_platform('car').G(np.zeros(4))\n"
        "mi.make_platform('car').rhs_for((1, 2))\n"
        "print('sympy' in sys.modules)\n"
    )
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        for _ in range(2)
    ]
    assert [r.stdout.strip() for r in runs] == ["True", "False"], [r.stderr for r in runs]


@pytest.mark.parametrize(
    ("fields", "pose", "words"),
    [
        ("[[1, 0], [0, 1]]", "(q[0], q[1], q[2])", ["fields()", "shape (2, 2)", "expected (3, 2)"]),
        ("[[1, 0], [0], [0, 1]]", "(q[0], q[1], q[2])", ["fields()", "3 rows of 2 entries"]),
        ("[[1, 0], [0, 1], [0, 1]]", "(q[0], q[1])", ["pose()", "(x, y, heading)", "got 2 entries"]),
    ],
)
def test_a_plugin_of_the_wrong_shape_is_named(tmp_path: Path, kernel_cache, fields, pose, words) -> None:
    text = (
        "from mobile_ik import Platform\n"
        "class Bad(Platform):\n"
        "    name = 'bad-plugin'\n"
        "    state = ('x', 'y', 'theta')\n"
        "    controls = ('v', 'omega')\n"
        f"    def fields(self, q, p):\n        return {fields}\n"
        f"    def pose(self, q, p):\n        return {pose}\n"
    )
    bad = _import_plugin(tmp_path, text, name="helper_plugin_mod")()
    with pytest.raises(mi.ProblemError) as info:
        bad.G(np.zeros(3))
    message = str(info.value)
    for word in ["platform 'bad-plugin'", *words]:
        assert word in message, (word, message)


# -- what the kernel cache trusts: this user's own files, never a bytecode file beside them -------


def _planted_kernel(path: Path, rate: str) -> None:
    """``path`` rewritten with ``turn_rate`` returning ``rate``, its digest line made anew (anyone
    can recompute it: the digest tells a whole file from a cut one, not who wrote it)."""
    rest = path.read_text().partition("\n")[2].replace("return [[", f"return [[{rate} * ", 1)
    path.write_text(platforms._with_digest(rest))


def _reloaded(cls: type[mi.Platform]) -> mi.Platform:
    for key in [k for k in platforms._UNROLLED if k[0] is cls]:
        platforms._UNROLLED.pop(key)
    platforms._MODULES.pop(cls, None)
    return cls()


@pytest.fixture()
def private(monkeypatch) -> list[Path]:
    """This test's own record of the private folder (the process's is left as it was)."""
    folders: list[Path] = []
    monkeypatch.setattr(platforms, "_PRIVATE", folders, raising=False)
    return folders


def test_a_planted_bytecode_file_is_never_executed(tmp_path: Path, kernel_cache: Path) -> None:
    """A ``.pyc`` stamped with the kernel's own size and time was run by the import machinery."""
    import py_compile

    q = np.array([0.0, 0.0, 0.3])
    cls = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="1"))
    cls().G(q)
    (path,) = kernel_cache.glob("helperunicycle_*.py")
    marker = tmp_path / "ran"
    planted = tmp_path / "planted.py"
    evil = f"open({str(marker)!r}, 'w').close()\n"
    planted.write_text(evil + "#" * (path.stat().st_size - len(evil) - 1) + "\n")
    assert planted.stat().st_size == path.stat().st_size
    os.utime(planted, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns))
    pyc = importlib.util.cache_from_source(str(path))
    py_compile.compile(str(planted), cfile=pyc, doraise=True)
    np.testing.assert_array_equal(_reloaded(cls).G(q)[:, 1], [0.0, 0.0, 1.0])
    assert not marker.exists()


def test_a_folder_others_may_write_is_not_trusted(
    tmp_path: Path, kernel_cache: Path, private: list[Path]
) -> None:
    q = np.array([0.0, 0.0, 0.3])
    cls = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="1"))
    cls().G(q)
    assert kernel_cache.stat().st_mode & 0o777 == 0o700  # made private
    (path,) = kernel_cache.glob("helperunicycle_*.py")
    _planted_kernel(path, "7")  # what another user could write in a shared folder
    kernel_cache.chmod(0o777)
    with pytest.warns(UserWarning) as caught:
        again = _reloaded(cls)
        assert again.G(q)[2, 1] == 1.0  # generated anew, not the planted 7
    (warning,) = caught
    message = str(warning.message)
    assert str(kernel_cache) in message and "others may write it" in message and "\n" not in message
    assert private and private[0] != kernel_cache and not private[0].stat().st_mode & 0o077
    assert Path(again._generated.__file__).parent == private[0]


def test_a_kernel_of_another_user_is_not_trusted(
    tmp_path: Path, kernel_cache: Path, private: list[Path]
) -> None:
    if os.name != "posix" or os.getuid() != 0:
        pytest.skip("giving a file to another user needs root (os.chown)")
    q = np.array([0.0, 0.0, 0.3])
    cls = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="1"))
    assert cls().rhs.address  # compiled: numba's files written beside the module
    (path,) = kernel_cache.glob("helperunicycle_*.py")
    written = path.read_bytes()
    _planted_kernel(path, "7")
    os.chown(path, 4321, 4321)
    with pytest.warns(UserWarning, match="is not this user's own"):
        assert _reloaded(cls).G(q)[2, 1] == 1.0
    path.write_bytes(written)
    os.chown(path, 0, 0)
    nbi = next((kernel_cache / "__pycache__").glob(f"{path.stem}.*.nbi"))
    os.chown(nbi, 4321, 4321)  # numba's index (a pickle) of another user's
    private.clear()
    with pytest.warns(UserWarning, match="is not this user's own"):
        assert Path(_reloaded(cls)._generated.__file__).parent == private[0]


def test_a_kernel_module_compiles_a_function_on_its_first_use(tmp_path: Path, kernel_cache: Path) -> None:
    """The plain-Python functions load no compiled code; ``rhs`` compiles ``rhs`` alone."""
    cls = _import_plugin(tmp_path, PLUGIN_WITH_HELPER.format(rate="1"))
    plat = cls()
    plat.G(np.zeros(3))
    module = plat._generated
    assert not {"mount", "rhs", "rhs_states"} & set(vars(module))
    assert plat.rhs is module.rhs and plat.rhs.address
    assert "rhs" in vars(module) and not {"mount", "rhs_states"} & set(vars(module))
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        module.nothing  # noqa: B018
