"""Re-running a recorded run and comparing it with its records, bit for bit.

The library behind ``edsr replay`` (:mod:`edsr.replay_cli`, which only parses arguments and
prints) and the CI gate's corpus replays (:func:`ci.gate.replay_check`): :func:`rerun` rebuilds
the scenario, controller and seed from a loaded run file's metadata and re-simulates;
:func:`compare_runs` compares every recorded integration point of the state (the 22 integrated
values: A, B, H, U, xbar_H, rho_hat) and every other recorded signal bit for bit;
:func:`derived_mismatches` checks that the file's derived messages (plots, Foxglove, events,
log, ``/outcome``) are what the writer makes of its records.

Example
-------
>>> from edsr.runfile import load_run
>>> new, cmp, prefix = rerun(load_run("out.mcap"))          # doctest: +SKIP
>>> cmp["reproduced"], cmp["max_abs_state_diff"]             # doctest: +SKIP
(True, 0.0)
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .trajectory import GRID_SIGNALS as _GRID
from .trajectory import SAMPLE_LABELS as _LABELS
from .trajectory import SAMPLE_SIGNALS as _SAMPLE
from .trajectory import TIMING_SIGNALS, Termination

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
        ``mismatched`` (names of signals whose bits differ) and the point counts. ``bit_exact``
        also requires every compared state row to be equal bit for bit (a backstop under the
        per-signal comparison).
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
    # the state rows as a backstop: whatever the per-signal slices above skip, a state bit
    # that differs is never bit-exact
    bit_exact = lengths_ok and same_end and not mismatched and not rows.size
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


def derived_mismatches(rf: Any) -> list[str] | None:
    """The topics of a run file's derived messages (the plotted and Foxglove channels, the
    events, the log and ``/outcome``) that the writer would not write from its own records,
    or None when they are not checked (a salvaged prefix, or a file of an older format).

    The writer derives every such message from the trajectory, so re-rendering the recorded
    trajectory (:class:`~edsr.runfile.McapRecorder` into a temporary directory) gives them
    bit for bit; an edited display value, a "safe" written over an unsafe run's log, or a
    dropped or added message there shows. Until 2026-12-24 replay compared only the records.
    """
    import os
    import tempfile

    from .errors import RunFileError
    from .runfile import McapRecorder
    from .runfile.layout import FORMAT, display_spacings, events_version
    from .runfile.reader import read_bytes, scan

    if not rf.complete or rf.format != FORMAT:
        return None
    try:
        display_dt_s, scene_dt_s = display_spacings(rf.metadata)
        events = events_version(rf.metadata)
    except ValueError as exc:
        raise RunFileError(f"{rf.path!r}: {exc}; re-record the run") from None
    with tempfile.TemporaryDirectory(prefix="edsr-replay-") as tmp:
        path = os.path.join(tmp, "rendered.mcap")
        McapRecorder(path, extra_metadata=rf.extra, display_dt_s=display_dt_s,
                     scene_dt_s=scene_dt_s, events_version=events).write(rf.trajectory)
        sc = scan(read_bytes(path))
    topics = {cid: ch.topic for cid, ch in sc.channels.items()}
    rendered = [(topics[m.channel_id], m.log_time, m.publish_time, bytes(m.data))
                for m in sc.messages if topics[m.channel_id] != "/replay/record"]
    if rendered == list(rf.derived):
        return []
    differ = set(rendered).symmetric_difference(rf.derived)
    bad = sorted({m[0] for m in differ})
    return bad or ["message order"]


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
    prefix = (not rf.complete) or rec.termination == Termination.STOPPED
    cmp = compare_runs(rec, new, prefix=prefix, open_end=rf.complete and prefix,
                       tolerance=None if exact else tolerance)
    derived = derived_mismatches(rf)
    cmp["derived_checked"] = derived is not None
    if derived:
        cmp["mismatched"] += [f"derived:{t}" for t in derived]
        cmp["reproduced"] = cmp["bit_exact"] = False
    return new, cmp, prefix
