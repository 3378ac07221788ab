"""Corpus replays: bit-exact files pass; tampered, worse, fixed and unreadable files are caught."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from _gate_support import (
    COMMITTED_BASELINES,
    FlippedCompensator,
    NoEllipseRows,
    WeakCompensator,
    import_path,
    run_json,
    write_config,
)

from ci.config import Tolerances
from ci.gate import replay_check
from edsr.controllers import CONTROLLERS
from edsr.recording import McapRecorder
from edsr.scenario import load_scenario
from edsr.simulator import simulate

SCENARIO = load_scenario("paper_drivable", ["sim.t_final_s=3.0"])
TOL = Tolerances()


def _record(path: Path, traj) -> Path:
    McapRecorder(path).write(traj)
    return path


def _gate_on(tmp_path: Path, corpus: Path) -> tuple[int, dict]:
    cfg = write_config(tmp_path / "gate.toml",
                       [{"name": "safe-edsr", "scenario": "safe", "controller": "edsr",
                         "seeds": [0]}], baselines=COMMITTED_BASELINES, corpus=[corpus])
    return run_json("--config", str(cfg))


@pytest.fixture
def corpus(tmp_path: Path) -> Path:
    d = tmp_path / "corpus"
    d.mkdir()
    return d


def test_a_faithful_file_replays_bit_exactly(corpus) -> None:
    path = _record(corpus / "run.mcap", simulate(SCENARIO, "edsr", seed=0))
    chk = replay_check(path, TOL)
    assert chk.status == "pass" and "bit-exactly" in chk.detail and chk.old == chk.new


def test_a_tampered_seed_is_detected(tmp_path, corpus) -> None:
    traj = simulate(SCENARIO, "edsr", seed=0)
    # same records, but the metadata now claims seed 7
    _record(corpus / "tampered.mcap", dataclasses.replace(traj, seed=7))
    code, rep = _gate_on(tmp_path, corpus)
    chk = next(c for c in rep["checks"] if c["kind"] == "corpus")
    assert code == 1 and chk["status"] == "fail"
    assert "seed 7" in chk["detail"] and "does not match its records" in chk["detail"]


def test_a_tampered_scenario_that_makes_the_run_less_safe_fails(tmp_path, corpus) -> None:
    traj = simulate(SCENARIO, "edsr", seed=0)
    worse = SCENARIO.with_overrides(['cbf.enabled=["speed"]'])
    _record(corpus / "tampered.mcap", dataclasses.replace(traj, scenario=worse))
    code, rep = _gate_on(tmp_path, corpus)
    chk = next(c for c in rep["checks"] if c["kind"] == "corpus")
    assert code == 1 and chk["status"] == "fail" and "worse than recorded" in chk["detail"]
    assert chk["new"] < chk["old"]


def test_a_counterexample_that_gets_worse_fails(tmp_path, corpus, monkeypatch) -> None:
    _record(corpus / "cx.mcap", simulate(SCENARIO, "edsr", seed=1))
    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(FlippedCompensator))
    chk = replay_check(corpus / "cx.mcap", TOL)
    assert chk.status == "fail" and chk.new < chk.old


def test_a_known_counterexample_that_no_longer_fails_is_an_improvement(tmp_path,
                                                                        corpus) -> None:
    # recorded with a broken `edsr` (no ellipse rows): unsafe; today's edsr is safe on it
    broken = simulate(SCENARIO, NoEllipseRows(SCENARIO), seed=0)
    assert broken.controller == "edsr"
    _record(corpus / "cx.mcap", broken)
    code, rep = _gate_on(tmp_path, corpus)
    chk = next(c for c in rep["checks"] if c["kind"] == "corpus")
    assert code == 0 and rep["verdict"] == "pass"
    assert chk["status"] == "improved" and "no longer fails" in chk["detail"]
    assert chk["old"] < 0 <= chk["new"]


def test_an_unreadable_corpus_file_fails(tmp_path, corpus) -> None:
    (corpus / "junk.mcap").write_bytes(b"not an mcap file")
    good = simulate(SCENARIO, "edsr", seed=0)
    data = _record(corpus / "cut.mcap", good).read_bytes()
    (corpus / "cut.mcap").write_bytes(data[: len(data) // 2])  # truncated
    code, rep = _gate_on(tmp_path, corpus)
    corpus_checks = {Path(c["name"]).name: c for c in rep["checks"] if c["kind"] == "corpus"}
    assert code == 1
    assert corpus_checks["junk.mcap"]["status"] == "fail"
    assert "not an MCAP file" in corpus_checks["junk.mcap"]["detail"]
    assert corpus_checks["cut.mcap"]["status"] == "fail"
    assert "truncated" in corpus_checks["cut.mcap"]["detail"]


def test_a_prefix_in_the_corpus_fails(tmp_path, corpus) -> None:
    """A salvaged prefix was compared as a prefix and passed: a counterexample cut before its
    unsafe instant was "reproduced bit-exactly, safe as recorded" under the strict gate. The
    corpus replays whole runs; the whole run is the positive control above."""
    from edsr.runfile import salvage

    whole = _record(tmp_path / "whole.mcap", simulate(SCENARIO, "edsr", seed=0))
    data = whole.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    salvage(tmp_path / "cut.mcap", corpus / "prefix.mcap")
    chk = replay_check(corpus / "prefix.mcap", TOL)
    assert chk.status == "fail" and "salvaged prefix" in chk.detail
    stopped = dataclasses.replace(simulate(SCENARIO, "edsr", seed=0), termination="stopped")
    chk = replay_check(_record(corpus / "stopped.mcap", stopped), TOL)
    assert chk.status == "fail" and "a stopped run" in chk.detail


def test_update_judges_the_corpus_strictly(tmp_path, corpus) -> None:
    """With ``strict = true`` a corpus file that no longer reproduces failed the plain gate but
    passed ``--update`` (strict mode was skipped for every check once baselines were written);
    the corpus is replayed and judged under --update as without it (a probe by helper 54). A
    file recorded with a 1 % weak compensator on ``safe``: as safe as recorded, ``changed``."""
    sc = load_scenario("safe")
    _record(corpus / "weak.mcap", simulate(sc, WeakCompensator(sc), seed=0))
    cfg = write_config(tmp_path / "gate.toml",
                       [{"name": "safe-edsr", "scenario": "safe", "controller": "edsr",
                         "seeds": [0]}], baselines=tmp_path / "baselines.json", corpus=[corpus])
    cfg.write_text(cfg.read_text().replace("[gate]\n", "[gate]\nstrict = true\n"))
    code, rep = run_json("--config", str(cfg), "--update")
    assert code == 1 and rep["verdict"] == "fail" and rep["updated"] is True
    (chk,) = [c for c in rep["checks"] if c["kind"] == "corpus"]
    assert chk["status"] == "fail" and chk["detail"].startswith("strict: changed, not reproduced")
    # the pinned runs' rows are the baselines just written: nothing for strict mode to fail
    assert {c["status"] for c in rep["checks"] if c["kind"] == "case"} == {"pass"}
    code, rep = run_json("--config", str(cfg))   # the plain gate judges the file the same way
    assert code == 1 and [c["status"] for c in rep["checks"] if c["kind"] == "corpus"] == ["fail"]
    code, rep = run_json("--config", str(cfg), "--update", "--no-strict")
    assert code == 0 and [c["status"] for c in rep["checks"]
                          if c["kind"] == "corpus"] == ["changed"]


def test_a_corpus_margin_drop_is_judged_at_the_tolerance(corpus) -> None:
    """A file whose re-run is less safe by ``d`` fails at a tolerance of ``d / 2`` and is only
    ``changed`` at ``2 d``: the tolerance is the one configured, not a multiple of it."""
    # recorded with a compensator 1 % weak, replayed with edsr: 7e-6 less safe (seed 1)
    _record(corpus / "cx.mcap", simulate(SCENARIO, WeakCompensator(SCENARIO), seed=1))
    first = replay_check(corpus / "cx.mcap", TOL)
    drop = first.old - first.new
    assert drop > 0, first.detail
    tight = replay_check(corpus / "cx.mcap", Tolerances(safety_robustness_abs=drop / 2,
                                                        safety_robustness_rel=0.0))
    loose = replay_check(corpus / "cx.mcap", Tolerances(safety_robustness_abs=2 * drop,
                                                        safety_robustness_rel=0.0))
    assert tight.status == "fail" and "worse than recorded" in tight.detail
    assert loose.status == "changed", loose.detail


def test_the_progress_line_counts_the_pinned_runs_apart_from_the_corpus(tmp_path, corpus) -> None:
    """While the corpus replays, the log line says how many pinned runs are done (docs/GATE.md:
    `gate: 104 pinned runs done; replaying corpus file 3/14`). It counted the corpus files
    replayed so far as pinned runs too (149 pinned runs gave `156 pinned runs done; replaying
    corpus file 8/16`)."""
    from ci.config import load_config
    from ci.gate import run_gate

    short = load_scenario("safe", ["sim.t_final_s=0.2"])
    for seed in (0, 1, 2):
        _record(corpus / f"run{seed}.mcap", simulate(short, "edsr", seed=seed))
    cfg = write_config(tmp_path / "gate.toml",
                       [{"name": "safe-edsr", "scenario": "safe", "controller": "edsr",
                         "seeds": [0]}], baselines=COMMITTED_BASELINES, corpus=[corpus])
    lines: list[str] = []
    report = run_gate(load_config(cfg), progress=lines.append)
    assert lines == ["simulating 1 pinned runs of 1 cases",
                     "1 pinned runs done; replaying corpus file 1/3",
                     "1 pinned runs done; replaying corpus file 2/3",
                     "1 pinned runs done; replaying corpus file 3/3"]
    assert report.runs == 4  # the JSON's "runs": pinned runs and corpus replays
