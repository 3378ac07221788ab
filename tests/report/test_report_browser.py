"""The pages as a person sees them: rendered in headless Chromium, every figure loaded, nothing
wider than the window or its container, and a screenshot saved.

Skipped, with the reason, where Chromium or playwright cannot be had (``.ci/run`` installs
Chromium from the distribution's packages). ``EDSR_REPORT_SCREENSHOTS=DIR`` keeps the
screenshots in DIR (default: the test's temporary directory).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from _report_support import chromium_missing, render

WHY = chromium_missing()
pytestmark = pytest.mark.skipif(WHY is not None, reason=WHY or "")
WIDTH = 1100


def _keep(shot: Path) -> None:
    keep = os.environ.get("EDSR_REPORT_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(keep) / shot.name)


def _looks_right(page: Path, shot: Path) -> dict:
    seen = render(page, shot, width=WIDTH)
    _keep(shot)
    assert seen["images"] > 0
    assert seen["broken"] == [], seen["broken"]
    assert seen["scrollWidth"] <= seen["viewport"] == WIDTH
    assert seen["overflowing"] == [], seen["overflowing"][:10]
    assert shot.is_file() and shot.stat().st_size > 10_000
    return seen


def test_report_page_renders(baseline_report, tmp_path) -> None:
    _, out, _ = baseline_report
    seen = _looks_right(Path(out["page"]), tmp_path / "report-baseline.png")
    assert seen["images"] >= 12


def test_edsr_report_page_renders(edsr_report, tmp_path) -> None:
    _, directory = edsr_report
    _looks_right(directory / "index.html", tmp_path / "report-edsr.png")


def test_the_browser_check_catches_a_broken_figure_and_an_overflow(tmp_path) -> None:
    """Negative control: a figure that does not load and a block wider than the window."""
    page = tmp_path / "bad.html"
    page.write_text('<!DOCTYPE html><html><body><main style="width:600px">'
                    '<img src="data:image/png;base64,AAAA" alt="broken">'
                    '<pre style="white-space:pre">' + "x" * 400 + "</pre></main></body></html>")
    seen = render(page, tmp_path / "bad.png", width=WIDTH)
    assert seen["broken"] == ["broken"]
    assert seen["scrollWidth"] > WIDTH
    assert any(o.startswith("pre ") for o in seen["overflowing"])
