"""`edsr gate --junit PATH`: valid JUnit (parsed back with junitparser), one testcase per check,
failures that name the case, metric, old and new values; a planted regression is named."""

from __future__ import annotations

import json
from pathlib import Path

from _gate_support import COMMITTED_BASELINES, run, write_config
from junitparser import Failure, JUnitXml

from ci.gate import Check, GateReport
from ci.junit import to_xml


def _cases(xml: JUnitXml) -> dict[str, object]:
    return {case.name: case for suite in xml for case in suite}


def _failures(xml: JUnitXml) -> dict[str, Failure]:
    return {case.name: r for suite in xml for case in suite for r in case.result
            if isinstance(r, Failure)}


def test_committed_gate_writes_valid_junit_with_one_testcase_per_check(tmp_path: Path) -> None:
    out = tmp_path / "gate.xml"
    res = run("--json", "--junit", str(out))
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    xml = JUnitXml.fromfile(str(out))
    cases = _cases(xml)
    assert len(cases) == len(report["checks"]) >= 1000
    assert set(cases) == {c["name"] for c in report["checks"]}
    assert xml.tests == len(cases) and xml.failures == 0 and not _failures(xml)
    suites = {s.name for s in xml}
    assert suites == {c["case"] for c in report["checks"] if c["kind"] == "case"} | {"corpus"}


def _tampered(tmp_path: Path, case: str, seed: str, delta: float) -> Path:
    data = json.loads(COMMITTED_BASELINES.read_text())
    data["cases"][case]["seeds"][seed]["safety_robustness"] += delta
    path = tmp_path / "baselines.json"
    path.write_text(json.dumps(data))
    return path


def test_a_planted_regression_is_named_by_its_failing_testcase(tmp_path: Path) -> None:
    """A baseline that claims more safety than the tree has: the one failing testcase names the
    case, the metric, and the old and new values."""
    base = _tampered(tmp_path, "safe-edsr", "0", +1.0)
    cfg = write_config(tmp_path / "gate.toml", [
        {"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]}],
        baselines=base)
    out = tmp_path / "gate.xml"
    res = run("--config", str(cfg), "--json", "--junit", str(out))
    assert res.exit_code == 1, res.output
    report = json.loads(res.stdout)
    (check,) = [c for c in report["checks"] if c["status"] == "fail"]
    xml = JUnitXml.fromfile(str(out))
    fails = _failures(xml)
    assert list(fails) == ["safe-edsr[seed=0].safety_robustness"] == [check["name"]]
    fail = fails[check["name"]]
    assert xml.failures == 1 and fail.type == "regression"
    for text in ("safe-edsr", "safety_robustness", f"old={check['old']!r}",
                 f"new={check['new']!r}"):
        assert text in fail.message, (text, fail.message)
    assert f"old: {check['old']!r}" in fail.text and "case: safe-edsr" in fail.text


def test_untampered_copy_passes(tmp_path: Path) -> None:
    base = _tampered(tmp_path, "safe-edsr", "0", 0.0)
    cfg = write_config(tmp_path / "gate.toml", [
        {"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]}],
        baselines=base)
    out = tmp_path / "gate.xml"
    assert run("--config", str(cfg), "--junit", str(out)).exit_code == 0
    assert JUnitXml.fromfile(str(out)).failures == 0


def test_unwritable_junit_path_exits_2_naming_it(tmp_path: Path) -> None:
    bad = tmp_path / "no_such_dir" / "gate.xml"
    cfg = write_config(tmp_path / "gate.toml", [
        {"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]}],
        baselines=COMMITTED_BASELINES)
    res = run("--config", str(cfg), "--junit", str(bad))
    assert res.exit_code == 2
    assert str(bad) in res.output and "Traceback" not in res.output
    (tmp_path / "a_file").write_text("")  # a parent that is a file is named as one
    res = run("--config", str(cfg), "--junit", str(tmp_path / "a_file" / "gate.xml"))
    assert res.exit_code == 2 and "is a file, not a directory" in res.output, res.output


def test_moved_checks_pass_with_their_values_in_system_out() -> None:
    checks = (
        Check(name="c[seed=0].safe", status="pass", old=True, new=True, case="c", seed=0,
              metric="safe"),
        Check(name="c[seed=0].completed", status="improved", old=False, new=True, case="c",
              seed=0, metric="completed", detail="now completes"),
        Check(name="corpus/x.mcap", status="changed", old=-1.0, new=-1.0, kind="corpus",
              metric="replay", detail="re-record"),
        Check(name="c[seed=1].qp_infeasible", status="fail", old=0, new=3, case="c", seed=1,
              metric="qp_infeasible", detail="3 infeasible QPs <&> 'quoted'"),
    )
    rep = GateReport(checks=checks, wall_s=0.5, config="g.toml", baselines="b.json")
    xml = JUnitXml.fromstring(to_xml(rep).decode())
    cases = _cases(xml)
    assert set(cases) == {c.name for c in checks}
    assert xml.tests == 4 and xml.failures == 1
    assert "status: improved" in cases["c[seed=0].completed"].system_out
    assert "status: changed" in cases["corpus/x.mcap"].system_out
    assert cases["c[seed=0].safe"].is_passed and cases["corpus/x.mcap"].is_passed
    fail = _failures(xml)["c[seed=1].qp_infeasible"]
    assert fail.message == "c qp_infeasible: old=0 new=3: 3 infeasible QPs <&> 'quoted'"
    assert "detail: 3 infeasible QPs <&> 'quoted'" in fail.text.splitlines()


def test_each_suite_counts_its_own_testcases_and_failures() -> None:
    """Two suites (a case, the corpus): each suite's tests and failures are its own, the root's
    the sums, and each testcase's classname is edsr.gate.<suite>."""
    import xml.etree.ElementTree as ET

    checks = (
        Check(name="a[seed=0].safe", status="fail", case="a", seed=0, metric="safe"),
        Check(name="a[seed=0].completed", status="pass", case="a", seed=0, metric="completed"),
        Check(name="a[seed=0].reproduces", status="changed", case="a", seed=0,
              metric="reproduces"),
        Check(name="corpus/x.mcap", status="pass", kind="corpus", metric="replay"),
        Check(name="corpus/y.mcap", status="fail", kind="corpus", metric="replay"),
        Check(name="corpus/z.mcap", status="fail", kind="corpus", metric="replay"),
        Check(name="corpus/w.mcap", status="improved", kind="corpus", metric="replay"),
    )
    root = ET.fromstring(to_xml(GateReport(checks=checks, wall_s=0.1, config="g.toml",
                                           baselines="b.json")))
    suites = {s.get("name"): s for s in root.iter("testsuite")}
    assert list(suites) == ["a", "corpus"]
    for name, suite in suites.items():
        cases = suite.findall("testcase")
        assert int(suite.get("tests")) == len(cases) == (3 if name == "a" else 4)
        assert int(suite.get("failures")) == sum(
            1 for c in cases if c.find("failure") is not None) == (1 if name == "a" else 2)
        assert {c.get("classname") for c in cases} == {f"edsr.gate.{name}"}
    assert (root.get("tests"), root.get("failures")) == ("7", "3")


def test_strict_failures_are_junit_failures(tmp_path: Path, monkeypatch) -> None:
    """With --strict a run that moved (a 1 % weak compensator on ``safe``) fails; its
    ``reproduces`` testcase carries the <failure>, and the root's count is the JSON's."""
    from _gate_support import WeakCompensator, import_path

    from edsr.controllers import CONTROLLERS

    monkeypatch.setitem(CONTROLLERS, "edsr", import_path(WeakCompensator))
    cfg = write_config(tmp_path / "gate.toml", [
        {"name": "safe-edsr", "scenario": "safe", "controller": "edsr", "seeds": [0]}],
        baselines=COMMITTED_BASELINES)
    out = tmp_path / "gate.xml"
    res = run("--config", str(cfg), "--json", "--strict", "--junit", str(out))
    assert res.exit_code == 1, res.output
    report = json.loads(res.stdout)
    xml = JUnitXml.fromfile(str(out))
    fails = _failures(xml)
    assert "safe-edsr[seed=0].reproduces" in fails
    assert fails["safe-edsr[seed=0].reproduces"].message.count("strict: changed") == 1
    assert xml.failures == report["failed"] == len(fails) >= 1


def test_a_write_that_fails_midway_leaves_the_old_file(tmp_path: Path, monkeypatch) -> None:
    """The JUnit file is written to a temporary name and renamed: a write that fails half way
    (a full disk) keeps the previous file whole, and is exit-2 material (JunitWriteError)."""
    import errno

    import pytest

    from ci.junit import JunitWriteError, write_junit

    out = tmp_path / "gate.xml"
    out.write_bytes(b"<old/>")
    real = Path.write_bytes

    def half_then_full(self: Path, data: bytes) -> int:
        real(self, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", half_then_full)
    rep = GateReport(checks=(Check(name="c[seed=0].safe", status="pass", case="c", seed=0,
                                   metric="safe"),), wall_s=0.1, config="g.toml",
                     baselines="b.json")
    with pytest.raises(JunitWriteError, match="No space left"):
        write_junit(rep, out)
    monkeypatch.undo()
    assert out.read_bytes() == b"<old/>"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gate.xml"]


def test_summary_counts_each_status_per_case_then_the_corpus() -> None:
    """The one per-case count both summaries (stderr table, report page) print."""
    checks = (
        Check(name="a[seed=0].safe", status="pass", case="a", seed=0, metric="safe"),
        Check(name="corpus/x.mcap", status="changed", kind="corpus", metric="replay"),
        Check(name="b[seed=0].safe", status="fail", case="b", seed=0, metric="safe"),
        Check(name="a[seed=1].safe", status="improved", case="a", seed=1, metric="safe"),
        Check(name="a[seed=2].safe", status="pass", case="a", seed=2, metric="safe"),
    )
    rep = GateReport(checks=checks, wall_s=0.1, config="g.toml", baselines="b.json")
    # DISPLAY_ORDER: pass, improved, changed, fail
    assert rep.summary() == [("a", [2, 1, 0, 0]), ("b", [0, 0, 0, 1]),
                             ("corpus replays", [0, 0, 1, 0])]


def test_characters_xml_cannot_hold_are_escaped() -> None:
    """A corpus file named "cx\\x01.mcap" (or a detail holding ESC) made the JUnit file not
    well-formed XML, which a CI server's publisher rejects; the gate still exited 0."""
    import xml.etree.ElementTree as ET

    checks = (
        Check(name="corpus/cx\x01.mcap", status="fail", old=-1.0, new=None, kind="corpus",
              metric="replay", detail="cannot be read: b\x1b[0m \ud800 \ufffe"),
        Check(name="c[seed=0].safe", status="improved", old=False, new=True, case="c",
              seed=0, metric="safe", detail="now \x0csafe"),
    )
    data = to_xml(GateReport(checks=checks, wall_s=0.1, config="g\x02.toml",
                             baselines="b.json"))
    ET.fromstring(data)   # well-formed
    xml = JUnitXml.fromstring(data.decode())
    assert set(_cases(xml)) == {"corpus/cx\\x01.mcap", "c[seed=0].safe"}
    fail = _failures(xml)["corpus/cx\\x01.mcap"]
    assert "b\\x1b[0m \\ud800 \\ufffe" in fail.message


# The structure Jenkins' xUnit plug-in accepts: the rules of its junit-10.xsd
# (https://github.com/jenkinsci/xunit-plugin, src/main/resources/org/jenkinsci/plugins/xunit/
# types/model/xsd/junit-10.xsd), transcribed here as the intersection of two published versions
# (the attributes both allow, the requirements either makes); the plug-in validates every report
# against it and rejects one that does not conform. Licence of the schema: MIT License,
# Copyright (c) 2014, Gregory Boissinot. "Permission is hereby granted, free of charge, to any
# person obtaining a copy of this software and associated documentation files (the
# "Software"), to deal in the Software without restriction, including without limitation the
# rights to use, copy, modify, merge, publish, distribute, sublicense, and/or sell copies of the
# Software, and to permit persons to whom the Software is furnished to do so, subject to the
# following conditions: The above copyright notice and this permission notice shall be
# included in all copies or substantial portions of the Software. THE SOFTWARE IS PROVIDED
# "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING BUT NOT LIMITED TO THE
# WARRANTIES OF MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO
# EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
# LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM, OUT OF OR IN
# CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE."
_XSD_ATTRS = {  # element: (allowed attributes, required attributes)
    "testsuites": ({"name", "time", "tests", "failures", "errors"}, set()),
    "testsuite": ({"name", "tests", "failures", "errors", "group", "time", "skipped",
                   "timestamp", "hostname", "id", "package", "file", "log", "url"},
                  {"name", "tests", "failures", "errors"}),
    "properties": (set(), set()),
    "property": ({"name", "value"}, {"name", "value"}),
    "testcase": ({"name", "time", "classname", "group"}, {"name"}),
    "failure": ({"type", "message"}, set()),
    "error": ({"type", "message"}, set()),
    "skipped": ({"type", "message"}, set()),
    "system-out": (set(), set()),
    "system-err": (set(), set()),
}
_XSD_CHILDREN = {
    "testsuites": {"testsuite"},
    "testsuite": {"testsuite", "properties", "testcase", "system-out", "system-err"},
    "properties": {"property"},
    "testcase": {"skipped", "error", "failure", "rerunFailure", "rerunError", "system-out",
                 "system-err"},
}
#: junit-10.xsd's SUREFIRE_TIME, the type of testsuite's and testsuites' ``time``.
_SUREFIRE_TIME = r"(([0-9]{0,3},)*[0-9]{3}|[0-9]{0,3})*(\.[0-9]*)?"


def _xsd_violations(data: bytes) -> list[str]:
    """Where ``data`` breaks junit-10.xsd's rules (above), and where a count disagrees with
    the elements it counts; empty when it conforms."""
    import re
    import xml.etree.ElementTree as ET

    root = ET.fromstring(data)
    out = [] if root.tag == "testsuites" else [f"root is <{root.tag}>"]
    for el in root.iter():
        allowed, required = _XSD_ATTRS.get(el.tag, (set(), set()))
        if el.tag not in _XSD_ATTRS:
            out.append(f"<{el.tag}> is not in the schema")
        out += [f"<{el.tag}> has undeclared attribute {a!r}" for a in sorted(set(el.attrib)
                                                                               - allowed)]
        out += [f"<{el.tag}> lacks required {a!r}" for a in sorted(required - set(el.attrib))]
        kids = {k.tag for k in el}
        out += [f"<{el.tag}> may not hold <{k}>" for k in sorted(kids - _XSD_CHILDREN.get(
            el.tag, set()))]
        if el.tag in ("testsuites", "testsuite") and "time" in el.attrib and not re.fullmatch(
                _SUREFIRE_TIME, el.get("time", "")):
            out.append(f"<{el.tag}> time={el.get('time')!r} is no SUREFIRE_TIME")
    for suite in [root, *root.iter("testsuite")]:
        cases = list(suite.iter("testcase"))
        for attr, tag in (("tests", None), ("failures", "failure"), ("errors", "error"),
                          ("skipped", "skipped")):
            want = len(cases) if tag is None else sum(c.find(tag) is not None for c in cases)
            if attr in suite.attrib and suite.get(attr) != str(want):
                out.append(f"<{suite.tag} name={suite.get('name')!r}> {attr}="
                           f"{suite.get(attr)!r}, counted {want}")
    return out


def test_the_junit_file_conforms_to_the_xunit_plugins_junit_schema() -> None:
    """Jenkins' xUnit plug-in validates a report against junit-10.xsd; <testsuites> declares
    name, time, tests, failures and errors only, and the gate also wrote skipped="0" there,
    so the plug-in rejected every gate report. A wall time that is not finite (a clock
    stepped back) gave time="nan", no SUREFIRE_TIME either."""
    checks = (
        Check(name="a[seed=0].safe", status="fail", old=True, new=False, case="a", seed=0,
              metric="safe", detail="now unsafe"),
        Check(name="a[seed=0].completed", status="improved", case="a", seed=0,
              metric="completed"),
        Check(name="corpus/x.mcap", status="pass", kind="corpus", metric="replay"),
    )
    for wall_s in (12.3456, 1234.5, 0.0, float("nan")):
        data = to_xml(GateReport(checks=checks, wall_s=wall_s, config="g.toml",
                                 baselines="b.json"))
        assert _xsd_violations(data) == [], wall_s
    assert _xsd_violations(b'<testsuites skipped="0"><testsuite name="a" tests="1" '
                           b'failures="0" errors="0"/></testsuites>') == [
        "<testsuites> has undeclared attribute 'skipped'",
        "<testsuite name='a'> tests='1', counted 0"]   # the checker can fail
