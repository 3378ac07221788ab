"""``falsify`` CLI: JSON contract, exit codes, bad input exits 2 naming the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from falsification.cli import falsify

CONTRACT_KEYS = {"controller", "space", "optimizer", "budget", "runs", "falsified_runs",
                 "falsification_rate", "sims_mean", "sims_median", "best_robustness",
                 "counterexamples", "wall_s"}


def _run(args: list[str]):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(falsify, args, catch_exceptions=False)


def _synthetic(box_file: Path, out: Path, objective: str, *extra: str) -> list[str]:
    return ["--controller", "edsr", "--space", str(box_file), "--objective", objective,
            "--out", str(out), "--json", *extra]


def test_json_contract_and_exit_1_when_falsified(box_file: Path, tmp_path: Path) -> None:
    res = _run(_synthetic(box_file, tmp_path / "c", "falsification.synthetic:ball(radius=0.2)",
                          "--optimizer", "random", "--budget", "100", "--runs", "3"))
    assert res.exit_code == 1, res.stderr
    data = json.loads(res.stdout)  # exactly one JSON object on stdout
    assert CONTRACT_KEYS <= set(data)
    assert data["falsified_runs"] == 3 and data["falsification_rate"] == 1.0
    assert len(data["counterexamples"]) == 3
    assert all(Path(p).is_file() for p in data["counterexamples"])


def test_exit_0_when_nothing_falsified(box_file: Path, tmp_path: Path) -> None:
    res = _run(_synthetic(box_file, tmp_path / "s", "falsification.synthetic:safe",
                          "--optimizer", "cmaes", "--budget", "30", "--runs", "2"))
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["falsified_runs"] == 0 and data["sims_mean"] is None
    assert data["counterexamples"] == []


@pytest.mark.parametrize(("args", "field", "json_field"), [
    (["--budget", "0"], "--budget", "--budget"),
    (["--runs", "x"], "--runs", "--runs"),
    (["--optimizer", "simplex"], "--optimizer", "--optimizer"),
    (["--space", "nowhere"], "nowhere", "--space"),
    (["--objective", "safty"], "safty", "--objective"),
    (["--set", "attack.nope=1"], "nope", "attack.nope"),
    (["--executor", "tcp://127.0.0.1:1", "--workers", "2"], "--workers", "--workers"),
    (["--executor", "localhost"], "--executor", "--executor"),
    (["--frobnicate"], "--frobnicate", "--frobnicate"),
])
def test_bad_flags_exit_2_naming_the_field(args: list[str], field: str, json_field: str,
                                           tmp_path: Path) -> None:
    res = _run(["--controller", "edsr", "--out", str(tmp_path / "o"), "--json", *args])
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert field in res.stderr
    assert "Traceback" not in res.stderr
    error = json.loads(res.stdout)["error"]  # with --json, the error is one object on stdout
    assert error["code"] == 2 and field in error["message"] and error["field"] == json_field
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_missing_controller_exits_2(tmp_path: Path) -> None:
    res = _run(["--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 2 and "--controller" in res.stderr


def test_malformed_space_file_exits_2_naming_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[dims.eta_A]\nlow = 0.0\nhihg = 5.0\n")
    res = _run(["--controller", "edsr", "--space", str(bad), "--out", str(tmp_path / "o"),
                "--json"])
    assert res.exit_code == 2
    assert "hihg" in res.stderr and "bad.toml" in res.stderr and "Traceback" not in res.stderr
    assert json.loads(res.stdout)["error"]["field"] == "dims.eta_A.hihg"


def test_existing_campaign_needs_resume(box_file: Path, tmp_path: Path) -> None:
    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:safe", "--budget", "5")
    assert _run(args).exit_code == 0
    again = _run(args)
    assert again.exit_code == 2 and "--resume" in again.stderr
    assert _run([*args, "--resume"]).exit_code == 0
    changed = _run([*args, "--resume", "--budget", "6"])
    assert changed.exit_code == 2 and "budget" in changed.stderr
    # The refused resume changed nothing: the bare --resume still takes budget 5 from the
    # ledger (it used to store the refused arguments, and every later resume was refused).
    bare = _run(["--out", str(tmp_path / "r"), "--resume", "--json"])
    assert bare.exit_code == 0, bare.stderr
    assert json.loads(bare.stdout)["budget"] == 5
    missing = _run(["--controller", "edsr", "--out", str(tmp_path / "none"), "--resume"])
    assert missing.exit_code == 2 and "ledger" in missing.stderr


@pytest.mark.parametrize("extra", [[], ["--resume"]])
def test_an_empty_out_is_exit_2_naming_out(extra: list[str], box_file: Path, tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """``--out ''`` is bad input (docs/CLI.md), as for the other commands' directories: it was
    taken for "no --out", and the campaign ran into ./falsify-out/ (exit 0)."""
    monkeypatch.chdir(tmp_path)
    res = _run(["--controller", "edsr", "--space", str(box_file), "--objective",
                "falsification.synthetic:safe", "--optimizer", "random", "--budget", "2",
                "--out", "", "--json", *extra])
    assert res.exit_code == 2, (res.stdout, res.stderr)
    error = json.loads(res.stdout)["error"]
    assert error["code"] == 2 and error["field"] == "--out" and "empty" in error["message"]
    assert "Traceback" not in res.stderr
    assert list(tmp_path.iterdir()) == []  # refused before anything was written


def test_a_ledger_that_is_not_sqlite_is_exit_2_naming_out(tmp_path: Path) -> None:
    out = tmp_path / "broken"
    out.mkdir()
    (out / "ledger.sqlite").write_text("not a database, " * 256)
    res = _run(["--out", str(out), "--resume", "--json"])
    assert res.exit_code == 2, res.stderr
    error = json.loads(res.stdout)["error"]
    assert error["field"] == "--out" and "not a campaign ledger" in error["message"]
    assert "Traceback" not in res.stderr


def test_another_programs_database_is_not_taken_for_a_ledger(tmp_path: Path) -> None:
    """--resume on an sqlite file of other tables added the ledger's tables to it and started
    a fresh campaign, exit 0."""
    import sqlite3

    out = tmp_path / "foreign"
    out.mkdir()
    db = sqlite3.connect(out / "ledger.sqlite")
    db.execute("CREATE TABLE foo (x)")
    db.commit()
    db.close()
    res = _run(["--controller", "edsr", "--out", str(out), "--resume", "--json"])
    assert res.exit_code == 2, res.stderr
    error = json.loads(res.stdout)["error"]
    assert error["field"] == "--out" and "tables foo" in error["message"]
    tables = sqlite3.connect(out / "ledger.sqlite").execute(
        "SELECT name FROM sqlite_master WHERE type = 'table'").fetchall()
    assert tables == [("foo",)]


@pytest.mark.parametrize(("update", "value"), [
    ("UPDATE meta SET value = ?", "{not json"),
    ("UPDATE sims SET error = ?", "parts:[1,"),
    ("UPDATE sims SET robustness = ? WHERE sim = 3", "abc"),
    ("UPDATE meta SET value = ? WHERE key = 'config'", "[1,2]"),
    ("UPDATE meta SET value = ? WHERE key = 'args'", "[1,2]"),
    ("UPDATE sims SET status = ? WHERE sim = 2", 7)])
def test_a_ledger_record_that_is_not_json_is_exit_2_naming_out(box_file: Path, tmp_path: Path,
                                                               update: str, value: object) -> None:
    """A hand-edited record (meta.args '{not json', a sims error 'parts:[1,') was exit 3; so
    were a robustness that is not a number and a config that is JSON but not an object
    ("internal error: TypeError")."""
    import sqlite3

    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:safe", "--budget", "5")
    assert _run(args).exit_code == 0
    db = sqlite3.connect(tmp_path / "r" / "ledger.sqlite")
    db.execute(update, (value,))
    db.commit()
    db.close()
    res = _run([*args, "--resume"])
    assert res.exit_code == 2, res.stderr
    error = json.loads(res.stdout)["error"]
    assert error["field"] == "--out" and "not a campaign ledger" in error["message"], res.stdout


def test_a_ledger_killed_before_its_config_was_stored_is_no_campaign(box_file: Path,
                                                                     tmp_path: Path) -> None:
    """A kill between the ledger's creation and its config left a directory that could be
    neither started ("already holds a campaign") nor resumed ("Missing option
    '--controller'"); a --resume with some arguments ran a new campaign from defaults."""
    from falsification.ledger import Ledger

    out = tmp_path / "r"
    out.mkdir()
    Ledger(out / "ledger.sqlite").close()  # schema only, as a kill just after it leaves it
    for extra in ([], ["--controller", "edsr", "--budget", "5"]):
        res = _run(["--out", str(out), "--resume", "--json", *extra])
        assert res.exit_code == 2, res.stderr
        error = json.loads(res.stdout)["error"]
        assert error["field"] == "--out", error
        assert (f"the campaign in {out} was killed before it started; run it again without "
                "--resume") in error["message"]
    args = _synthetic(box_file, out, "falsification.synthetic:safe", "--budget", "5")
    res = _run(args)
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["sims_total"] == 5
    assert _run(["--out", str(out), "--resume", "--json"]).exit_code == 0


def test_a_tampered_ledger_point_is_refused(box_file: Path, tmp_path: Path) -> None:
    import sqlite3

    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:safe", "--budget", "5",
                      "--optimizer", "random")
    assert _run(args).exit_code == 0
    db = sqlite3.connect(tmp_path / "r" / "ledger.sqlite")
    db.execute("UPDATE sims SET point = ? WHERE run = 0 AND sim = 2", ("[0.5, 0.5, 0.5]",))
    db.commit()
    db.close()
    res = _run([*args, "--resume"])
    assert res.exit_code == 2, res.stderr
    assert "simulation 2 was [0.5, 0.5, 0.5] in the ledger but is" in res.stderr, res.stderr


def test_a_deleted_counterexample_is_written_again(box_file: Path, tmp_path: Path) -> None:
    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:ball(radius=0.2)",
                      "--optimizer", "random", "--budget", "100", "--runs", "3")
    first = _run(args)
    assert first.exit_code == 1, first.stderr
    written = json.loads(first.stdout)["counterexamples"]
    assert written
    for path in (tmp_path / "r").glob("cx_*.json"):
        path.unlink()
    res = _run([*args, "--resume"])
    assert res.exit_code == 1, res.stderr
    reported = json.loads(res.stdout)["counterexamples"]
    assert len(reported) == len(written)
    assert all(Path(p).is_file() for p in reported)


def test_a_resume_with_another_seed_is_refused_naming_seed(box_file: Path,
                                                           tmp_path: Path) -> None:
    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:safe", "--budget", "5",
                      "--optimizer", "random", "--seed", "7")
    assert _run(args).exit_code == 0
    res = _run([*args, "--resume", "--seed", "8"])
    assert res.exit_code == 2, res.stderr
    assert "different seed (7 there, 8 now)" in res.stderr, res.stderr


def test_a_refused_resume_names_the_field_that_differs(box_file: Path, tmp_path: Path) -> None:
    """Two scenarios differing in one field were shown as the same 57 characters."""
    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:safe", "--budget", "5")
    assert _run(args).exit_code == 0
    res = _run([*args, "--resume", "--set", "attack.kappa=[0.7, 0.7]"])
    assert res.exit_code == 2
    assert "different scenario.attack.kappa ([0.5, 0.5] there, [0.7, 0.7] now)" in res.stderr, \
        res.stderr


def test_a_resume_from_another_directory_finds_a_relative_space_file(
        box_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(box_file, work / "box.toml")
    monkeypatch.chdir(work)
    args = ["--controller", "edsr", "--space", "box.toml", "--objective",
            "falsification.synthetic:safe", "--optimizer", "random", "--budget", "5",
            "--out", str(tmp_path / "r"), "--json"]
    assert _run(args).exit_code == 0
    monkeypatch.chdir(tmp_path)
    res = _run(["--out", str(tmp_path / "r"), "--resume", "--json"])
    assert res.exit_code == 0, res.stderr


def test_a_resume_takes_the_same_options_in_another_order_or_spelling(box_file: Path,
                                                                      tmp_path: Path) -> None:
    """beta=3.0 then faces=0 was refused when given again as faces=0, beta=3."""
    args = _synthetic(box_file, tmp_path / "r", "falsification.synthetic:safe", "--budget", "5",
                      "--optimizer", "bandit_gp")
    first = ["--optimizer-option", "beta=3.0", "--optimizer-option", "faces=0"]
    assert _run([*args, *first]).exit_code == 0
    again = ["--optimizer-option", "faces=0", "--optimizer-option", "beta=3"]
    res = _run([*args, "--resume", *again])
    assert res.exit_code == 0, res.stderr
    other = _run([*args, "--resume", "--optimizer-option", "faces=1", "--optimizer-option",
                  "beta=3"])
    assert other.exit_code == 2 and "optimizer_options" in other.stderr


def test_a_campaign_directory_in_use_is_refused(box_file: Path, tmp_path: Path) -> None:
    """Two campaigns started at once into one --out both passed the "already holds a campaign"
    check and both ran into the same ledger (3 trials in 6); the campaign now holds an
    exclusive lock on DIR/.lock, and a second start, fresh or --resume, exits 2."""
    import fcntl

    out = tmp_path / "r"
    out.mkdir()
    args = _synthetic(box_file, out, "falsification.synthetic:safe", "--budget", "5")
    with open(out / ".lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        res = _run(args)
        assert res.exit_code == 2, res.stderr
        error = json.loads(res.stdout)["error"]
        assert error["field"] == "--out"
        assert f"another campaign is running in {out}" in error["message"], error
        fcntl.flock(held, fcntl.LOCK_UN)
        assert _run(args).exit_code == 0
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        res = _run([*args, "--resume"])
        assert res.exit_code == 2, res.stderr
        assert "another campaign is running in" in json.loads(res.stdout)["error"]["message"]
    assert _run([*args, "--resume"]).exit_code == 0


def test_a_copied_campaign_reports_its_own_counterexamples(box_file: Path,
                                                           tmp_path: Path) -> None:
    """The ledger stored the counterexamples' paths as written: a --resume of a copy
    (cp -r D D2) reported D's files."""
    import shutil

    args = _synthetic(box_file, tmp_path / "d", "falsification.synthetic:ball(radius=0.2)",
                      "--optimizer", "random", "--budget", "100", "--runs", "3")
    assert _run(args).exit_code == 1
    shutil.copytree(tmp_path / "d", tmp_path / "d2")
    res = _run(["--out", str(tmp_path / "d2"), "--resume", "--json"])
    assert res.exit_code == 1, res.stderr
    reported = json.loads(res.stdout)["counterexamples"]
    assert reported and all(Path(p).parent == tmp_path / "d2" and Path(p).is_file()
                            for p in reported), reported


@pytest.mark.parametrize("given", ["attack.kappa=0.1", " attack.kappa = [0.1, 0.2]"])
def test_a_set_of_a_field_the_space_searches_is_refused(tmp_path: Path, given: str) -> None:
    """eq30's overrides set attack.kappa at every point, after the base scenario's --set: the
    campaign ran with kappa drawn from the space and the user's kappa=0.1 in no simulation,
    and said nothing."""
    res = CliRunner().invoke(falsify, ["--controller", "edsr", "--space", "eq30", "--set",
                                       given, "--budget", "1", "--out", str(tmp_path / "o"),
                                       "--json"])
    assert res.exit_code == 2, res.stdout
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "attack.kappa", err
    assert "space 'eq30' sets attack.kappa at every point" in err["message"], err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_a_plugin_objective_that_cannot_be_pickled_is_refused_with_workers(
        box_file: Path, tmp_path: Path) -> None:
    """A local-function objective ran serially, but with --workers 2 every simulation "failed"
    ("worker died twice: AttributeError: Can't pickle local object ...", no worker had died):
    exit 3 after the whole budget, and a ledger was left that refused the corrected command.
    Now exit 2 naming --objective before anything is written; serially it still runs."""
    spec = "_falsification_support:closure_plugin"
    out = tmp_path / "pool"
    res = CliRunner().invoke(falsify, [*_synthetic(box_file, out, spec, "--optimizer",
                                                   "random", "--budget", "4"),
                                       "--workers", "2", "--json"])
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "--objective" and "cannot be pickled" in err["message"]
    assert not out.exists()
    serial = _run([*_synthetic(box_file, tmp_path / "serial", spec, "--optimizer", "random",
                               "--budget", "4"), "--json"])
    assert serial.exit_code == 0 and json.loads(serial.stdout)["failed_sims"] == 0


def test_a_resume_does_not_take_workers_from_the_ledger(box_file: Path, tmp_path: Path) -> None:
    """--workers and --executor are execution settings, not stored (docs/FALSIFICATION.md's
    --resume row): a bare --resume of a --workers 2 campaign runs serially, with the same
    figures, and one given --workers 2 again runs on the pool."""
    args = _synthetic(box_file, tmp_path / "w", "falsification.synthetic:ball(radius=0.05)",
                      "--optimizer", "random", "--budget", "8", "--runs", "2")
    first = _run([*args, "--workers", "2"])
    assert first.exit_code in (0, 1), first.stderr
    bare = _run(["--out", str(tmp_path / "w"), "--resume", "--json"])
    again = _run(["--out", str(tmp_path / "w"), "--resume", "--json", "--workers", "2"])
    data = [json.loads(r.stdout) for r in (first, bare, again)]
    assert [d["executor"] for d in data] == ["process_pool(2)", "serial", "process_pool(2)"]
    figures = [(d["falsified_runs"], d["sims_total"], d["best_robustness"], d["runs_detail"])
               for d in data]
    assert figures[0] == figures[1] == figures[2]
