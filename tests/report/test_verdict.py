"""The overall verdict and its sentence: each part can make it worse, none can make it better.

The real controllers always violate something on the generated sample (docs/FINDINGS.md), so
the positive control is EDSR's evidence with every part replaced by a passing one; each test
then plants one failing part back.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import pytest

from report.evidence import sample_cases
from report.verdict import overall, sentence, verdicts


def _passing(ev):
    props = tuple(dataclasses.replace(p, held=p.cases) for p in ev.properties)
    audit = SimpleNamespace(verdict="consistent", violated=())
    run = dataclasses.replace(ev.run, summary=ev.run.summary | {"min_barrier": 0.5})
    campaign = dataclasses.replace(ev.campaign, result=dataclasses.replace(
        ev.campaign.result, falsified_runs=0))
    return dataclasses.replace(ev, properties=props, audit=audit, run=run, campaign=campaign)


def test_every_part_passing_is_consistent(edsr_report) -> None:
    ev = _passing(edsr_report[0])
    assert overall(ev) == "consistent" and verdicts(ev)["overall"] == "consistent"
    assert "showed no violation" in sentence(ev)
    assert "0 of 6 properties fail" in sentence(ev)


@pytest.mark.parametrize(("plant", "expected"), [
    ("run_unsafe", "unsafe"), ("forward_invariance", "unsafe"), ("falsified", "unsafe"),
    ("trigger_promise", "not_established"), ("audit", "not_established"),
])
def test_one_failing_part_decides(edsr_report, plant, expected) -> None:
    ev = _passing(edsr_report[0])
    if plant == "run_unsafe":
        ev = dataclasses.replace(ev, run=dataclasses.replace(
            ev.run, summary=ev.run.summary | {"min_barrier": -0.1}))
    elif plant == "falsified":
        ev = dataclasses.replace(ev, campaign=dataclasses.replace(
            ev.campaign, result=dataclasses.replace(ev.campaign.result, falsified_runs=1)))
    elif plant == "audit":
        ev = dataclasses.replace(ev, audit=SimpleNamespace(verdict="assumption_violated",
                                                           violated=("eq18_error_bounds",)))
    else:
        ev = dataclasses.replace(ev, properties=tuple(
            dataclasses.replace(p, held=p.cases - 1) if p.name == plant else p
            for p in ev.properties))
    assert overall(ev) == expected
    head = {"unsafe": "is UNSAFE", "not_established": "is NOT shown safe"}[expected]
    assert head in sentence(ev)


def test_the_sample_is_the_same_under_every_hypothesis_profile() -> None:
    from hypothesis import settings

    import property_tests.conftest  # noqa: F401  (registers dev and ci; loads one of them)

    before = getattr(settings, "_current_profile", None) or "default"
    try:
        settings.load_profile("dev")
        first = sample_cases(6, scenario_arg="paper_drivable", overrides=())
        settings.load_profile("ci")
        again = sample_cases(6, scenario_arg="paper_drivable", overrides=())
    finally:
        settings.load_profile(before)
    assert first == again and len(set(first)) == 6
    assert all(c.scenario_name == "paper_drivable" for c in first)


def test_a_diverged_run_with_every_barrier_positive_is_not_said_to_leave_the_safe_set(
        edsr_report) -> None:
    """compensator.alpha = 1000 diverges with every barrier >= 0: the sentence said "its run
    leaves the safe set (b_A-U = 1.231)", quoting a positive barrier as the evidence."""
    ev = _passing(edsr_report[0])
    ev = dataclasses.replace(ev, run=dataclasses.replace(
        ev.run, summary=ev.run.summary | {"min_barrier": 1.231, "diverged": True}))
    assert overall(ev) == "unsafe"
    text = sentence(ev)
    assert "leaves the safe set" not in text and "its run diverges" in text
    ev = dataclasses.replace(ev, run=dataclasses.replace(
        ev.run, summary=ev.run.summary | {"min_barrier": -0.1, "diverged": False}))
    assert "leaves the safe set" in sentence(ev)


def test_vacuous_cases_are_counted_and_not_shown_as_a_checked_pass(edsr_report) -> None:
    """A property held only vacuously on every case (B = 1e300 m/s) was "24/24 held" in green,
    and the JSON could not tell it from a checked pass."""
    from report.page import _properties

    ev = _passing(edsr_report[0])
    props = tuple(dataclasses.replace(p, vacuous=p.cases) if p.name == "speed_error_uub" else p
                  for p in ev.properties)
    ev = dataclasses.replace(ev, properties=props)
    row = verdicts(ev)["properties"]["speed_error_uub"]
    assert row["vacuous"] == row["cases"] == row["held"]
    html = _properties(ev)
    uub = html[html.index("<code>speed_error_uub</code>"):]
    uub = uub[:uub.index("</tr>")]
    assert 'class="good"' not in uub and "vacuously" in uub


def test_the_sentence_gives_a_short_run_its_end_time() -> None:
    """A run that diverged at t = 0.002 s "ends diverged at t = 0.00 s" (``.2f``)."""
    import math
    from types import SimpleNamespace as NS

    from verification.audit import AuditVerdict

    def said(t_end: float) -> str:
        summ = {"min_barrier": math.nan, "diverged": True, "termination": "diverged",
                "t_end": t_end, "min_barrier_by_pair": {"A-B": math.nan},
                "min_barrier_other": {}}
        ev = NS(run=NS(summary=summ), properties=(NS(name="forward_invariance", violated=0,
                                                     cases=3),),
                controller="edsr", scenario=NS(name="paper"), seed=0,
                campaign=NS(result=NS(falsified_runs=0, runs=1, budget=4)),
                audit=NS(verdict=AuditVerdict.CONSISTENT, violated=()))
        return sentence(ev)

    assert "ends diverged at t = 0.002 s" in said(0.002)
    assert "ends diverged at t = 2e-05 s" in said(2e-05)
    assert "ends diverged at t = 5 s" in said(5.0)


def test_the_sample_does_not_depend_on_what_else_is_imported(tmp_path, monkeypatch) -> None:
    """Hypothesis (6.131 and later) sometimes draws a constant it found in the *local* modules
    imported so far, so a derandomized sample changed once another module was loaded: the
    report's fourth case moved from seed 2023 to 670 after importing the audit and the
    falsifier (a probe by helper 61, 2026-12-25)."""
    first = sample_cases(8, scenario_arg="paper_drivable", overrides=())
    mod = tmp_path / "edsr_probe_constants_module.py"
    mod.write_text("VALUES = (" + ", ".join(f"{1000 + 37 * k}, {k / 13.7:.17g}, {-k / 3.1:.17g}"
                                           for k in range(1, 30)) + ")\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import edsr_probe_constants_module  # noqa: F401  (its constants are what matters)

    again = sample_cases(8, scenario_arg="paper_drivable", overrides=())
    assert first == again
