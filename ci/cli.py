"""``edsr gate``: the CI safety regression gate (loaded through the ``edsr.commands`` entry point).

``edsr gate [--config PATH] [--update] [--json] [--junit PATH] [--report DIR] [--verbose]`` runs
:func:`ci.gate.run_gate`; ``--junit PATH`` also writes the checks as JUnit XML
(:mod:`ci.junit`).
Exit 0 when no check failed (improvements are reported, not failing), 1 on any regression,
2 for a bad config or baselines file (the message names the field), 3 for an internal error.
With ``--json`` one object ``{"verdict", "checks", "improved", "failed", "wall_s", ...}`` goes
to stdout; otherwise a table goes to stderr.

Example
-------
``edsr gate --json | jq .verdict`` prints ``"pass"`` on a tree whose safety is unchanged.
"""

from __future__ import annotations

from typing import Any

import click

from edsr.cli import EXIT_OK, EXIT_VIOLATED, emit_json, guarded
from edsr.progress import ProgressLine, stderr_is_terminal


def _val(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}={v[k]}" for k in v)
    return "" if v is None else str(v)


def _print_report(report: Any, *, verbose: bool) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from .gate import DISPLAY_ORDER, GateStatus

    style = {GateStatus.PASS: "green", GateStatus.FAIL: "bold red",
             GateStatus.IMPROVED: "cyan", GateStatus.CHANGED: "yellow"}
    con = Console(stderr=True)
    if not con.is_terminal:  # a CI log: do not fold check names at 80 columns
        con = Console(stderr=True, width=200)
    overview = Table("case", *DISPLAY_ORDER,
                     title="edsr gate" + (" --update" if report.updated else ""))
    for name, counts in report.summary():
        overview.add_row(escape(name), *(str(n) if n else "" for n in counts),
                         style="red" if counts[-1] else None)
    con.print(overview)
    shown = [c for c in report.checks if verbose or c.status != GateStatus.PASS]
    if shown:
        tab = Table("status", "check", "old", "new", "detail")
        tab.columns[1].no_wrap = True
        for c in shown:
            tab.add_row(f"[{style[c.status]}]{c.status}[/]", escape(c.name),
                        escape(_val(c.old)), escape(_val(c.new)), escape(c.detail))
        con.print(tab)
        for status in DISPLAY_ORDER[1:]:
            if any(c.status == status for c in shown):
                con.print(f"[{style[status]}]{status}[/]: {escape(status.message)}")
    if report.stale:
        con.print(f"[yellow]note[/]: the baselines also hold {len(report.stale)} case(s) that "
                  f"this config does not list (not checked): {escape(', '.join(report.stale))}")
    colour = "red" if report.verdict == GateStatus.FAIL else "green"
    con.print(f"[bold {colour}]{report.verdict.upper()}[/]: {report.failed} failed, "
              f"{report.improved} improved, {report.count(GateStatus.CHANGED)} changed, "
              f"{report.count(GateStatus.PASS)} passed; {report.runs} runs in "
              f"{report.wall_s:.1f} s"
              + ("; baselines written to " + report.baselines if report.updated else ""))
    hint = report.hint()
    if hint:
        con.print(escape(hint))


@click.command()
@click.option("--config", "config_path", default=None, type=click.Path(dir_okay=False),
              help="Gate configuration (default: ci/gate.toml of the installed package).")
@click.option("--update", is_flag=True,
              help="Rewrite the baselines from this run (review and commit the diff).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--junit", "junit_path", default=None, type=click.Path(dir_okay=False),
              metavar="PATH", help="Also write the checks as JUnit XML (one testcase per "
                                   "check) to PATH.")
@click.option("-v", "--verbose", is_flag=True, help="List every check, not only the non-pass.")
@click.option("--strict/--no-strict", "strict", default=None,
              help="Fail a check that moved without failing (improved, changed): every pinned "
                   "run and corpus file must reproduce its record (default: [gate] strict).")
@click.option("--report", "report_dir", default=None, type=click.Path(file_okay=False),
              help="Also write DIR/index.html: each failing check with its run drawn.")
@guarded
def gate(config_path: str | None, update: bool, as_json: bool, junit_path: str | None,
         verbose: bool, strict: bool | None, report_dir: str | None) -> int:
    """Did a change make safety worse? Replay the pinned cases and the MCAP corpus."""
    from .config import DEFAULT_CONFIG, load_config
    from .gate import GateStatus, run_gate

    cfg = load_config(config_path or DEFAULT_CONFIG)
    if junit_path is not None:
        from .junit import junit_target, write_junit

        junit_target(junit_path)  # a bad path fails before the runs, not after
    from edsr.outputs import output_dir, output_file, output_files

    if report_dir is not None:
        from report.gate_page import RUNS_DIR
        from report.html import PAGE_NAME

        output_files(output_dir(report_dir, "--report"), (PAGE_NAME,), "--report",
                     subdirs=(RUNS_DIR,))
    if update:  # where --update writes, checked before the runs
        from edsr.errors import OutputPathError

        from .errors import GateConfigError

        try:
            output_dir(cfg.baselines.parent, "gate.baselines")
            output_file(cfg.baselines, "gate.baselines")
        except OutputPathError as exc:
            raise GateConfigError(f"{cfg.path}: [gate] baselines = {str(cfg.baselines)!r} "
                                  f"cannot be written by --update: {exc}",
                                  field="gate.baselines") from None
    if stderr_is_terminal():
        report = run_gate(cfg, update=update, strict=strict)
    else:  # a CI log: a plain line at least every EDSR_PROGRESS_S seconds
        with ProgressLine("gate") as line:
            report = run_gate(cfg, update=update, progress=line.update, strict=strict)
    if junit_path is not None:
        write_junit(report, junit_path)
    page = None
    if report_dir is not None:  # the page lives in the report package (edsr report)
        from pathlib import Path

        from report.gate_page import write_gate_report

        page = str(write_gate_report(report, cfg, Path(report_dir)))
    if as_json:
        emit_json(report.to_dict() | ({"report": page} if page else {}))
    else:
        _print_report(report, verbose=verbose)
        if page:
            click.echo(f"report: {page}", err=True)
    return EXIT_OK if report.verdict == GateStatus.PASS else EXIT_VIOLATED
