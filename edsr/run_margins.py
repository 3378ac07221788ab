"""Margins of a whole run: the safety margin and the UUB margin (DESIGN.md's "robustness").

Not to be confused with eq19's robust set R(t_k) (:mod:`edsr.robust_set`) or with eq19's row
margin at one sample (:func:`edsr.safety_qp.eq19_row_margin`, recorded as ``min_margin``):
those are about one QP; these are about a run. The falsifier's objective value (its
"robustness", JSON ``best_robustness``) and the gate's metric ``safety_robustness`` (a key of
``ci/baselines.json``, kept for compatibility) are :func:`safety_margin` of a run.

Both are plain functions of a :class:`~edsr.trajectory.Trajectory`, evaluated on the
integration grid (a violation between samples is a violation), negative when violated. The
property tests, the falsifier, the audit and the CI gate all use these.

Example
-------
>>> from edsr.scenario import load_scenario
>>> from edsr.simulator import simulate
>>> traj = simulate(load_scenario("paper", ["sim.t_final_s=0.1"]), "edsr")
>>> safety_margin(traj) > 0
True
"""

from __future__ import annotations

import math

import numpy as np

from .trajectory import Trajectory


def barrier_minima(traj: Trajectory) -> dict[str, float]:
    """Min over the grid of every barrier (b_ij, lane and speed bounds)."""
    return {k: float(v.min()) for k, v in traj.barriers().items()}


def safety_margin(traj: Trajectory, *, names: tuple[str, ...] | None = None) -> float:
    """Min over time and over the chosen constraints (default: all) of the barrier values.

    A run that diverged or whose state became non-finite (:attr:`Trajectory.diverged`) has
    margin -inf whatever its recorded barriers say: it is never safe (docs/MODEL_CHOICES.md,
    "divergence"), and it ranks as the most falsifying outcome. So has a run with a barrier
    that is NaN somewhere (a 0/0 ellipse: ``edsr simulate`` calls it UNSAFE): Python's ``min``
    skips a NaN that is not first, which made such a run's margin 2.0, safe.

    Units mix (b_ij is dimensionless, lane bounds in m, speed bounds in m/s); only the sign
    and the ordering within one constraint are meaningful.
    """
    if traj.diverged:
        return -math.inf
    mins = barrier_minima(traj)
    keys = names if names is not None else tuple(mins)
    values = [mins[k] for k in keys]
    if any(math.isnan(v) for v in values):
        return -math.inf
    return min(values)


def uub_margin(traj: Trajectory, *, bound: float, t_settle: float) -> float:
    """bound - max |eps_i(t)| over t >= t_settle and both CAVs (eq22).

    Returns +inf when the run ended before ``t_settle`` (nothing to check: vacuous).
    """
    mask = traj.t >= t_settle
    if not mask.any():
        return math.inf
    return float(bound - np.abs(traj.eps[mask]).max())
