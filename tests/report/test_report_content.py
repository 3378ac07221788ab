"""The page says what the evidence says: each row of each section compared with the data.

The other report tests check that the page is well formed and that its commands give its
numbers; none compared a row with the evidence, so a property row in green while it was
violated, an audit row "held" while the audit said violated, or an unescaped scenario name
passed them all (a probe planted ten such one-line bugs, 2026-12-25). Here the property
evidence is recomputed from the cases, and each row's class (good, bad, dim) and number is
compared with the evidence it shows. Where the fixture's evidence has no such row (its run is
safe, every certificate is as pinned, no run was falsified), the evidence is changed with
``dataclasses.replace`` and the section is drawn again.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path
from typing import Any

import pytest
from _report_support import Cell, classes_of, page_problems, parse, section_rows

from edsr.properties import PROPERTIES, PropertyResult, run_uub_bound, speed_error_uub
from report import draw, evidence, page
from report.html import esc, num
from report.page import SECTIONS
from report.profiles import Profile
from report.verdict import overall

FIGURES = ("paths", "states", "barriers", "speed_errors", "events", "margins", "worst_case",
           "campaign", "audit_timeline")
#: The smallest PNG :func:`report.html.figure` accepts (it reads the size from IHDR).
PNG = b"\x89PNG\r\n\x1a\n" + b"\0\0\0\rIHDR" + struct.pack(">II", 1, 1)


@pytest.fixture
def no_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """Sections drawn again without their figures (the rows are what is compared)."""
    for name in FIGURES:
        monkeypatch.setattr(draw, name, lambda *_a, **_k: PNG)


def _page(directory: Path) -> str:
    return (directory / "index.html").read_text(encoding="utf-8")


def _cls(cell: Cell) -> str:
    found = cell.classes & {"good", "bad", "dim"}
    assert len(found) == 1, cell
    return next(iter(found))


def _order(margin: float) -> float:   # the worst case: NaN below everything, then the first
    return -math.inf if math.isnan(margin) else margin


# --------------------------------------------------------------------------- properties


def test_property_evidence_is_what_the_cases_give(edsr_report, edsr_report_cases) -> None:
    """Each property's held, vacuous and violated counts, margins and worst case, recomputed
    from :func:`property_tests.runs.results` on the report's cases."""
    from property_tests.runs import results

    ev, _ = edsr_report
    cases = edsr_report_cases
    assert len(cases) == ev.profile.property_cases
    verdicts = [results(c, ev.controller) for c in cases]
    assert [p.name for p in ev.properties] == list(PROPERTIES)
    for p in ev.properties:
        mine = [v[p.name] for v in verdicts]
        k = min(range(len(cases)), key=lambda i: (_order(mine[i].margin), i))
        assert p.cases == len(cases)
        assert p.held == sum(r.held for r in mine), p.name
        assert p.vacuous == sum(r.held and r.vacuous for r in mine), p.name
        assert p.violated == sum(not r.held for r in mine), p.name
        assert p.margins == tuple(r.margin for r in mine), p.name
        assert p.worst == mine[k] and p.worst_case == cases[k], p.name
    # the fixture has teeth: something was violated, and the margins are not all equal
    assert any(p.violated for p in ev.properties)
    assert any(len(set(p.margins)) > 1 for p in ev.properties)


def _result(name: str, held: bool, margin: float, vacuous: bool = False) -> PropertyResult:
    return PropertyResult(name=name, held=held, margin=margin, vacuous=vacuous,
                          first_violation_t=None if held else 1.0, detail=f"m={margin}")


def test_gather_properties_counts_vacuous_holds_and_takes_nan_as_the_worst(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """On verdicts made up to have every kind of case (the fixture's has no vacuous one):
    a checked hold, a vacuous hold, a violation and a NaN margin (diverged: the worst)."""
    import property_tests.runs

    table = [(True, 2.0, False), (True, math.inf, True), (False, -3.0, False),
             (False, math.nan, False)]
    cases = evidence.sample_cases(len(table), scenario_arg="paper_drivable", overrides=())
    made = {c: {n: _result(n, *row) for n in PROPERTIES} for c, row in zip(cases, table,
                                                                          strict=True)}
    monkeypatch.setattr(property_tests.runs, "results", lambda case, _controller: made[case])
    monkeypatch.setattr(evidence, "_record_case", lambda case, _controller, _path: case)
    rows = evidence.gather_properties(cases, "edsr", tmp_path)
    for p in rows:
        assert (p.cases, p.held, p.vacuous, p.violated) == (4, 2, 1, 2), p.name
        assert p.worst_case == cases[3] and math.isnan(p.worst.margin), p.name
        assert p.worst_mcap == "properties/case003.mcap"


def test_each_property_row_is_its_evidence(edsr_report) -> None:
    ev, directory = edsr_report
    rows = section_rows(_page(directory), "properties")
    assert [r[0].text for r in rows] == [p.name for p in ev.properties]
    for p, row in zip(ev.properties, rows, strict=True):
        verdict, margin, first = row[1], row[2], row[4]
        if p.violated:
            assert (_cls(verdict), verdict.text) == ("bad", f"{p.violated}/{p.cases} violated")
        elif p.vacuous:
            assert _cls(verdict) == "dim" and verdict.text.startswith(f"{p.held}/{p.cases}")
        else:
            assert (_cls(verdict), verdict.text) == ("good", f"{p.held}/{p.cases} held")
        assert margin.text == num(p.worst.margin), p.name
        t = p.worst.first_violation_t
        assert first.text == ("-" if t is None else f"{t:.3f}"), p.name
    assert {_cls(r[1]) for r in rows} >= {"good", "bad"}  # both kinds are on this page
    assert any(p.worst.margin not in (0.0, math.inf) for p in ev.properties)


def test_the_uub_worst_case_is_drawn_with_its_own_bound(edsr_report, no_figures,
                                                        monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """The speed_error_uub worst case was drawn against the main run's t_settle and B (2.76 s
    for paper_drivable) instead of its own (its initial speeds differ)."""
    ev, _ = edsr_report
    drawn: dict[str, Any] = {}

    def worst_case(prop: str, traj: Any, uub: Any) -> bytes:
        drawn[prop] = (traj, uub)
        return PNG

    monkeypatch.setattr(draw, "worst_case", worst_case)
    page._properties(ev)
    p = next(p for p in ev.properties if p.name == "speed_error_uub")
    traj, uub = drawn["speed_error_uub"]
    assert traj is p.worst_trajectory
    assert uub == run_uub_bound(p.worst_trajectory, signal="compensator")
    assert uub.t_settle_s != ev.run.uub.t_settle_s  # the fixture tells the two apart
    # the bound drawn is the one the property judged the case by
    assert PROPERTIES["speed_error_uub"](traj) == speed_error_uub(traj, signal="compensator")
    assert p.worst.held and f"after {uub.t_settle_s:.2f}s" in p.worst.detail


def test_a_diverged_case_is_drawn_in_the_margins_figure(monkeypatch: pytest.MonkeyPatch) -> None:
    """Margins -inf and NaN (diverged runs, violated) were mapped to NaN and not drawn, while
    the table said "4/4 violated, -inf"; they are red marks at the left edge, counted."""
    seen: list[Any] = []
    png = draw._png

    def keep(fig: Any) -> bytes:
        ax = fig.axes[0]
        seen.append(([(line.get_xdata(), line.get_color(), line.get_marker())
                      for line in ax.lines], [t.get_text() for t in ax.texts], ax.get_xlim()))
        return png(fig)

    monkeypatch.setattr(draw, "_png", keep)
    draw.margins(["fi", "uub"], [[1.0, -math.inf, math.nan], [0.5, math.inf]])
    lines, texts, (left, _) = seen[0]
    red = [float(x) for xs, color, marker in lines if color == "red" and marker == "x"
           for x in xs]
    green = [float(x) for xs, color, marker in lines if color == "tab:green" for x in xs]
    assert red == [left, left] and left < 0, red
    assert sorted(green) == [0.5, 1.0]
    assert "2 diverged (-inf/nan)" in texts and "1 vacuous (inf)" in texts


def test_misreported_solves_are_drawn_in_their_own_legended_colour(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Until 2026-12-25 the events figure drew every status outside STATUS_COLORS in red: a
    ``misreported_infeasible`` or ``misreported_optimal`` solve (a verdict edsr.qp.checks
    contradicted) looked like a true ``infeasible`` one. Each status is now one colour on the
    QP status row, the legend entry of that status has it, and the misreported ones share
    none with a true failure or a usable solve."""
    from matplotlib.colors import to_rgba

    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("safe", ["sim.t_final_s=0.3"]), "edsr", seed=0)
    fired = [k for k, f in enumerate(traj.triggered) if f]
    plan = ["infeasible", "misreported_infeasible", "misreported_optimal", "max_iter",
            "optimal_inaccurate"]
    assert len(fired) > len(plan)
    st = list(traj.qp_status)
    for k, status in zip(fired[1:], plan, strict=False):
        st[k] = status
    run = dataclasses.replace(traj, qp_status=tuple(st))
    seen: list[Any] = []
    png = draw._png

    def keep(fig: Any) -> bytes:
        ax = fig.axes[0]
        marks: dict[str, set[tuple[float, ...]]] = {}
        for line in ax.lines:
            if line.get_marker() == "s":   # the QP status row
                (t,), (y,) = line.get_xdata(), line.get_ydata()
                assert y == 0
                k = list(run.sample_t).index(t)
                marks.setdefault(run.qp_status[k], set()).add(to_rgba(line.get_color()))
        legend = ax.get_legend()
        named = {t.get_text(): to_rgba(h.get_color())
                 for t, h in zip(legend.get_texts(), legend.legend_handles, strict=True)}
        seen.append((marks, named))
        return png(fig)

    monkeypatch.setattr(draw, "_png", keep)
    draw.events(run)
    marks, named = seen[0]
    assert set(plan) | {"optimal"} <= set(marks), marks
    for status, colours in marks.items():
        assert len(colours) == 1, (status, colours)
        assert named[status] == next(iter(colours)), (status, named)  # the legend names it
    failure = {named[s] for s in ("infeasible", "max_iter")}
    usable = {named[s] for s in ("optimal", "optimal_inaccurate")}
    for status in ("misreported_infeasible", "misreported_optimal"):
        assert named[status] not in failure | usable, (status, named)


# --------------------------------------------------------------------------- the other sections


def test_the_header_is_coloured_by_the_overall_verdict(edsr_report, no_figures) -> None:
    ev, directory = edsr_report
    assert overall(ev) == "unsafe"
    assert f"v-{overall(ev)}" in classes_of(_page(directory), "verdict")
    props = tuple(dataclasses.replace(p, held=p.cases) for p in ev.properties)
    calm = dataclasses.replace(ev, properties=props, campaign=dataclasses.replace(
        ev.campaign, result=dataclasses.replace(ev.campaign.result, falsified_runs=0)))
    assert overall(calm) == "not_established"   # the audit still fails
    assert "v-not_established" in classes_of(page._header(calm), "verdict")


def _barrier_rows(text: str, traj: Any) -> None:
    bars = traj.barriers()
    rows = section_rows(text, "run")
    assert [r[0].text for r in rows] == [draw.label(k) for k in draw.barrier_names(traj)]
    for k, row in zip(draw.barrier_names(traj), rows, strict=True):
        lo = float(bars[k].min())
        assert row[1].text == num(lo), k
        assert _cls(row[1]) == ("good" if lo >= 0 else "bad"), k


def test_each_run_row_is_the_barriers_minimum(edsr_report, no_figures) -> None:
    ev, directory = edsr_report
    _barrier_rows(_page(directory), ev.run.trajectory)
    # the fixture's run is safe: draw the section again on a run that leaves the safe set
    fi = next(p for p in ev.properties if p.name == "forward_invariance")
    unsafe = dataclasses.replace(ev, run=dataclasses.replace(ev.run,
                                                             trajectory=fi.worst_trajectory))
    text = page._run(unsafe)
    _barrier_rows(text, fi.worst_trajectory)
    assert "bad" in {_cls(r[1]) for r in section_rows(text, "run")}


def test_each_audit_row_is_its_check(edsr_report) -> None:
    """A check held only vacuously was "held (vacuous)" in green, where the properties show a
    vacuous hold in grey."""
    ev, directory = edsr_report
    a = ev.audit
    checks = [c for g in (a.hypotheses, a.proof_conditions, a.conclusions, a.implementation)
              for c in g]
    rows = section_rows(_page(directory), "audit")
    assert [r[1].text for r in rows] == [c.name for c in checks]
    for c, row in zip(checks, rows, strict=True):
        want = (("dim", "held (vacuous)") if c.vacuous else ("good", "held")) if c.held \
            else ("bad", "violated")
        assert (_cls(row[2]), row[2].text) == want, c.name
        t = c.first_violation_t
        assert row[3].text == ("-" if t is None else f"{t:.3f}"), c.name
    assert {_cls(r[2]) for r in rows} == {"good", "bad", "dim"}  # all three on this page


def test_each_certificate_row_says_whether_it_is_as_pinned(edsr_report) -> None:
    ev, directory = edsr_report
    rows = section_rows(_page(directory), "certificates")
    assert [r[0].text for r in rows] == [c["name"] for c in ev.claims]
    for c, row in zip(ev.claims, rows, strict=True):
        pinned = ev.claims_expected.get(c["name"])
        ok = pinned == (c["status"], c["kind"])
        assert (_cls(row[-1]), row[-1].text == "as pinned") == (("good", True) if ok
                                                                 else ("bad", False)), c["name"]
        st = c["status"]
        assert row[2].text == st
        assert _cls(row[2]) == {"verified": "good", "refuted": "bad"}.get(st, "dim")
    # the fixture's claims are all as pinned: move one pin, drop another
    first, second = ev.claims[0]["name"], ev.claims[1]["name"]
    moved = {k: v for k, v in ev.claims_expected.items() if k != second}
    moved[first] = ("refuted", "refutation")
    rows = section_rows(page._certificates(dataclasses.replace(ev, claims_expected=moved)),
                        "certificates")
    assert (_cls(rows[0][-1]), rows[0][-1].text) == ("bad", "pinned refuted/refutation")
    assert (_cls(rows[1][-1]), rows[1][-1].text) == ("bad", "not pinned")
    assert {_cls(r[-1]) for r in rows[2:]} == {"good"}


def test_each_falsification_row_is_its_run(edsr_report, no_figures) -> None:
    ev, _ = edsr_report
    res = ev.campaign.result
    hit = dataclasses.replace(res.run_results[0], falsified=True, sims_to_falsify=3,
                              best_robustness=-0.25)
    campaign = dataclasses.replace(ev.campaign, result=dataclasses.replace(
        res, run_results=(hit, *res.run_results[1:])))
    rows = section_rows(page._falsification(dataclasses.replace(ev, campaign=campaign)),
                        "falsification")
    for r, row in zip(campaign.result.run_results, rows, strict=True):
        assert row[0].text == str(r.run) and row[1].text == str(r.sims)
        want = ("bad", f"falsified at simulation {r.sims_to_falsify}") if r.falsified \
            else ("good", "not falsified")
        assert (_cls(row[2]), row[2].text) == want
        assert row[3].text == num(r.best_robustness)
    assert rows[0][3].text == "-0.25"


# --------------------------------------------------------------------------- escaping


def test_a_scenario_name_is_shown_as_text_not_markup(edsr_report, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """``--set name=<script>x</script>&``: the page shows the name and runs nothing (the
    certificates, which do not depend on the scenario, are the fixture's)."""
    from report import gather, write_report

    ev, _ = edsr_report
    monkeypatch.setattr(evidence, "gather_claims", lambda: (ev.claims, ev.claims_expected))
    name = "<script>x</script>&"
    small = Profile(name="tiny", property_cases=1, campaign_runs=1, campaign_budget=1)
    mine = gather("paper_drivable", controller="edsr", profile=small, out=tmp_path,
                  overrides=(f"name={name}",))
    assert mine.scenario.name == name
    text = write_report(mine, tmp_path).read_text(encoding="utf-8")
    doc = parse(text)
    assert "script" not in doc.tags
    assert f"edsr report: edsr on {name}" in "".join(doc.text)
    assert page_problems(tmp_path / "index.html", SECTIONS) == []


def test_the_parser_sees_unescaped_markup() -> None:
    """Negative control of the check above: markup that is not escaped is seen as markup."""
    assert "script" in parse("<p><script>x</script></p>").tags
    assert "script" not in parse(f"<p>{esc('<script>x</script>&')}</p>").tags


def test_the_run_paragraph_names_misreported_solves(tmp_path: Path) -> None:
    """Until 2026-12-25 the page's run paragraph said "N QP solves, M infeasible" only: the
    solves a solver misreported (``misreported_*``, counted by qp_failures, not by
    qp_infeasible) were not mentioned; they are now, as in ``edsr simulate``'s summary."""
    from types import SimpleNamespace

    from edsr.scenario import load_scenario
    from edsr.trajectory import summary
    from report.evidence import gather_run
    from report.page import _run

    run = gather_run(load_scenario("safe", ["sim.t_final_s=0.3"]), "safe",
                     ["sim.t_final_s=0.3"], "edsr", 0, tmp_path)
    page = _run(SimpleNamespace(run=run))  # type: ignore[arg-type]
    assert f"{run.summary['qp_solves']} QP solves, 0 infeasible, min barrier" in page
    traj = run.trajectory
    st = list(traj.qp_status)
    st[1], st[2] = "misreported_infeasible", "infeasible"
    bad = dataclasses.replace(traj, qp_status=tuple(st))
    page = _run(SimpleNamespace(run=dataclasses.replace(run, trajectory=bad,
                                                        summary=summary(bad))))
    assert "1 infeasible, 2 unusable (1 infeasible, 1 misreported_infeasible), min" in page


def test_a_falsification_run_whose_every_simulation_failed_is_not_a_green_pass(
        edsr_report, no_figures) -> None:
    """A run whose every simulation failed (no robustness) was a green "not falsified" with
    best robustness nan, and the heading called its point "the least robust point"; each row
    now gives its failed count, and a run that searched nothing is red "no simulation ran"."""
    ev, _ = edsr_report
    res = ev.campaign.result
    first, *rest = res.run_results
    dead = dataclasses.replace(first, failed_sims=first.sims, best_robustness=math.nan,
                               first_error="RuntimeError: planted")
    some = [dataclasses.replace(r, failed_sims=1) for r in rest]
    result = dataclasses.replace(res, run_results=(dead, *some),
                                 failed_sims=first.sims + len(some),
                                 first_error="RuntimeError: planted")
    ev = dataclasses.replace(ev, campaign=dataclasses.replace(ev.campaign, result=result))
    text = page._falsification(ev)
    rows = section_rows(text, "falsification")
    assert (_cls(rows[0][2]), rows[0][2].text) == ("bad", f"no simulation ran ({first.sims} "
                                                          "failed)")
    assert [r[2].text for r in rows[1:]] == ["not falsified"] * len(some)
    assert [r[4].text for r in rows] == [str(first.sims)] + ["1"] * len(some)  # failed
    assert "first error: RuntimeError: planted" in "".join(parse(text).text)
    # every simulation of every run failed: the drawn point is no least robust point
    every = dataclasses.replace(result, run_results=tuple(
        dataclasses.replace(r, failed_sims=r.sims, best_robustness=math.nan)
        for r in result.run_results), failed_sims=result.sims_total)
    text = page._falsification(dataclasses.replace(ev, campaign=dataclasses.replace(
        ev.campaign, result=every, best_robustness=math.nan)))
    said = "".join(parse(text).text)
    assert "least robust point" not in said and "every simulation failed" in said


def test_a_disagreeing_cross_check_is_red(edsr_report) -> None:
    """``cross_check = disagrees`` (``edsr certify`` exits 1) was plain text in the row."""
    ev, _ = edsr_report
    claims = (ev.claims[0] | {"cross_check": "disagrees"}, *ev.claims[1:])
    rows = section_rows(page._certificates(dataclasses.replace(ev, claims=claims)),
                        "certificates")
    assert (_cls(rows[0][4]), rows[0][4].text) == ("bad", "disagrees")
    assert all("bad" not in r[4].classes for r in rows[1:])


def test_the_run_table_states_each_barriers_unit(edsr_report, no_figures) -> None:
    """The minima of eq4 (dimensionless), eq3 (m) and eq2 (m/s) were in one "min" column with
    no unit."""
    ev, _ = edsr_report
    rows = section_rows(page._run(ev), "run")
    units = {r[0].text: r[2].text for r in rows}
    assert units["b_B-H"] == "1 (dimensionless)"
    assert units["lane_lo_A"] == "m" and units["v_max_B"] == "m/s"
    assert len(units) == len(rows) and set(units.values()) == {"1 (dimensionless)", "m", "m/s"}


def _captions(text: str) -> list[str]:
    import re

    return [parse(c).text[0] if parse(c).text else "" for c in
            re.findall(r"<figcaption>(.*?)</figcaption>", text, flags=re.S)]


def test_a_run_that_ends_before_t_settle_says_its_uub_window_is_empty(edsr_report,
                                                                      no_figures) -> None:
    """The fixture's run ends (qp_infeasible, 1.75 s) before t_settle (2.68 s): the caption
    gave the bound "from t_settle = 2.68 s" and the figure shaded an empty window, with nothing
    saying the run never reached it (the audit says uub held only vacuously)."""
    ev, _ = edsr_report
    traj = ev.run.trajectory
    assert traj.t_end < ev.run.uub.t_settle_s
    said = " ".join(_captions(page._run(ev)))
    assert ("on this run the bound held only vacuously, nothing was checked (vacuous: run "
            f"qp_infeasible at t_end={traj.t_end:.3f}s before t_settle="
            f"{ev.run.uub.t_settle_s:.3f}s)") in said, said
    # a run that reaches t_settle: the worst UUB case of the sample (5 s)
    uub = next(p for p in ev.properties if p.name == "speed_error_uub")
    bound = run_uub_bound(uub.worst_trajectory, signal="compensator")
    assert uub.worst_trajectory.t_end > bound.t_settle_s
    later = dataclasses.replace(ev, run=dataclasses.replace(
        ev.run, trajectory=uub.worst_trajectory, uub=bound))
    assert "nothing was checked" not in " ".join(_captions(page._run(later)))


def test_a_stop_a_misreport_may_have_caused_is_said_as_edsr_simulate_says_it(
        tmp_path: Path) -> None:
    """``edsr simulate`` adds :func:`edsr.trajectory.misreport_note` to a qp_infeasible stop
    with misreported solves (the stop may be a solver defect); the page's run paragraph did
    not."""
    from types import SimpleNamespace

    from edsr.scenario import load_scenario
    from edsr.trajectory import Termination, misreport_note, summary
    from report.evidence import gather_run

    run = gather_run(load_scenario("safe", ["sim.t_final_s=0.3"]), "safe",
                     ["sim.t_final_s=0.3"], "edsr", 0, tmp_path)
    st = list(run.trajectory.qp_status)
    st[-1] = "misreported_infeasible"
    bad = dataclasses.replace(run.trajectory, qp_status=tuple(st),
                              termination=Termination.QP_INFEASIBLE)
    s = summary(bad)
    assert misreport_note(s)
    with pytest.MonkeyPatch.context() as mp:
        for name in FIGURES:
            mp.setattr(draw, name, lambda *_a, **_k: PNG)
        text = page._run(SimpleNamespace(run=dataclasses.replace(run, trajectory=bad,
                                                                 summary=s)))
    assert esc(misreport_note(s)) in text
