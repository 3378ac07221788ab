"""``edsr replay`` and ``edsr salvage``: re-run a recorded run bit-exactly; repair a damaged file.

``edsr replay RUN.mcap`` rebuilds the scenario, controller and seed from the file's own
metadata, re-simulates, and compares every recorded integration point of the state (the 22
integrated values: A, B, H, U, xbar_H, rho_hat) and every other recorded signal bit for bit.
Exit 0 when the run reproduces, 1 when it does not, 2 for a missing, foreign or truncated file.
With ``--backend`` the QP backend is swapped and the states are compared within
``--tolerance`` instead (the output names the backend and the tolerance).

Argument parsing and printing only: the re-run and the comparison are :mod:`edsr.replay`.

``edsr salvage BROKEN.mcap -o FIXED.mcap`` copies every complete record into a valid, indexed
file (exit 0; 1 if the source held no complete sample record, or is empty).

Example
-------
``edsr simulate --mcap out.mcap && edsr replay out.mcap --json`` prints
``{"reproduced": true, "max_abs_state_diff": 0.0, ...}``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import click

from .cli import EXIT_OK, EXIT_VIOLATED, FiniteFloat, emit_json, guarded
from .errors import RunFileError
from .replay import rerun
from .trajectory import Termination


@click.command()
@click.argument("run", metavar="RUN.mcap", type=click.Path(dir_okay=False))
@click.option("--backend", default=None,
              help="Re-simulate with this QP backend (e.g. cvxpy) instead of the recorded one; "
                   "states are then compared within --tolerance.")
@click.option("--tolerance", default=1e-6, show_default=True, type=FiniteFloat(min=0.0),
              help="Largest absolute state difference accepted when --backend differs from "
                   "the recorded backend (ignored otherwise: replay is bit-exact).")
@click.option("--rerecord", "rerecord", default=None, type=click.Path(dir_okay=False),
              help="Write the re-run to this file, with the source's scenario, controller, seed "
                   "and extra metadata (after an intended change; docs/GATE.md). Exit 0 once "
                   "written, whether or not the source reproduced.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@guarded
def replay(run: str, backend: str | None, tolerance: float, rerecord: str | None,
           as_json: bool) -> int:
    """Re-simulate RUN.mcap from its own metadata; exit 0 only if it reproduces."""
    from .outputs import output_file
    from .runfile import McapRecorder, load_run, package_version
    from .trajectory import summary

    if rerecord is not None:
        output_file(rerecord, "--rerecord")  # a bad path fails before the re-run
    if backend is not None:
        from .errors import UnknownName
        from .qp.problem import BACKENDS

        if backend not in BACKENDS:  # was named as the scenario's [qp] backend
            raise UnknownName(f"--backend {backend!r} is unknown; use one of "
                              f"{', '.join(BACKENDS)}", field="--backend")
    rf = load_run(run, allow_partial=True)
    rec = rf.trajectory
    recorded_backend = rec.scenario.qp.backend
    exact = backend is None or backend == recorded_backend
    if rerecord is not None and (not rf.complete or rec.termination == Termination.STOPPED):
        raise RunFileError(f"{run!r} is a prefix (salvaged or stopped): its full run is not "
                               "known, so it cannot be re-recorded; re-run the original "
                               "command instead")
    new, cmp, prefix = rerun(rf, backend=backend, tolerance=tolerance)
    if rerecord is not None:
        McapRecorder(rerecord, extra_metadata=rf.extra).write(new)
    sc = new.scenario
    out: dict[str, Any] = {
        "reproduced": cmp.pop("reproduced"),
        "max_abs_state_diff": cmp.pop("max_abs_state_diff"),
        "min_barrier": summary(new)["min_barrier"],
        "min_barrier_recorded": summary(rec)["min_barrier"],
        "comparison": "bit_exact" if exact else "tolerance",
        "tolerance": None if exact else tolerance,
        "backend": sc.qp.backend, "recorded_backend": recorded_backend,
        "run": run, "scenario": sc.name, "controller": rec.controller, "seed": rec.seed,
        "termination": new.termination, "recorded_termination": rec.termination,
        # the whole original run: an intact file of a run that was not stopped (a SIGTERM
        # leaves a complete file of a prefix)
        "prefix": prefix,
        "complete_file": rf.intact and rec.termination != Termination.STOPPED,
        "format": rf.format, "integrity": rf.integrity,
        **cmp,
        "package_version": package_version(),
        "package_version_recorded": rf.metadata.get("package_version"),
        "extra": rf.extra,
        "rerecorded": rerecord,
        "wall_s": new.wall_s,
    }
    if as_json:
        emit_json(out)
    else:
        verdict = "reproduced" if out["reproduced"] else "NOT reproduced"
        how = ("bit-exact" if exact else
               f"within {tolerance:g} with backend {sc.qp.backend} "
               f"(recorded {recorded_backend})")
        click.echo(f"{run}: {verdict} ({how}); {rec.controller} seed {rec.seed}, "
                   f"{out['compared_points']} grid points compared, max |state diff| "
                   f"{out['max_abs_state_diff']:.3g}, min barrier {out['min_barrier']:.4g}",
                   err=True)
        if out["mismatched"]:
            click.echo(f"differs in: {', '.join(out['mismatched'])}; first state difference at "
                       f"t={out['first_diff_t']}", err=True)
        if rerecord is not None:
            click.echo(f"re-recorded to {rerecord}", err=True)
    return EXIT_OK if out["reproduced"] or rerecord is not None else EXIT_VIOLATED


@click.command()
@click.argument("broken", metavar="BROKEN.mcap", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Where to write the repaired file.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@guarded
def salvage(broken: str, output: str, as_json: bool) -> int:
    """Recover every complete record of BROKEN.mcap into a valid, indexed FIXED.mcap."""
    from .outputs import output_file
    from .runfile import salvage as run_salvage

    rep = run_salvage(broken, output_file(output, "-o"))
    out = dataclasses.asdict(rep)
    if as_json:
        emit_json(out)
    else:
        state = "was already complete" if rep.source_complete else (
            f"was damaged after byte {rep.recovered_bytes} of {rep.source_bytes}")
        last = "none" if rep.last_good_t is None else f"t={rep.last_good_t} s"
        if not rep.written and rep.source_bytes == 0:
            click.echo(f"{broken} is {rep.error}, so there is no run to recover: nothing "
                       f"written to {output}; re-run the original command", err=True)
        elif not rep.written:
            click.echo(f"{broken} {state}; no sample record survived before it, so there is "
                       f"no run to recover: nothing written to {output}; re-run the original "
                       "command", err=True)
        else:
            incomplete = "" if rep.has_outcome else ", run incomplete: replay checks the prefix"
            click.echo(f"{broken} {state}; wrote {output} with {rep.messages} messages "
                       f"(last good timestamp {last}{incomplete})", err=True)
    return EXIT_OK if rep.written else EXIT_VIOLATED
