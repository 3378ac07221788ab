"""The ``edsr certify`` subcommand (loaded by ``edsr`` through the ``edsr.commands`` entry point).

``edsr certify [--json] [--claim NAME]... [--backend NAME]``: decide every claim of the proof of
Theorem 1 and compare with the pinned table in :mod:`verification.expected`. With ``--json``
stdout carries exactly one JSON object ``{"claims": [...]}``; the human table goes to stderr.
Exit 0 when every claim has its pinned status and kind, 1 otherwise, 2 on bad input, 3 on an
internal error.
"""

from __future__ import annotations

import json
import sys
import traceback

import click

from edsr.errors import EdsrError


def _table(reports: list, expected: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="Theorem 1: proof steps")
    for col in ("claim", "status", "kind", "residual", "min_eig", "solve s", "check s",
                "pinned"):
        table.add_column(col, no_wrap=True)
    for r in reports:
        pinned = expected.get(r.name)
        ok = pinned == (r.status, r.kind)
        table.add_row(r.name, r.status.value, r.kind,
                      "" if r.residual is None else f"{r.residual:.1e}",
                      "" if r.min_eig is None else f"{r.min_eig:.1e}",
                      f"{r.solve_s:.2f}", f"{r.check_s:.3f}",
                      "ok" if ok else f"EXPECTED {pinned[0].value}/{pinned[1]}" if pinned
                      else "not pinned")
    Console(stderr=True, width=160).print(table)


@click.command("certify")
@click.option("--json", "as_json", is_flag=True, help="One JSON object on stdout.")
@click.option("--claim", "names", multiple=True, metavar="NAME",
              help="Only this claim (repeatable); default: every claim of the proof.")
@click.option("--backend", "backends", multiple=True, type=click.Choice(["clarabel", "scs"]),
              help="SOS backend(s) to try in order; default: every installed one.")
def certify(as_json: bool, names: tuple[str, ...], backends: tuple[str, ...]) -> None:
    """Certify or refute each step of the proof of Theorem 1 (eq27-eq29 and after)."""
    try:
        from .certify import certify_all
        from .claims import CLAIMS, claim_named
        from .expected import EXPECTED

        try:
            claims = [claim_named(n) for n in names] if names else list(CLAIMS)
        except EdsrError as exc:
            raise click.UsageError(f"--claim: {exc}") from None
        if backends:
            from .sos import installed_backends

            missing = [b for b in backends if b not in installed_backends()]
            if missing:
                raise click.UsageError(f"--backend {missing[0]} is not installed; install its "
                                       "package or pick one of "
                                       f"{', '.join(installed_backends())}")
        reports = list(certify_all(claims, backends=backends or None))
    except click.UsageError:
        raise
    except Exception as exc:  # an internal error: report it, exit 3 (never a silent pass)
        click.echo(f"edsr certify: internal error: {exc!r}", err=True)
        traceback.print_exc(file=sys.stderr)
        sys.exit(3)
    if as_json:
        click.echo(json.dumps({"claims": [r.to_json() for r in reports]}))
    _table(reports, EXPECTED)
    ok = all(EXPECTED.get(r.name) == (r.status, r.kind) for r in reports)
    sys.exit(0 if ok else 1)
