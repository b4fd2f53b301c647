"""mobile_ik.viz.recorder: the notebook cell, the standalone HTML page (played offline in headless
Chromium) and `mobile-ik view --html`."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

import mobile_ik as mi
from mobile_ik import viz

from .viz_helpers import (
    NETWORK_URL,
    SCENE_LOADED,
    _check_two_times,
    _wait,
    needs_browser,
)


def test_notebook_entry_is_standalone(fig2_result: mi.Result) -> None:
    cell = viz.notebook(fig2_result, height=300)
    page = cell._repr_html_()
    assert page.startswith("<div") and "srcdoc=" in page and "height: 300px" in page
    assert "MeshCat.Viewer" in cell.html


@pytest.mark.slow
@needs_browser
def test_standalone_html_plays_offline(browser: Any, fig2_result: mi.Result, tmp_path: Path) -> None:
    page = viz.write_html(fig2_result, tmp_path / "fig2.html", play=False, duration=4.0)
    text = page.read_text()
    assert NETWORK_URL.findall(text) == []
    assert "<script src" not in text and "<link" not in text
    browser.get(page.as_uri())
    _wait(browser, "return window.mobile_ik_ready === true")
    _wait(browser, SCENE_LOADED)
    assert browser.execute_script("return viewer.animator.duration") == pytest.approx(4.0)
    _check_two_times(browser, 4.0, tmp_path, "html")
    loaded = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert all(re.match(r"(data|file|blob):", name) for name in loaded), loaded


def test_view_command_writes_html_and_refuses_bad_input(fig2_result: mi.Result, tmp_path: Path) -> None:
    from mobile_ik.cli import main

    result_file = tmp_path / "fig2.json"
    fig2_result.save(result_file)
    page = tmp_path / "fig2.html"
    assert main(["view", str(result_file), "--html", str(page)]) == 0
    assert page.read_text().lstrip().lower().startswith("<!doctype html") or "<html" in page.read_text()[:200]
    solved = tmp_path / "solved.html"
    assert (
        main(
            [
                "solve",
                str(Path(__file__).parents[1] / "examples" / "paper_fig2.toml"),
                "--quiet",
                "--html",
                str(solved),
            ]
        )
        == 0
    )
    assert solved.stat().st_size > 10_000
    assert main(["view", str(tmp_path / "absent.json")]) == 2
    assert main(["view", str(result_file), "--port", "70000"]) == 2
    data = json.loads(result_file.read_text())
    data["problem"]["platform"]["name"] = "hovercraft"
    alien = tmp_path / "alien.json"
    alien.write_text(json.dumps(data))
    assert main(["view", str(alien), "--html", str(tmp_path / "alien.html")]) == 2
    assert not (tmp_path / "alien.html").exists()
