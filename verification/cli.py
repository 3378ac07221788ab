"""The ``edsr certify`` and ``edsr audit`` subcommands (loaded through ``edsr.commands``).

``edsr certify [--json] [--claim NAME]... [--backend NAME] [--smt-timeout S]``: decide every
claim of the proof of Theorem 1, cross-check each verdict with z3 and arb
(:mod:`verification.crosscheck`) and compare with the pinned table in
:mod:`verification.expected`. With ``--json`` stdout carries exactly one JSON object
``{"claims": [...]}``, each claim with its ``cross_check``; the human table goes to stderr.
Exit 0 when every claim has its pinned status and kind and no cross-check disagrees, 1
otherwise, 2 on bad input or when z3-solver / python-flint is missing (the message says how to
install them), 3 on an internal error.

``edsr audit RUN.mcap [--json]``: each hypothesis of Theorem 1, the proof's extra conditions and
the conclusions along a recorded run (:mod:`verification.audit`), and a verdict. With ``--json``
stdout carries one object ``{"verdict", "violated", "hypotheses", "proof_conditions",
"conclusions", ...}``, each row ``{"name", "held", "first_violation_t", "detail", ...}``;
otherwise rich tables go to stderr. Exit 0 when the verdict is ``consistent``, 1 for
``inconclusive``, ``theorem_counterexample`` or ``assumption_violated``, 2 for a missing,
truncated or foreign run file (the message names the file and the fix), 3 on an internal error.
"""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

import click

from edsr.cli import EXIT_OK, EXIT_VIOLATED, FiniteFloat, emit_json, guarded
from edsr.errors import EdsrError

from .crosscheck import CrossCheck
from .smt import TIMEOUT_MAX_S as SMT_TIMEOUT_MAX_S

if TYPE_CHECKING:
    from .audit import AuditReport


def _table(reports: list, expected: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="Theorem 1: proof steps")
    for col in ("claim", "status", "kind", "residual", "min_eig", "solve s", "check s",
                "pinned", "cross-check"):
        table.add_column(col, no_wrap=True)
    for r in reports:
        pinned = expected.get(r.name)
        ok = pinned == (r.status, r.kind)
        table.add_row(r.name, r.status.value, r.kind,
                      "" if r.residual is None else f"{r.residual:.1e}",
                      "" if r.min_eig is None else f"{r.min_eig:.1e}",
                      f"{r.solve_s:.2f}", f"{r.check_s:.3f}",
                      "ok" if ok else f"EXPECTED {pinned[0].value}/{pinned[1]}" if pinned
                      else "not pinned",
                      "" if r.cross_check is None else r.cross_check.value)
    con = Console(stderr=True, width=170)
    con.print(table)
    counts = Counter(r.cross_check.value for r in reports if r.cross_check is not None)
    con.print("cross-check (z3 + arb): " + ", ".join(f"{counts[v.value]} {v.value}"
                                                     for v in CrossCheck))
    for r in reports:
        if r.cross_check is CrossCheck.DISAGREES and r.cross_check_detail:
            con.print(f"[red]DISAGREES[/red] {r.name}: {r.cross_check_detail['message']}")


@click.command("certify")
@click.option("--json", "as_json", is_flag=True, help="One JSON object on stdout.")
@click.option("--claim", "names", multiple=True, metavar="NAME",
              help="Only this claim (repeatable); default: every claim of the proof.")
@click.option("--backend", "backends", multiple=True, type=click.Choice(["clarabel", "scs"]),
              help="SOS backend(s) to try in order; default: every installed one.")
@click.option("--smt-timeout", "smt_timeout_s", type=FiniteFloat(above=0.0, max=SMT_TIMEOUT_MAX_S),
              default=None, metavar="S",
              help=f"z3's time limit per claim in seconds (default 10, at most "
                   f"{SMT_TIMEOUT_MAX_S:.10g} = 2^32 - 1 ms, z3's limit); a claim that reaches "
                   "it gets cross_check 'timeout'.")
@guarded
def certify(as_json: bool, names: tuple[str, ...], backends: tuple[str, ...],
            smt_timeout_s: float | None) -> int:
    """Certify or refute each step of the proof of Theorem 1 (eq27-eq29 and after)."""
    from .certify import certify_all
    from .claims import CLAIMS, claim_named
    from .expected import EXPECTED

    try:
        # a claim named twice is decided once (it was listed twice)
        claims = [claim_named(n) for n in dict.fromkeys(names)] if names else list(CLAIMS)
    except EdsrError as exc:
        raise click.UsageError(f"--claim: {exc}") from None
    if backends:
        from .sos import installed_backends

        missing = [b for b in backends if b not in installed_backends()]
        if missing:
            raise click.UsageError(f"--backend {missing[0]} is not installed; install its "
                                   "package or pick one of "
                                   f"{', '.join(installed_backends())}")
    reports = list(certify_all(claims, backends=backends or None, smt_timeout_s=smt_timeout_s))
    if as_json:
        emit_json({"claims": [r.to_json() for r in reports]})
    _table(reports, EXPECTED)
    ok = all(EXPECTED.get(r.name) == (r.status, r.kind) for r in reports)
    ok = ok and not any(r.cross_check is CrossCheck.DISAGREES for r in reports)
    return EXIT_OK if ok else EXIT_VIOLATED


def _audit_table(report: AuditReport, path: str) -> None:
    from rich.console import Console
    from rich.table import Table

    from .audit import AuditVerdict

    con = Console(stderr=True, width=160)
    colour = {AuditVerdict.CONSISTENT: "green", AuditVerdict.INCONCLUSIVE: "yellow",
              AuditVerdict.THEOREM_COUNTEREXAMPLE: "red",
              AuditVerdict.ASSUMPTION_VIOLATED: "yellow"}[report.verdict]
    con.print(f"[bold]{path}[/bold]: {report.controller} on {report.scenario} "
              f"(seed {report.seed}), {report.termination} at t={report.t_end:.3f} s")
    for title, rows in (("hypotheses (decide the verdict)", report.hypotheses),
                        ("proof conditions (do not change the verdict)",
                         report.proof_conditions),
                        ("conclusions", report.conclusions),
                        ("implementation checks", report.implementation)):
        table = Table(title=title, title_justify="left")
        for col in ("check", "held", "first violation s", "detail"):
            table.add_column(col, no_wrap=col != "detail")
        for c in rows:
            held = ("[green]held[/green]" + (" (vacuous)" if c.vacuous else "") if c.held
                    else "[red]violated[/red]")
            table.add_row(c.name, held, "" if c.first_violation_t is None
                          else f"{c.first_violation_t:.3f}", c.detail)
        con.print(table)
    tail = f" ({', '.join(report.violated)})" if report.violated else ""
    con.print(f"verdict: [bold {colour}]{report.verdict}[/bold {colour}]{tail}: "
              f"{report.verdict.message}")
    for note in report.notes:
        con.print(f"note: {note}")


@click.command("audit")
@click.argument("run_file", metavar="RUN.mcap")
@click.option("--json", "as_json", is_flag=True, help="One JSON object on stdout.")
@click.option("--delta-bar", "delta_bar", type=FiniteFloat(min=0.0), default=None, metavar="X",
              help="Bound on the speed-CLF slack for the proof condition slack_bound "
                   "(default c3 alpha_u / (4 p), 0.25 for the paper).")
@click.option("--strict-eq18", is_flag=True,
              help="Also require |e_dot| <= nu at the pre-reset values of event samples.")
@click.option("--partial", is_flag=True,
              help="Accept a salvaged file holding only a prefix of a run.")
@guarded
def audit(run_file: str, as_json: bool, delta_bar: float | None, strict_eq18: bool,
          partial: bool) -> int:
    """Audit Theorem 1 along a recorded run: each hypothesis and conclusion, and a verdict.

    Exit 0 when the verdict is consistent, 1 for inconclusive (a conclusion held only
    vacuously), theorem_counterexample or assumption_violated, 2 for a missing, damaged or
    foreign file, 3 on an internal error.
    """
    from edsr.recording import load_run

    from .audit import AuditVerdict, audit_trajectory

    run = load_run(run_file, allow_partial=partial)
    report = audit_trajectory(run.trajectory, strict_eq18=strict_eq18,
                              delta_bar=None if delta_bar is None else (delta_bar, delta_bar),
                              theorem=run.metadata.get("theorem"))
    if as_json:
        out = report.to_json()
        out["run"]["path"] = run.path
        out["run"]["complete"] = run.complete
        emit_json(out)
    else:
        _audit_table(report, run.path)
    return EXIT_OK if report.verdict == AuditVerdict.CONSISTENT else EXIT_VIOLATED
