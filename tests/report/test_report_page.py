"""``edsr report``: the JSON object, the page's sections and links, and its numbers against the
commands it prints."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import jsonschema
import pytest
from _report_support import page_problems, parse
from click.testing import CliRunner

from edsr.properties import PROPERTIES
from edsr.recording import load_run
from edsr.replay import rerun
from report.cli import report
from report.page import SECTIONS, linked_files

KEYS = {"schema_version", "page", "scenario", "controller", "profile", "seed", "verdict",
        "sentence", "verdicts", "files", "page_bytes", "wall_s"}


def test_json_object_names_the_page_and_the_verdicts(baseline_report) -> None:
    code, out, directory = baseline_report
    assert set(out) == KEYS
    schema = json.loads((Path(__file__).resolve().parents[2] / "docs" / "schemas"
                         / "report.schema.json").read_text())
    validator = jsonschema.Draft202012Validator(schema)
    assert list(validator.iter_errors(out)) == []  # the real output matches docs/schemas
    assert list(validator.iter_errors({**out, "verdict": "safe"}))  # a wrong verdict is caught
    assert out["verdict"] == "unsafe" and code == 1  # a counterexample was found: exit 1
    assert Path(out["page"]) == directory / "index.html" and Path(out["page"]).is_file()
    v = out["verdicts"]
    assert set(v["properties"]) == set(PROPERTIES)
    assert all(p["cases"] == 24 for p in v["properties"].values())  # quick: tens of cases
    assert v["falsification"]["runs"] == 4 and v["falsification"]["falsified_runs"] == 4
    assert v["run"]["verdict"] == "unsafe" and v["audit"] == "assumption_violated"
    assert v["certificates_as_pinned"] is True
    assert all(Path(f).is_file() for f in out["files"])
    assert out["sentence"].startswith("baseline on paper_drivable (seed 0) is UNSAFE")


def test_page_has_every_section_figure_and_link(baseline_report) -> None:
    _, out, _ = baseline_report
    assert page_problems(Path(out["page"]), SECTIONS) == []


def test_page_problems_catches_a_broken_page(tmp_path: Path, baseline_report) -> None:
    """Negative control: a page missing a section, with a dangling link, an external image
    and a script is reported on every count."""
    _, out, _ = baseline_report
    text = Path(out["page"]).read_text()
    text = text.replace('id="audit"', 'id="audit-gone"').replace(
        'href="run.mcap"', 'href="missing.mcap"').replace(
        "</main>", '<img src="https://example.invalid/x.png" alt="x"><script>1</script></main>')
    bad = tmp_path / "index.html"
    bad.write_text(text)
    problems = page_problems(bad, SECTIONS)
    assert "section #audit missing" in problems
    assert "link missing.mcap points to no file" in problems
    assert "<script> on the page" in problems
    assert any(p.startswith("external resource https://example.invalid") for p in problems)
    assert any("not an inline PNG" in p for p in problems)


def test_every_property_has_its_worst_case_drawn_with_a_replay_command(baseline_report) -> None:
    _, out, _ = baseline_report
    doc = parse(Path(out["page"]).read_text())
    text = "".join(doc.text)
    for name in PROPERTIES:
        assert f"worst-{name}" in doc.ids
    assert text.count("edsr simulate paper_drivable --controller baseline --seed") >= 2
    assert "properties/" in " ".join(doc.links)


def test_linked_run_files_replay_bit_exactly(edsr_report) -> None:
    ev, directory = edsr_report
    for rel in linked_files(ev):
        rf = load_run(directory / rel)
        _, cmp, _ = rerun(rf)
        assert cmp["reproduced"], (rel, cmp["mismatched"])


def test_edsr_report_without_a_counterexample_draws_the_closest_point(edsr_report) -> None:
    ev, directory = edsr_report
    c = ev.campaign
    assert c.result.falsified_runs == 0  # EDSR is not falsified on eq30 (docs/FALSIFICATION.md)
    assert not c.best_is_counterexample and c.best_mcap.startswith("falsify/closest_")
    assert c.best_robustness == c.result.best_robustness >= 0
    assert [len(r) for r in c.robustness] == [4, 4]
    text = (directory / "index.html").read_text()
    assert "least robust point (no run was falsified: not a counterexample)" in text
    assert page_problems(directory / "index.html", SECTIONS) == []


def test_falsification_numbers_are_what_the_printed_command_gives(tmp_path, baseline_report
                                                                  ) -> None:
    """The page's `edsr falsify ...` line, run as printed, gives the page's FR and curves."""
    from falsification.cli import falsify

    _, out, _ = baseline_report
    doc = parse(Path(out["page"]).read_text())
    line = next(t for t in "".join(doc.text).splitlines() if t.startswith("edsr falsify "))
    args = shlex.split(line)[2:]
    args[args.index("--out") + 1] = str(tmp_path / "again")
    res = CliRunner().invoke(falsify, args, catch_exceptions=False)
    again = json.loads(res.stdout)
    mine = out["verdicts"]["falsification"]
    assert again["falsified_runs"] == mine["falsified_runs"]
    assert again["best_robustness"] == mine["best_robustness"]


def test_run_numbers_are_what_edsr_simulate_gives(tmp_path, baseline_report) -> None:
    from edsr.cli import simulate

    _, out, _ = baseline_report
    res = CliRunner().invoke(simulate, ["paper_drivable", "--controller", "baseline", "--seed",
                                        "0", "--json"], catch_exceptions=False)
    assert json.loads(res.stdout)["min_barrier"] == out["verdicts"]["run"]["min_barrier"]


@pytest.mark.parametrize(("args", "field"), [
    (["--controller", "nope"], "controller"),
    (["--controller", "edsr", "--profile", "huge"], "--profile"),
    (["--controller", "edsr", "--set", "attack.nope=1"], "attack.nope"),
    (["no_such_scenario", "--controller", "edsr"], "no_such_scenario"),
    (["--controller", "edsr", "--workers", "0"], "--workers"),
    (["--controller", "edsr", "--seed", "-1"], "--seed"),
])
def test_bad_input_exits_2_naming_the_field(tmp_path, args, field) -> None:
    res = CliRunner().invoke(report, [*args, "--out", str(tmp_path / "r")])
    assert res.exit_code == 2, res.output
    assert field in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "r" / "index.html").exists()


def test_out_that_is_a_file_exits_2(tmp_path) -> None:
    f = tmp_path / "file"
    f.write_text("")
    res = CliRunner().invoke(report, ["--controller", "edsr", "--out", str(f)])
    assert res.exit_code == 2 and "--out" in res.stderr


def test_an_empty_out_exits_2_and_writes_nothing_in_the_cwd(tmp_path, monkeypatch) -> None:
    """``--out ''`` became Path('') = '.', so the report ran (exit 1) and wrote its page, run
    file and evidence into the current directory, removing matching old files there first."""
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(report, ["--controller", "edsr", "--out", ""])
    assert res.exit_code == 2 and "--out '' is empty" in res.stderr, res.output
    assert not list(tmp_path.iterdir())


def test_a_report_that_fails_midway_leaves_no_old_page(tmp_path, monkeypatch) -> None:
    """The old page survived a report killed or failing after it had removed and replaced the
    evidence the page links (the run file, the property cases, the counterexamples): a page
    that vouched for files no longer there, or for another controller's run."""
    from report import evidence

    out = tmp_path / "r"
    out.mkdir()
    (out / "index.html").write_text("<p>the old page</p>")

    def killed(*_a, **_k):  # type: ignore[no-untyped-def]
        raise KeyboardInterrupt

    monkeypatch.setattr(evidence, "gather_properties", killed)
    res = CliRunner().invoke(report, ["--controller", "edsr", "--out", str(out), "--json"])
    assert res.exit_code == 130, res.output
    assert (out / "run.mcap").exists() and not (out / "index.html").exists()


def test_property_cases_made_invalid_by_the_overrides_are_refused_before_any_work(
        tmp_path) -> None:
    """The property cases force the constant HDV policy: an accel_script that needs the
    drivable one was refused only after run.mcap was written."""
    out = tmp_path / "r"
    res = CliRunner().invoke(report, [
        "--controller", "edsr", "--out", str(out), "--set", "hdv.policy='drivable'",
        "--set", "hdv.accel_script=[1.0]", "--set", "hdv.accel_script_knots_s=[0.0]"])
    assert res.exit_code == 2, res.output
    assert not out.exists() or not any(out.iterdir())


def test_the_repaired_controller_is_reported_on(tmp_path) -> None:
    """edsr_repaired refuses a value of a field it forces, and the report's property cases
    carry BASE's qp.on_infeasible=hold: `edsr report --controller edsr_repaired` exited 2
    blaming the user's input, after simulating every case and leaving a 0-byte .tmp."""
    from report.evidence import gather_properties, sample_cases

    cases = sample_cases(2, scenario_arg="paper_drivable", overrides=(),
                         controller="edsr_repaired")
    rows = gather_properties(cases, "edsr_repaired", tmp_path)
    assert rows and all(p.cases == 2 for p in rows)
    assert {p.worst_trajectory.scenario.qp.on_infeasible for p in rows} == {"backup"}
    assert not list(tmp_path.rglob("*.tmp"))
    assert all("qp.on_infeasible=hold" not in p.worst_command for p in rows)


def test_a_scenario_file_is_named_by_its_absolute_path(tmp_path, monkeypatch) -> None:
    """A scenario file without the .toml suffix stayed relative on the page, whose commands
    are run from its own directory: each exited 2 "unknown scenario 'myscen'"."""
    from report.evidence import page_scenario_arg

    monkeypatch.chdir(tmp_path)
    (tmp_path / "myscen").write_text((Path(__file__).parents[2] / "scenarios" /
                                      "paper_drivable.toml").read_text())
    assert page_scenario_arg("myscen") == str(tmp_path / "myscen")
    assert page_scenario_arg("paper_drivable") == "paper_drivable"
    (tmp_path / "x.TOML").write_text("")
    assert page_scenario_arg("x.TOML") == str(tmp_path / "x.TOML")
