"""The gate compares each reference-kernel case with its fast twin: the two kernels must give
the same outcome, so a bug in code only one kernel runs cannot be stored in the baselines."""

from __future__ import annotations

import pytest
from _gate_support import by_status, run, run_json, write_config

import edsr.cbf
from ci.config import GateConfigError, load_config

PAPER = {"scenario": "paper", "controller": "edsr", "seeds": [0]}
TWINS = [{"name": "paper-edsr"} | PAPER,
         {"name": "paper-edsr-reference", "overrides": ["sim.kernel=reference"]} | PAPER]


def _parity(report: dict, status: str) -> dict[str, dict]:
    return {k: c for k, c in by_status(report, status).items() if c["metric"] == "kernel_parity"}


def test_twins_that_agree_pass_and_update_writes_them(tmp_path) -> None:
    cfg = write_config(tmp_path / "gate.toml", TWINS, baselines=tmp_path / "b.json")
    assert run("--config", str(cfg), "--update").exit_code == 0
    code, rep = run_json("--config", str(cfg))
    assert code == 0, rep
    assert list(_parity(rep, "pass")) == ["paper-edsr-reference[seed=0].kernel_parity"]


def _plant_reference_only_bug(monkeypatch) -> None:
    """eq4's CBF row 1 % weaker in edsr/cbf.py, which only the reference kernel runs."""
    real = edsr.cbf.constraint_terms

    def weaker(name, r, h, scenario):
        b, lf, lg = real(name, r, h, scenario)
        return b, (0.99 * lf if "-" in name else lf), lg
    monkeypatch.setattr(edsr.cbf, "constraint_terms", weaker)


def test_a_bug_in_one_kernel_fails_parity_even_with_fresh_baselines(tmp_path,
                                                                    monkeypatch) -> None:
    cfg = write_config(tmp_path / "gate.toml", TWINS, baselines=tmp_path / "b.json")
    _plant_reference_only_bug(monkeypatch)
    res = run("--config", str(cfg), "--update")
    assert res.exit_code == 1 and not (tmp_path / "b.json").exists(), res.output
    code, rep = run_json("--config", str(cfg), "--update")
    failed = _parity(rep, "fail")
    assert code == 1 and list(failed) == ["paper-edsr-reference[seed=0].kernel_parity"]
    assert "paper-edsr" in failed["paper-edsr-reference[seed=0].kernel_parity"]["detail"]


def test_a_bug_in_one_kernel_fails_parity_against_stored_baselines(tmp_path,
                                                                   monkeypatch) -> None:
    cfg = write_config(tmp_path / "gate.toml", TWINS, baselines=tmp_path / "b.json")
    assert run("--config", str(cfg), "--update").exit_code == 0
    _plant_reference_only_bug(monkeypatch)
    code, rep = run_json("--config", str(cfg))
    assert code == 1 and list(_parity(rep, "fail")) == [
        "paper-edsr-reference[seed=0].kernel_parity"]


def test_a_documented_tolerance_widens_one_case_only(tmp_path, monkeypatch) -> None:
    cases = [TWINS[0], TWINS[1] | {"kernel_parity_rel": 0.5}]
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=tmp_path / "b.json")
    _plant_reference_only_bug(monkeypatch)
    code, rep = run_json("--config", str(cfg), "--update")
    assert code == 0 and _parity(rep, "pass"), rep


@pytest.mark.parametrize("value, message", [
    (0, "in \\(0, 1\\)"), (1.5, "in \\(0, 1\\)"), ("1e-3", "in \\(0, 1\\)"),
    (True, "in \\(0, 1\\)")])
def test_the_tolerance_is_validated(tmp_path, value, message) -> None:
    cases = [TWINS[0], TWINS[1] | {"kernel_parity_rel": value}]
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=tmp_path / "b.json")
    with pytest.raises(GateConfigError, match=message):
        load_config(cfg)


def test_the_tolerance_needs_a_reference_case_with_a_twin(tmp_path) -> None:
    cases = [TWINS[0] | {"kernel_parity_rel": 1e-3}]
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=tmp_path / "b.json")
    with pytest.raises(GateConfigError, match="fast twin"):
        load_config(cfg)


def test_every_committed_reference_case_has_its_twin() -> None:
    cfg = load_config()
    ref = [c for c in cfg.cases if c.resolved.sim.kernel == "reference"]
    assert len(ref) >= 5
    assert all(cfg.kernel_twin(c) is not None for c in ref)


def test_each_seed_is_compared_with_any_fast_case_that_ran_it(tmp_path) -> None:
    """The twin was the first fast case sharing *any* seed, so a reference seed another fast
    case ran went unchecked; a reference seed no fast case runs was silent (a review by
    helper 49). Each seed now has its check, failing where there is nothing to compare."""
    from ci.gate import kernel_parity_checks, run_cases

    cases = [{"name": "a", "seeds": [0]} | {k: v for k, v in PAPER.items() if k != "seeds"},
             {"name": "b", "seeds": [1]} | {k: v for k, v in PAPER.items() if k != "seeds"},
             {"name": "r", "overrides": ["sim.kernel=reference"]} | PAPER | {"seeds": [0, 1, 2]}]
    cfg = load_config(write_config(tmp_path / "gate.toml", cases, baselines=tmp_path / "b.json"))
    checks = {c.name: c for c in kernel_parity_checks(cfg, run_cases(cfg.cases))}
    assert set(checks) == {f"r[seed={s}].kernel_parity" for s in (0, 1, 2)}
    assert checks["r[seed=0].kernel_parity"].status == "pass"
    assert checks["r[seed=1].kernel_parity"].status == "pass"
    lonely = checks["r[seed=2].kernel_parity"]
    assert lonely.status == "fail" and "no fast-kernel case runs seed 2" in lonely.detail


def test_a_twin_under_another_scenario_name_is_still_the_twin(tmp_path) -> None:
    """Only the model is compared: a copy of paper.toml under another name is the same run."""
    from ci.gate import kernel_parity_checks, run_cases

    copy = tmp_path / "mine.toml"
    copy.write_text('name = "mine"\ndescription = "a copy"\n')
    cases = [TWINS[0], TWINS[1] | {"scenario": str(copy)}]
    cfg = load_config(write_config(tmp_path / "gate.toml", cases, baselines=tmp_path / "b.json"))
    checks = kernel_parity_checks(cfg, run_cases(cfg.cases))
    assert [c.status for c in checks] == ["pass"]


def test_the_hint_after_a_parity_failure_does_not_offer_update(tmp_path, monkeypatch) -> None:
    cfg = write_config(tmp_path / "gate.toml", TWINS, baselines=tmp_path / "b.json")
    assert run("--config", str(cfg), "--update").exit_code == 0
    _plant_reference_only_bug(monkeypatch)
    code, rep = run_json("--config", str(cfg))
    assert code == 1 and "kernels disagree" in rep["hint"], rep["hint"]
    assert "record it with" not in rep["hint"]
