"""The report's verdicts: one per part, an overall one, and the sentence at the top of the page.

Overall verdict:

``unsafe``
    a safety counterexample exists: the run left the safe set, forward invariance failed on a
    generated case, or the falsifier found a counterexample (objective ``safety``).
``not_established``
    no safety counterexample, but something the safety argument needs did not hold: a property
    failed on the sample, the audit of the run is not ``consistent``, a certificate is not as
    pinned or its cross-check disagrees (``edsr certify`` exits 1), or every simulation of the
    campaign failed, so it searched nothing (``edsr falsify`` exits 3). Until 2026-12-25 the
    last two were "consistent": the certificates did not count, and a campaign that ran no
    simulation "found no counterexample".
``consistent``
    every part held. This is evidence on the sampled cases, not a proof.
"""

from __future__ import annotations

import math
from typing import Any

from falsification.campaign import all_failed
from verification.audit import AuditVerdict

from .evidence import Evidence

#: Each overall verdict and what it means (the page's header explains the one it shows).
OVERALL_MEANING = {
    "unsafe": "a safety counterexample exists: the run left the safe set (a barrier < 0, or it "
              "diverged), forward invariance failed on a generated case, or the falsifier found "
              "a counterexample",
    "not_established": "no safety counterexample, but something the safety argument needs did "
                       "not hold: a property failed on the sample, the audit is not consistent, "
                       "a certificate is not as pinned or its cross-check disagrees, or every "
                       "simulation of the campaign failed",
    "consistent": "every part held: evidence on the sampled cases, not a proof",
}
OVERALL = tuple(OVERALL_MEANING)
#: How :func:`sentence` words each overall verdict.
HEADLINES = {"unsafe": "is UNSAFE", "not_established": "is NOT shown safe",
             "consistent": "showed no violation"}


def _fmt(v: float) -> str:
    return "inf" if v == math.inf else ("-inf" if v == -math.inf else f"{v:.4g}")


def run_verdict(ev: Evidence) -> str:
    """``safe`` when every barrier stayed >= 0 on the run's grid and the run did not diverge
    (a diverged run is never safe, docs/MODEL_CHOICES.md), else ``unsafe``."""
    s = ev.run.summary
    return "safe" if s["min_barrier"] >= 0 and not s.get("diverged", False) else "unsafe"


def certificate_findings(ev: Evidence) -> tuple[list[str], list[str]]:
    """The claims ``edsr certify`` exits 1 for: (not as pinned, cross-check ``disagrees``)."""
    unpinned = [c["name"] for c in ev.claims
                if ev.claims_expected.get(c["name"]) != (c["status"], c["kind"])]
    disagree = [c["name"] for c in ev.claims if c.get("cross_check") == "disagrees"]
    return unpinned, disagree


def verdicts(ev: Evidence) -> dict[str, Any]:
    """Every part's verdict as plain data (the ``--json`` object's ``verdicts``)."""
    res = ev.campaign.result
    unpinned, disagree = certificate_findings(ev)
    return {
        "overall": overall(ev),
        "run": {"verdict": run_verdict(ev), "termination": ev.run.summary["termination"],
                "t_end": ev.run.summary["t_end"], "min_barrier": ev.run.summary["min_barrier"]},
        "properties": {p.name: {"cases": p.cases, "held": p.held, "violated": p.violated,
                                "vacuous": p.vacuous, "worst_margin": p.worst.margin}
                       for p in ev.properties},
        "falsification": {"runs": res.runs, "falsified_runs": res.falsified_runs,
                          "falsification_rate": res.falsification_rate,
                          "best_robustness": res.best_robustness,
                          "sims_total": res.sims_total, "failed_sims": res.failed_sims},
        "certificates": {c["name"]: c["status"] for c in ev.claims},
        "certificates_as_pinned": not unpinned,
        "certificates_disagree": disagree,
        "audit": ev.audit.verdict,
    }


def overall(ev: Evidence) -> str:
    """``unsafe``, ``not_established`` or ``consistent`` (module docstring)."""
    fi = next(p for p in ev.properties if p.name == "forward_invariance")
    if run_verdict(ev) == "unsafe" or fi.violated or ev.campaign.result.falsified_runs:
        return "unsafe"
    if any(p.violated for p in ev.properties) or ev.audit.verdict != AuditVerdict.CONSISTENT:
        return "not_established"
    if any(certificate_findings(ev)) or all_failed(ev.campaign.result):
        return "not_established"
    return "consistent"


def lowest(mins: dict[str, float]) -> str:
    """The barrier of ``mins`` (name -> minimum) with the smallest minimum, a NaN one first
    (a NaN barrier is not >= 0: the worst)."""
    return min(mins, key=lambda k: mins[k] if mins[k] == mins[k] else -math.inf)


def _worst_barrier(summary: dict[str, Any]) -> tuple[str, float]:
    mins = {f"b_{k}": v for k, v in summary["min_barrier_by_pair"].items()}
    mins |= summary["min_barrier_other"]
    name = lowest(mins)
    return name, mins[name]


def sentence(ev: Evidence) -> str:
    """The verdict in one sentence, each clause backed by a section of the page."""
    s = ev.run.summary
    name, value = _worst_barrier(s)
    head = HEADLINES[overall(ev)]
    if run_verdict(ev) == "unsafe" and not s["min_barrier"] >= 0:
        run = f"its run leaves the safe set ({name} = {_fmt(value)})"
    elif run_verdict(ev) == "unsafe":   # every barrier >= 0: unsafe because it diverged
        run = f"its run diverges (never safe; min {name} = {_fmt(value)} before it did)"
    else:
        run = f"its run stays safe (min {name} = {_fmt(value)})"
    run += f" and ends {s['termination']} at t = {_fmt(s['t_end'])} s"  # 0.002 s, not 0.00
    failed = [f"{p.name} on {p.violated}" for p in ev.properties if p.violated]
    n = ev.properties[0].cases if ev.properties else 0
    props = (f"{len(failed)} of {len(ev.properties)} properties fail on the {n} generated cases"
             + (f" ({', '.join(failed)})" if failed else ""))
    res = ev.campaign.result
    error = f": {res.first_error}" if res.first_error else ""
    if res.falsified_runs:
        fals = f"the falsifier found a counterexample in {res.falsified_runs}/{res.runs} runs"
    elif all_failed(res):   # edsr falsify exits 3: it searched nothing
        fals = f"the falsifier ran no simulation (all {res.sims_total} failed{error})"
    else:
        fals = (f"the falsifier found no counterexample in {res.runs} runs x {res.budget} "
                "simulations")
    if res.failed_sims and not all_failed(res):
        fals += f" ({res.failed_sims} of {res.sims_total} failed{error})"
    unpinned, disagree = certificate_findings(ev)
    certs = [f"{len(unpinned)} of {len(ev.claims)} certificates not as pinned "
             f"({', '.join(unpinned)})"] if unpinned else []
    certs += [f"the cross-check disagrees on {len(disagree)} ({', '.join(disagree)})"] \
        if disagree else []
    cert = ", ".join(certs) or f"the {len(ev.claims)} certificates are as pinned"
    first = f", {ev.audit.violated[0]} first" if ev.audit.violated else ""
    audit = f"the audit of the run says {ev.audit.verdict}{first}"
    return (f"{ev.controller} on {ev.scenario.name} (seed {ev.seed}) {head}: {run}; {props}; "
            f"{fals}; {cert}; {audit}.")
