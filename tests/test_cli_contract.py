"""The CLI contract across commands (docs/CLI.md): schema_version and the JSON Schemas of
docs/schemas/ on real outputs, JSON error objects, exit 2 for bad input of every kind (files
that are not UTF-8, plug-in references of the wrong kind, non-finite numbers), Ctrl-C exits
130, human output on stderr, progress lines off a terminal."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from click.testing import CliRunner, Result

from edsr.cli import SCHEMA_VERSION, main

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = ROOT / "docs" / "schemas"
COMMANDS = ("simulate", "falsify", "certify", "audit", "gate", "replay", "salvage", "figures",
            "report")
BOX = '[dims.x]\nlow = 0.0\nhigh = 1.0\n[dims.y]\nlow = 0.0\nhigh = 1.0\n'


def schema(name: str) -> dict[str, Any]:
    return json.loads((SCHEMAS / f"{name}.schema.json").read_text())


def invalid(name: str, obj: Any) -> list[str]:
    """Messages of every way ``obj`` violates the schema of command ``name`` (empty: valid)."""
    validator = jsonschema.Draft202012Validator(schema(name))
    return [f"{'/'.join(map(str, e.path))}: {e.message}" for e in validator.iter_errors(obj)]


def undeclared(name: str, obj: dict[str, Any]) -> set[str]:
    """Top-level keys of ``obj`` that the schema of command ``name`` does not declare: the
    schemas allow added keys ("at least"), so a key a command prints and its schema never
    names is documented nowhere a consumer's validator looks (simulate's `qp_backup_counts`,
    falsify's `spec`, audit's `implementation`, `parameters` and `notes` were)."""
    return set(obj) - set(schema(name)["properties"])


def cli(*args: str, **env: str) -> Result:
    return CliRunner(env=env or None).invoke(main, list(args))


def one_json(res: Result) -> dict[str, Any]:
    assert res.stdout.count("\n") == 1, res.stdout  # exactly one JSON object on stdout
    out: dict[str, Any] = json.loads(res.stdout)
    return out


# -- schemas ---------------------------------------------------------------------------------
def test_every_command_has_a_valid_schema_with_the_one_schema_version() -> None:
    names = {p.name.removesuffix(".schema.json") for p in SCHEMAS.glob("*.schema.json")}
    assert names == {*COMMANDS, "error"}
    for name in names:
        sch = schema(name)
        jsonschema.Draft202012Validator.check_schema(sch)
        assert sch["properties"]["schema_version"] == {
            "const": SCHEMA_VERSION, "description": "edsr.cli.SCHEMA_VERSION"}, name
        assert "schema_version" in sch["required"]


@pytest.fixture(scope="module")
def run_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    path = tmp_path_factory.mktemp("contract") / "run.mcap"
    res = cli("simulate", "paper_drivable", "--set", "sim.t_final_s=3", "--mcap", str(path),
               "--json")
    assert res.exit_code in (0, 1), res.stderr
    return path, one_json(res)


def test_simulate_output_matches_its_schema(run_file: tuple[Path, dict[str, Any]]) -> None:
    out = run_file[1]
    assert out["schema_version"] == SCHEMA_VERSION
    assert invalid("simulate", out) == []
    assert undeclared("simulate", out) == set()
    assert undeclared("simulate", {**out, "new_key": 1}) == {"new_key"}  # it can fail
    # negative controls: a missing documented key and a wrong type are caught
    assert invalid("simulate", {k: v for k, v in out.items() if k != "min_barrier"})
    assert invalid("simulate", {**out, "qp_solves": "12"})
    assert invalid("simulate", {k: v for k, v in out.items() if k != "schema_version"})
    # "at least": an added key (another helper's `kernel`) does not break it
    assert invalid("simulate", {**out, "kernel": "fast"}) == []


def test_every_key_simulate_prints_is_described_by_its_schema(
        run_file: tuple[Path, dict[str, Any]]) -> None:
    """"At least" lets a key through unvalidated, so a new key must be added to the schema
    (docs/schemas/simulate.schema.json) to be checked at all: qp_backup_counts (c98f8b9) was
    printed but not described until 2026-12-25 (helper 104)."""
    out = run_file[1]
    assert set(out) - set(schema("simulate")["properties"]) == set()
    assert invalid("simulate", {**out, "qp_backup_counts": {"level1": 0}})
    assert invalid("simulate", {**out, "qp_backup_counts": {"level3": 1}})
    from edsr.trajectory import BACKUP_LABELS
    names = schema("simulate")["properties"]["qp_backup_counts"]["propertyNames"]["enum"]
    assert names == list(BACKUP_LABELS[1:])   # one list, the schema's copy guarded


def test_replay_salvage_audit_outputs_match_their_schemas(
        run_file: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    path = run_file[0]
    res = cli("replay", str(path), "--json")
    assert res.exit_code == 0, res.stderr
    assert invalid("replay", one_json(res)) == []
    assert undeclared("replay", one_json(res)) == set()
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: 2 * len(data) // 3])
    res = cli("salvage", str(cut), "-o", str(tmp_path / "fixed.mcap"), "--json")
    assert res.exit_code in (0, 1), res.stderr
    assert invalid("salvage", one_json(res)) == []
    assert undeclared("salvage", one_json(res)) == set()
    res = cli("audit", str(path), "--json")
    assert res.exit_code in (0, 1), res.stderr
    out = one_json(res)
    assert invalid("audit", out) == []
    assert undeclared("audit", out) == set()
    assert invalid("audit", {**out, "verdict": "fine"})  # negative control: not a verdict


def _doc_keys(doc: str, start: str, end: str = "\n\n") -> set[str]:
    """The backticked names of ``doc`` from ``start`` to the next ``end``."""
    text = (ROOT / "docs" / doc).read_text()
    part = text[text.index(start):]
    spans = re.findall(r"`([a-z_, \n]+)`", part[:part.index(end)])  # `a`, or `a, b, c`
    return {k.strip() for span in spans for k in span.split(",") if k.strip()}


def test_the_docs_list_every_key_of_simulate_replay_and_salvage(
        run_file: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """docs/CLI.md's simulate table, docs/RUN_FILES.md's replay key list and docs/CLI.md's
    salvage list name exactly the keys the commands print (RUN_FILES.md lacked
    `derived_checked` and `rerecorded`)."""
    path, sim = run_file
    text = (ROOT / "docs" / "CLI.md").read_text()
    section = text[text.index("## `edsr simulate"):text.index("## `edsr figures")]
    table = {k for row in re.findall(r"^\| ([^|]*) \|", section, re.M)
             for k in re.findall(r"`([a-z_]+)`", row)}
    assert table == set(sim) - {"schema_version"}  # the run was recorded: "mcap" is there
    replay = one_json(cli("replay", str(path), "--json"))
    listed = _doc_keys("RUN_FILES.md", "JSON keys: `reproduced`")
    values = {"bit_exact", "tolerance", "verified", "unchecked", "termination", "length"}
    assert set(replay) - {"schema_version"} - listed == set()
    assert listed - values - set(replay) == set()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    salvage = one_json(cli("salvage", str(cut), "-o", str(tmp_path / "fixed.mcap"), "--json"))
    listed = _doc_keys("CLI.md", "into a new, indexed file; keys", ". Exit 0")
    assert listed == set(salvage) - {"schema_version"}


def test_certify_output_matches_its_schema() -> None:
    res = cli("certify", "--claim", "eq27_chain_rule", "--json")
    assert res.exit_code in (0, 1), res.stderr
    out = one_json(res)
    assert invalid("certify", out) == []
    assert undeclared("certify", out) == set()
    bad = {**out, "claims": [{**out["claims"][0], "status": "probably"}]}
    assert invalid("certify", bad)


def test_falsify_outputs_match_their_schema(tmp_path: Path) -> None:
    space = tmp_path / "box.toml"
    space.write_text(BOX)
    synthetic = cli("falsify", "--controller", "edsr", "--space", str(space), "--optimizer",
                     "random", "--budget", "30", "--objective",
                     "falsification.synthetic:ball(radius=0.3)", "--out",
                     str(tmp_path / "a"), "--json")
    real = cli("falsify", "paper_drivable", "--controller", "baseline", "--budget", "2",
                "--optimizer", "random", "--set", "sim.t_final_s=2", "--out",
                str(tmp_path / "b"), "--json")
    for res in (synthetic, real):
        assert res.exit_code in (0, 1), res.stderr
        out = one_json(res)
        assert invalid("falsify", out) == [], out
        assert undeclared("falsify", out) == set()
    assert invalid("falsify", {**out, "failed_sims": None})


def test_gate_output_matches_its_schema_and_logs_progress(tmp_path: Path) -> None:
    sys.path.insert(0, str(ROOT / "tests" / "ci"))
    from _gate_support import write_config

    cfg = write_config(tmp_path / "gate.toml", [{"name": "safe-edsr", "scenario": "safe",
                                                  "controller": "edsr", "seeds": [0]}],
                       baselines=tmp_path / "baselines.json")
    assert cli("gate", "--config", str(cfg), "--update").exit_code == 0
    res = cli("gate", "--config", str(cfg), "--json", EDSR_PROGRESS_S="0")
    assert res.exit_code == 0, res.stderr
    out = one_json(res)
    assert invalid("gate", out) == []
    assert undeclared("gate", out) == set()
    assert invalid("gate", {**out, "verdict": "ok"})
    assert "gate: simulating 1 pinned runs of 1 cases" in res.stderr  # stderr is not a TTY


def test_figures_output_matches_its_schema(tmp_path: Path) -> None:
    res = cli("figures", "safe", "--out", str(tmp_path), "--json")
    assert res.exit_code == 0, res.stderr
    out = one_json(res)
    assert invalid("figures", out) == []
    assert undeclared("figures", out) == set()
    assert all(Path(p).is_file() for p in out["figures"])


# -- errors ----------------------------------------------------------------------------------
def _non_utf8(tmp_path: Path, name: str, text: str) -> tuple[Path, int]:
    raw = text.encode()
    at = raw.index(b"@")
    path = tmp_path / name
    path.write_bytes(raw.replace(b"@", b"\xff"))
    return path, at


ERROR_CASES: list[tuple[list[str], str]] = [
    (["simulate", "--set", "attack.kappa=abc"], "attack.kappa"),
    (["simulate", "--set", "attack.nosuch=1"], "attack.nosuch"),
    (["simulate", "--seed", "-1"], "--seed"),
    (["simulate", "--frobnicate"], "--frobnicate"),
    (["falsify", "--controller", "edsr", "--budget", "0"], "--budget"),
    (["falsify", "--controller", "edsr", "--optimizer", "os:getcwd"], "--optimizer"),
    (["falsify", "--controller", "edsr", "--objective", "builtins:dict"], "--objective"),
    (["falsify", "--budget", "3"], "--controller"),
    (["falsify", "--controller", "nope", "--budget", "3"], "--controller"),
    (["simulate", "--controller", "nope"], "--controller"),
    (["replay", "RUN", "--tolerance", "nan"], "--tolerance"),
    (["replay", "RUN", "--tolerance", "-1"], "--tolerance"),
    (["audit", "RUN", "--delta-bar", "inf"], "--delta-bar"),
    (["certify", "--claim", "no_such_claim"], "--claim"),
    (["gate", "--config", "no/such/gate.toml"], "--config"),
    (["figures", "safe"], "--out"),
    (["salvage", "RUN"], "-o"),
    (["nosuchcmd"], "nosuchcmd"),
]


@pytest.mark.parametrize(("args", "field"), ERROR_CASES)
def test_bad_input_is_exit_2_and_one_json_error_object(
        args: list[str], field: str, run_file: tuple[Path, dict[str, Any]],
        tmp_path: Path) -> None:
    args = [str(run_file[0]) if a == "RUN" else a for a in args]
    if args[0] == "falsify":
        args += ["--out", str(tmp_path / "o")]
    res = cli(*args, "--json")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert "Traceback" not in res.stderr
    out = one_json(res)
    assert invalid("error", out) == []
    assert out["error"]["code"] == 2 and out["error"]["field"] == field, out


OUTPUT_OPTIONS: list[tuple[list[str], str]] = [
    (["figures", "safe", "--out"], "--out"),
    (["report", "--controller", "baseline", "--out"], "--out"),
    (["falsify", "--controller", "baseline", "--budget", "2", "--out"], "--out"),
    (["gate", "--report"], "--report"),
]


@pytest.mark.parametrize(("args", "field"), OUTPUT_OPTIONS)
def test_an_output_directory_that_cannot_be_made_is_exit_2_naming_the_option(
        args: list[str], field: str, tmp_path: Path) -> None:
    """A directory below a regular file cannot be created: bad input (exit 2, the option
    named), found before the work, never an internal error (it was exit 3 after the runs)."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    res = cli(*args, str(blocker / "sub"), "--json")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert "Traceback" not in res.stderr
    out = one_json(res)
    assert invalid("error", out) == []
    assert out["error"]["field"] == field, out
    assert "cannot create the directory" in out["error"]["message"], out


@pytest.mark.parametrize(("args", "field"), OUTPUT_OPTIONS)
def test_an_output_directory_whose_name_is_too_long_is_exit_2_naming_the_option(
        args: list[str], field: str, tmp_path: Path) -> None:
    """A 300-byte directory name was exit 3 (ENAMETOOLONG from ``Path.exists``, which pathlib
    does not ignore), until 2026-12-25; now bad input naming the option, before the work."""
    res = cli(*args, str(tmp_path / ("d" * 300)), "--json", EDSR_PROGRESS_S="0")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert "Traceback" not in res.stderr and "simulating" not in res.stderr
    err = one_json(res)["error"]
    assert err["field"] == field and "too long" in err["message"], err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "taken", "field"), [
    (["figures", "safe", "--out"], "fig05_edsr_barriers.png", "--out"),
    (["report", "safe", "--controller", "baseline", "--out"], "index.html", "--out"),
    (["report", "safe", "--controller", "baseline", "--out"], "run.mcap", "--out"),
    (["gate", "--report"], "index.html", "--report"),
    # and a file where a command writes a directory (a review by helper 49: exit 3 after)
    (["report", "safe", "--controller", "baseline", "--out"], "properties", "--out"),
    (["report", "safe", "--controller", "baseline", "--out"], "falsify", "--out"),
    (["gate", "--report"], "runs", "--report"),
])
def test_an_output_file_name_taken_by_a_directory_is_exit_2_before_the_work(
        args: list[str], taken: str, field: str, tmp_path: Path) -> None:
    """A directory where the command's fixed file name goes: exit 3 (IsADirectoryError)
    after every simulation, and ``figures`` left fig02-fig04 written (a probe by helper 45).
    Now bad input, named, before anything is simulated or written."""
    out = tmp_path / "out"
    if "." in taken:
        (out / taken).mkdir(parents=True)
    else:   # a file where a directory goes
        out.mkdir()
        (out / taken).write_text("in the way\n")
    res = cli(*args, str(out), "--json")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    err = one_json(res)["error"]
    assert err["field"] == field and taken in err["message"], err
    assert sorted(p.name for p in out.iterdir()) == [taken]   # nothing written


def test_gate_update_onto_a_directory_is_exit_2_before_the_runs(tmp_path: Path) -> None:
    base = tmp_path / "b.json"
    base.mkdir()
    cfg = tmp_path / "gate.toml"
    cfg.write_text(f'[gate]\nbaselines = "{base}"\n[corpus]\ndirs = []\n[[case]]\n'
                   'name = "safe-edsr"\nscenario = "safe"\ncontroller = "edsr"\nseeds = [0]\n')
    res = cli("gate", "--config", str(cfg), "--update", "--json")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    err = one_json(res)["error"]
    assert err["field"] == "gate.baselines" and "is a directory" in err["message"], err
    assert "simulating" not in res.stderr


def test_a_rename_onto_a_directory_is_an_output_error_not_an_internal_one(
        tmp_path: Path) -> None:
    """The safety net under every writer: a target that became a directory after the checks."""
    from edsr.errors import OutputPathError
    from edsr.outputs import write_text_atomically

    (tmp_path / "x.json").mkdir()
    with pytest.raises(OutputPathError, match=r"x\.json") as info:
        write_text_atomically(tmp_path / "x.json", "{}")
    assert info.value.field == str(tmp_path / "x.json")
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]   # no temporary left


@pytest.mark.parametrize("command", ["replay", "audit", "salvage"])
def test_a_file_that_is_not_mcap_is_the_field_of_the_error(command: str, tmp_path: Path) -> None:
    """The field is the file, not the ``--mcap`` of the hint at the message's end."""
    bad = tmp_path / "bad.mcap"
    bad.write_text("not an mcap file\n")
    extra = ["-o", str(tmp_path / "out.mcap")] if command == "salvage" else []
    res = cli(command, str(bad), *extra, "--json")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert one_json(res)["error"]["field"] == str(bad)


def test_a_rejected_report_makes_no_directory(tmp_path: Path) -> None:
    res = cli("report", "--controller", "nope", "--out", str(tmp_path / "r"), "--json")
    assert res.exit_code == 2 and one_json(res)["error"]["field"] == "--controller", res.stdout
    assert not (tmp_path / "r").exists()


def test_a_rejected_campaign_writes_nothing_so_the_corrected_one_runs(tmp_path: Path) -> None:
    """A falsify command refused for bad input leaves no ledger in --out; before, it did, and
    the corrected command was refused ("already holds a campaign; pass --resume")."""
    out = tmp_path / "campaign"
    bad = cli("falsify", "--controller", "baseline", "--spec", "always(", "--budget", "1",
              "--out", str(out), "--json")
    assert bad.exit_code == 2, (bad.stdout, bad.stderr)
    assert one_json(bad)["error"]["field"] == "--spec"
    assert not out.exists()
    good = cli("falsify", "--controller", "baseline", "--budget", "1", "--out", str(out),
               "--json")
    assert good.exit_code in (0, 1), (good.stdout, good.stderr)
    assert (out / "ledger.sqlite").is_file()


def test_non_utf8_files_are_exit_2_naming_the_file_and_byte_offset(tmp_path: Path) -> None:
    scen, at = _non_utf8(tmp_path, "scen.toml", 'name = "caf@"\n')
    res = cli("simulate", str(scen), "--json")
    assert res.exit_code == 2 and "Traceback" not in res.stderr
    assert f"{scen} is not UTF-8: byte 0xff at offset {at}" in res.stderr
    assert one_json(res)["error"]["field"] == str(scen)
    space, at = _non_utf8(tmp_path, "space.toml", 'description = "@"\n' + BOX)
    res = cli("falsify", "--controller", "edsr", "--space", str(space), "--out",
               str(tmp_path / "o"))
    assert res.exit_code == 2 and f"{space} is not UTF-8: byte 0xff at offset {at}" in res.stderr
    gate, at = _non_utf8(tmp_path, "gate.toml", "# @\n[gate]\n")
    res = cli("gate", "--config", str(gate))
    assert res.exit_code == 2 and f"{gate} is not UTF-8: byte 0xff at offset {at}" in res.stderr


@pytest.mark.parametrize(("builder", "expected"), [
    ("os:getcwd", "cannot be called with 2 positional arguments"),
    ("os:sep", "not callable"),
    ("operator:eq", "returned a bool"),      # callable with 2 arguments, returns no Scenario
    ("builtins:max", "raised TypeError"),    # raises on (point, scenario)
    ("no_such_module:f", "cannot be imported"),
])
def test_space_builder_of_the_wrong_kind_is_exit_2(builder: str, expected: str,
                                                   tmp_path: Path) -> None:
    space = tmp_path / "space.toml"
    space.write_text(f'builder = "{builder}"\n' + BOX)
    res = cli("falsify", "--controller", "edsr", "--space", str(space), "--out",
               str(tmp_path / "o"), "--json")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    error = one_json(res)["error"]
    msg = error["message"]
    assert f"builder {builder!r}" in msg and expected in msg and "Scenario" in msg, msg
    assert error["field"] == "builder"


def test_optimizer_of_the_wrong_kind_names_what_was_expected(tmp_path: Path) -> None:
    res = cli("falsify", "--controller", "edsr", "--optimizer", "os:getcwd", "--out",
               str(tmp_path / "o"))
    assert res.exit_code == 2
    assert "--optimizer 'os:getcwd' returned a str" in res.stderr
    assert "expected a class with a minimize(" in res.stderr


# -- Ctrl-C ----------------------------------------------------------------------------------
_WORK = {  # where each command spends its time, to raise KeyboardInterrupt in
    "simulate": ("edsr.simulator", "simulate"), "figures": ("edsr.figures", "write_figures"),
    "replay": ("edsr.replay_cli", "rerun"), "salvage": ("edsr.runfile", "salvage"),
    "audit": ("verification.audit", "audit_trajectory"),
    "certify": ("verification.certify", "certify_all"), "gate": ("ci.gate", "run_gate"),
    "falsify": ("falsification.cli", "run_campaign"), "report": ("report.evidence", "gather"),
}


@pytest.mark.parametrize("command", COMMANDS)
def test_ctrl_c_exits_130_in_every_command(command: str, monkeypatch: pytest.MonkeyPatch,
                                           run_file: tuple[Path, dict[str, Any]],
                                           tmp_path: Path) -> None:
    import importlib

    def interrupt(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    module, name = _WORK[command]
    monkeypatch.setattr(importlib.import_module(module), name, interrupt)
    args = {"simulate": ["simulate", "safe"], "figures": ["figures", "--out", str(tmp_path)],
            "replay": ["replay", str(run_file[0])],
            "salvage": ["salvage", str(run_file[0]), "-o", str(tmp_path / "x.mcap")],
            "audit": ["audit", str(run_file[0])], "certify": ["certify"], "gate": ["gate"],
            "falsify": ["falsify", "--controller", "edsr", "--budget", "1", "--out",
                        str(tmp_path / "o")],
            "report": ["report", "--controller", "edsr", "--out", str(tmp_path / "r")]}[command]
    res = cli(*args, "--json")
    assert res.exit_code == 130, (res.stdout, res.stderr)
    assert one_json(res)["error"]["code"] == 130 and "interrupted" in res.stderr


def test_ctrl_c_swallowed_by_a_library_still_exits_130(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """numba catches a KeyboardInterrupt raised while it compiles; the command goes on, but
    its exit code is still 130."""
    import edsr.simulator

    real = edsr.simulator.simulate

    def swallowing(*args: Any, **kwargs: Any) -> Any:
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):  # the handler raises at the next bytecode
                pass
        except KeyboardInterrupt:
            pass
        return real(*args, **kwargs)

    monkeypatch.setattr(edsr.simulator, "simulate", swallowing)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal
    try:
        res = cli("simulate", "safe", "--json")
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, before)
    assert res.exit_code == 130, (res.stdout, res.stderr)


def test_serial_executor_lets_ctrl_c_through() -> None:
    from falsification.executors import SerialExecutor

    def interrupt() -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        SerialExecutor().submit(interrupt)
    assert isinstance(SerialExecutor().submit(lambda: 1 / 0).exception(), ZeroDivisionError)


def _interrupt_when(args: list[str], ready: str, cwd: Path,
                    group: bool = False) -> tuple[int, str]:
    """Start ``python -m edsr ARGS``, send SIGINT once stderr shows ``ready`` (``group``: to
    its whole process group, workers included, as a terminal's Ctrl-C does)."""
    env = {**os.environ, "EDSR_PROGRESS_S": "0", "PYTHONPATH": str(ROOT)}
    def default_sigint() -> None:  # as from a terminal, even when pytest runs in background
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    with subprocess.Popen([sys.executable, "-m", "edsr", *args], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True, env=env, cwd=cwd,
                          preexec_fn=default_sigint, start_new_session=group) as proc:
        assert proc.stderr is not None
        seen = []
        for line in proc.stderr:
            seen.append(line)
            if ready in line:
                if group:
                    os.killpg(proc.pid, signal.SIGINT)
                else:
                    proc.send_signal(signal.SIGINT)
                break
        try:
            _, err = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            err += "\n(no exit 300 s after SIGINT: killed)"
    return proc.returncode, "".join(seen) + err


def test_sigint_to_a_running_campaign_exits_130(tmp_path: Path) -> None:
    space = tmp_path / "box.toml"
    space.write_text(BOX)
    code, err = _interrupt_when(
        ["falsify", "--controller", "edsr", "--space", str(space), "--optimizer", "random",
         "--budget", "100000", "--objective",
         "falsification.synthetic:ball(radius=0.0001,delay_s=0.05)", "--out",
         str(tmp_path / "o")], ready="falsify: 2/", cwd=tmp_path)
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err


@pytest.mark.parametrize("group", [False, True])
def test_sigint_stops_a_campaign_on_a_pool(tmp_path: Path, group: bool) -> None:
    """With --workers 2 the runs are driven by threads, which the main thread's exit joined:
    each ran on to its budget (4 x 1500 simulations, 37 s) before exit 130, and a Ctrl-C to
    the process group also raised KeyboardInterrupt in the workers. The drivers now stop at
    their next evaluation; here the budget (4 x 100 000) would take hours."""
    space = tmp_path / "box.toml"
    space.write_text(BOX)
    out = tmp_path / "o"
    code, err = _interrupt_when(
        ["falsify", "--controller", "edsr", "--space", str(space), "--optimizer", "random",
         "--budget", "100000", "--runs", "4", "--workers", "2", "--objective",
         "falsification.synthetic:ball(radius=0.0001,delay_s=0.01)", "--out", str(out)],
        ready="falsify: 8/", cwd=tmp_path, group=group)
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err
    import sqlite3

    with sqlite3.connect(out / "ledger.sqlite") as db:
        sims = db.execute("SELECT COUNT(*) FROM sims").fetchone()[0]
    assert 8 <= sims < 4 * 100000


def test_sigint_to_a_running_gate_exits_130(tmp_path: Path) -> None:
    code, err = _interrupt_when(["gate"], ready="gate: simulating", cwd=tmp_path)
    assert code == 130, err
    assert "Traceback" not in err


# -- human output ----------------------------------------------------------------------------
def test_simulate_prints_its_table_on_stderr_like_every_command() -> None:
    res = cli("simulate", "safe")
    assert res.exit_code == 0
    assert res.stdout == ""
    assert "safe" in res.stderr and "b_B-H" in res.stderr


@pytest.mark.parametrize("command", ["replay", "salvage", "audit", "falsify", "figures"])
def test_human_output_is_on_stderr(command: str, run_file: tuple[Path, dict[str, Any]],
                                   tmp_path: Path) -> None:
    run = str(run_file[0])
    args = {"replay": ["replay", run], "salvage": ["salvage", run, "-o", str(tmp_path / "s")],
            "audit": ["audit", run], "figures": ["figures", "safe", "--out", str(tmp_path)],
            "falsify": ["falsify", "--controller", "edsr", "--optimizer", "random", "--budget",
                        "3", "--objective", "falsification.synthetic:safe", "--out",
                        str(tmp_path / "o")]}[command]
    res = cli(*args)
    assert res.exit_code in (0, 1), res.stderr
    assert res.stdout == "" and res.stderr.strip()


def test_falsify_help_marks_controller_required() -> None:
    res = cli("falsify", "--help")
    line = res.stdout[res.stdout.index("--controller"):].split("--space")[0]
    assert "[required" in " ".join(line.split())


def test_falsify_summary_is_readable_and_progress_is_logged(tmp_path: Path) -> None:
    space = tmp_path / "box.toml"
    space.write_text(BOX)
    base = ["falsify", "--controller", "edsr", "--space", str(space), "--optimizer", "random",
            "--budget", "20"]
    res = cli(*base, "--objective", "falsification.synthetic:safe", "--out",
               str(tmp_path / "a"), EDSR_PROGRESS_S="0")
    assert res.exit_code == 0
    assert "None" not in res.stderr and "no counterexample found" in res.stderr
    assert "falsify: 20/20 sims, 0 run(s) falsified, best robustness" in res.stderr
    res = cli(*base, "--objective", "falsification.synthetic:ball(radius=0.3)", "--out",
               str(tmp_path / "b"))
    assert res.exit_code == 1
    assert "sims to first counterexample: mean" in res.stderr and "None" not in res.stderr


@pytest.mark.parametrize("sets", [["road.lane_width_m=1e308"],
                                  ["vehicles.A=[1e308, 4.0, 0.0, 29.0]",
                                   "vehicles.B=[-1e308, 0.0, 0.0, 25.0]"]])
def test_a_run_matplotlib_cannot_draw_is_exit_2_naming_the_figure(tmp_path: Path,
                                                                  sets: list[str]) -> None:
    """A road or position near 1e308 passes the scenario's checks and simulates, but its axis
    limits overflow: matplotlib's ValueError was exit 3."""
    res = cli("figures", "paper", "--out", str(tmp_path), "--json",
              *(a for s in sets for a in ("--set", s)))
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert err["message"].startswith("fig02_edsr_snapshots.png cannot be drawn"), err


def test_an_extra_argument_is_named_as_the_field() -> None:
    """click's "Got unexpected extra argument (x)" was bad input with field null, which the
    contract keeps for internal errors."""
    res = cli("replay", "a.mcap", "b.mcap", "--json")
    assert res.exit_code == 2
    assert json.loads(res.stdout)["error"]["field"] == "b.mcap"


# -- stdout that cannot be written -----------------------------------------------------------
#: ``report``'s JSON goes through the same emit_json (test_every_command_writes_stdout_only_
#: through_emit_json); a run of it takes a minute, so it is left out of the subprocess runs.
_STDOUT_COMMANDS = tuple(c for c in COMMANDS if c != "report")
#: The checkout under test, not the installed one, from any working directory.
_ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _stdout_args(command: str, run: Path, tmp_path: Path) -> list[str]:
    """A quick, valid ``command`` line (its JSON is written after the work)."""
    if command == "gate":
        sys.path.insert(0, str(ROOT / "tests" / "ci"))
        from _gate_support import write_config

        cfg = write_config(tmp_path / "gate.toml", [{"name": "safe-edsr", "scenario": "safe",
                                                      "controller": "edsr", "seeds": [0]}],
                           baselines=tmp_path / "baselines.json")
        assert cli("gate", "--config", str(cfg), "--update").exit_code == 0
        return ["gate", "--config", str(cfg)]
    space = tmp_path / "box.toml"
    space.write_text(BOX)
    return {"simulate": ["simulate", "safe"], "replay": ["replay", str(run)],
            "salvage": ["salvage", str(run), "-o", str(tmp_path / "x.mcap")],
            "audit": ["audit", str(run)], "certify": ["certify", "--claim", "eq27_chain_rule"],
            "falsify": ["falsify", "--controller", "edsr", "--space", str(space), "--optimizer",
                        "random", "--budget", "5", "--objective",
                        "falsification.synthetic:ball(radius=0.3)", "--out",
                        str(tmp_path / "f")],
            "figures": ["figures", "safe", "--out", str(tmp_path / "fig")]}[command]


def _assert_stdout_named_once(err: str) -> None:
    """No traceback, nothing Python says at exit, and one stderr line naming stdout."""
    assert "Traceback" not in err and "Exception ignored" not in err, err
    named = [line for line in err.splitlines() if line.startswith("error:") and "stdout" in line]
    assert len(named) == 1 and named[0].startswith("error: cannot write"), err


@pytest.mark.parametrize("command", _STDOUT_COMMANDS)
def test_a_full_stdout_is_exit_2_naming_stdout_in_every_command(
        command: str, run_file: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """``edsr simulate safe --json > /dev/full`` exited 1 ("violated") with two tracebacks:
    the JSON's write failed (ENOSPC), the internal-error handler wrote its JSON error to the
    same stdout and failed again (until 2026-12-25). An output that cannot be written is exit
    2 (docs/CLI.md), here with one line on stderr naming stdout, which is not retried."""
    args = _stdout_args(command, run_file[0], tmp_path)
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "edsr", *args, "--json"], cwd=tmp_path,
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=300,
                              env=_ENV)
    assert proc.returncode == 2, proc.stderr
    _assert_stdout_named_once(proc.stderr)
    assert "No space left on device" in proc.stderr


def test_a_closed_pipe_on_stdout_is_exit_2_naming_stdout(tmp_path: Path) -> None:
    """``edsr simulate safe --json | head -c0``: the reader is gone before the JSON is
    written. It was exit 1 (click's EPIPE handler), the code for "violated"."""
    with open(tmp_path / "err", "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "edsr", "simulate", "safe", "--json"],
                                cwd=tmp_path, stdout=subprocess.PIPE, stderr=err, env=_ENV)
        assert proc.stdout is not None
        proc.stdout.close()   # the reader exits before the run ends
        code = proc.wait(timeout=300)
    text = (tmp_path / "err").read_text()
    assert code == 2, text
    _assert_stdout_named_once(text)


@pytest.mark.parametrize("command", _STDOUT_COMMANDS)
def test_a_full_stderr_is_exit_2_when_it_held_the_output(
        command: str, run_file: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """Without ``--json`` the summary on stderr is the command's output. ``edsr simulate safe
    2>/dev/full`` exited 1, the code for "violated", on a safe run (rich's write failed, the
    internal-error handler's failed too, and the interpreter ended on the OSError), as did
    ``... 2>&1 | head -c1`` (rich's EPIPE handler exits 1). An output that cannot be written
    is exit 2 (docs/CLI.md), whatever the verdict; nothing goes to stdout."""
    args = _stdout_args(command, run_file[0], tmp_path)
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "edsr", *args], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=full, text=True, timeout=300,
                              env=_ENV)
    assert (proc.returncode, proc.stdout) == (2, "")


@pytest.mark.parametrize(("scenario", "code"), [("safe", 0), ("unsafe", 1)])
def test_with_json_a_full_stderr_keeps_the_verdict(scenario: str, code: int,
                                                   tmp_path: Path) -> None:
    """With ``--json`` the output is the object on stdout, written whole: a stderr that
    cannot take the warnings or progress changes nothing, the exit code is the verdict's."""
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "edsr", "simulate", scenario, "--json"],
                              cwd=tmp_path, stdout=subprocess.PIPE, stderr=full, text=True,
                              timeout=300, env=_ENV)
    assert proc.returncode == code
    assert json.loads(proc.stdout)["scenario"] == scenario


@pytest.mark.parametrize(("command", "code"), [("certify", 0), ("falsify", 1)])
def test_with_json_a_full_stderr_keeps_the_verdict_of_a_command_that_prints_there(
        command: str, code: int, run_file: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    """``falsify`` and ``certify`` print their summary on stderr with ``--json`` too
    (docs/CLI.md), so their stderr is lost where ``simulate --json``'s never is: the exit
    code is still the verdict's (certify 0; falsify 1, the ball is found), not 2. Dropping
    ``not as_json`` from ``edsr.cli.guarded``'s lost-stderr rule passed the simulate-only test
    above."""
    args = _stdout_args(command, run_file[0], tmp_path)
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "edsr", *args, "--json"], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=full, text=True, timeout=300,
                              env=_ENV)
    out = json.loads(proc.stdout)
    assert proc.returncode == code, out
    assert (out["falsified_runs"] > 0) if command == "falsify" else len(out["claims"]) == 1


def test_a_closed_pipe_on_stderr_is_exit_2(tmp_path: Path) -> None:
    """``edsr simulate safe 2>&1 | head -c1``: the reader of the summary is gone. It was exit
    1 on a safe run as on an unsafe one (rich's EPIPE handler)."""
    proc = subprocess.Popen([sys.executable, "-m", "edsr", "simulate", "safe"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_ENV)
    assert proc.stderr is not None
    proc.stderr.close()   # the reader exits before the run ends
    assert proc.wait(timeout=300) == 2


def test_an_error_with_a_full_stdout_keeps_its_code_and_message(tmp_path: Path) -> None:
    """The JSON error object cannot be written either: the error's own exit code (2 here) and
    message on stderr, one line naming stdout, no traceback."""
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "edsr", "simulate", "no-such-scenario",
                               "--json"], cwd=tmp_path, stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=300, env=_ENV)
    assert proc.returncode == 2, proc.stderr
    assert "no-such-scenario" in proc.stderr
    _assert_stdout_named_once(proc.stderr)


def _stdout_writes(source: str, allowed: tuple[str, ...] = ()) -> list[str]:
    """Every call in ``source`` that may write stdout other than through emit_json:
    ``click.echo`` without ``err=True``, ``Console`` without ``stderr=True``, ``print``,
    ``sys.stdout``; the functions named in ``allowed`` are skipped."""
    import ast

    def keyword_true(call: ast.Call, name: str) -> bool:
        return any(k.arg == name and isinstance(k.value, ast.Constant) and k.value.value is True
                   for k in call.keywords)

    found: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name in allowed:
            return
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if (name == "echo" and not keyword_true(node, "err")) \
                    or (name == "Console" and not keyword_true(node, "stderr")) \
                    or (isinstance(f, ast.Name) and f.id == "print"):
                found.append(f"line {node.lineno}: {ast.unparse(node)[:60]}")
        if isinstance(node, ast.Attribute) and node.attr == "stdout" \
                and isinstance(node.value, ast.Name) and node.value.id == "sys":
            found.append(f"line {node.lineno}: sys.stdout")
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(source))
    return found


def test_every_command_writes_stdout_only_through_emit_json() -> None:
    """What item "a full stdout" relies on: each command's JSON reaches stdout through
    edsr.cli.emit_json alone, so its handling of a write that fails covers every command."""
    import inspect

    import click

    from edsr import cli as edsr_cli

    # negative controls: the writes the check must catch
    assert len(_stdout_writes("import click, sys\nclick.echo('x')\nprint(1)\nsys.stdout.write('')"
                              "\nConsole()\n")) == 4
    assert _stdout_writes("click.echo('x', err=True)\nConsole(stderr=True)\n") == []
    ctx = click.Context(main)
    for name in COMMANDS:
        cmd = main.get_command(ctx, name)
        assert cmd is not None and cmd.callback is not None, name
        module = sys.modules[cmd.callback.__module__]
        source = inspect.getsource(module)
        assert "emit_json(" in source, name
        allowed = ("emit_json", "_write_stdout", "_abandon_stdout") if module is edsr_cli else ()
        assert _stdout_writes(source, allowed) == [], (name, module.__name__)
