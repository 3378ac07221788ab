"""Build the reports once per session; make ``import report`` find the package, not this folder.

``tests/`` is on ``sys.path`` under pytest's default import mode, so ``tests/report`` (no
``__init__.py``) could be imported as a namespace package ``report`` ahead of the installed
editable package (as for ``tests/ci``); with the repository root on ``sys.path`` the regular
package wins.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))
for _pkg in ("report", "ci"):
    if _pkg in sys.modules and getattr(sys.modules[_pkg], "__file__", None) is None:
        for name in [m for m in sys.modules if m == _pkg or m.startswith(_pkg + ".")]:
            del sys.modules[name]

from click.testing import CliRunner  # noqa: E402

from report.cli import report  # noqa: E402
from report.profiles import Profile  # noqa: E402

#: A profile small enough for the tests (the CLI's profiles are quick and full).
TINY = Profile(name="tiny", property_cases=4, campaign_runs=2, campaign_budget=4)


@pytest.fixture(scope="session")
def baseline_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], Path]:
    """``edsr report paper_drivable --controller baseline --profile quick --json`` (exit, JSON,
    directory): the acceptance command, in-process."""
    out = tmp_path_factory.mktemp("report-baseline")
    res = CliRunner().invoke(report, ["paper_drivable", "--controller", "baseline", "--profile",
                                      "quick", "--out", str(out), "--json"],
                             catch_exceptions=False)
    assert res.stdout.count("\n") == 1, res.stdout + res.stderr
    return res.exit_code, json.loads(res.stdout), out


@pytest.fixture(scope="session")
def _edsr_gathered(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path, tuple[Any, ...]]:
    """:func:`edsr_report` and the property cases its gather drew."""
    from report import evidence, gather, write_report

    drawn: list[Any] = []
    sample = evidence.sample_cases

    def keep(*args: Any, **kwargs: Any) -> list[Any]:
        out = sample(*args, **kwargs)
        drawn.extend(out)
        return out

    out = tmp_path_factory.mktemp("report-edsr")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(evidence, "sample_cases", keep)
        ev = gather("paper_drivable", controller="edsr", profile=TINY, out=out)
    write_report(ev, out)
    return ev, out, tuple(drawn)


@pytest.fixture(scope="session")
def edsr_report(_edsr_gathered: tuple[Any, Path, tuple[Any, ...]]) -> tuple[Any, Path]:
    """EDSR on paper_drivable with the tiny profile, through the API (evidence, directory)."""
    return _edsr_gathered[:2]


@pytest.fixture(scope="session")
def edsr_report_cases(_edsr_gathered: tuple[Any, Path, tuple[Any, ...]]) -> tuple[Any, ...]:
    """The property cases of :func:`edsr_report`, as its gather drew them. Drawing them again
    need not give the same cases: Hypothesis seeds its draws with constants of the modules
    imported so far, so a derandomized sample depends on what else the process has loaded."""
    return _edsr_gathered[2]
