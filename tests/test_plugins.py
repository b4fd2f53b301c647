"""A third-party plugin package, declared through the entry-point groups, used from TOML."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest

import mobile_ik as mi
from mobile_ik.registry import Registry, RegistryError

from .conftest import RTR

PLUGIN = '''
"""A third-party mobile_ik plugin: one platform, one map (entry points only, no decorators)."""
import numpy as np
import sympy as sp

from mobile_ik import Platform


class AckermannTrailer(Platform):
    """A unicycle that carries its arm ``hitch`` behind the axle."""

    state = ("x", "y", "theta")
    controls = ("v", "omega")
    parameters = {"hitch": 0.5}

    def fields(self, q, p):
        return [[sp.cos(q[2]), 0], [sp.sin(q[2]), 0], [0, 1]]

    def pose(self, q, p):
        return q[0] - p.hitch * sp.cos(q[2]), q[1] - p.hitch * sp.sin(q[2]), q[2]


class CubicCoupling:
    """H = ((x_j + x_j**3) λ^i)_i: only value and jacobian, so the generic engine runs it."""

    def __init__(self, layout, joints=(0, 1)):
        self.s = layout.s
        self.blocks = layout.basis.blocks()
        self.joints = [layout.joint_index(j) for j in joints]

    def value(self, z):
        lam, x = z[: self.s], z[self.s :]
        return np.concatenate([(x[j] + x[j] ** 3) * lam[b] for j, b in zip(self.joints, self.blocks)])

    def jacobian(self, z):
        lam, x = z[: self.s], z[self.s :]
        out = np.zeros((self.s, z.size))
        for j, b in zip(self.joints, self.blocks):
            rows = np.arange(b.start, b.stop)
            out[rows, rows] = x[j] + x[j] ** 3
            out[rows, self.s + j] = (1 + 3 * x[j] ** 2) * lam[b]
        return out
'''

PROBLEM = """
[platform]
name = "trailer"
q0 = [-9.0, 3.0, 0.0]
hitch = 0.4

[arm]
urdf = "{urdf}"
x0 = [1.5707963267948966, 0.5, 1.5707963267948966]

[controls]
harmonics = [1, 1]
lambda0 = [1.0, 1.0, 1.0, -0.1, -0.1, -0.1]

[task]
target = [0.0, 0.0, 1.0]

[map]
name = "cubic"
joints = ["x1", "x3"]

[solver]
max_iterations = 500
"""


@pytest.fixture()
def plugin_path(tmp_path: Path) -> Path:
    site = tmp_path / "site"
    pkg = site / "acme_mobile"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(PLUGIN)
    dist = site / "acme_mobile-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-mobile\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        textwrap.dedent("""
        [mobile_ik.platforms]
        trailer = acme_mobile:AckermannTrailer

        [mobile_ik.maps]
        cubic = acme_mobile:CubicCoupling
        broken = acme_mobile:DoesNotExist
    """)
    )
    return site


@pytest.mark.slow
def test_third_party_plugin_is_used_by_name_from_toml(tmp_path: Path, plugin_path: Path) -> None:
    problem = tmp_path / "trailer.toml"
    problem.write_text(PROBLEM.format(urdf=RTR))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(plugin_path), os.environ.get("PYTHONPATH", "")]))
    listing = subprocess.run(
        [sys.executable, "-m", "mobile_ik", "list"], capture_output=True, text=True, env=env, timeout=120
    )
    assert listing.returncode == 0, listing.stderr
    assert "trailer" in listing.stdout and "cubic" in listing.stdout
    assert "could not load map plugin 'broken'" in listing.stderr  # a warning, not a crash
    proc = subprocess.run(
        [sys.executable, "-m", "mobile_ik", "solve", str(problem), "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["status"] == "converged"
    assert data["verified_error"] < 1e-9
    assert data["problem"]["platform"] == {"name": "trailer", "q0": [-9.0, 3.0, 0.0], "hitch": 0.4}
    assert data["problem"]["map"]["name"] == "cubic"


def test_registry_warns_for_a_broken_plugin_and_keeps_the_rest(plugin_path: Path, monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(plugin_path))
    registry: Registry[object] = Registry("map", "mobile_ik.maps")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        names = registry.names()
    assert {"cubic", "hyperbolic", "hyperbolic-eps"} <= set(names)
    assert "broken" not in names
    assert any("broken" in str(w.message) for w in caught)


def test_decorator_registration_and_lookup() -> None:
    registry: Registry[object] = Registry("thing", "mobile_ik.no-such-group")

    @registry.register("one")
    class One:
        pass

    assert registry.get("one") is One
    with pytest.raises(mi.UnknownNameError, match="available: one"):
        registry.get("two")


def test_registering_a_taken_name_refuses_unless_replace() -> None:
    registry: Registry[object] = Registry("map", "mobile_ik.no-such-group")

    class HyperbolicMap:
        pass

    class Other:
        pass

    registry.register("hyperbolic")(HyperbolicMap)
    registry.register("hyperbolic")(HyperbolicMap)  # the same object again: allowed
    with pytest.raises(RegistryError) as info:
        registry.register("hyperbolic")(Other)
    assert str(info.value) == (
        "map 'hyperbolic' is already registered (by tests.test_plugins."
        "test_registering_a_taken_name_refuses_unless_replace.<locals>.HyperbolicMap); "
        "pass replace=True to replace it"
    )
    assert isinstance(info.value, mi.MobileIKError)
    assert info.value.kind == "map" and info.value.name == "hyperbolic"
    assert registry.get("hyperbolic") is HyperbolicMap  # unchanged by the refusal
    registry.register("hyperbolic", replace=True)(Other)
    assert registry.get("hyperbolic") is Other


def test_register_platform_refuses_a_taken_name() -> None:
    car = mi.PLATFORMS.get("car")

    taken = r"platform 'car' is already registered \(by mobile_ik_plugins\.car\.Car\)"
    with pytest.raises(RegistryError, match=taken):

        @mi.register_platform("car")
        class NotACar(mi.Platform):
            state = ("x",)
            controls = ("v",)

    assert mi.PLATFORMS.get("car") is car
    assert car.name == "car"


def test_an_entry_point_platform_is_named_in_its_messages(plugin_path: Path, monkeypatch) -> None:
    from mobile_ik.platforms import _adopt

    monkeypatch.syspath_prepend(str(plugin_path))
    registry = Registry("platform", "mobile_ik.platforms", adopt=_adopt)
    trailer = registry.get("trailer")
    assert trailer.name == "trailer"
    with pytest.raises(mi.ProblemError) as info:
        trailer(width=1.0)
    assert "platform 'trailer'" in str(info.value) and info.value.key == "width"
