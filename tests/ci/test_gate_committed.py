"""The committed gate: it passes on main, its JSON contract, --update determinism."""

from __future__ import annotations

import json

from _gate_support import COMMITTED_BASELINES, ROOT, run, run_json, write_config
from click.testing import CliRunner

from ci.config import DEFAULT_CONFIG, load_config
from edsr.cli import main


def test_gate_passes_on_committed_baselines() -> None:
    code, rep = run_json()
    failed = {c["name"]: c["detail"] for c in rep["checks"] if c["status"] == "fail"}
    assert code == 0, failed
    assert rep["verdict"] == "pass" and rep["failed"] == 0
    assert set(rep) >= {"verdict", "checks", "improved", "failed", "wall_s"}
    assert {c["status"] for c in rep["checks"]} <= {"pass", "improved", "changed"}
    cfg = load_config(DEFAULT_CONFIG)
    corpus = [c for c in rep["checks"] if c["kind"] == "corpus"]
    assert len(corpus) == len(cfg.corpus_files()) >= 12
    assert all(c["status"] == "pass" for c in corpus)  # every counterexample replays bit-exactly
    cases = {c["case"] for c in rep["checks"] if c["kind"] == "case"}
    assert cases == {c.name for c in cfg.cases}
    for c in rep["checks"]:
        assert set(c) >= {"name", "status", "old", "new", "detail"}


def test_committed_config_covers_both_controllers_on_every_reference_scenario() -> None:
    cfg = load_config(DEFAULT_CONFIG)
    got = {(c.scenario, c.controller, c.overrides) for c in cfg.cases}
    for scenario, overrides in (("paper", ()), ("paper_drivable", ()),
                                ("paper_drivable", ("qp.on_infeasible=hold",)), ("safe", ()),
                                ("unsafe", ())):
        for controller in ("edsr", "baseline"):
            assert (scenario, controller, overrides) in got
    assert {d.relative_to(ROOT).as_posix() for d in cfg.corpus_dirs} == {
        "property_tests/corpus", "ci/corpus"}


def test_committed_config_runs_every_controller_on_both_kernels() -> None:
    """The reference kernel is gated too: a bug in code only it runs (edsr/cbf.py's terms, the
    controllers' Python paths) must move a gated run."""
    from edsr.controllers import CONTROLLERS

    cfg = load_config(DEFAULT_CONFIG)
    got = {(c.controller, "sim.kernel=reference" in c.overrides) for c in cfg.cases}
    for controller in CONTROLLERS:
        assert (controller, False) in got and (controller, True) in got, controller


def test_edsr_gate_is_a_subcommand() -> None:
    res = CliRunner().invoke(main, ["gate", "--help"])
    assert res.exit_code == 0 and "--update" in res.output


def test_update_is_deterministic_and_matches_the_committed_baselines(tmp_path) -> None:
    committed = json.loads(COMMITTED_BASELINES.read_text())["cases"]
    cases = [{"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]},
             {"name": "paper_drivable-baseline", "scenario": "paper_drivable",
              "controller": "baseline", "seeds": [0, 1]}]
    base = tmp_path / "baselines.json"
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=base)
    assert run("--config", str(cfg), "--update").exit_code == 0
    first = base.read_bytes()
    assert run("--config", str(cfg), "--update").exit_code == 0
    assert base.read_bytes() == first
    mine = json.loads(first)["cases"]
    assert mine["safe-edsr"] == committed["safe-edsr"]
    for seed in ("0", "1"):
        assert (mine["paper_drivable-baseline"]["seeds"][seed]
                == committed["paper_drivable-baseline"]["seeds"][seed])
    code, rep = run_json("--config", str(cfg))
    assert code == 0 and rep["failed"] == 0 and rep["improved"] == 0
    assert rep["wall_s"] > 0
