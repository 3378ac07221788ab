"""The result of a run: every signal on the integration grid and every sample's record.

Grid arrays have one row per inner integration point t_n = n dt (n = 0..N-1); sample arrays
one row per sampling instant t_k = k Ts actually executed. The value at t_k is taken right
after the controller acted (the HDV estimate is already reset there).

Example
-------
>>> from edsr.simulator import simulate
>>> from edsr.scenario import load_scenario
>>> traj = simulate(load_scenario("paper", ["sim.t_final_s=0.04"]), "baseline", seed=0)
>>> traj.x.shape[1:], traj.termination == Termination.HORIZON, traj.termination.message
((4, 4), True, 'the run reached the horizon sim.t_final_s without completing')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .barriers import PAIRS, all_barriers, with_crossings
from .scenario import Scenario
from .verdict import MessageEnum

#: The run's signals, declared once: name and per-row shape of every grid signal (one row per
#: integration point t_n) and every numeric sample signal (one row per sampling instant t_k),
#: in the order of a run file's lossless blocks. The run-file layout, ``load_run``, replay's
#: comparison and the run-file writer's windows derive from these lists; the check at the end
#: of this module fails when a field of :class:`Trajectory` is missing from them.
GRID_SIGNALS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("t", ()), ("x", (4, 4)), ("xbar_h", (4,)), ("rho_hat", (2,)), ("gamma", (2,)),
    ("gamma_hat", (2,)), ("u_applied", (2,)), ("e", (4,)), ("e_dot", (4,)),
)
SAMPLE_SIGNALS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("sample_t", ()), ("u_s", (2,)), ("phi", (2,)), ("delta", (4,)), ("h", (4,)),
    ("xi_h", (2,)), ("disturbance", (4,)), ("solve_s", ()), ("e_pre", (4,)),
    ("e_dot_pre", (4,)), ("min_margin", ()),
)
#: Per-sample values that are not float64 rows: a bool array and three tuples of strings.
SAMPLE_LABELS = ("triggered", "reasons", "qp_status", "qp_backup")
#: ``qp_backup`` values: how the ``qp.on_infeasible = "backup"`` fallback re-solved eq20 after
#: an unusable solve ('' when eq20 was usable, not solved, or another fallback applied): with
#: H's rows soft (level 1), with every pair row soft and only each CAV's own lane and speed
#: rows hard (level 2), or neither usable (the last input held; ``held_misreported`` when a
#: level's verdict was contradicted by :func:`edsr.qp.checks.checked_solve`, a solver defect).
#: docs/REPAIR.md, "The backup law".
BACKUP_LABELS = ("", "soft_H", "soft_pairs", "held", "held_misreported")
#: Signals that measure the machine, not the model (never compared by replay).
TIMING_SIGNALS = ("solve_s", "wall_s")
RUN_FIELDS = ("scenario", "controller", "seed")
OUTCOME_FIELDS = ("termination", "t_complete", "t_end", "wall_s")


def signal_width(shape: tuple[int, ...]) -> int:
    """Float64 values per row of a signal of per-row ``shape``."""
    return math.prod(shape)




class Termination(MessageEnum):
    """How a run ended (``Trajectory.termination``); each member's ``message`` says what it
    means for the run's verdicts."""

    COMPLETED = "completed", ("B reached its target lane (within sim.sigma_m) and the run "
                              "stopped there (sim.stop_on_completion)")
    HORIZON = "horizon", "the run reached the horizon sim.t_final_s without completing"
    QP_INFEASIBLE = "qp_infeasible", (
        "eq20's QP had no usable solution and qp.on_infeasible stopped the run (the paper's "
        "premature termination); Theorem 1's feasibility hypothesis failed (unless the "
        "solve that stopped it was misreported, which the summary then says)")
    DIVERGED = "diverged", ("a speed, rho_hat or state blew up or became non-finite: the run "
                            "is never safe (docs/MODEL_CHOICES.md, divergence)")
    STOPPED = "stopped", ("the run was interrupted (a signal) before its end: only its prefix "
                          "is known; replay compares the prefix")


TERMINATIONS = Termination.values()
#: Keys ``edsr simulate --json`` promises (DESIGN.md); :func:`summary` adds a few more.
CONTRACT_KEYS = ("scenario", "controller", "seed", "completed", "t_complete", "t_end", "steps",
                 "qp_solves", "qp_infeasible", "min_barrier", "min_barrier_by_pair",
                 "unsafe_intervals", "eps_range", "wall_s")


@dataclass(frozen=True, slots=True, kw_only=True)
class Trajectory:
    """A closed-loop run (grid signals, sample records, outcome)."""

    scenario: Scenario
    controller: str
    seed: int
    # integration grid, N points
    t: np.ndarray            # (N,) s
    x: np.ndarray            # (N, 4, 4) states of A, B, H, U: [x_m, y_m, theta_rad, v_mps]
    xbar_h: np.ndarray       # (N, 4) HDV estimate
    rho_hat: np.ndarray      # (N, 2)
    gamma: np.ndarray        # (N, 2) attack, m/s^2
    gamma_hat: np.ndarray    # (N, 2) compensation, m/s^2
    u_applied: np.ndarray    # (N, 2) u = u^s - gamma_hat (after saturation if enabled)
    e: np.ndarray            # (N, 4) HDV estimation error x_H - xbar_H
    e_dot: np.ndarray        # (N, 4)
    # samples, K points
    sample_t: np.ndarray     # (K,)
    u_s: np.ndarray          # (K, 2) QP accelerations held over each sample
    phi: np.ndarray          # (K, 2) steering held over each sample
    delta: np.ndarray        # (K, 4) CLF slacks (NaN when no solve)
    h: np.ndarray            # (K, 4) adaptive terms of eq14 over each sample
    xi_h: np.ndarray         # (K, 2) HDV inputs u_H, phi_H
    disturbance: np.ndarray  # (K, 4) HDV disturbances
    triggered: np.ndarray    # (K,) bool
    reasons: tuple[str, ...]     # (K,) comma-joined trigger reasons ('' when none)
    qp_status: tuple[str, ...]   # (K,) QpStatus value, or 'held'
    qp_backup: tuple[str, ...]   # (K,) a BACKUP_LABELS value: the backup level used
    solve_s: np.ndarray      # (K,) QP wall time (eq20's plus the backup levels' solves);
    #                          NaN where not timed per solve (the fast kernel's in-loop
    #                          solver), 0 where no QP was solved
    e_pre: np.ndarray        # (K, 4) e at t_k before the reset (what the trigger saw)
    e_dot_pre: np.ndarray    # (K, 4)
    min_margin: np.ndarray   # (K,) min eq19 row margin at the applied input (NaN: no solve;
    #                           not the run's safety margin, edsr.run_margins; run-file name)
    # outcome
    termination: Termination     # a plain string is accepted and converted
    t_complete: float | None
    t_end: float
    wall_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "termination", Termination(self.termination))

    @property
    def eps(self) -> np.ndarray:
        """Speed errors eps_A, eps_B = v - v_d (eq22), (N, 2)."""
        return self.x[:, :2, 3] - self.scenario.cav.v_desired_mps

    @property
    def completed(self) -> bool:
        return self.termination == Termination.COMPLETED

    @property
    def diverged(self) -> bool:
        """The run ended ``diverged`` or a recorded state is non-finite: never safe.

        The rule of docs/MODEL_CHOICES.md ("divergence"): such a run's safety margin is
        -inf (:func:`edsr.run_margins.safety_margin`), ``edsr simulate`` exits 1, forward
        invariance is violated, and the falsifier, the gate and the audit count it as unsafe.
        """
        return self.termination == Termination.DIVERGED or not (
            np.isfinite(self.x).all() and np.isfinite(self.xbar_h).all()
            and np.isfinite(self.rho_hat).all())

    @property
    def steps(self) -> int:
        return int(self.sample_t.shape[0])

    @property
    def qp_solves(self) -> int:
        return int(np.count_nonzero(self.triggered))

    @property
    def qp_infeasible(self) -> int:
        return sum(1 for s in self.qp_status if s.startswith("infeasible"))

    @property
    def qp_failures(self) -> int:
        return sum(1 for s in self.qp_status if s not in ("held", "optimal",
                                                          "optimal_inaccurate"))

    @property
    def qp_status_counts(self) -> dict[str, int]:
        """How many solves ended in each status (``QpStatus`` values, 'held' samples left
        out), keys sorted: what ``qp_infeasible`` and ``qp_failures`` add up, by status, so
        that a ``misreported_*`` verdict (:mod:`edsr.qp.checks`) is seen by name."""
        counts: dict[str, int] = {}
        for s in self.qp_status:
            if s != "held":
                counts[s] = counts.get(s, 0) + 1
        return dict(sorted(counts.items()))

    @property
    def qp_backup_counts(self) -> dict[str, int]:
        """At how many samples each level of the ``qp.on_infeasible = "backup"`` fallback ran
        (:data:`BACKUP_LABELS` order, levels that never ran left out; {} without the backup)."""
        return {b: n for b in BACKUP_LABELS[1:] if (n := self.qp_backup.count(b))}

    def barriers(self, *, before: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Every barrier of eq2-eq4 on the grid (name -> (N,)), with an eq4 ellipse crossed
        between two grid points marked at the later one (:func:`edsr.barriers.with_crossings`).
        A speed that underflows makes eq4 inf or NaN (0/0): that is the value, and the verdict
        says not safe, so numpy is not asked to warn about it. ``before``: the grid row before
        this one's first, when this is a window of a run (the recorder's)."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            bars = all_barriers(self.x, self.scenario)
        # a pass between two grid points
        return with_crossings(bars, self.x, self.scenario, before=before)


def min_barrier(bars: dict[str, np.ndarray]) -> float:
    """The minimum over every barrier and grid point; NaN if any value is NaN (a NaN barrier
    is not >= 0, so the run is not safe: Python's ``min`` would skip it unless it came
    first)."""
    return float(np.min([v.min() for v in bars.values()]))


def unsafe_intervals(t: np.ndarray, b: np.ndarray) -> list[list[float]]:
    """Maximal grid intervals [t0, t1] on which b is not >= 0 (negative or NaN)."""
    neg = ~(b >= 0)
    if not neg.any():
        return []
    edges = np.diff(neg.astype(np.int8))
    starts = [int(i) for i in np.flatnonzero(edges == 1) + 1]
    ends = [int(i) for i in np.flatnonzero(edges == -1)]
    if neg[0]:
        starts.insert(0, 0)
    if neg[-1]:
        ends.append(len(b) - 1)
    return [[float(t[s]), float(t[e])] for s, e in zip(starts, ends, strict=True)]


def summary(traj: Trajectory) -> dict[str, Any]:
    """The JSON contract of ``edsr simulate`` (DESIGN.md)."""
    bars = traj.barriers()
    pairs = [f"{i}-{j}" for i, j in PAIRS]
    eps = traj.eps
    return {
        "scenario": traj.scenario.name,
        "controller": traj.controller,
        "seed": traj.seed,
        "completed": traj.completed,
        "termination": traj.termination.value,
        "diverged": traj.diverged,
        "t_complete": traj.t_complete,
        "t_end": traj.t_end,
        "steps": traj.steps,
        "qp_solves": traj.qp_solves,
        "qp_infeasible": traj.qp_infeasible,
        "qp_failures": traj.qp_failures,
        "qp_status_counts": traj.qp_status_counts,
        "qp_backup_counts": traj.qp_backup_counts,
        "min_barrier": min_barrier(bars),
        "min_barrier_by_pair": {p: float(bars[p].min()) for p in pairs},
        "min_barrier_other": {k: float(v.min()) for k, v in bars.items() if k not in pairs},
        "unsafe_intervals": {p: unsafe_intervals(traj.t, bars[p]) for p in pairs
                             if not (bars[p] >= 0).all()},
        "eps_range": {"A": [float(eps[:, 0].min()), float(eps[:, 0].max())],
                      "B": [float(eps[:, 1].min()), float(eps[:, 1].max())]},
        "rho_hat_max": [float(traj.rho_hat[:, 0].max()), float(traj.rho_hat[:, 1].max())],
        "wall_s": traj.wall_s,
    }


def unusable_note(out: dict[str, Any]) -> str:
    """``", N unusable (k status, ...)"`` for a :func:`summary` whose unusable solves are not
    all ``infeasible*`` (a solver failure, or a verdict :mod:`edsr.qp.checks` contradicted,
    ``misreported_*``), else ''; what follows "M infeasible" in a human summary."""
    if out["qp_failures"] == out["qp_infeasible"]:
        return ""
    parts = [f"{n} {s}" for s, n in out["qp_status_counts"].items()
             if s not in ("optimal", "optimal_inaccurate")]
    return f", {out['qp_failures']} unusable ({', '.join(parts)})"


def backup_note(out: dict[str, Any]) -> str:
    """``", backup at N samples (k level, ...)"`` for a :func:`summary` of a run whose
    ``qp.on_infeasible = "backup"`` fallback ran, else ''; what follows the solve counts in a
    human summary."""
    ran = out["qp_backup_counts"]
    if not ran:
        return ""
    levels = ", ".join(f"{n} {b}" for b, n in ran.items())
    return f", backup at {sum(ran.values())} samples ({levels})"


def misreport_note(out: dict[str, Any]) -> str:
    """For a :func:`summary` of a run that eq20 stopped (``qp_infeasible``) with solves whose
    verdict :mod:`edsr.qp.checks` contradicted (``misreported_*``): a sentence saying the
    stop may be the solver's defect, not the model's; else ''. (Until 2026-12-25 the
    termination's message said so on every such stop, a true infeasible QP included.)"""
    wrong = {s: n for s, n in out["qp_status_counts"].items() if s.startswith("misreported_")}
    if out["termination"] != Termination.QP_INFEASIBLE.value or not wrong:
        return ""
    counts = ", ".join(f"{n} {s}" for s, n in wrong.items())
    return (f"{counts}: a solver verdict edsr.qp.checks contradicted (a misreported_infeasible "
            "QP was feasible); if the stopping solve is one, the stop is a solver defect, not "
            "a failed feasibility hypothesis: pick another [qp] backend")


def _check_declarations() -> None:
    declared = [*RUN_FIELDS, *(n for n, _ in GRID_SIGNALS), *(n for n, _ in SAMPLE_SIGNALS),
                *SAMPLE_LABELS, *OUTCOME_FIELDS]
    actual = [f.name for f in fields(Trajectory)]
    if sorted(declared) != sorted(actual):
        raise AssertionError(
            "Trajectory's fields and the signal declarations of edsr/trajectory.py drifted: "
            f"only declared {sorted(set(declared) - set(actual))}, "
            f"only fields {sorted(set(actual) - set(declared))}")


_check_declarations()
