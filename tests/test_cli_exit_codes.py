"""Each subcommand's verdict -> exit code mapping at its boundaries, in process, with the work
stubbed (no simulation, no SOS solve): docs/CLI.md's table, 0 ok, 1 a finding, 3 for a
campaign that searched nothing.

The end-to-end tests (tests/test_simulate_cli.py, tests/verification/, tests/falsification/,
tests/ci/, tests/report/) run real commands and so only reach the verdicts real runs give;
a mapping bug at a boundary no run reaches (a margin of exactly 0, one falsified run out of
many, one claim off its pin among many) passed all of them.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from click.testing import CliRunner

import edsr.simulator
import edsr.trajectory
from edsr.cli import main


def _simulate_with(monkeypatch: pytest.MonkeyPatch, **summary: Any) -> Any:
    """``edsr simulate --json`` whose run summary is ``summary`` (the run is not simulated)."""
    out = {"controller": "edsr", "scenario": "safe", "seed": 0, "diverged": False,
           "min_barrier": 1.0} | summary
    monkeypatch.setattr(edsr.simulator, "simulate", lambda *a, **k: None)
    monkeypatch.setattr(edsr.trajectory, "summary", lambda traj: dict(out))
    return CliRunner().invoke(main, ["simulate", "safe", "--json"])


@pytest.mark.parametrize(("min_barrier", "diverged", "code"), [
    (1.0, False, 0),
    (0.0, False, 0),            # the safe set is b >= 0 (docs/CLI.md: "stayed >= 0")
    (-0.0, False, 0),
    (5e-324, False, 0),
    (-5e-324, False, 1),
    (math.nan, False, 1),       # a NaN barrier is not >= 0
    (-math.inf, False, 1),
    (0.0, True, 1),             # a diverged run is never safe
    (math.inf, True, 1),
])
def test_simulate_exit_code_at_the_safe_set_boundary(monkeypatch: pytest.MonkeyPatch,
                                                     min_barrier: float, diverged: bool,
                                                     code: int) -> None:
    res = _simulate_with(monkeypatch, min_barrier=min_barrier, diverged=diverged)
    assert res.exit_code == code, res.output
    assert json.loads(res.stdout)["min_barrier"] == (min_barrier if math.isfinite(min_barrier)
                                                     else None)


def _certify_with(monkeypatch: pytest.MonkeyPatch, edit: dict[str, dict[str, Any]]) -> Any:
    """``edsr certify --json`` whose reports are the pinned ones (verification.expected), each
    cross-check ``agrees``, with the fields in ``edit[name]`` replaced; a name not pinned is
    added as a claim of its own."""
    import verification.certify
    from verification.certify import ClaimReport
    from verification.crosscheck import CrossCheck
    from verification.expected import EXPECTED

    base = {n: {"status": s, "kind": k} for n, (s, k) in EXPECTED.items()}
    reports = [ClaimReport(name=n, equation="eq",
                           **({"cross_check": CrossCheck.AGREES} | base.get(n, {}) | fields))
               for n, fields in ({n: {} for n in base} | edit).items()]
    monkeypatch.setattr(verification.certify, "certify_all", lambda *a, **k: iter(reports))
    return CliRunner().invoke(main, ["certify", "--json"])


def _certify_cases() -> list[Any]:
    from verification.crosscheck import CrossCheck
    from verification.status import Status

    one = "eq16_speed_clf"   # pinned verified/lp
    return [
        pytest.param({}, 0, id="every-claim-as-pinned"),
        pytest.param({one: {"status": Status.NUMERICALLY_CERTIFIED}}, 1, id="one-status-off"),
        pytest.param({one: {"kind": "sos"}}, 1, id="one-kind-off"),
        pytest.param({"t1_dominance_exists": {"status": Status.INCONCLUSIVE,
                                              "kind": "condition"}}, 1,
                     id="a-refutation-lost"),
        pytest.param({"not_pinned": {"status": Status.VERIFIED, "kind": "lp"}}, 1,
                     id="a-claim-without-a-pin"),
        pytest.param({one: {"cross_check": CrossCheck.DISAGREES}}, 1, id="one-disagrees"),
        pytest.param({one: {"cross_check": CrossCheck.TIMEOUT}}, 0, id="a-timeout-is-no-finding"),
        pytest.param({one: {"cross_check": CrossCheck.NOT_APPLICABLE}}, 0, id="not-applicable"),
    ]


@pytest.mark.parametrize(("edit", "code"), _certify_cases())
def test_certify_exits_1_when_any_claim_is_off_its_pin_or_disagrees(
        monkeypatch: pytest.MonkeyPatch, edit: dict[str, dict[str, Any]], code: int) -> None:
    """docs/CLI.md: exit 0 when every status is the pinned one and no cross-check disagrees,
    1 otherwise; one claim among 29 is enough."""
    res = _certify_with(monkeypatch, edit)
    assert res.exit_code == code, res.output
    assert len(json.loads(res.stdout)["claims"]) >= 29


def _audit_verdicts() -> list[Any]:
    from verification.audit import AuditVerdict

    return [pytest.param(v, 0 if v == AuditVerdict.CONSISTENT else 1, id=v.value)
            for v in AuditVerdict]


@pytest.mark.parametrize(("verdict", "code"), _audit_verdicts())
def test_audit_exits_0_only_for_consistent(monkeypatch: pytest.MonkeyPatch, verdict: Any,
                                           code: int) -> None:
    """docs/CLI.md: exit 0 only for ``consistent``; ``inconclusive`` (a conclusion held only
    vacuously) and ``assumption_violated`` are 1 as ``theorem_counterexample`` is."""
    from types import SimpleNamespace

    import edsr.recording
    import verification.audit

    run = SimpleNamespace(trajectory=None, metadata={}, path="run.mcap", complete=True)
    report = SimpleNamespace(verdict=verdict, to_json=lambda: {"verdict": verdict.value,
                                                               "run": {}})
    monkeypatch.setattr(edsr.recording, "load_run", lambda path, allow_partial: run)
    monkeypatch.setattr(verification.audit, "audit_trajectory", lambda *a, **k: report)
    res = CliRunner().invoke(main, ["audit", "run.mcap", "--json"])
    assert res.exit_code == code, res.output
    assert json.loads(res.stdout)["verdict"] == verdict.value


def _boom(*args: Any, **kwargs: Any) -> Any:
    raise RuntimeError("boom")


@pytest.mark.parametrize(("command", "module", "attr"), [
    (["simulate", "safe"], "edsr.simulator", "simulate"),
    (["certify"], "verification.certify", "certify_all"),
    (["audit", "run.mcap"], "edsr.recording", "load_run"),
])
@pytest.mark.parametrize("as_json", [True, False])
def test_an_unexpected_exception_is_exit_3_an_internal_error(
        monkeypatch: pytest.MonkeyPatch, command: list[str], module: str, attr: str,
        as_json: bool) -> None:
    """docs/CLI.md: 3 is an internal error (a bug), never 2 (bad input, the user's to fix) nor
    1; the JSON error's code is the exit code and its field null; the traceback only with
    EDSR_DEBUG=1. Until this test, ``sys.exit(EXIT_BAD_INPUT)`` there passed every CLI test."""
    import importlib

    monkeypatch.setattr(importlib.import_module(module), attr, _boom)
    monkeypatch.delenv("EDSR_DEBUG", raising=False)
    res = CliRunner().invoke(main, [*command, *(["--json"] if as_json else [])])
    assert res.exit_code == 3, res.output
    assert "internal error: RuntimeError: boom" in res.stderr
    assert "EDSR_DEBUG=1" in res.stderr and "Traceback" not in res.stderr
    if as_json:
        assert json.loads(res.stdout)["error"] == {
            "code": 3, "message": "internal error: RuntimeError: boom", "field": None}
    else:
        assert res.stdout == ""
    monkeypatch.setenv("EDSR_DEBUG", "1")
    res = CliRunner().invoke(main, command)
    assert res.exit_code == 3 and "Traceback" in res.stderr, res.output


_BOX = '[dims.x]\nlow = 0.0\nhigh = 1.0\n[dims.y]\nlow = 0.0\nhigh = 1.0\n'


@pytest.mark.parametrize(("falsified", "sims", "failed", "code"), [
    (0, 40, 0, 0),     # nothing falsified
    (0, 40, 39, 0),    # one simulation gave a robustness: something was searched
    (0, 40, 40, 3),    # every simulation failed: nothing was searched
    (0, 0, 0, 3),      # none ran (an optimizer that evaluated no point)
    (1, 40, 0, 1),     # one falsified run of four is a counterexample
    (1, 40, 39, 1),    # a finding outranks the failures
    (4, 40, 0, 1),
])
def test_falsify_exit_code_from_the_campaign_counts(monkeypatch: pytest.MonkeyPatch, tmp_path: Any,
                                                    falsified: int, sims: int, failed: int,
                                                    code: int) -> None:
    """docs/CLI.md: 1 when any run was falsified; otherwise 3 when every simulation failed or
    none ran (``failed_sims == sims_total``), else 0."""
    import falsification.cli
    from falsification.campaign import CampaignResult

    def campaign(*args: Any, **kwargs: Any) -> CampaignResult:
        return CampaignResult(
            controller="edsr", space="box", optimizer="random", objective="o", scenario="paper",
            budget=10, runs=4, seed=0, falsified_runs=falsified,
            falsification_rate=falsified / 4, sims_mean=5.0 if falsified else None,
            sims_median=5.0 if falsified else None,
            sims_total=sims, failed_sims=failed,
            best_robustness=-1.0 if falsified else (math.nan if failed == sims else 0.5),
            counterexamples=(), run_results=(), first_error="E" if failed else None)

    monkeypatch.setattr(falsification.cli, "run_campaign", campaign)
    space = tmp_path / "box.toml"
    space.write_text(_BOX)
    res = CliRunner().invoke(main, [
        "falsify", "--controller", "edsr", "--space", str(space), "--optimizer", "random",
        "--budget", "10", "--runs", "4", "--objective",
        "falsification.synthetic:ball(radius=0.3)", "--out", str(tmp_path / "f"), "--json"])
    assert res.exit_code == code, res.output
    out = json.loads(res.stdout)
    assert (out["falsified_runs"], out["sims_total"], out["failed_sims"]) == (falsified, sims,
                                                                             failed)


@pytest.mark.parametrize(("statuses", "code"), [
    (["pass"] * 3, 0),
    (["pass", "improved", "changed"], 0),   # reported, not failed (strict turns them to fail)
    (["pass"] * 20 + ["fail"], 1),          # one regression among many fails the gate
    (["fail", "improved"], 1),
])
def test_gate_exits_1_on_any_failed_check(monkeypatch: pytest.MonkeyPatch, tmp_path: Any,
                                          statuses: list[str], code: int) -> None:
    """docs/GATE.md: exit 1 when at least one check failed, 0 otherwise (the committed config
    is loaded; its runs are replaced by the checks given)."""
    import ci.gate
    from ci.gate import Check, GateReport

    def gate(config: Any, **kwargs: Any) -> GateReport:
        return GateReport(checks=tuple(Check(name=f"c[seed=0].m{i}", status=s, case="c",
                                             seed=0, metric=f"m{i}")
                                       for i, s in enumerate(statuses)),
                          wall_s=0.0, config="g.toml", baselines="b.json")

    monkeypatch.setattr(ci.gate, "run_gate", gate)
    res = CliRunner().invoke(main, ["gate", "--json", "--junit", str(tmp_path / "j.xml")])
    assert res.exit_code == code, res.output
    out = json.loads(res.stdout)
    assert out["verdict"] == ("fail" if code else "pass")
    assert out["failed"] == statuses.count("fail")
    xml = (tmp_path / "j.xml").read_text()
    assert xml.count("<failure") == statuses.count("fail")


@pytest.mark.parametrize(("verdict", "code"), [("consistent", 0), ("not_established", 1),
                                               ("unsafe", 1)])
def test_report_exits_0_only_for_consistent(monkeypatch: pytest.MonkeyPatch, tmp_path: Any,
                                            verdict: str, code: int) -> None:
    """docs/CLI.md: ``edsr report`` exits 0 only for the verdict ``consistent``
    (report.verdict.OVERALL; the evidence is not gathered here)."""
    from types import SimpleNamespace

    import report.evidence
    import report.page
    import report.verdict

    assert verdict in report.verdict.OVERALL
    page = tmp_path / "out" / "index.html"

    def write(ev: Any, directory: Any) -> Any:
        page.parent.mkdir(exist_ok=True)
        page.write_text("<html></html>")
        return page

    ev = SimpleNamespace(scenario=SimpleNamespace(name="paper_drivable"))
    monkeypatch.setattr(report.evidence, "gather", lambda *a, **k: ev)
    monkeypatch.setattr(report.page, "write_report", write)
    monkeypatch.setattr(report.page, "linked_files", lambda ev: [])
    monkeypatch.setattr(report.verdict, "overall", lambda ev: verdict)
    monkeypatch.setattr(report.verdict, "sentence", lambda ev: f"it is {verdict}")
    monkeypatch.setattr(report.verdict, "verdicts", lambda ev: {})
    res = CliRunner().invoke(main, ["report", "--controller", "edsr", "--out",
                                    str(tmp_path / "out"), "--json"])
    assert res.exit_code == code, res.output
    assert json.loads(res.stdout)["verdict"] == verdict
