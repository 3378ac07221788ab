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
    ("audit_inconclusive", "not_established"), ("audit_counterexample", "not_established"),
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
    elif plant.startswith("audit_"):   # every audit verdict but consistent (helper 98's plant:
        verdict = {"audit_inconclusive": "inconclusive",   # inconclusive passed as consistent)
                   "audit_counterexample": "theorem_counterexample"}[plant]
        ev = dataclasses.replace(ev, audit=SimpleNamespace(verdict=verdict, violated=()))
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


def test_a_run_whose_least_barrier_is_exactly_zero_is_safe(edsr_report) -> None:
    """The safe set is b >= 0 (run_verdict's docstring, edsr.properties.forward_invariance):
    a run that touches its boundary (min barrier 0.0) stays in it. A ``> 0`` in run_verdict
    (a planted bug, helper 98) called such a run unsafe and no test noticed."""
    ev = _passing(edsr_report[0])
    ev = dataclasses.replace(ev, run=dataclasses.replace(
        ev.run, summary=ev.run.summary | {"min_barrier": 0.0, "diverged": False}))
    assert verdicts(ev)["run"]["verdict"] == "safe"
    assert overall(ev) == "consistent"
    assert "its run stays safe" in sentence(ev)
    ev = dataclasses.replace(ev, run=dataclasses.replace(
        ev.run, summary=ev.run.summary | {"min_barrier": -5e-324}))
    assert overall(ev) == "unsafe"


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
                campaign=NS(result=NS(falsified_runs=0, runs=1, budget=4, sims_total=4,
                                      failed_sims=0, first_error=None)),
                claims=(), claims_expected={},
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


def _failed_campaign(ev, failed_per_run):
    """``ev``'s campaign with ``failed_per_run[r]`` of run r's simulations failed (NaN
    robustness, as :func:`falsification.campaign.failed` counts them)."""
    import math

    res = ev.campaign.result
    runs = tuple(dataclasses.replace(
        r, failed_sims=n, first_error="RuntimeError: planted" if n else None,
        best_robustness=math.nan if n == r.sims else r.best_robustness)
        for r, n in zip(res.run_results, failed_per_run, strict=True))
    failed = sum(failed_per_run)
    everything = failed == res.sims_total
    result = dataclasses.replace(
        res, run_results=runs, failed_sims=failed, falsified_runs=0,
        first_error="RuntimeError: planted" if failed else None,
        best_robustness=math.nan if everything else res.best_robustness)
    return dataclasses.replace(ev, campaign=dataclasses.replace(ev.campaign, result=result))


def test_a_campaign_whose_every_simulation_failed_found_nothing_because_it_searched_nothing(
        edsr_report) -> None:
    """Every simulation of the campaign failed (the objective raised): ``edsr falsify`` exits 3
    ("no simulation ran", falsification.campaign.all_failed), but the report said "the falsifier
    found no counterexample in 4 runs x 16 simulations", drew each run as a green "not
    falsified" and could call the whole subject consistent (exit 0)."""
    from falsification.cli import all_failed

    ev = _passing(edsr_report[0])
    runs = ev.campaign.result.run_results
    ev = _failed_campaign(ev, [r.sims for r in runs])
    assert all_failed(ev.campaign.result)  # edsr falsify's exit-3 case
    assert overall(ev) == "not_established"
    text = sentence(ev)
    assert "found no counterexample" not in text, text
    assert "the falsifier ran no simulation" in text and "RuntimeError: planted" in text, text
    fals = verdicts(ev)["falsification"]
    assert fals["failed_sims"] == fals["sims_total"] == ev.campaign.result.sims_total


def test_a_campaign_with_some_failed_simulations_says_how_many(edsr_report) -> None:
    """``edsr falsify`` warns "N of M simulations failed"; the sentence said nothing of it."""
    ev = _passing(edsr_report[0])
    res = ev.campaign.result
    ev = _failed_campaign(ev, [1] + [0] * (len(res.run_results) - 1))
    assert overall(ev) == "consistent"  # as edsr falsify: a warning, exit 0
    assert (f"the falsifier found no counterexample in {res.runs} runs x {res.budget} "
            f"simulations (1 of {res.sims_total} failed: RuntimeError: planted)") \
        in sentence(ev)
    assert verdicts(ev)["falsification"]["failed_sims"] == 1


@pytest.mark.parametrize("plant", ["moved_pin", "unpinned", "disagrees"])
def test_certificates_that_edsr_certify_fails_are_not_consistent(edsr_report, plant) -> None:
    """``edsr certify`` exits 1 when a claim is not as pinned or its cross-check disagrees; the
    report's verdict ignored the certificates (and the sentence had no clause for them), so it
    said "consistent" (exit 0) over a changed proof step."""
    good = _passing(edsr_report[0])
    ev, name = good, good.claims[0]["name"]
    if plant == "moved_pin":
        ev = dataclasses.replace(ev, claims_expected=ev.claims_expected
                                 | {name: ("refuted", "refutation")})
        said = f"1 of {len(ev.claims)} certificates not as pinned ({name})"
    elif plant == "unpinned":
        ev = dataclasses.replace(ev, claims_expected={k: v for k, v in
                                                      ev.claims_expected.items() if k != name})
        said = f"1 of {len(ev.claims)} certificates not as pinned ({name})"
    else:
        ev = dataclasses.replace(ev, claims=(ev.claims[0] | {"cross_check": "disagrees"},
                                             *ev.claims[1:]))
        said = f"the cross-check disagrees on 1 ({name})"
    assert overall(ev) == "not_established"
    assert verdicts(ev)["overall"] == "not_established"
    assert said in sentence(ev), sentence(ev)
    assert "is NOT shown safe" in sentence(ev)
    assert f"the {len(good.claims)} certificates are as pinned" in sentence(good)
