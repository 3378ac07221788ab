"""The gate fails on deliberately broken controllers and scenarios, and reports improvements."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from _gate_support import (
    COMMITTED_BASELINES,
    ROOT,
    Crashing,
    FlippedCompensator,
    NoEllipseRows,
    WeakCompensator,
    by_status,
    import_path,
    run,
    run_json,
    write_config,
)

from edsr.controllers import CONTROLLERS

CASES = [{"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]},
         {"name": "paper_drivable-edsr", "scenario": "paper_drivable", "controller": "edsr",
          "seeds": [0, 1]}]


def test_gate_fails_when_the_compensator_sign_is_flipped(tmp_path, monkeypatch) -> None:
    # The change under test: `edsr` now resolves to a controller with eq23's sign flipped.
    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(FlippedCompensator))
    cfg = write_config(tmp_path / "gate.toml", CASES, baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg))
    assert code == 1 and rep["verdict"] == "fail"
    fails = by_status(rep, "fail")
    for name in ("safe-edsr[seed=0].safety_robustness", "safe-edsr[seed=0].safe",
                 "safe-edsr[seed=0].completed", "safe-edsr[seed=0].qp_infeasible",
                 "safe-edsr[seed=0].property:forward_invariance",
                 "paper_drivable-edsr[seed=0].safety_robustness",
                 "paper_drivable-edsr[seed=1].safe"):
        assert name in fails, sorted(fails)
    sr = fails["safe-edsr[seed=0].safety_robustness"]
    assert sr["case"] == "safe-edsr" and sr["metric"] == "safety_robustness"
    assert sr["old"] == 2.0 and sr["new"] < 0 and "decreased by" in sr["detail"]
    assert "now unsafe" in fails["safe-edsr[seed=0].safe"]["detail"]
    assert rep["failed"] == len(fails)
    # the human report names the case and the metric too
    res = run("--config", str(cfg))
    assert res.exit_code == 1
    assert "safe-edsr[seed=0].safety_robustness" in res.stderr.replace("\n", "")
    assert res.stdout == ""


def test_gate_fails_when_a_case_is_pointed_at_a_controller_without_ellipse_rows(
        tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(CONTROLLERS, "gate_test_no_ellipse", import_path(NoEllipseRows))
    cases = [dict(CASES[1], controller="gate_test_no_ellipse")]
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg))
    assert code == 1
    fails = by_status(rep, "fail")
    assert "paper_drivable-edsr.definition" in fails  # the edit itself is flagged
    for seed in (0, 1):
        assert f"paper_drivable-edsr[seed={seed}].safety_robustness" in fails
        assert f"paper_drivable-edsr[seed={seed}].property:forward_invariance" in fails
        assert "b_" in fails[f"paper_drivable-edsr[seed={seed}].safety_robustness"]["detail"]
    # dropping the rows also removes the infeasible QP: reported as an improvement, not hidden
    assert "paper_drivable-edsr[seed=0].qp_infeasible" in by_status(rep, "improved")


def _scenario_case(tmp_path: Path, text: str) -> Path:
    sc = tmp_path / "drivable_copy.toml"
    sc.write_text(text)
    return write_config(tmp_path / "gate.toml",
                        [{"name": "copy-edsr", "scenario": str(sc), "controller": "edsr",
                          "seeds": [0, 1]}], baselines=tmp_path / "baselines.json")


DRIVABLE = (ROOT / "scenarios" / "paper_drivable.toml").read_text()
NO_ELLIPSE = DRIVABLE + '\n[cbf]\nenabled = ["speed"]\n'


def test_gate_fails_when_the_scenario_drops_the_ellipse_rows(tmp_path) -> None:
    cfg = _scenario_case(tmp_path, DRIVABLE)
    assert run("--config", str(cfg), "--update").exit_code == 0
    (tmp_path / "drivable_copy.toml").write_text(NO_ELLIPSE)  # the regression
    code, rep = run_json("--config", str(cfg))
    assert code == 1
    fails = by_status(rep, "fail")
    assert {"copy-edsr[seed=0].safety_robustness", "copy-edsr[seed=0].safe",
            "copy-edsr[seed=1].property:forward_invariance"} <= set(fails)
    assert "copy-edsr.definition" not in fails  # the case is the same; the model changed


def test_improvement_is_reported_but_passes(tmp_path, monkeypatch) -> None:
    base = tmp_path / "baselines.json"
    cfg = write_config(tmp_path / "gate.toml", CASES, baselines=base)
    with monkeypatch.context() as m:  # baselines written while `edsr` was broken
        m.setitem(CONTROLLERS, "edsr", import_path(FlippedCompensator))
        assert run("--config", str(cfg), "--update").exit_code == 0
    code, rep = run_json("--config", str(cfg))  # the fix
    assert code == 0 and rep["verdict"] == "pass" and rep["failed"] == 0
    improved = by_status(rep, "improved")
    assert rep["improved"] == len(improved) > 0
    assert {"safe-edsr[seed=0].safety_robustness", "safe-edsr[seed=0].safe",
            "safe-edsr[seed=0].completed", "safe-edsr[seed=0].qp_infeasible",
            "safe-edsr[seed=0].property:forward_invariance",
            "paper_drivable-edsr[seed=1].safe"} <= set(improved)
    assert "--update" in rep["hint"]
    res = run("--config", str(cfg))
    assert res.exit_code == 0 and "--update" in res.stderr
    assert "safe-edsr[seed=0].safety_robustness" in res.stderr


def test_a_crashing_controller_is_a_regression_not_an_internal_error(tmp_path,
                                                                     monkeypatch) -> None:
    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(Crashing))
    cfg = write_config(tmp_path / "gate.toml", CASES[:1], baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg))
    assert code == 1
    run_fail = by_status(rep, "fail")["safe-edsr[seed=0].run"]
    assert "controller bug at k=2" in run_fail["detail"]


def test_update_refuses_to_write_when_a_run_crashes(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(Crashing))
    base = tmp_path / "baselines.json"
    cfg = write_config(tmp_path / "gate.toml", CASES[:1], baselines=base)
    code, rep = run_json("--config", str(cfg), "--update")
    assert code == 1 and not base.exists() and rep["updated"] is False


@pytest.mark.parametrize("missing", ["case", "seed"])
def test_a_case_or_seed_without_baseline_fails(tmp_path, missing) -> None:
    case = dict(CASES[0])
    if missing == "case":
        case["name"] = "brand-new"
    else:
        case["seeds"] = [0, 99]
    cfg = write_config(tmp_path / "gate.toml", [case], baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg))
    assert code == 1
    fails = by_status(rep, "fail")
    assert len(fails) == 1 and "--update" in next(iter(fails.values()))["detail"]


def test_a_property_that_is_now_only_vacuous_fails(tmp_path, monkeypatch) -> None:
    """The plant: UUB judged from a settling time past every run's end (a unit slip, say), so
    it can no longer fail. It still "holds", vacuously; the gate must not call that a pass
    where the baseline judged it (paper_drivable-edsr_repaired's runs reach t_settle)."""
    from edsr import properties

    cases = [{"name": "paper_drivable-edsr_repaired", "scenario": "paper_drivable",
              "controller": "edsr_repaired", "seeds": [0]},
             {"name": "paper-edsr", "scenario": "paper", "controller": "edsr", "seeds": [0]}]
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg))  # positive control: unplanted, it passes
    assert code == 0, by_status(rep, "fail")
    row = {c["name"]: c for c in rep["checks"]}[
        "paper_drivable-edsr_repaired[seed=0].property:speed_error_uub"]
    assert row["status"] == "pass" and row["vacuous"] is False
    # paper-edsr's run ends at 0.05 s, before t_settle: vacuous in the baseline and now
    same = {c["name"]: c for c in rep["checks"]}["paper-edsr[seed=0].property:speed_error_uub"]
    assert same["status"] == "pass" and same["vacuous"] is True
    monkeypatch.setitem(properties.PROPERTIES, "speed_error_uub", lambda traj: (
        properties.speed_error_uub(traj, signal="compensator", t_settle_s=1e3)))
    code, rep = run_json("--config", str(cfg))
    assert code == 1
    fails = by_status(rep, "fail")
    assert list(fails) == ["paper_drivable-edsr_repaired[seed=0].property:speed_error_uub"]
    row = fails["paper_drivable-edsr_repaired[seed=0].property:speed_error_uub"]
    assert row["vacuous"] is False and "now only vacuously" in row["detail"]
    assert row["old"] > 0 and row["new"] is None  # inf, which strict JSON writes as null


def test_a_violated_property_that_is_now_only_vacuous_is_no_improvement() -> None:
    """Violated in the baseline, vacuous now: nothing judged it, so the gate fails rather than
    reporting an improvement; judged and holding now is the improvement."""
    from ci.config import Tolerances
    from ci.gate import compare_outcome

    def outcome(held: bool, margin: float) -> dict:
        return {"safety_robustness": 1.0, "min_barrier_by_pair": {"A-B": 1.0},
                "min_barrier_other": {"v_max_A": 2.0},
                "termination": "completed", "completed": True, "t_complete": 1.0, "t_end": 1.0,
                "qp_infeasible": 0, "qp_solves": 10,
                "properties": {"speed_error_uub": {"held": held, "margin": margin,
                                                   "detail": "d"}}}

    def status(old: dict, new: dict) -> str:
        rows = {c.metric: c for c in compare_outcome("c", 0, old, new, Tolerances())}
        return rows["property:speed_error_uub"].status

    violated, vacuous, holds = outcome(False, -0.5), outcome(True, math.inf), outcome(True, 0.2)
    assert status(violated, vacuous) == "fail"
    assert status(holds, vacuous) == "fail"
    assert status(violated, holds) == "improved"
    assert status(vacuous, holds) == "improved"
    assert status(vacuous, vacuous) == "pass"


def test_a_run_that_moved_without_losing_safety_is_changed_and_fails_strict(tmp_path,
                                                                           monkeypatch) -> None:
    """A 1 % compensator error on ``safe``: every safety check passes (the worst barrier is the
    lane plateau, 2.0), so before the ``reproduces`` check the gate passed it silently. Now the
    run is ``changed`` (naming what moved), and ``--strict`` (or ``[gate] strict``) fails it.
    The unchanged controller is the positive control: it reproduces, strict or not."""
    cases = CASES[:1]
    cfg = write_config(tmp_path / "gate.toml", cases, baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg), "--strict")
    assert code == 0 and rep["changed"] == 0
    assert by_status(rep, "pass")["safe-edsr[seed=0].reproduces"]["detail"] == (
        "every stored value reproduced")
    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(WeakCompensator))
    code, rep = run_json("--config", str(cfg))
    assert code == 0 and rep["failed"] == 0 and rep["improved"] == 0
    moved = by_status(rep, "changed")
    assert set(moved) == {"safe-edsr[seed=0].reproduces"}
    # B's three ellipse minima and lane_hi_B (qp_solutions_valid's margin also moves, 0 ->
    # 3.5e-18: round-off, within REPRODUCE_ABS)
    assert (moved["safe-edsr[seed=0].reproduces"]["old"], moved["safe-edsr[seed=0].reproduces"][
        "new"]) == (0, 4)
    assert "stored value(s) moved: min_barrier_by_pair.B-A: 717.797" in moved[
        "safe-edsr[seed=0].reproduces"]["detail"]
    code, rep = run_json("--config", str(cfg), "--strict")
    assert code == 1
    fail = by_status(rep, "fail")["safe-edsr[seed=0].reproduces"]
    assert fail["detail"].startswith("strict: changed, not reproduced: ")
    strict_cfg = write_config(tmp_path / "strict.toml", cases, baselines=COMMITTED_BASELINES,
                              extra="")
    strict_cfg.write_text(strict_cfg.read_text().replace("[gate]\n", "[gate]\nstrict = true\n"))
    assert run_json("--config", str(strict_cfg))[0] == 1
    assert run_json("--config", str(strict_cfg), "--no-strict")[0] == 0


def test_reproduction_names_each_stored_value_that_moved() -> None:
    """Known answers of the comparison: nested keys, list items, a missing key; floats within
    REPRODUCE_REL are the same value, inf and nan equal themselves, True is not 1."""
    from ci.gate import REPRODUCE_REL, _differences

    old = {"steps": 40, "t_end": 2.0, "eps_range": {"A": [-1.0, 0.5]}, "margin": math.inf,
           "x": math.nan, "held": True, "gone": 1}
    same = {"steps": 40, "t_end": 2.0 * (1 + REPRODUCE_REL / 2), "eps_range": {"A": (-1.0, 0.5)},
            "margin": math.inf, "x": math.nan, "held": True, "gone": 1}
    assert _differences(old, same) == []
    new = dict(same, steps=41, eps_range={"A": [-1.0, 0.6]}, held=1)
    del new["gone"]
    assert _differences(old, new) == ["steps: 40 -> 41", "eps_range.A[1]: 0.5 -> 0.6",
                                      "held: True -> 1", "gone: missing now"]


def test_reproduction_forgives_the_last_bit_of_a_cancellation_only() -> None:
    """A margin near 0 that is a cancellation (compensator_sanity's ``1 - |gamma_hat| /
    exp(rho_hat)``) carries its operands' last bit: measured between two CPUs' numpy ``exp``,
    5.55e-16 on the baseline's machine, 4.44e-16 on another. Within REPRODUCE_ABS that is the
    same value; a move of 1e-9 on a margin of 1e-3 (relative 1e-6) is not, nor 1e-10 at 0."""
    from ci.gate import REPRODUCE_ABS, _differences

    old = {"margin": 5.551115123125783e-16, "b": 1e-3, "z": 0.0}
    assert _differences(old, {"margin": 4.440892098500626e-16, "b": 1e-3, "z": 0.0}) == []
    assert _differences(old, dict(old, z=REPRODUCE_ABS)) == []
    assert _differences(old, dict(old, b=1e-3 + 1e-9)) == ["b: 0.001 -> 0.001000001"]
    assert _differences(old, dict(old, z=1e-10)) == ["z: 0 -> 1e-10"]


# ---------------------------------------------------------------- known answers, no simulation
# (each catches a plant that no test caught: a probe by helper 54)


def _record(robustness: float = 1.0, **props: tuple[bool, float]) -> dict:
    """A whole :func:`ci.baselines.outcome` record: every property of PROPERTIES holds with
    margin 0.5 but those given as ``name=(held, margin)``."""
    from edsr.properties import PROPERTIES

    margins = {name: props.get(name, (True, 0.5)) for name in PROPERTIES}
    return {"termination": "completed", "completed": True, "t_complete": 1.0, "t_end": 1.0,
            "steps": 100, "qp_solves": 10, "qp_infeasible": 0, "qp_failures": 0,
            "min_barrier": robustness, "min_barrier_by_pair": {"A-B": robustness},
            "min_barrier_other": {"v_max_A": 2.0}, "eps_range": {"A": [0.0, 1.0]},
            "safety_robustness": robustness,
            "properties": {name: {"held": h, "margin": m, "detail": "d"}
                           for name, (h, m) in margins.items()}}


def _rows(old: dict, new: dict, tol=None) -> dict:  # type: ignore[no-untyped-def]
    """The rows of ``new`` against ``old`` stored as the baseline (no detail texts)."""
    from ci.baselines import stored
    from ci.config import Tolerances
    from ci.gate import compare_outcome

    return {c.metric: c for c in compare_outcome("c", 0, stored(old), new, tol or Tolerances())}


@pytest.mark.parametrize("factor", [2.0, 0.5])
def test_a_pinned_margin_drop_is_judged_at_the_tolerance(factor: float) -> None:
    from ci.config import Tolerances

    tol = Tolerances()
    drop = factor * tol.safety_robustness_abs
    row = _rows(_record(1.0), _record(1.0 - drop))["safety_robustness"]
    assert row.status == ("fail" if factor > 1 else "pass"), row.detail
    row = _rows(_record(1.0), _record(1.0 + drop))["safety_robustness"]
    assert row.status == ("improved" if factor > 1 else "pass"), row.detail


def test_a_drop_within_the_tolerance_that_crosses_0_fails_safe() -> None:
    """The boundary of the gate's two safety rows (a tolerance audit, 2026-12-25): a drop
    inside safety_robustness's 1e-4 passes that row, but a margin that goes below 0 fails
    ``safe``, and a margin of exactly 0 is safe (as in edsr.properties and edsr simulate)."""
    rows = _rows(_record(5e-5), _record(-4e-5))
    assert rows["safety_robustness"].status == "pass" and rows["safe"].status == "fail"
    rows = _rows(_record(5e-5), _record(0.0))
    assert rows["safety_robustness"].status == "pass" and rows["safe"].status == "pass"
    rows = _rows(_record(0.0), _record(-5e-324))
    assert rows["safe"].status == "fail"


def _property_names() -> list[str]:
    from edsr.properties import PROPERTIES

    return list(PROPERTIES)


@pytest.mark.parametrize("name", _property_names())
def test_every_property_gets_a_row_and_held_to_violated_fails(name: str) -> None:
    rows = _rows(_record(), _record(**{name: (False, -0.25)}))
    assert {f"property:{n}" for n in _property_names()} <= set(rows)
    assert rows[f"property:{name}"].status == "fail"
    assert "held, now violated" in rows[f"property:{name}"].detail
    assert [m for m, c in rows.items() if c.status == "fail"] == [f"property:{name}"]


def test_a_relative_move_of_1e_8_is_reported_by_the_reproduce_check() -> None:
    """REPRODUCE_REL forgives a last-bit difference (1e-9), not a move of 1e-8."""
    old = _record(1.0)
    moved = dict(_record(1.0), t_end=1.0 + 1e-8)
    row = _rows(old, moved)["reproduces"]
    assert row.status == "changed" and row.new == 1 and "t_end" in row.detail, row.detail
    assert _rows(old, dict(_record(1.0), t_end=1.0 + 1e-10))["reproduces"].status == "pass"


def test_a_minus_inf_baseline_gets_the_absolute_tolerance_and_a_finite_run_improves() -> None:
    """A diverged baseline (-inf) scaled the relative tolerance by inf: any run was "within
    tolerance" of it."""
    from ci.config import Tolerances

    tol = Tolerances()
    assert tol.allowed(-math.inf) == tol.safety_robustness_abs
    assert tol.allowed(-2e6) == tol.safety_robustness_rel * 2e6   # the relative one, scaled
    row = _rows(_record(-math.inf), _record(-0.5))["safety_robustness"]
    assert row.status == "improved", row.detail


def test_a_changed_definition_fails_as_such() -> None:
    """The stored spec is the scenario, controller and overrides: each one edited fails
    ``<case>.definition``; the unedited spec does not."""
    from ci.config import Case, Tolerances
    from ci.gate import RunFailure, compare_case
    from edsr.scenario import load_scenario

    case = Case(name="c", scenario="safe", controller="edsr", seeds=(0,),
                overrides=("sim.t_final_s=1.0",),
                resolved=load_scenario("safe", ["sim.t_final_s=1.0"]))
    results = {0: RunFailure(message="not run")}
    spec = case.spec()

    def definition(stored_spec: dict) -> list[str]:
        checks = compare_case(case, {"spec": stored_spec, "seeds": {}}, results, Tolerances())
        return [c.status for c in checks if c.metric == "definition"]

    assert definition(spec) == []
    assert definition(dict(spec, overrides=[])) == ["fail"]
    assert definition(dict(spec, overrides=["sim.t_final_s=2.0"])) == ["fail"]
    assert definition(dict(spec, scenario="unsafe")) == ["fail"]
    assert definition(dict(spec, controller="baseline")) == ["fail"]


def test_the_json_counts_add_up_to_the_checks() -> None:
    from ci.gate import Check, GateReport

    checks = tuple(Check(name=f"c[seed=0].m{i}", status=s, case="c", seed=0, metric=f"m{i}")
                   for i, s in enumerate(["pass", "pass", "improved", "changed", "fail",
                                          "improved"]))
    d = GateReport(checks=checks, wall_s=0.1, config="g.toml", baselines="b.json").to_dict()
    assert (d["passed"], d["improved"], d["changed"], d["failed"]) == (2, 2, 1, 1)
    assert d["passed"] + d["failed"] + d["improved"] + d["changed"] == len(d["checks"])


def test_strict_fails_an_improvement(tmp_path) -> None:
    """A baseline less safe than the tree: ``improved`` (exit 0), and with ``--strict`` a
    failure (exit 1) whose detail says so."""
    import json

    data = json.loads(COMMITTED_BASELINES.read_text())
    data["cases"]["safe-edsr"]["seeds"]["0"]["safety_robustness"] -= 1.0
    base = tmp_path / "baselines.json"
    base.write_text(json.dumps(data))
    cfg = write_config(tmp_path / "gate.toml", CASES[:1], baselines=base)
    code, rep = run_json("--config", str(cfg))
    assert code == 0 and "safe-edsr[seed=0].safety_robustness" in by_status(rep, "improved")
    code, rep = run_json("--config", str(cfg), "--strict")
    assert code == 1
    row = by_status(rep, "fail")["safe-edsr[seed=0].safety_robustness"]
    assert row["detail"].startswith("strict: improved, not reproduced: ")


def test_more_unusable_solves_fail_and_a_relabelled_infeasible_is_no_improvement() -> None:
    """Until 2026-12-25 the gate counted only ``infeasible*`` solves: a run with three more
    unusable ones (a solver misreporting, ``misreported_optimal``, or failing, ``max_iter``)
    passed every safety row (``reproduces`` changed: a failure only with strict), and a run
    whose three infeasible solves became ``misreported_infeasible`` (still unusable) was
    reported ``improved``."""
    old = dict(_record(), qp_infeasible=3, qp_failures=3)
    rows = _rows(old, dict(_record(), qp_infeasible=3, qp_failures=6))
    assert rows["qp_failures"].status == "fail", rows["qp_failures"].detail
    assert "6 unusable solves, baseline 3" in rows["qp_failures"].detail
    assert rows["qp_infeasible"].status == "pass"
    rows = _rows(old, dict(_record(), qp_infeasible=0, qp_failures=3))
    assert rows["qp_infeasible"].status == "pass", rows["qp_infeasible"].detail
    assert "as many unusable" in rows["qp_infeasible"].detail
    assert rows["qp_failures"].status == "pass"
    # the positive controls: fewer unusable solves improve; the same record passes
    rows = _rows(old, dict(_record(), qp_infeasible=1, qp_failures=1))
    assert rows["qp_infeasible"].status == rows["qp_failures"].status == "improved"
    rows = _rows(old, dict(old))
    assert rows["qp_infeasible"].status == rows["qp_failures"].status == "pass"


def test_baseline_cases_the_config_does_not_list_are_named_stale(tmp_path) -> None:
    """``stale_baselines`` (and the human output's note) name the stored cases the config does
    not list, which nothing checks; a baselines file of exactly the config's cases has none.
    Helper 98's plant ``n in names`` for ``n not in names`` in run_gate (it named the checked
    cases as unchecked) passed every test in tests/ci."""
    import json

    data = json.loads(COMMITTED_BASELINES.read_text())
    cfg = write_config(tmp_path / "gate.toml", CASES[:1], baselines=COMMITTED_BASELINES)
    code, rep = run_json("--config", str(cfg))
    others = [n for n in data["cases"] if n != "safe-edsr"]
    assert code == 0 and others and rep["stale_baselines"] == others
    text = run("--config", str(cfg)).stderr   # the human report is on stderr
    assert f"the baselines also hold {len(others)} case(s)" in text and "not checked" in text
    data["cases"] = {"safe-edsr": data["cases"]["safe-edsr"]}
    only = tmp_path / "only.json"
    only.write_text(json.dumps(data))
    cfg = write_config(tmp_path / "only.toml", CASES[:1], baselines=only)
    code, rep = run_json("--config", str(cfg))
    assert code == 0 and rep["stale_baselines"] == []
