"""``edsr gate --report DIR``: a failing gate draws each failing run before and after; a passing
gate says so above its summary table."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest
from _report_support import chromium_missing, page_problems, parse, render
from click.testing import CliRunner

from ci.cli import gate
from edsr.controllers import CONTROLLERS

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "ci"))
from _gate_support import FlippedCompensator, import_path, write_config  # noqa: E402

GATE_SECTIONS = ("header", "summary", "failing", "versions")
SAFE = [{"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]}]


def _gate(tmp_path: Path, corpus: list[Path] | None = None) -> tuple[int, dict, Path]:
    cfg = write_config(tmp_path / "gate.toml", SAFE, baselines=ROOT / "ci" / "baselines.json",
                       corpus=corpus)
    out = tmp_path / "page"
    res = CliRunner().invoke(gate, ["--config", str(cfg), "--report", str(out), "--json"],
                             catch_exceptions=False)
    assert res.stdout.count("\n") == 1, res.stdout
    return res.exit_code, json.loads(res.stdout), out


def test_a_passing_gate_page_says_so(tmp_path) -> None:
    code, rep, out = _gate(tmp_path)
    assert code == 0 and rep["verdict"] == "pass" and rep["report"] == str(out / "index.html")
    text = (out / "index.html").read_text()
    assert "edsr gate PASSED: 0 failed" in text and "None: every pinned case" in text
    assert page_problems(out / "index.html", GATE_SECTIONS, figures=False) == []
    assert "safe-edsr" in "".join(parse(text).text)


def test_a_failing_gate_page_draws_each_failing_run(tmp_path, monkeypatch) -> None:
    # the change under test: `edsr` now resolves to EDSR with eq23's sign flipped, and a corpus
    # file recorded with the real EDSR no longer replays
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    shutil.copy(ROOT / "property_tests" / "corpus" / "MINIMAL-edsr.mcap", corpus)
    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(FlippedCompensator))
    code, rep, out = _gate(tmp_path, corpus=[corpus])
    assert code == 1 and rep["verdict"] == "fail"
    page = out / "index.html"
    assert page_problems(page, GATE_SECTIONS) == []
    doc = parse(page.read_text())
    text = "".join(doc.text)
    assert "edsr gate FAILED" in text
    for c in rep["checks"]:
        if c["status"] == "fail":
            assert c["name"] in text
    assert "safe-edsr seed 0" in text and str(corpus / "MINIMAL-edsr.mcap") in text
    assert "runs/safe-edsr_seed0.mcap" in doc.links
    assert "runs/MINIMAL-edsr.after.mcap" in doc.links
    alts = [i["alt"] for i in doc.images]
    assert "barriers of safe-edsr seed 0, before and after" in alts
    assert "barriers of MINIMAL-edsr.mcap before and after" in alts
    why = chromium_missing()
    if why is not None:
        pytest.skip(why)
    seen = render(page, tmp_path / "gate-fail.png")
    assert seen["broken"] == [] and seen["overflowing"] == []
    assert seen["scrollWidth"] <= seen["viewport"]
