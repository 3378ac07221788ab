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


#: An edsr_repaired run (Theorem 1'), 1 s with a constant HDV: eq18 holds either way, but its
#: worst |e_dot| is at an event sample's pre-reset value, which only --strict-eq18 counts.
REPAIRED = ("paper_drivable", "--controller", "edsr_repaired", "--set", "attack.kappa=0.2",
            "--set", "sim.t_final_s=1.0", "--set", "hdv.policy=constant")


@pytest.fixture(scope="module")
def repaired_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The REPAIRED run recorded by ``edsr simulate --mcap``."""
    path = tmp_path_factory.mktemp("audit_repaired") / "repaired.mcap"
    res = CliRunner().invoke(main, ["simulate", *REPAIRED, "--mcap", str(path), "--json"])
    assert res.exit_code in (0, 1), res.output
    return path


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


def _rows(data: dict) -> dict[str, dict]:
    return {r["name"]: r for key in ("hypotheses", "proof_conditions", "conclusions")
            for r in data[key]}


def test_delta_bar_below_the_runs_slack_fails_the_slack_bound(runs):
    """Theorem 1: the ideal run's slack peaks near 2.6e-7, inside the default delta_bar 0.25 and
    above --delta-bar 1e-8; a proof condition, so the verdict stays."""
    _, default, _, _ = _audit(str(runs["ideal_baseline"]), "--json")
    code, tight, _, _ = _audit(str(runs["ideal_baseline"]), "--json", "--delta-bar", "1e-8")
    assert default["parameters"]["delta_bar"] == [0.25, 0.25]
    assert tight["parameters"]["delta_bar"] == [1e-8, 1e-8]
    for cav in ("A", "B"):
        assert _rows(default)[f"slack_bound_{cav}"]["held"]
        row = _rows(tight)[f"slack_bound_{cav}"]
        assert not row["held"] and "delta_bar = 1e-08" in row["detail"]
    assert code == 0 and tight["verdict"] == default["verdict"] == "consistent"


def test_delta_bar_is_recorded_under_theorem1_prime(repaired_run):
    """Theorem 1' has no slack_bound condition: --delta-bar changes only the stated parameter
    (and no row)."""
    _, default, _, _ = _audit(str(repaired_run), "--json")
    _, tight, _, _ = _audit(str(repaired_run), "--json", "--delta-bar", "1e-8")
    assert default["theorem"] == tight["theorem"] == "theorem1_prime"
    assert default["parameters"]["delta_bar"] == [0.25, 0.25]
    assert tight["parameters"]["delta_bar"] == [1e-8, 1e-8]
    assert not any(n.startswith("slack_bound") for n in _rows(tight))


@pytest.mark.parametrize("run", ["theorem1", "theorem1_prime"])
def test_strict_eq18_counts_the_pre_reset_e_dot_at_event_samples(runs, repaired_run, run):
    """On both runs the worst |e_dot| relative to nu is at an event sample's pre-reset value
    (the HDV's new input jumps there): only --strict-eq18 reports it."""
    path = runs["drivable_hold_baseline"] if run == "theorem1" else repaired_run
    _, loose, _, _ = _audit(str(path), "--json")
    _, strict, _, _ = _audit(str(path), "--json", "--strict-eq18")
    assert loose["theorem"] == strict["theorem"] == run
    assert not loose["parameters"]["strict_eq18"] and strict["parameters"]["strict_eq18"]
    before, after = _rows(loose)["eq18_error_bounds"], _rows(strict)["eq18_error_bounds"]
    assert "(between samples)" in before["detail"]
    assert "(at a sample)" in after["detail"]
    assert before["held"] == after["held"] == (run == "theorem1_prime")


@pytest.mark.parametrize("command", ["audit", "replay", "salvage"])
def test_an_empty_run_file_path_is_named_like_any_other(command, tmp_path):
    """`field` is the run-file path as given, for every bad one: for '' it was null (the
    pattern that reads the path off the message needed one character), the value docs/CLI.md
    keeps for an internal error."""
    extra = ["-o", str(tmp_path / "fixed.mcap")] if command == "salvage" else []
    for path in ("", str(tmp_path / "nope.mcap")):
        res = CliRunner().invoke(main, [command, path, *extra, "--json"])
        assert res.exit_code == 2, res.output
        error = json.loads(res.stdout)["error"]
        assert error["field"] == path, (path, error)
        if not path:
            assert "no file name" in error["message"] and "does not exist" not in res.stderr


_PLUGIN = '''from edsr.controllers.repaired import EdsrRepairedController


class Mine(EdsrRepairedController):
    name = "mine"
'''


def test_a_plug_in_controllers_file_is_audited_against_the_theorem_it_was_made_with(
        tmp_path, monkeypatch):
    """A run file records its controller's declared theorem (edsr.run "theorem"): a plug-in
    subclass of edsr_repaired, registered in the process that made the file and not in the
    one auditing it, was audited against Theorem 1 (assumption_violated) instead of Theorem 1'
    (consistent), silently (a probe of `edsr audit`)."""
    from edsr.controllers import CONTROLLERS
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate
    from verification.audit import audit_trajectory

    (tmp_path / "myctl.py").write_text(_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = tmp_path / "mine.mcap"
    sets = ["attack.kappa=0.2", "sim.t_final_s=1.0"]
    with monkeypatch.context() as m:
        m.setitem(CONTROLLERS, "mine", "myctl:Mine")
        here = audit_trajectory(simulate(load_scenario("paper_drivable", sets), "mine", seed=0))
        res = CliRunner().invoke(main, ["simulate", "paper_drivable", "--controller", "mine",
                                        "--set", sets[0], "--set", sets[1],
                                        "--mcap", str(path), "--json"])
        assert res.exit_code in (0, 1), res.output
    assert "mine" not in CONTROLLERS
    assert (here.theorem, here.verdict) == ("theorem1_prime", "consistent")
    run = load_run(path)
    assert run.metadata["theorem"] == "theorem1_prime"
    code, data, _, _ = _audit(str(path), "--json")
    assert (data["theorem"], data["verdict"], code) == ("theorem1_prime", "consistent", 0)
    assert [r["name"] for r in data["hypotheses"]] == [h.name for h in here.hypotheses]


def test_a_file_without_the_theorem_of_an_unregistered_controller_says_so():
    """Files written before 2026-12-25 record no theorem: a registered controller's is looked
    up (the corpus file still reads and audits as before); an unregistered one's is Theorem 1,
    and a note says that it was not known."""
    import dataclasses

    from verification.audit import audit_trajectory

    corpus = Path(__file__).parents[2] / "ci" / "corpus"
    run = load_run(next(corpus.glob("cx_edsr_*.mcap")))
    assert "theorem" not in run.metadata
    code, data, _, _ = _audit(str(run.path), "--json")
    assert data["theorem"] == "theorem1" and code in (0, 1)
    assert not any("not registered" in n for n in data["notes"])
    gone = audit_trajectory(dataclasses.replace(run.trajectory, controller="gone"))
    assert gone.theorem == "theorem1"
    assert any("'gone' is not registered" in n for n in gone.notes), gone.notes
