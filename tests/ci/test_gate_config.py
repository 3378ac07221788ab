"""Bad gate configs and baselines exit 2 with a message that names the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _gate_support import COMMITTED_BASELINES, ROOT, run, run_json, write_config

from ci.config import load_config
from ci.errors import GateConfigError

GOOD_CASE = '[[case]]\nname = "safe-edsr"\nscenario = "safe"\ncontroller = "edsr"\nseeds = [0]\n'
HEAD = f'[gate]\nroot = "{ROOT}"\nbaselines = "{COMMITTED_BASELINES}"\n'


@pytest.mark.parametrize(("text", "needle"), [
    (HEAD + GOOD_CASE.replace("seeds = [0]", 'seeds = "0"'), "seeds="),
    (HEAD + GOOD_CASE.replace("seeds = [0]", "seeds = []"), "seeds="),
    (HEAD + GOOD_CASE.replace("seeds = [0]", "seeds = [-1]"), "seeds="),
    (HEAD + GOOD_CASE.replace('"edsr"', '"nope"'), "controller='nope'"),
    (HEAD + GOOD_CASE + "sedes = [1]\n", "'sedes'"),
    (HEAD + GOOD_CASE.replace('"safe"', '"no_such_scenario"'), "no_such_scenario"),
    (HEAD + GOOD_CASE + 'overrides = ["attack.nope=1"]\n', "nope"),
    (HEAD + GOOD_CASE + 'overrides = "attack.kappa=1"\n', "overrides="),
    (HEAD + GOOD_CASE.replace('name = "safe-edsr"', 'name = "has space"'), "name="),
    (HEAD + GOOD_CASE + GOOD_CASE, "used twice"),
    # its JUnit suite merged with the corpus replays' (23 testcases under one suite)
    (HEAD + GOOD_CASE.replace('name = "safe-edsr"', 'name = "corpus"'), "corpus replays"),
    (HEAD, "no [[case]]"),
    (HEAD + "workers = 0\n" + GOOD_CASE, "workers=0"),
    (HEAD + 'strict = "yes"\n' + GOOD_CASE, "strict='yes'"),
    (HEAD + "[tolerances]\nsafety_robustness_abs = -1\n" + GOOD_CASE, "safety_robustness_abs"),
    (HEAD + "[tolerances]\nrobustness = 1\n" + GOOD_CASE, "'robustness'"),
    (HEAD + '[corpus]\ndirs = ["no/such/dir"]\n' + GOOD_CASE, "no/such/dir"),
    (HEAD + "[extra]\n" + GOOD_CASE, "'extra'"),
    (HEAD + "this is = not toml [\n", "not valid TOML"),
])
def test_bad_config_exits_2_naming_the_field(tmp_path: Path, text: str, needle: str) -> None:
    cfg = tmp_path / "gate.toml"
    cfg.write_text(text)
    with pytest.raises(GateConfigError, match=None) as info:
        load_config(cfg)
    assert needle in str(info.value)
    res = run("--config", str(cfg), "--json")
    assert res.exit_code == 2
    error = json.loads(res.stdout)["error"]  # with --json, the error is one object on stdout
    assert error["code"] == 2 and needle in error["message"] and error["field"]
    assert needle in res.stderr and "Traceback" not in res.stderr


def test_missing_config_exits_2(tmp_path: Path) -> None:
    res = run("--config", str(tmp_path / "absent.toml"))
    assert res.exit_code == 2 and "does not exist" in res.stderr


@pytest.mark.parametrize("content", [None, "{not json", '{"format": "other"}',
                                     '{"format": "edsr-gate-baselines/1", "cases": {"x": 1}}'])
def test_missing_or_broken_baselines_exit_2_and_say_update(tmp_path: Path,
                                                           content: str | None) -> None:
    base = tmp_path / "baselines.json"
    if content is not None:
        base.write_text(content)
    cfg = tmp_path / "gate.toml"
    cfg.write_text(f'[gate]\nroot = "{ROOT}"\nbaselines = "{base}"\n' + GOOD_CASE)
    res = run("--config", str(cfg))
    assert res.exit_code == 2 and "--update" in res.stderr


def test_a_baselines_file_of_another_format_is_exit_2_naming_it(tmp_path: Path) -> None:
    """A file of another format with no cases was read as empty baselines (every case "no
    baseline", exit 1) when the format went unchecked."""
    base = tmp_path / "baselines.json"
    base.write_text('{"format": "edsr-gate-baselines/2", "cases": {}}')
    cfg = tmp_path / "gate.toml"
    cfg.write_text(f'[gate]\nroot = "{ROOT}"\nbaselines = "{base}"\n' + GOOD_CASE)
    code, out = run_json("--config", str(cfg))
    assert code == 2, out
    assert "'edsr-gate-baselines/2'" in out["error"]["message"]
    assert "'edsr-gate-baselines/1'" in out["error"]["message"]


@pytest.mark.parametrize(("line", "field"), [
    ('root = "\\u0000"', "gate.root"), ('root = "loop"', "gate.root"),
    ('baselines = "\\u0000.json"', "gate.baselines")])
def test_a_gate_path_that_is_no_path_is_exit_2_naming_it(tmp_path: Path, line: str,
                                                         field: str) -> None:
    """``root = "\\u0000"`` was an internal error (ValueError: embedded null byte), exit 3, as
    a root that is a symlink loop (RuntimeError) and, with ``--update``, such a baselines
    path."""
    (tmp_path / "loop").symlink_to("loop")
    cfg = tmp_path / "gate.toml"
    cfg.write_text(f"[gate]\n{line}\n" + GOOD_CASE)
    code, out = run_json("--config", str(cfg), "--update")
    assert code == 2, out
    key = field.split(".")[1]
    assert out["error"]["field"] == field and f"{key}=" in out["error"]["message"]


def test_a_corpus_directory_listed_twice_is_replayed_once(tmp_path: Path) -> None:
    """``dirs = ["ci/corpus", "ci/corpus/", "./ci/corpus"]`` replayed each file three times,
    under one testcase name each time (a probe by helper 54): the resolved directories are
    deduplicated, the first spelling kept."""
    d = tmp_path / "ci" / "corpus"
    d.mkdir(parents=True)
    (d / "a.mcap").write_bytes(b"")
    (tmp_path / "alias").symlink_to(d)
    cfg = tmp_path / "gate.toml"
    cfg.write_text('[gate]\nroot = "."\n[corpus]\ndirs = ["ci/corpus", "ci/corpus/", '
                   f'"./ci/corpus", "{d}", "alias"]\n' + GOOD_CASE)
    loaded = load_config(cfg)
    assert [p.resolve() for p in loaded.corpus_dirs] == [d.resolve()]
    assert [p.resolve() for p in loaded.corpus_files()] == [(d / "a.mcap").resolve()]


def test_update_into_a_baselines_path_that_cannot_be_written_is_exit_2(tmp_path: Path) -> None:
    """The baselines' directory below a regular file: exit 2 naming gate.baselines, before the
    runs (it was an internal error, exit 3, after them)."""
    (tmp_path / "a_file").write_text("")
    cfg = write_config(tmp_path / "gate.toml", [
        {"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]}],
        baselines=tmp_path / "a_file" / "baselines.json")
    code, out = run_json("--config", str(cfg), "--update")
    assert code == 2, out
    assert out["error"]["field"] == "gate.baselines" and "--update" in out["error"]["message"]


def test_gate_workers_above_four_per_cpu_are_refused(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    cfg = tmp_path / "gate.toml"
    cfg.write_text('[gate]\nworkers = 9\n\n[[case]]\nname = "safe-edsr"\nscenario = "safe"\n'
                   'controller = "edsr"\nseeds = [0]\n')
    with pytest.raises(GateConfigError, match="at most 8") as info:
        load_config(cfg)
    assert info.value.field == "gate.workers"


@pytest.mark.parametrize(("change", "needle"), [
    (lambda r: r.pop("safety_robustness"), "lacks safety_robustness"),
    (lambda r: r.pop("properties"), "lacks properties"),
    (lambda r: r.update(safety_robustness="1.2"), "safety_robustness='1.2', not a number"),
    (lambda r: r.update(steps=1.5), "steps=1.5, not an integer"),
    # a NaN baseline compared "within 0.0001" of any value (a probe of 2026-12-24)
    (lambda r: r.update(safety_robustness="nan"), "safety_robustness NaN"),
    (lambda r: r.update(safety_robustness=float("nan")), "NaN is not strict JSON"),
    (lambda r: r["properties"]["forward_invariance"].update(held="yes"),
     "properties that are not"),
    # these were exit 3 after every run (TypeError, AttributeError in the comparison), or a
    # hand-stripped record passed --strict (a probe by helper 45)
    (lambda r: r["min_barrier_by_pair"].update({"A-B": "x"}), "min_barrier_by_pair"),
    (lambda r: r.update(min_barrier_by_pair=[1, 2]), "min_barrier_by_pair"),
    (lambda r: r.update(min_barrier_by_pair={}), "min_barrier_by_pair"),
    (lambda r: r.update(min_barrier_other=5), "min_barrier_other"),
    (lambda r: r["min_barrier_other"].pop("lane_lo_A"), "min_barrier_other"),
    (lambda r: r.update(eps_range={"A": [0.0], "B": [0.0, 1.0]}), "eps_range"),
    (lambda r: r.update(t_complete="soon"), "t_complete"),
    (lambda r: r.update(properties={}), "lacks the properties"),
    # records the gate never writes (a probe by helper 54): a violated property stored as
    # vacuous turned "now only vacuously judged" (a fail) into "improved"
    (lambda r: r["properties"]["speed_error_uub"].update(held=False, margin="inf"),
     "speed_error_uub violated with margin inf"),
    (lambda r: r["properties"]["speed_error_uub"].update(held=True, margin="nan"),
     "speed_error_uub held with margin nan"),
    (lambda r: r["properties"]["speed_error_uub"].update(held=True, margin=-0.5),
     "speed_error_uub held with margin -0.5"),
    (lambda r: r.update(t_complete="nan"), "t_complete=nan"),
    (lambda r: r.update(termination="bogus"), "termination='bogus'"),
    (lambda r: r.update(t_end="x"), "t_end='x', not a number"),
    (lambda r: r.update(qp_failures=1.5), "qp_failures=1.5, not an integer"),
])
def test_a_malformed_baseline_record_is_exit_2_before_any_run(tmp_path: Path, change,  # type: ignore[no-untyped-def]
                                                              needle: str) -> None:
    """A record with a key deleted or of the wrong type was exit 3 (KeyError, TypeError)
    after all the runs; the file is checked record by record when it is read."""
    data = json.loads(Path(COMMITTED_BASELINES).read_text())
    case = next(iter(data["cases"].values()))
    change(next(iter(case["seeds"].values())))
    base = tmp_path / "baselines.json"
    base.write_text(json.dumps(data))
    cfg = tmp_path / "gate.toml"
    cfg.write_text(f'[gate]\nroot = "{ROOT}"\nbaselines = "{base}"\n' + GOOD_CASE)
    res = run("--config", str(cfg), "--json")
    assert res.exit_code == 2, res.stdout
    error = json.loads(res.stdout)["error"]
    assert needle in error["message"] and error["field"] == str(base)
    assert "simulating" not in res.stderr


@pytest.mark.parametrize(("line", "field"), [
    ('seeds = "0"', "case.c.seeds"), ('controller = "nope"', "case.c.controller"),
    ("overrides = [1]", "case.c.overrides"), ('overrides = ["attack.kappa=x"]', "case.c.overrides"),
    ("extra = 1", "case.c.extra"), ('scenario = ""', "case.c.scenario"),
    # a scenario file that does not load was named case.c.overrides (a probe by helper 54)
    ('scenario = "nope.toml"', "case.c.scenario"),
    ('scenario = "no_such_scenario"', "case.c.scenario")])
def test_a_case_field_error_names_the_case_and_the_field(tmp_path: Path, line: str,
                                                         field: str) -> None:
    """The JSON error's field was bare ("seeds", "extra") for some keys and
    ``case.<name>.description`` for another (a probe by helper 45): one form now."""
    keys = {"name": '"c"', "scenario": '"safe"', "controller": '"edsr"', "seeds": "[0]"}
    k, v = line.split(" = ", 1)
    keys[k] = v
    cfg = tmp_path / "gate.toml"
    cfg.write_text("[[case]]\n" + "".join(f"{a} = {b}\n" for a, b in keys.items()))
    with pytest.raises(GateConfigError) as info:
        load_config(cfg)
    assert info.value.field == field, (info.value.field, str(info.value))
