"""The ``Example`` sections of the modules' docstrings run, and print what they show.

pytest collects ``tests/`` and ``property_tests/`` only, so until 2026-12-25 no example was run:
two had gone stale (``verification.audit`` showed an enum as its value, and ``edsr.trajectory``
showed the baseline reaching a 0.2 s horizon that eq20's infeasible QP ends at 0.05 s).
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("edsr", "verification", "falsification", "ci", "benchmarks")


def _modules_with_examples() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if ">>> " not in path.read_text(encoding="utf-8"):
                continue
            parts = path.relative_to(ROOT).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def _failures(module: object) -> tuple[int, str]:
    """Run every example of ``module``; return (failed count, the runner's report)."""
    report: list[str] = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in doctest.DocTestFinder().find(module):
        runner.run(test, out=report.append)
    return runner.summarize(verbose=False).failed, "".join(report)


MODULES = _modules_with_examples()


def test_the_examples_are_found() -> None:
    # 55 modules held an example on 2026-12-25; a finder that found none would pass everything.
    assert len(MODULES) >= 50
    assert "verification.audit" in MODULES and "edsr.trajectory" in MODULES


def test_a_wrong_example_is_reported() -> None:
    """Negative control: an example whose shown output is wrong counts as a failure."""

    def planted() -> None:
        """
        >>> 1 + 1
        3
        """

    planted.__module__ = __name__
    failed, report = _failures(planted)
    assert failed == 1 and "Expected:" in report


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name: str) -> None:
    failed, report = _failures(importlib.import_module(name))
    assert failed == 0, report
