"""The documentation site (docs/) cannot drift from the code: the guide's marked Python blocks run,
the API page documents every public name, the CLI page is generated from the parser."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

import mobile_ik as mi

from .conftest import ROOT

DOCS = ROOT / "docs"
#: A MyST comment line right before a ```python block marks it to be run.
MARK = "% test: run"
BLOCK = re.compile(r"^% test: run\n```python\n(.*?)^```$", re.DOTALL | re.MULTILINE)


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)


def _marked(page: Path) -> list[str]:
    return BLOCK.findall(page.read_text(encoding="utf-8"))


RUN = [p for p in _pages() if _marked(p)]


def test_the_marked_blocks_are_found() -> None:
    names = {p.relative_to(DOCS).as_posix() for p in RUN}
    assert {"guide/quickstart.md", "guide/export.md"} <= names
    for page in _pages():  # a mark always precedes a python block
        text = page.read_text(encoding="utf-8")
        assert text.count(MARK) == len(_marked(page)), page


@pytest.mark.parametrize("page", RUN, ids=lambda p: p.relative_to(DOCS).as_posix())
def test_the_guide_runs(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each page's marked blocks, in order, in one namespace, from a folder with examples/ and urdf/."""
    for name in ("examples", "urdf"):
        os.symlink(ROOT / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for k, code in enumerate(_marked(page)):
        exec(compile(code, f"{page.name}[block {k}]", "exec"), namespace)


def test_the_api_page_documents_every_public_name() -> None:
    text = (DOCS / "api.md").read_text(encoding="utf-8")
    documented = re.findall(r"^\.\. auto(?:class|function|data):: mobile_ik\.(\w+)$", text, re.MULTILINE)
    assert sorted(documented) == sorted(mi.__all__)
    assert len(documented) == len(set(documented))


def test_the_cli_page_is_generated_from_the_parser() -> None:
    from mobile_ik.cli import build_parser

    text = (DOCS / "cli.md").read_text(encoding="utf-8")
    assert ".. argparse::" in text and ":module: mobile_ik.cli" in text and ":func: build_parser" in text
    assert build_parser().prog == "mobile-ik"


def test_every_page_is_in_a_toctree() -> None:
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    entries = set(re.findall(r"^([a-z][\w/-]*)$", index, re.MULTILINE))
    pages = {p.relative_to(DOCS).with_suffix("").as_posix() for p in _pages()} - {"index"}
    assert pages <= entries, pages - entries


def test_the_algorithm_tables_are_the_registry() -> None:
    """The algorithms are an open set, the registry (``ALGORITHM_REGISTRY``): the guide's table
    names each registered algorithm, in order, with exactly the options it declares; the problem
    file page's ``[solver]`` comments and the README's table name the same algorithms."""
    from mobile_ik.algorithms import ALGORITHM_REGISTRY
    from mobile_ik.settings import OPTIONS

    names = list(ALGORITHM_REGISTRY.in_order())
    guide = (DOCS / "guide" / "algorithms.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `([a-z-]+)`(?: \(default\))? \|.*\| (.+) \|$", guide, re.MULTILINE)
    assert [name for name, _ in rows] == names
    for name, options in rows:
        assert set(re.findall(r"`([a-z_]+)` \(", options)) == ALGORITHM_REGISTRY.get(name).options, name
    page = (DOCS / "guide" / "problem-file.md").read_text(encoding="utf-8")
    listed = re.search(r'^algorithm = "auto" +# (.+)$', page, re.MULTILINE)
    assert listed is not None and listed.group(1).replace(" (default)", "").split(", ") == names
    options = "|".join(OPTIONS)
    for option, users in re.findall(rf"^# ({options}) = .*?# (.+?) only", page, re.MULTILINE):
        takers = [name for name in names if option in ALGORITHM_REGISTRY.get(name).options]
        assert re.split(r", | and ", users) == takers, option
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = readme[readme.index("| `[solver] algorithm` |") :].split("\n\n")[0]
    first = [line.split("|")[1] for line in table.splitlines()[2:]]
    assert [n for cell in first for n in re.findall(r"`([a-z-]+)`", cell)] == names
