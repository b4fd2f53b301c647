"""Sphinx configuration of the mobile_ik documentation site.

Build: ``pip install ".[docs]" && sphinx-build -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the source tree's mobile_ik, installed or not

import mobile_ik  # noqa: E402

project = "mobile_ik"
author = "the mobile_ik authors"
copyright = "the mobile_ik authors"  # noqa: A001
release = version = mobile_ik.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinxarg.ext",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build"]

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
# docs/design.md is included as it is (others edit it): its heading levels are its own
suppress_warnings = ["myst.header"]

autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True
# field types stay in the signatures: annotations such as NDArray[np.bool_] are not reST
napoleon_attr_annotations = False

html_theme = "alabaster"
html_title = f"mobile_ik {release}"
html_static_path: list[str] = []
