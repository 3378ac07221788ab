"""The gate's report as JUnit XML, what CI servers display (``edsr gate --junit PATH``).

One ``<testsuite>`` per pinned case (in config order) and one ``corpus`` suite; one
``<testcase>`` per :class:`ci.gate.Check`, named by the check's name, with ``classname``
``edsr.gate.<suite>``. The structure is the one Jenkins' xUnit plug-in validates against
(its junit-10.xsd): ``<testsuites>`` carries name, time, tests, failures and errors, each
``<testsuite>`` also skipped (always 0). A ``fail`` check carries a ``<failure>`` whose
message names the case, metric, old and new values, and whose text repeats them one per
line with the detail. Checks that passed while moving (``improved``, ``changed``) pass, with
the same lines in ``<system-out>`` so a reviewer sees them. Written with
:mod:`xml.etree.ElementTree`, to a temporary name renamed when complete.

Example
-------
>>> from ci.gate import Check, GateReport
>>> rep = GateReport(checks=(Check(name="c[seed=0].safe", status="fail", old=True, new=False,
...                                case="c", seed=0, metric="safe", detail="now unsafe"),),
...                  wall_s=1.0, config="gate.toml", baselines="b.json")
>>> b"<failure" in to_xml(rep)
True
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from edsr.errors import EdsrError
from edsr.outputs import output_file, replaced_atomically

from .config import CORPUS_SUITE
from .gate import Check, GateReport, GateStatus

#: Characters XML 1.0 does not allow (C0 controls but tab, newline, return; surrogates;
#: U+FFFE, U+FFFF): a check named after a file called "cx\x01.mcap" made the file unparsable.
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


class JunitWriteError(EdsrError, OSError):
    """``--junit PATH`` cannot be written; the message names the path and the reason."""


def _xml(text: str) -> str:
    """``text`` with every character XML 1.0 cannot hold written as its escape (``\\x01``)."""
    return _NOT_XML.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


def _value(v: Any) -> str:
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    if v is None:
        return "null"
    return str(v)


def _lines(c: Check) -> str:
    return "\n".join([f"status: {c.status}", f"case: {c.case or CORPUS_SUITE}",
                      f"seed: {_value(c.seed)}", f"metric: {c.metric or ''}",
                      f"old: {_value(c.old)}", f"new: {_value(c.new)}",
                      f"detail: {c.detail}"])


def _suite_of(c: Check) -> str:
    return c.case if c.kind == "case" and c.case else CORPUS_SUITE


def to_xml(report: GateReport) -> bytes:
    """The JUnit XML document of ``report`` (UTF-8 bytes with an XML declaration)."""
    suites: dict[str, list[Check]] = {}
    for c in report.checks:
        suites.setdefault(_suite_of(c), []).append(c)
    # <testsuites> takes name, time, tests, failures and errors only (junit-10.xsd of Jenkins'
    # xUnit plug-in, which rejects a report with any other attribute there): no skipped.
    wall_s = report.wall_s if math.isfinite(report.wall_s) and report.wall_s >= 0 else 0.0
    root = ET.Element("testsuites", name="edsr gate", tests=str(len(report.checks)),
                      failures=str(report.failed), errors="0", time=f"{wall_s:.3f}")
    for name, checks in suites.items():
        failed = sum(1 for c in checks if c.status == GateStatus.FAIL)
        suite = ET.SubElement(root, "testsuite", name=_xml(name), tests=str(len(checks)),
                              failures=str(failed), errors="0", skipped="0", time="0")
        props = ET.SubElement(suite, "properties")
        ET.SubElement(props, "property", name="config", value=_xml(report.config))
        ET.SubElement(props, "property", name="baselines", value=_xml(report.baselines))
        for c in checks:
            case = ET.SubElement(suite, "testcase", name=_xml(c.name),
                                 classname=_xml(f"edsr.gate.{name}"), time="0")
            if c.status == GateStatus.FAIL:
                msg = (f"{c.case or CORPUS_SUITE} {c.metric or ''}: old={_value(c.old)} "
                       f"new={_value(c.new)}: {c.detail}")
                fail = ET.SubElement(case, "failure", message=_xml(msg), type="regression")
                fail.text = _xml(_lines(c))
            elif c.status != GateStatus.PASS:
                ET.SubElement(case, "system-out").text = _xml(_lines(c))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def junit_target(path: str | os.PathLike[str]) -> Path:
    """``path`` if it can be written (checked before the gate runs: :func:`output_file`),
    else OutputPathError naming ``--junit``."""
    return output_file(path, "--junit")


def write_junit(report: GateReport, path: str | os.PathLike[str]) -> Path:
    """Write :func:`to_xml` to ``path`` (via a temporary name); returns the path.

    Raises
    ------
    JunitWriteError
        The directory does not exist or is not writable (the message names the path).
    """
    out = Path(path)
    try:
        with replaced_atomically(out) as tmp:
            tmp.write_bytes(to_xml(report))
    except OSError as exc:  # OutputPathError (no file name) included
        raise JunitWriteError(f"--junit {str(out)!r}: cannot write the JUnit file "
                              f"({exc.strerror or exc}); give a path in an existing, writable "
                              "directory") from None
    return out
