"""``edsr audit RUN.mcap``: agreement with the property functions on recorded runs, the JSON
contract, human output on stderr, and exit codes (0 consistent, 1 violated or inconclusive, 2
bad file)."""

import json
from pathlib import Path

import pytest
from _audit_runs import SETTLED, SHORT
from click.testing import CliRunner

from edsr.cli import main
from edsr.properties import check_all
from edsr.recording import load_run
from verification.cli import audit

#: name -> (controller, --set overrides): the paper-literal run (ends at 0.05 s on an
#: infeasible QP), a drivable-HDV run that holds the input, the idealised run past t_settle
#: (consistent) and the same idealisation ending before it (inconclusive: UUB is vacuous).
RUNS = {
    "paper_edsr": ("edsr", ("sim.t_final_s=1.0",)),
    "drivable_hold_baseline": ("baseline", ("sim.t_final_s=1.0", "hdv.policy=drivable",
                                            "qp.on_infeasible=hold")),
    "ideal_baseline": ("baseline", SETTLED),
    "short_baseline": ("baseline", SHORT),
}
#: audit row -> property function of edsr.properties it must agree with.
SAME_AS = {"eq18_error_bounds": "trigger_promise", "qp_feasible": "qp_feasibility",
           "forward_invariance": "forward_invariance", "uub": "speed_error_uub"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each run of RUNS recorded by ``edsr simulate --mcap``."""
    out = {}
    d = tmp_path_factory.mktemp("audit_runs")
    for name, (controller, sets) in RUNS.items():
        path = d / f"{name}.mcap"
        args = ["simulate", "--controller", controller, "--mcap", str(path), "--json"]
        for s in sets:
            args += ["--set", s]
        res = CliRunner().invoke(main, args)
        assert res.exit_code in (0, 1), res.output
        assert path.exists()
        out[name] = path
    return out


def _audit(*args: str) -> tuple[int, dict | None, str, str]:
    res = CliRunner().invoke(audit, list(args))
    data = json.loads(res.stdout) if "--json" in args and res.stdout.strip() else None
    return res.exit_code, data, res.stdout, res.stderr


@pytest.mark.parametrize("name", list(RUNS))
def test_audit_agrees_with_property_functions(runs, name):
    code, data, _, _ = _audit(str(runs[name]), "--json")
    traj = load_run(runs[name]).trajectory
    props = check_all(traj)
    rows = {r["name"]: r for r in (*data["hypotheses"], *data["conclusions"])}
    for mine, theirs in SAME_AS.items():
        assert rows[mine]["held"] == props[theirs].held, mine
        assert rows[mine]["first_violation_t"] == props[theirs].first_violation_t, mine
    assert code == (0 if data["verdict"] == "consistent" else 1)
    assert data["run"]["controller"] == RUNS[name][0]
    assert data["run"]["t_end"] == traj.t_end


def test_paper_literal_run_violates_eq18_then_the_qp(runs):
    code, data, _, _ = _audit(str(runs["paper_edsr"]), "--json")
    assert code == 1
    assert data["verdict"] == "assumption_violated"
    assert data["violated"][:2] == ["eq18_error_bounds", "qp_feasible"]
    rows = {r["name"]: r for r in data["hypotheses"]}
    assert rows["eq18_error_bounds"]["first_violation_t"] == 0.0
    assert rows["qp_feasible"]["first_violation_t"] == pytest.approx(0.05)


def test_consistent_run_exits_0(runs):
    code, data, _, _ = _audit(str(runs["ideal_baseline"]), "--json")
    assert code == 0
    assert data["verdict"] == "consistent"
    assert not any(r["vacuous"] for r in data["conclusions"])


def test_inconclusive_run_exits_1(runs):
    """Every hypothesis held and nothing failed, but UUB was vacuous: not a pass."""
    code, data, _, _ = _audit(str(runs["short_baseline"]), "--json")
    assert code == 1
    assert data["verdict"] == "inconclusive" and data["violated"] == []
    assert {r["name"]: r["vacuous"] for r in data["conclusions"]}["uub"]
    code, _, _, stderr = _audit(str(runs["short_baseline"]))
    assert code == 1 and "inconclusive" in stderr and "vacuously" in stderr


def test_json_is_one_object_with_the_contract_keys(runs):
    code, data, stdout, _ = _audit(str(runs["drivable_hold_baseline"]), "--json")
    assert code == 1
    assert stdout.strip().count("\n") == 0
    assert {"verdict", "hypotheses", "conclusions", "proof_conditions", "violated"} <= set(data)
    assert data["verdict"] in ("consistent", "theorem_counterexample", "assumption_violated",
                               "inconclusive")
    for key in ("hypotheses", "conclusions", "proof_conditions"):
        assert data[key]
        for row in data[key]:
            assert {"name", "held", "first_violation_t", "detail"} <= set(row)
            assert isinstance(row["held"], bool)
    assert data["run"]["path"] == str(runs["drivable_hold_baseline"])


def test_human_output_goes_to_stderr(runs):
    code, _, stdout, stderr = _audit(str(runs["paper_edsr"]))
    assert code == 1
    assert stdout == ""
    assert "verdict" in stderr and "assumption_violated" in stderr
    assert "eq18_error_bounds" in stderr


def test_through_the_edsr_entry_point(runs):
    res = CliRunner().invoke(main, ["audit", str(runs["ideal_baseline"]), "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["verdict"] == "consistent"


def test_truncated_file_exits_2(runs, tmp_path):
    data = runs["paper_edsr"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    code, _, stdout, stderr = _audit(str(cut), "--json")
    assert code == 2
    error = json.loads(stdout)["error"]  # with --json, the error is one object on stdout
    assert error["code"] == 2 and error["field"] == str(cut)
    assert "cut.mcap" in stderr and "edsr salvage" in stderr
    assert "Traceback" not in stderr


def test_not_an_mcap_file_exits_2(tmp_path):
    bogus = tmp_path / "notes.mcap"
    bogus.write_text("not a run\n")
    code, _, _, stderr = _audit(str(bogus))
    assert code == 2
    assert "notes.mcap" in stderr and "not an MCAP file" in stderr


def test_missing_file_exits_2(tmp_path):
    code, _, _, stderr = _audit(str(tmp_path / "nope.mcap"), "--json")
    assert code == 2
    assert "nope.mcap" in stderr and "does not exist" in stderr


def test_salvaged_prefix_needs_partial(runs, tmp_path):
    data = runs["drivable_hold_baseline"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    fixed = tmp_path / "fixed.mcap"
    res = CliRunner().invoke(main, ["salvage", str(cut), "-o", str(fixed)])
    if res.exit_code != 0 or not fixed.exists():
        pytest.skip(f"salvage recovered nothing from this cut: {res.output}")
    code, _, _, stderr = _audit(str(fixed), "--json")
    assert code == 2 and "part of a run" in stderr
    code, data, _, _ = _audit(str(fixed), "--json", "--partial")
    assert code in (0, 1)
    assert data["run"]["complete"] is False
