"""pyproject.toml installs every package of the source tree (a non-editable install, as CI's,
would otherwise miss a subpackage that an editable one finds)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_subpackage_is_installed() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "mobile_ik").rglob("__init__.py")
        if "__pycache__" not in init.parts
    }
    assert found <= listed, f"not installed: {sorted(found - listed)}"
    assert config["package-dir"]["mobile_ik_plugins"] == "plugins" and "mobile_ik_plugins" in listed
