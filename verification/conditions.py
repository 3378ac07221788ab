"""Trajectory-level conditions of the proof of Theorem 1, as predicates over sampled runs.

Each predicate takes the grid ``t`` (s, increasing) and one CAV's ``eps`` (m/s), ``rho_hat``
and ``gamma`` (m/s^2) as 1-D numpy arrays of equal length, plus keyword parameters, and returns
a :class:`ConditionResult` with ``held`` and the first time it failed. They are what the audit
checks along runs for the claims that are not pointwise (see ``Claim.condition``).

Example
-------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 11)
>>> res = t1_dominance(t, np.ones(11), np.zeros(11), 2 * np.ones(11), kappa=0.5, t1_s=0.0)
>>> res.held, res.first_violation_t
(False, 0.0)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from edsr.verdict import Verdict

from .errors import InvalidTrajectory


@dataclass(frozen=True, slots=True, kw_only=True)
class ConditionResult(Verdict):
    """Outcome of one condition along one run: an :class:`edsr.verdict.Verdict` (held, first
    violation time, detail; no margin: each condition is a pointwise test on the grid)."""


def _arrays(t: np.ndarray, *others: np.ndarray) -> tuple[np.ndarray, ...]:
    arrs = tuple(np.asarray(a, dtype=float) for a in (t, *others))
    n = arrs[0].shape
    for name, a in zip(("t", "eps", "rho_hat", "gamma"), arrs, strict=False):
        if a.ndim != 1 or a.shape != n:
            raise InvalidTrajectory(f"{name} must be a 1-D array of the same length as t "
                                    f"({n[0] if n else 0}), got shape {a.shape}; pass one "
                                    "CAV's column, e.g. traj.eps[:, 1]")
        if not np.all(np.isfinite(a)):
            raise InvalidTrajectory(f"{name} has non-finite values; cut the run at divergence")
    if arrs[0].size and np.any(np.diff(arrs[0]) <= 0):
        raise InvalidTrajectory("t must be strictly increasing")
    return arrs


def _result(name: str, t: np.ndarray, bad: np.ndarray, detail: str) -> ConditionResult:
    idx = np.flatnonzero(bad)
    first = float(t[idx[0]]) if idx.size else None
    return ConditionResult(name=name, held=idx.size == 0, first_violation_t=first,
                           detail=detail + (f"; {idx.size} violating samples" if idx.size else ""))


def t1_dominance(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray, gamma: np.ndarray, *,
                 kappa: float, t1_s: float) -> ConditionResult:
    """Paragraph after eq29: for t >= t1, outside Upsilon (|eps| > kappa),
    |eps| |gamma| - |eps| exp(rho_hat) <= 0."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    r = np.abs(eps)
    with np.errstate(over="ignore"):
        bad = (t >= t1_s) & (r > kappa) & (r * np.abs(gamma) - r * np.exp(rho_hat) > 0)
    return _result("t1_dominance", t, bad, f"t1 = {t1_s} s, Upsilon radius {kappa}")


def dominance_onset(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray, gamma: np.ndarray, *,
                    kappa: float) -> float | None:
    """The smallest grid time t1 after which :func:`t1_dominance` holds, or None if it fails
    at the last sample (on a finite run "there exists t1" is only meaningful with a tail)."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    r = np.abs(eps)
    with np.errstate(over="ignore"):
        bad = (r > kappa) & (r * np.abs(gamma) - r * np.exp(rho_hat) > 0)
    idx = np.flatnonzero(bad)
    if not idx.size:
        return float(t[0]) if t.size else None
    if idx[-1] == t.size - 1:
        return None
    return float(t[idx[-1] + 1])


def strong_dominance(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray, gamma: np.ndarray, *,
                     kappa: float, c: float, t1_s: float, floor: float = 0.0) -> ConditionResult:
    """Repaired final step: for t >= t1 and |eps| > kappa,
    exp(rho_hat) >= |gamma| (1 + D / |eps|) with D = max(exp(-c t^2), floor), eq24's time part
    with ``compensator.boundary_layer`` = floor (makes Vdot <= 0, claims
    ``vdot_nonpositive_repaired``, ``repaired_layer_strong_dominance``)."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    r = np.abs(eps)
    out = (t >= t1_s) & (r > kappa)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        need = np.abs(gamma) * (1 + np.maximum(np.exp(-c * t**2), floor)
                                / np.where(r > 0, r, np.inf))
        bad = out & (np.exp(rho_hat) < need)
    layer = f", boundary layer {floor}" if floor > 0 else ""
    return _result("strong_dominance", t, bad,
                   f"t1 = {t1_s} s, radius {kappa}, c = {c}{layer}")


def vdot_nonpositive_outside(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray,
                             gamma: np.ndarray, *, kappa: float, t1_s: float,
                             tol: float = 1e-9) -> ConditionResult:
    """Final step: V = eps^2 does not increase between grid points where |eps| > kappa,
    t >= t1 (a finite-difference reading of Vdot <= 0; ``tol`` in m^2/s^2 per step)."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    v = eps**2
    bad = np.zeros(t.shape, dtype=bool)
    if t.size > 1:
        bad[:-1] = (t[:-1] >= t1_s) & (np.abs(eps[:-1]) > kappa) & (np.diff(v) > tol)
    return _result("vdot_nonpositive_outside", t, bad, f"t1 = {t1_s} s, radius {kappa}")


def rho_hat_integral(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray, gamma: np.ndarray, *,
                     alpha: float, rho0: float = 0.0, atol: float = 1e-3,
                     rtol: float = 1e-3, drift: float = 0.0) -> ConditionResult:
    """eq25's integral solution: rho_hat(t) = rho0 + drift t + alpha int_0^t |eps| (trapezoid
    on the grid, within ``atol + rtol * |rho_hat|``; ``drift`` is ``compensator.rho_drift``,
    0 in the paper)."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    integral = np.concatenate(([0.0], np.cumsum(np.diff(t) * (np.abs(eps[1:]) + np.abs(eps[:-1]))
                                                / 2)))
    want = rho0 + drift * t + alpha * integral
    bad = np.abs(rho_hat - want) > atol + rtol * np.abs(want)
    extra = f", drift = {drift}" if drift else ""
    return _result("rho_hat_integral", t, bad, f"alpha = {alpha}, rho0 = {rho0}{extra}")


def attack_term_decay(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray, gamma: np.ndarray, *,
                      c: float, t_from_s: float, bound: float) -> ConditionResult:
    """exp(-c t^2) |gamma(t)| <= ``bound`` for t >= ``t_from_s`` (claim attack_term_vanishes,
    on a finite run)."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    bad = (t >= t_from_s) & (np.exp(-c * t**2) * np.abs(gamma) > bound)
    return _result("attack_term_decay", t, bad, f"bound {bound} from t = {t_from_s} s")


def uub(t: np.ndarray, eps: np.ndarray, rho_hat: np.ndarray, gamma: np.ndarray, *,
        bound: float, t_settle_s: float) -> ConditionResult:
    """Definition 1 on a finite run: |eps(t)| <= ``bound`` for every t >= ``t_settle_s``."""
    t, eps, rho_hat, gamma = _arrays(t, eps, rho_hat, gamma)
    bad = (t >= t_settle_s) & (np.abs(eps) > bound)
    return _result("uub", t, bad, f"bound {bound} m/s after {t_settle_s} s")


#: Condition name (as in ``Claim.condition``) -> predicate.
CONDITIONS: dict[str, Callable[..., ConditionResult]] = {
    "t1_dominance": t1_dominance,
    "strong_dominance": strong_dominance,
    "vdot_nonpositive_outside": vdot_nonpositive_outside,
    "rho_hat_integral": rho_hat_integral,
    "attack_term_decay": attack_term_decay,
    "uub": uub,
}
