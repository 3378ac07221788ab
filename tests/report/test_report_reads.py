"""The page read by someone who was not there: every number with its unit, no green "safe" on
a run that stopped early, the fallback that ran on an unusable eq20.

A probe (2026-12-25) read a page built for ``edsr_repaired`` on ``paper`` and ``edsr`` on
``paper_drivable`` as a newcomer would: the properties' "worst margin" column mixed m, m/s,
counts and ratios with no unit; the run's paragraph said a green "safe" for a run that eq20
stopped at 1.75 s of a 5.95 s manoeuvre; the backup levels ``edsr_repaired`` ran (the run
file's ``qp_backup``) were nowhere on the page; the barrier panels and the margins figure had
no unit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from _report_support import parse, section_rows
from test_report_content import FIGURES, PNG

from edsr.barriers import barrier_unit
from edsr.properties import MARGIN_UNITS, PROPERTIES
from edsr.run_margins import barrier_minima
from report import draw, page


@pytest.fixture
def no_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in FIGURES:
        monkeypatch.setattr(draw, name, lambda *_a, **_k: PNG)


def _said(text: str) -> str:
    return "".join(parse(text).text)


def test_every_property_declares_the_unit_of_its_margin() -> None:
    assert set(MARGIN_UNITS) == set(PROPERTIES)
    assert MARGIN_UNITS["speed_error_uub"] == "m/s"
    assert MARGIN_UNITS["trigger_promise"].startswith("1 (dimensionless")


def test_each_barrier_has_its_unit() -> None:
    assert barrier_unit("B-H") == barrier_unit("b_B-H") == "1 (dimensionless)"
    assert barrier_unit("lane_lo_A") == "m" and barrier_unit("v_max_B") == "m/s"
    with pytest.raises(ValueError, match="barrier"):
        barrier_unit("speed")


def test_the_properties_table_gives_each_margins_unit(edsr_report, no_figures) -> None:
    """The worst margins of six properties (a barrier's value, m/s, fractions of a bound,
    a count of solves) were one column with no unit."""
    ev, _ = edsr_report
    text = page._properties(ev)
    header = [h for h in parse(text.split("<thead>")[1].split("</thead>")[0]).text]
    assert header[:4] == ["property", "verdict", "worst margin", "margin unit"], header
    rows = section_rows(text, "properties")
    units = {r[0].text: r[3].text for r in rows}
    fi = next(p for p in ev.properties if p.name == "forward_invariance")
    mins = barrier_minima(fi.worst_trajectory)
    worst = min(mins, key=lambda k: mins[k])
    assert units["forward_invariance"] == f"{barrier_unit(worst)}, of {draw.label(worst)}"
    for name in PROPERTIES:
        if name != "forward_invariance":
            assert units[name] == MARGIN_UNITS[name], name
    assert units["qp_feasibility"] == "solves (-N: N solves unusable)"


def test_a_safe_run_that_stopped_early_is_not_a_green_safe(edsr_report, no_figures) -> None:
    """The fixture's run is stopped by an infeasible eq20 at 1.75 s: every barrier >= 0 up to
    there, but the manoeuvre did not finish. The paragraph said a green "safe"."""
    ev, _ = edsr_report
    assert ev.run.summary["termination"] == "qp_infeasible"
    text = page._run(ev)
    para = text.split("<p>", 1)[1].split("</p>", 1)[0]
    assert '<span class="good">safe</span>' not in para
    assert '<span class="dim">safe until it stopped early (qp_infeasible)</span>' in para
    said = _said(para)
    assert "eq20's QP had no usable solution" in said   # the termination's own message
    # a completed run is a green safe
    fine = dataclasses.replace(ev, run=dataclasses.replace(
        ev.run, summary=ev.run.summary | {"termination": "completed", "completed": True}))
    assert '<span class="good">safe</span>' in page._run(fine)


def test_the_run_paragraph_names_the_worst_barrier_with_its_unit(edsr_report,
                                                                  no_figures) -> None:
    ev, _ = edsr_report
    said = _said(page._run(ev))
    assert "min barrier b_B-H = 0.2781 (dimensionless)" in said, said


def _repaired_run(tmp_path: Path, scenario: str = "paper") -> Any:
    from edsr.scenario import load_scenario
    from report.evidence import gather_run

    return gather_run(load_scenario(scenario), scenario, [], "edsr_repaired", 0, tmp_path)


def test_the_run_paragraph_says_which_backup_levels_ran(tmp_path: Path, no_figures) -> None:
    """edsr_repaired's eq20 is infeasible at 20 samples of the paper's scenario, and its
    backup re-solves each with H's rows soft (level 1, ``qp_backup = soft_H``); the page said
    "20 infeasible" and nothing of what was applied instead."""
    run = _repaired_run(tmp_path)
    assert run.trajectory.qp_backup.count("soft_H") == 20
    said = _said(page._run(SimpleNamespace(run=run)))  # type: ignore[arg-type]
    assert ("On an unusable eq20 (qp.on_infeasible = backup, docs/REPAIR.md): the backup ran "
            "at 20 samples: 20 soft_H (level 1, H's rows soft)") in said, said
    # the same run with no backup needed says so; a terminating controller says it stops
    quiet = dataclasses.replace(run.trajectory, qp_backup=("",) * len(run.trajectory.qp_backup))
    said = _said(page._run(SimpleNamespace(run=dataclasses.replace(  # type: ignore[arg-type]
        run, trajectory=quiet))))
    assert "the backup never ran" in said
    stop = dataclasses.replace(quiet, scenario=dataclasses.replace(
        quiet.scenario, qp=dataclasses.replace(quiet.scenario.qp, on_infeasible="terminate")))
    said = _said(page._run(SimpleNamespace(run=dataclasses.replace(  # type: ignore[arg-type]
        run, trajectory=stop))))
    assert "On an unusable eq20 (qp.on_infeasible = terminate): the run stops there." in said


def _titles(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    import matplotlib.axes

    seen: list[str] = []
    real = matplotlib.axes.Axes.set_title

    def spy(self: Any, label: str, *a: Any, **k: Any) -> Any:
        seen.append(label)
        return real(self, label, *a, **k)

    monkeypatch.setattr(matplotlib.axes.Axes, "set_title", spy)
    return seen


def test_every_barrier_panel_states_its_unit(edsr_report,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    ev, _ = edsr_report
    seen = _titles(monkeypatch)
    draw.barriers(ev.run.trajectory)
    by_name = {t.split()[0]: t for t in seen}
    assert by_name["b_B-H"].endswith("(dimensionless)")
    assert by_name["lane_lo_A"].endswith(" m") and by_name["v_min_B"].endswith(" m/s")
    assert len(by_name) == len(draw.barrier_names(ev.run.trajectory))


def test_the_margins_figure_labels_each_property_with_its_unit(
        edsr_report, monkeypatch: pytest.MonkeyPatch) -> None:
    ev, _ = edsr_report
    got: list[Any] = []
    monkeypatch.setattr(draw, "margins", lambda names, values: got.append(list(names)) or PNG)
    for name in FIGURES:
        if name != "margins":
            monkeypatch.setattr(draw, name, lambda *_a, **_k: PNG)
    page._properties(ev)
    labels = got[0]
    assert "speed_error_uub [m/s]" in labels and "trigger_promise [dimensionless]" in labels
    assert "compensator_sanity [mixed]" in labels and "qp_feasibility [solves]" in labels
    assert any(lab.startswith("forward_invariance [") for lab in labels)


def test_the_falsification_robustness_names_its_barrier_and_unit(edsr_report,
                                                                 no_figures) -> None:
    """The campaign's robustness is the run's safety margin, the smallest barrier value: its
    unit is that barrier's; the page gave a bare number."""
    ev, _ = edsr_report
    c = ev.campaign
    mins = barrier_minima(c.best_trajectory)
    worst = min(mins, key=lambda k: mins[k])
    said = _said(page._falsification(ev))
    unit = "dimensionless" if "-" in worst else barrier_unit(worst)
    assert (f"robustness {page.num(c.best_robustness)} (min {draw.label(worst)}, "
            f"{unit})") in said, said


def _legend(text: str) -> dict[str, str]:
    """``<dt>word</dt><dd>meaning</dd>`` pairs of every ``dl.legend`` in ``text``."""
    import re

    out = {}
    for dl in re.findall(r'<dl class="legend">(.*?)</dl>', text, flags=re.S):
        for dt, dd in re.findall(r"<dt>(.*?)</dt><dd>(.*?)</dd>", dl, flags=re.S):
            out[_said(dt)] = _said(dd)
    return out


def test_every_verdict_word_is_explained_where_it_is_used(edsr_report, no_figures) -> None:
    """"refuted" in red beside a green "as pinned", "inconclusive", "not_applicable",
    "assumption_violated", "vacuous", NOT shown safe: words of the suite that the page used
    and nowhere said what they mean."""
    from report.verdict import OVERALL, OVERALL_MEANING
    from verification.audit import AuditVerdict
    from verification.crosscheck import CrossCheck
    from verification.status import Status

    ev, _ = edsr_report
    head = _legend(page._header(ev))
    assert set(head) >= set(OVERALL) and head["unsafe"].endswith(OVERALL_MEANING["unsafe"])
    certs = _legend(page._certificates(ev))
    for cl in ev.claims:
        assert certs[cl["status"]] == Status(cl["status"]).message
        if cl.get("cross_check"):
            assert certs[cl["cross_check"]] == CrossCheck(cl["cross_check"]).message
    assert "as pinned" in certs
    audit = _legend(page._audit(ev))
    assert audit[ev.audit.verdict] == AuditVerdict(ev.audit.verdict).message
    assert {"held", "violated", "held (vacuous)"} <= set(audit)
    props = _legend(page._properties(ev))
    assert {"held", "violated", "vacuously", "worst margin"} <= set(props)
    fals = _legend(page._falsification(ev))
    assert {"FR", "robustness", "not falsified"} <= set(fals)
