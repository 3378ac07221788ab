"""``edsr report``: a verification report a person can read (loaded through ``edsr.commands``).

``edsr report [SCENARIO] --controller NAME [--profile quick|full] --out DIR [--seed N]
[--set KEY=VALUE]... [--workers W] [--json]`` gathers the run, the properties on a generated
sample, a short falsification campaign, the certificates and the audit
(:func:`report.evidence.gather`) and writes ``DIR/index.html`` beside the MCAP files it links.

Exit codes: 0 when the overall verdict is ``consistent``; 1 when it is ``unsafe`` or
``not_established`` (a property was violated, a counterexample was found, or the audit found a
hypothesis or conclusion violated); 2 bad input (the message names the field); 3 internal error.
With ``--json`` one object goes to stdout: ``{"schema_version", "page", "scenario",
"controller", "profile", "verdict", "sentence", "verdicts", "files", "wall_s"}``.
"""

from __future__ import annotations

import time
from pathlib import Path

import click

from edsr.cli import EXIT_OK, EXIT_VIOLATED, emit_json, guarded

from .errors import InvalidReport
from .profiles import PROFILES, get_profile


@click.command("report")
@click.argument("scenario", required=False, default="paper_drivable")
@click.option("--controller", required=True,
              help="Controller to report on: edsr, baseline, or any registered name.")
@click.option("--profile", "profile_name", default="quick", show_default=True,
              help=f"How much evidence to gather: {' or '.join(PROFILES)}.")
@click.option("--out", "out", required=True, type=str,
              help="Directory for index.html and the MCAP files it links.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the run.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override one scenario field, e.g. --set attack.kappa=0.3.")
@click.option("--workers", default=1, show_default=True, type=int,
              help="Worker processes of the falsification campaign (1: serial).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@guarded
def report(scenario: str, controller: str, profile_name: str, out: str, seed: int,
           overrides: tuple[str, ...], workers: int, as_json: bool) -> int:
    """Write an HTML verification report of CONTROLLER on SCENARIO (default paper_drivable)."""
    from edsr.outputs import named_dir
    from edsr.scenario import distinct_assignments
    from falsification.executors import check_workers

    from .evidence import gather
    from .page import PAGE_NAME, linked_files, write_report
    from .verdict import overall, sentence, verdicts

    distinct_assignments(overrides)  # a key given twice: bad input, before any work
    profile = get_profile(profile_name)
    check_workers(workers)  # before any work (the campaign is the report's third part)
    if seed < 0:
        raise InvalidReport(f"--seed must be >= 0, got --seed={seed}", field="--seed")
    directory = Path(named_dir(out, "--out"))  # Path("") is "."; --out '' wrote into the cwd
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not as_json:
            click.echo(f"edsr report: {msg}", err=True)

    ev = gather(scenario, controller=controller, profile=profile, out=directory, seed=seed,
                overrides=overrides, workers=workers, progress=say)
    page = write_report(ev, directory)
    verdict = overall(ev)
    if as_json:
        emit_json({"page": str(page),  # emit_json adds edsr.cli.SCHEMA_VERSION
                   "scenario": ev.scenario.name, "controller": controller,
                   "profile": profile.name, "seed": seed, "verdict": verdict,
                   "sentence": sentence(ev), "verdicts": verdicts(ev),
                   "files": [str(directory / f) for f in linked_files(ev)],
                   "page_bytes": page.stat().st_size, "wall_s": time.perf_counter() - t0})
    else:
        click.echo(sentence(ev), err=True)
        click.echo(f"wrote {page} ({page.stat().st_size / 1024:.0f} KiB, "
                   f"{time.perf_counter() - t0:.1f} s); open it in a browser "
                   f"({PAGE_NAME} links the MCAP files beside it)", err=True)
    return EXIT_OK if verdict == "consistent" else EXIT_VIOLATED
