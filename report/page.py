"""The ``edsr report`` page: one self-contained HTML file from a :class:`report.Evidence`.

Sections (their ``id`` in brackets): the header with the verdict, versions, the scenario's
difference from the paper's and the commands (``header``), the run (``run``), the properties
on a generated sample (``properties``), the falsification campaign (``falsification``), the
certificates of Theorem 1's proof (``certificates``), the audit of the run (``audit``) and the
files the page links (``files``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from edsr.barriers import barrier_unit
from edsr.figures import drawable
from edsr.properties import CLAIMED_UUB_SIGNAL, MARGIN_UNITS, PROPERTIES, run_uub_bound
from edsr.run_margins import barrier_minima
from edsr.trajectory import (
    BACKUP_LABELS,
    Termination,
    Trajectory,
    misreport_note,
    unsafe_intervals,
    unusable_note,
)
from falsification.campaign import all_failed
from verification.audit import AuditVerdict
from verification.crosscheck import CrossCheck
from verification.status import Status

from . import draw
from .evidence import Evidence
from .html import (
    PAGE_NAME,
    code,
    esc,
    figure,
    legend,
    link,
    num,
    status,
    table,
    versions,
    write_page,
)
from .verdict import HEADLINES, OVERALL_MEANING, lowest, overall, run_verdict, sentence

PROPERTY_WORDS = (
    ("held", "the property's check passed on that case (margin >= 0)"),
    ("violated", "it failed on that case (margin < 0); first violation: when, on the worst case"),
    ("vacuously", "held with nothing to check (a run that ended before t_settle, a bound no run "
                  "inside the speed box can break): grey, not a checked pass"),
    ("worst margin", "the smallest margin over the cases, in the margin unit column's unit; its "
                     "case is drawn and recorded below"),
)
FALSIFICATION_WORDS = (
    ("FR", "falsification rate: the fraction of the independent runs that found a "
           "counterexample within their budget of simulations"),
    ("robustness", "the objective's value on one simulation; negative = a counterexample"),
    ("not falsified", "the run spent its whole budget without a negative robustness: no "
                      "counterexample found, which is not a proof of safety"),
    ("falsified at simulation N", "the run's N-th simulation was a counterexample, recorded "
                                  "under falsify/"),
)
PINNED_WORDS = (
    ("as pinned", "the claim's status and kind are those recorded in "
                  "verification.expected.EXPECTED: a refuted claim that is as pinned is a known "
                  "gap of the paper's proof (docs/FINDINGS.md), not a new finding; 'pinned X/Y' "
                  "in red: the certificate changed"),
)
AUDIT_WORDS = (
    ("held", "the check held at every sample of the run"),
    ("violated", "it failed; first violation: the first time it did"),
    ("held (vacuous)", "nothing to check on this run (e.g. it ended before t_settle): grey, not "
                       "a checked pass"),
)

SECTIONS = ("header", "run", "properties", "falsification", "certificates", "audit", "files")


def scenario_diff(ev: Evidence) -> list[tuple[str, Any, Any]]:
    """``(section.field, paper value, this scenario's value)`` for every field that differs."""
    mine, paper = ev.scenario.to_dict(), ev.paper.to_dict()
    rows = []
    for sec, fields in mine.items():
        if not isinstance(fields, dict):
            continue
        for name, value in fields.items():
            if paper[sec].get(name) != value:
                rows.append((f"{sec}.{name}", paper[sec].get(name), value))
    return rows


def _header(ev: Evidence) -> str:
    diff = scenario_diff(ev)
    diff_html = (table(("field", "paper (scenarios/paper.toml)", ev.scenario.name),
                       [(code(k), code(repr(a)), code(repr(b))) for k, a, b in diff])
                 if diff else "<p>Identical to the paper's Section IV scenario.</p>")
    vers = table(("component", "version"), [(esc(k), code(v)) for k, v in versions().items()])
    cmds = "\n".join(f"# {k}\n{v}" for k, v in ev.commands.items())
    nav = " ".join(link(f"#{s}", s) for s in SECTIONS[1:])
    wall = ", ".join(f"{k} {v:.1f} s" for k, v in ev.wall_s.items())
    return (f'<header id="header"><h1>edsr report: {esc(ev.controller)} on '
            f"{esc(ev.scenario.name)}</h1>"
            f'<p class="verdict v-{overall(ev)}" id="verdict">{esc(sentence(ev))}</p>'
            f"<nav>{nav}</nav>"
            + legend((w, f"the sentence's '{h}': {OVERALL_MEANING[w]}")
                     for w, h in HEADLINES.items()) +
            f"<p>Profile <b>{esc(ev.profile.name)}</b>: {ev.profile.property_cases} generated "
            f"property cases, a campaign of {ev.profile.campaign_runs} runs x "
            f"{ev.profile.campaign_budget} simulations ({esc(ev.profile.optimizer)} search on "
            f"space {esc(ev.profile.space)}); seed {ev.seed}. Time spent: {esc(wall)}.</p>"
            f"<h3>The scenario against the paper's defaults</h3>{diff_html}"
            "<h3>Reproduce every number on this page</h3>"
            "<p>Run from this page's directory (paths are relative to it); each section names "
            f"its command.</p><pre>{esc(cmds)}</pre>"
            f"<h3>Versions</h3>{vers}</header>")


#: What each level of ``qp.on_infeasible = backup`` applied (docs/REPAIR.md, "The backup law").
BACKUP_WORDS = {"soft_H": "level 1, H's rows soft",
                "soft_pairs": "level 2, every pair row soft",
                "held": "neither level usable: the last input held",
                "held_misreported": "the last input held, a level's solver verdict "
                                    "contradicted by edsr.qp.checks"}
if tuple(BACKUP_WORDS) != BACKUP_LABELS[1:]:   # a backup level added without its words
    raise AssertionError(f"BACKUP_WORDS {tuple(BACKUP_WORDS)} != {BACKUP_LABELS[1:]}")
#: Terminations after which the run's barriers cover the whole run asked for: "safe" in green.
#: Any other (eq20 stopped it, a signal interrupted it) is safe only up to where it stopped.
WHOLE_RUN = (Termination.COMPLETED.value, Termination.HORIZON.value)


def worst_barrier(traj: Trajectory) -> str:
    """The barrier with the smallest minimum over the run (a NaN one first)."""
    return lowest(barrier_minima(traj))


def fallback_note(traj: Trajectory) -> str:
    """What the run did on an unusable eq20 (``qp.on_infeasible``) and, for ``backup``, which
    of its levels ran how often (the run file's per-sample ``qp_backup``)."""
    mode = traj.scenario.qp.on_infeasible
    head = f"On an unusable eq20 (qp.on_infeasible = {mode}"
    if mode == "terminate":
        return f"{head}): the run stops there."
    if mode == "hold":
        return f"{head}): the last input is held; {traj.qp_failures} times on this run."
    if mode == "brake":
        return f"{head}): u^s = u_min, phi = 0 applied; {traj.qp_failures} times on this run."
    ran = traj.qp_backup_counts
    if not ran:
        return f"{head}, docs/REPAIR.md): the backup never ran."
    levels = ", ".join(f"{ran[b]} {b} ({BACKUP_WORDS[b]})" for b in BACKUP_WORDS if b in ran)
    return f"{head}, docs/REPAIR.md): the backup ran at {sum(ran.values())} samples: {levels}."


def _run(ev: Evidence) -> str:
    s, traj = ev.run.summary, ev.run.trajectory
    bars = traj.barriers()
    rows = [(code(draw.label(k)), status(float(bars[k].min()) >= 0, num(float(bars[k].min())),
                                         num(float(bars[k].min()))), esc(barrier_unit(k)),
             esc(", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in unsafe_intervals(traj.t, bars[k]))))
            for k in draw.barrier_names(traj)]
    ub = ev.run.uub
    # a run that ends before t_settle (or a bound that is not finite) checks nothing of the
    # UUB: the registry's speed_error_uub says so, as the audit does
    uub_check = PROPERTIES["speed_error_uub"](traj)
    empty = (f"; on this run the bound held only vacuously, nothing was checked "
             f"({uub_check.detail})" if uub_check.vacuous else "")
    note = misreport_note(s)
    term = s["termination"]
    if run_verdict(ev) == "safe" and term not in WHOLE_RUN:   # safe only up to the stop
        said = f'<span class="dim">{esc(f"safe until it stopped early ({term})")}</span>'
    else:
        said = status(run_verdict(ev) == "safe", "safe", "UNSAFE")
    worst = worst_barrier(traj)
    return (f'<section id="run"><h2>The run</h2>'
            f"<p>{said}: "
            f"{esc(term)} at t = {s['t_end']:.3f} s ({esc(Termination(term).message)}), "
            f"{s['steps']} samples, "
            f"{s['qp_solves']} QP solves, {s['qp_infeasible']} infeasible"
            f"{esc(unusable_note(s))}, min barrier {esc(draw.label(worst))} = "
            f"{num(s['min_barrier'])} {esc(draw.unit_after(worst))}. "
            f"{esc(fallback_note(traj))} Recorded as {link(ev.run.mcap)} "
            f"(<code>edsr replay {esc(ev.run.mcap)}</code> re-simulates it bit-exactly).</p>"
            + (f'<p class="bad">{esc(note)}</p>' if note else "") +
            f"<pre>{esc(ev.run.command)}</pre>"
            + figure(draw.paths(traj), alt="paths of A, B, H and U in the road plane",
                     caption="Paths of the four vehicles; dashed: the lane divider.")
            + figure(draw.states(traj), alt="lateral position and speed over time")
            + figure(draw.barriers(traj), alt="every barrier over time, unsafe intervals "
                                              "shaded", caption="b_i-j: CAV i's eq4 ellipse "
                                                                "around j; lane_*: eq3; v_*: "
                                                                "eq2. Red: b < 0.")
            + figure(draw.speed_errors(traj, ub), alt="speed errors against the UUB bound",
                     caption=esc(f"UUB bound B = {[round(b, 3) for b in ub.bound_mps]} m/s "
                                 f"from t_settle = {ub.t_settle_s:.2f} s: {ub.rationale}"
                                 f"{empty}."))
            + figure(draw.events(traj), alt="trigger events and QP status")
            + table(("barrier", "min", "unit", "unsafe intervals [s]"), rows)
            + "</section>")


def margin_unit(p: Any) -> str:
    """The unit of a property's worst margin: :data:`edsr.properties.MARGIN_UNITS`, and for
    ``forward_invariance`` that of the barrier that set it on the worst case."""
    if p.name == "forward_invariance":
        worst = worst_barrier(p.worst_trajectory)
        return f"{barrier_unit(worst)}, of {draw.label(worst)}"
    return MARGIN_UNITS[p.name]


def _short_unit(p: Any) -> str:
    """A margin unit short enough for the margins figure's row labels."""
    if p.name == "forward_invariance":   # each case's own worst barrier: any of the three
        return "b_ij: 1, lane: m, v: m/s"
    head = re.split(r" \(|:", MARGIN_UNITS[p.name])[0]
    return "dimensionless" if head == "1" else head


def _properties(ev: Evidence) -> str:
    props = ev.properties
    n = props[0].cases if props else 0
    # BASE's hold, or the controller's own (edsr_repaired forces backup): as the cases ran
    fallback = props[0].worst_trajectory.scenario.qp.on_infeasible if props else "hold"
    rows = []
    for p in props:
        t = p.worst.first_violation_t
        if p.violated == 0 and p.vacuous:   # nothing (or not all) was checked: not green
            held = (f"{p.held}/{p.cases} held, {p.vacuous} of them vacuously (nothing to "
                    "check)")
            verdict = f'<span class="dim">{esc(held)}</span>'   # grey: not a checked pass
        else:
            verdict = status(p.violated == 0, f"{p.held}/{p.cases} held",
                             f"{p.violated}/{p.cases} violated")
        rows.append((code(p.name), verdict,
                     num(p.worst.margin), esc(margin_unit(p)), "-" if t is None else f"{t:.3f}",
                     esc(p.worst.detail)))
    parts = [f'<section id="properties"><h2>Properties on {n} generated cases</h2>'
             f"<p>Cases drawn (derandomized) from <code>property_tests.strategies.cases()</code> "
             f"on {esc(ev.scenario_arg)} with the property suite's base settings "
             f"(qp.on_infeasible={esc(fallback)}, no stop at the lane change, 5 s), each "
             "judged by <code>edsr.properties</code>.</p>",
             table(("property", "verdict", "worst margin", "margin unit",
                    "first violation [s]", "worst case"), rows),
             legend(PROPERTY_WORDS),
             figure(draw.margins([f"{p.name} [{_short_unit(p)}]" for p in props],
                                 [p.margins for p in props]),
                    alt="margins of every property on every case, each in its own unit",
                    caption="Each row in its property's unit (the table's margin unit): "
                            "compare margins of one property only; < 0 is violated.")]
    for p in props:
        parts.append(f'<h3 id="worst-{esc(p.name)}">{esc(p.name)}: worst case</h3>'
                     f"<p>{esc(p.worst.detail)}. Recorded as {link(p.worst_mcap)}; "
                     "re-run with:</p>"
                     f"<pre>{esc(p.worst_command)}</pre>")
        # the worst case's own bound and t_settle (its initial speeds are drawn, its
        # sampling mismatch is its own), as the registry's speed_error_uub judged it, not
        # the report's run's
        uub = run_uub_bound(p.worst_trajectory, signal=CLAIMED_UUB_SIGNAL)
        parts.append(figure(draw.worst_case(p.name, p.worst_trajectory, uub),
                            alt=f"{p.name} on its worst case"))
    parts.append("</section>")
    return "".join(parts)


def _run_verdict(r: Any) -> str:
    """A campaign run's verdict; one whose every simulation failed searched nothing (red, as
    ``edsr falsify`` exits 3 when every simulation of the campaign failed), not a green "not
    falsified"."""
    if not r.falsified and r.failed_sims >= r.sims:
        return status(False, "", f"no simulation ran ({r.failed_sims} failed)")
    return status(not r.falsified, "not falsified",
                  f"falsified at simulation {r.sims_to_falsify}")


def _falsification(ev: Evidence) -> str:
    c = ev.campaign
    res = c.result
    rows = [(str(r.run), str(r.sims), _run_verdict(r), num(r.best_robustness),
             str(r.failed_sims),
             link(f"falsify/{Path(r.counterexample).name}") if r.counterexample else "-")
            for r in res.run_results]
    if c.best_is_counterexample:
        what = "best counterexample"
    elif all_failed(res):   # no robustness anywhere: the point is no least robust one
        what = ("point of a failed simulation (every simulation failed: no robustness, so "
                "neither a counterexample nor the closest point to one)")
    else:
        what = "least robust point (no run was falsified: not a counterexample)"
    mean = "-" if res.sims_mean is None else f"{res.sims_mean:.3g}"
    best = worst_barrier(c.best_trajectory)
    safety = res.objective == "safety"   # the objective is the run's safety margin
    safety_unit = (": a run's robustness is its smallest barrier value "
                   "(edsr.run_margins.safety_margin), in that barrier's unit" if safety else "")
    unit = f" (min {esc(draw.label(best))}, {esc(draw.unit_words(best))})" if safety else ""
    error = (f' <span class="bad">first error: {esc(res.first_error)}</span>'
             if res.failed_sims and res.first_error else "")
    return (f'<section id="falsification"><h2>Falsification</h2>'
            f"<p>FR = {res.falsified_runs}/{res.runs} = {res.falsification_rate:.2f}; "
            f"simulations to falsify: mean {mean}; best robustness "
            f"{num(res.best_robustness)}; {res.sims_total} simulations, {res.failed_sims} "
            f"failed.{error} Objective <code>{esc(res.objective)}</code> (negative = "
            f"falsified){safety_unit}.</p>"
            f"<pre>{esc(c.command)}</pre>"
            + figure(draw.campaign(c.robustness, objective=res.objective),
                     alt="robustness against simulations for each run")
            + table(("run", "simulations", "verdict", "best robustness", "failed",
                     "counterexample"), rows)
            + legend(FALSIFICATION_WORDS)
            + f"<h3>The {esc(what)}: run {c.best_run}, robustness {num(c.best_robustness)}"
            f"{unit}</h3>"
            f"<p>{link(c.best_mcap)} (<code>edsr replay {esc(c.best_mcap)}</code>).</p>"
            + figure(draw.barriers(c.best_trajectory, title=f"{what}: every barrier "
                                                             f"(run {c.best_run})"),
                     alt=f"barriers of the {what}")
            + "</section>")


def _certificates(ev: Evidence) -> str:
    has_cross = any("cross_check" in cl for cl in ev.claims)
    header = ["claim", "equation", "status", "kind", "pinned"]
    if has_cross:
        header.insert(4, "cross_check")
    rows = []
    for cl in ev.claims:
        pinned = ev.claims_expected.get(cl["name"])
        ok = pinned == (cl["status"], cl["kind"])
        st = cl["status"]
        cls = "good" if st == "verified" else ("bad" if st == "refuted" else "dim")
        row = [code(cl["name"]), esc(cl["equation"]), f'<span class="{cls}">{esc(st)}</span>',
               esc(cl["kind"]),
               status(ok, "as pinned", f"pinned {pinned[0]}/{pinned[1]}" if pinned
                      else "not pinned")]
        if has_cross:   # disagrees: edsr certify exits 1
            cross = cl.get("cross_check")
            row.insert(4, "-" if cross is None else
                       status(False, "", cross) if cross == "disagrees" else esc(cross))
        rows.append(row)
    return (f'<section id="certificates"><h2>Certificates of Theorem 1\'s proof</h2>'
            f"<pre>{esc(ev.commands['certify'])}</pre>" + table(header, rows)
            + legend([(s.value, s.message) for s in Status]
                     + ([(c.value, c.message) for c in CrossCheck] if has_cross else [])
                     + list(PINNED_WORDS))
            + "</section>")


def _held(check: Any) -> str:
    """An audit check's verdict: a vacuous hold in grey, as in the properties' table (nothing
    was checked, so it is not a green pass)."""
    if check.held and check.vacuous:
        return '<span class="dim">held (vacuous)</span>'
    return status(check.held, "held", "violated")


def _audit(ev: Evidence) -> str:
    a = ev.audit
    groups = (("hypothesis", a.hypotheses), ("proof", a.proof_conditions),
              ("conclusion", a.conclusions), ("implementation", a.implementation))
    rows = [(esc(g), code(c.name), _held(c),
             "-" if c.first_violation_t is None else f"{c.first_violation_t:.3f}",
             esc(c.source), esc(c.detail)) for g, checks in groups for c in checks]
    notes = "".join(f"<p class=\"dim\">note: {esc(n)}</p>" for n in a.notes)
    violated = f" ({', '.join(a.violated)})" if a.violated else ""
    return (f'<section id="audit"><h2>Audit of the run</h2>'
            f"<p>Verdict <b>{esc(a.verdict)}</b>{esc(violated)}.</p>"
            f"<pre>{esc(ev.commands['audit'])}</pre>"
            + figure(draw.audit_timeline(groups, a.t_end),
                     alt="timeline of hypotheses and conclusions")
            + notes
            + table(("group", "check", "held", "first violation [s]", "source", "detail"),
                    rows)
            + legend([(v.value, v.message) for v in AuditVerdict] + list(AUDIT_WORDS))
            + "</section>")


def linked_files(ev: Evidence) -> list[str]:
    """Every file the page links (relative to the page)."""
    files = [ev.run.mcap, *sorted({p.worst_mcap for p in ev.properties})]
    files += [f"falsify/{Path(r.counterexample).name}" for r in ev.campaign.result.run_results
              if r.counterexample]
    if ev.campaign.best_mcap not in files:
        files.append(ev.campaign.best_mcap)
    return files


def _files(ev: Evidence, out: Path) -> str:
    rows = [(link(f), f"{(out / f).stat().st_size / 1024:.0f} KiB") for f in linked_files(ev)]
    return ('<section id="files"><h2>Files</h2><p>MCAP run files (Foxglove opens them; '
            "<code>edsr replay FILE</code> re-simulates each bit-exactly).</p>"
            + table(("file", "size"), rows) + "</section>")


def write_report(ev: Evidence, out: Path) -> Path:
    """Write ``out/index.html`` and return its path."""
    with drawable("the report's figures"):
        body = "".join((_header(ev), _run(ev), _properties(ev), _falsification(ev),
                        _certificates(ev), _audit(ev), _files(ev, out)))
    return write_page(out / PAGE_NAME, f"edsr report: {ev.controller} on {ev.scenario.name}",
                      body)
