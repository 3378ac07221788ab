"""``edsr replay`` and ``edsr salvage``: re-run a recorded run bit-exactly; repair a damaged file.

``edsr replay RUN.mcap`` rebuilds the scenario, controller and seed from the file's own
metadata, re-simulates, and compares every recorded integration point of the state (the 22
integrated values: A, B, H, U, xbar_H, rho_hat) and every other recorded signal bit for bit.
Exit 0 when the run reproduces, 1 when it does not, 2 for a missing, foreign or truncated file.
With ``--backend`` the QP backend is swapped and the states are compared within
``--tolerance`` instead (the output names the backend and the tolerance).

``edsr salvage BROKEN.mcap -o FIXED.mcap`` copies every complete record into a valid, indexed
file (exit 0; 1 if the source held no complete message).

Example
-------
``edsr simulate --mcap out.mcap && edsr replay out.mcap --json`` prints
``{"reproduced": true, "max_abs_state_diff": 0.0, ...}``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import click
import numpy as np

from .cli import EXIT_OK, EXIT_VIOLATED, FiniteFloat, emit_json, guarded
from .errors import RunFileError
from .trajectory import GRID_SIGNALS as _GRID
from .trajectory import SAMPLE_LABELS as _LABELS
from .trajectory import SAMPLE_SIGNALS as _SAMPLE
from .trajectory import TIMING_SIGNALS

#: What replay compares bit for bit: every declared signal except the timings.
GRID_SIGNALS = tuple(n for n, _ in _GRID if n not in TIMING_SIGNALS)
SAMPLE_SIGNALS = tuple(n for n, _ in _SAMPLE if n not in TIMING_SIGNALS)
SAMPLE_LABELS = tuple(n for n in _LABELS if n not in TIMING_SIGNALS)
#: Signals whose value at t_k depends on the controller's action at t_k (the estimate reset).
PRE_SAMPLE = ("xbar_h", "u_applied", "e", "e_dot")


def _state(traj: Any) -> np.ndarray:
    """The integrated state on the grid, (N, 22): x of A, B, H, U, then xbar_H and rho_hat."""
    n = traj.t.shape[0]
    return np.concatenate([traj.x.reshape(n, 16), traj.xbar_h, traj.rho_hat], axis=1)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _same_labels(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray):
        return _same_bits(a, b)
    return bool(a == b)


def compare_runs(recorded: Any, replayed: Any, *, prefix: bool, open_end: bool = False,
                 tolerance: float | None) -> dict[str, Any]:
    """Compare a recorded trajectory with its re-simulation.

    Parameters
    ----------
    recorded, replayed
        :class:`edsr.trajectory.Trajectory` objects.
    prefix
        The recording holds only the start of the run (stopped by a signal, or salvaged): it
        must match the start of the replay.
    open_end
        The recording's last grid point is the state at the instant the run was stopped,
        before the controller acted there (termination ``"stopped"``): at that point only the
        plant states and rho_hat are compared, not the signals of :data:`PRE_SAMPLE`.
    tolerance
        None for a bit-exact comparison; otherwise the largest accepted absolute state
        difference (used when the QP backend differs from the recorded one).

    Returns
    -------
    dict
        ``reproduced``, ``bit_exact``, ``max_abs_state_diff``, ``first_diff_t``,
        ``mismatched`` (names of signals whose bits differ) and the point counts.
    """
    n_rec, n_new = recorded.t.shape[0], replayed.t.shape[0]
    k_rec, k_new = recorded.sample_t.shape[0], replayed.sample_t.shape[0]
    n, k = min(n_rec, n_new), min(k_rec, k_new)
    if prefix:
        lengths_ok = n_rec <= n_new and k_rec <= k_new
    else:
        lengths_ok = n_rec == n_new and k_rec == k_new
    s_rec, s_new = _state(recorded)[:n], _state(replayed)[:n]
    if open_end and n:
        s_new = s_new.copy()
        s_new[-1, 16:20] = s_rec[-1, 16:20]  # xbar_H at the stop instant is pre-reset
    diff = np.abs(s_rec - s_new)
    max_diff = float(np.nanmax(diff)) if diff.size else 0.0
    if diff.size and np.isnan(diff).any():
        max_diff = float("inf")
    rows = np.flatnonzero((s_rec.view(np.uint64) != s_new.view(np.uint64)).any(axis=1))
    first_diff_t = float(recorded.t[rows[0]]) if rows.size else None
    def upto(name: str) -> int:
        return n - 1 if open_end and name in PRE_SAMPLE else n

    mismatched = [name for name in GRID_SIGNALS
                  if not _same_bits(getattr(recorded, name)[:upto(name)],
                                    getattr(replayed, name)[:upto(name)])]
    mismatched += [name for name in SAMPLE_SIGNALS
                   if not _same_bits(getattr(recorded, name)[:k], getattr(replayed, name)[:k])]
    mismatched += [name for name in SAMPLE_LABELS if not _same_labels(
        getattr(recorded, name)[:k], getattr(replayed, name)[:k])]
    same_end = prefix or (recorded.termination == replayed.termination
                          and recorded.t_complete == replayed.t_complete)
    if not same_end:
        mismatched.append("termination")
    if not lengths_ok:
        mismatched.append("length")
    bit_exact = lengths_ok and same_end and not mismatched
    if tolerance is None:
        reproduced = bit_exact
    else:
        reproduced = lengths_ok and same_end and max_diff <= tolerance
    return {
        "reproduced": reproduced, "bit_exact": bit_exact, "max_abs_state_diff": max_diff,
        "first_diff_t": first_diff_t, "mismatched": mismatched,
        "grid_points_recorded": n_rec, "grid_points_replayed": n_new, "compared_points": n,
        "samples_recorded": k_rec, "samples_replayed": k_new, "compared_samples": k,
    }


def rerun(rf: Any, *, backend: str | None = None,
          tolerance: float = 1e-6) -> tuple[Any, dict[str, Any], bool]:
    """Re-simulate a loaded run file and compare it with its records.

    The one place that knows how a recorded run is re-run (used by ``edsr replay`` and the CI
    gate): same scenario, controller and seed; a salvaged or stopped file is compared as a
    prefix. Bit-exact unless ``backend`` swaps the QP backend, then within ``tolerance``.

    Returns
    -------
    (Trajectory, dict, bool)
        The re-run, :func:`compare_runs`'s report, and whether it was compared as a prefix.
    """
    from .simulator import simulate

    rec = rf.trajectory
    sc = rec.scenario
    exact = backend is None or backend == sc.qp.backend
    if not exact:
        sc = sc.replace(qp=dataclasses.replace(sc.qp, backend=backend))
    new = simulate(sc, rec.controller, seed=rec.seed)
    prefix = (not rf.complete) or rec.termination == "stopped"
    cmp = compare_runs(rec, new, prefix=prefix, open_end=rf.complete and prefix,
                       tolerance=None if exact else tolerance)
    return new, cmp, prefix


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
    from .runfile import McapRecorder, load_run, package_version
    from .trajectory import summary

    rf = load_run(run, allow_partial=True)
    rec = rf.trajectory
    recorded_backend = rec.scenario.qp.backend
    exact = backend is None or backend == recorded_backend
    if rerecord is not None and (not rf.complete or rec.termination == "stopped"):
        raise RunFileError(f"{run} is a prefix (salvaged or stopped): its full run is not "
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
        "prefix": prefix, "complete_file": rf.intact,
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
    from .runfile import salvage as run_salvage

    rep = run_salvage(broken, output)
    out = dataclasses.asdict(rep)
    if as_json:
        emit_json(out)
    else:
        state = "was already complete" if rep.source_complete else (
            f"was damaged after byte {rep.recovered_bytes} of {rep.source_bytes}")
        last = "none" if rep.last_good_t is None else f"t={rep.last_good_t} s"
        click.echo(f"{broken} {state}; wrote {output} with {rep.messages} messages "
                   f"(last good timestamp {last}"
                   f"{'' if rep.has_outcome else ', run incomplete: replay checks the prefix'})",
                   err=True)
    return EXIT_OK if rep.messages else EXIT_VIOLATED
