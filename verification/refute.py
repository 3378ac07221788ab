"""Counterexample search for claims: random sampling plus local optimization, in ORIGINAL variables.

The search maximizes the robust violation ``min(-target, hyp_1, ..., hyp_n)`` of the claim's
original expressions (float arithmetic), so that a positive value is a point strictly inside
every hypothesis and strictly violating the target; the point is then rounded to rationals and
must pass :func:`verification.checker.check_point_refutation` at 60 digits. A failed search
proves nothing (the claim stays ``inconclusive``).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from .certificates import PointRefutation, PulseTrajectoryRefutation
from .checker import check_point_refutation
from .precision import FLOAT
from .spec import Claim
from .status import Status


def _robust_violation(claim: Claim, names: list[str], x: np.ndarray) -> float:
    point = dict(zip(names, (float(v) for v in x), strict=True))
    assert claim.original_target is not None
    try:
        vals = [-claim.original_target.margin(point, FLOAT)]
        vals += [h.margin(point, FLOAT) for h in claim.original_hypotheses]
    except (ValueError, OverflowError, ZeroDivisionError):
        return -math.inf
    out = min(vals)
    return out if math.isfinite(out) else -math.inf


def search_point(claim: Claim, *, seed: int = 0, samples: int = 4000,
                 starts: int = 5) -> PointRefutation | None:
    """A checked refuting point of ``claim`` in its original variables, or None.

    Parameters
    ----------
    claim : Claim
        A pointwise claim with an original form (``original_target`` set).
    seed : int
        Seed of the sampling stream (``numpy.random.SeedSequence``).
    samples, starts : int
        Random samples in the variables' search box; best samples refined by Nelder-Mead.
    """
    from scipy.optimize import minimize

    if claim.original_target is None or not claim.original_variables:
        return None
    names = [v.name for v in claim.original_variables]
    lo = np.array([float(v.lower if v.lower is not None else -10) for v in
                   claim.original_variables])
    hi = np.array([float(v.upper if v.upper is not None else 10) for v in
                   claim.original_variables])
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    pts = lo + (hi - lo) * rng.random((samples, len(names)))
    scores = np.array([_robust_violation(claim, names, p) for p in pts])
    order = np.argsort(-scores)[:starts]
    candidates = []
    for i in order:
        res = minimize(lambda x: -_robust_violation(claim, names, np.clip(x, lo, hi)), pts[i],
                       method="Nelder-Mead", options={"maxiter": 3000, "xatol": 1e-10,
                                                      "fatol": 1e-14})
        x = np.clip(res.x, lo, hi)
        candidates.append((_robust_violation(claim, names, x), x))
        candidates.append((scores[i], pts[i]))
    candidates.sort(key=lambda c: -c[0])
    for score, x in candidates:
        if not score > 0:
            break
        for den in (10**3, 10**6, 10**9):
            point = tuple((n, Fraction(float(v)).limit_denominator(den))
                          for n, v in zip(names, x, strict=True))
            ref = PointRefutation(claim=claim.name, point=point)
            if check_point_refutation(claim, ref).status is Status.REFUTED:
                return ref
    return None


def pulse_refutation(claim: Claim) -> PulseTrajectoryRefutation:
    """The periodic pulse train that refutes the existence of t1 (see the certificate class).

    Period 1 s, ramps of 1/20 s, height 2 kappa (outside Upsilon), the claim's alpha and the
    paper's attack rate; eta = 2 (CAV A of eq30). The gap exponent per period is
    kappa (P - 4 alpha d) > 0 whenever P > 4 alpha d, so the ramp is shortened for large alpha.
    """
    p = claim.params
    alpha, kappa = p["alpha"], p["kappa"]
    period = Fraction(1)
    ramp = min(Fraction(1, 20), period / (8 * alpha))
    return PulseTrajectoryRefutation(
        claim=claim.name, period=period, ramp=ramp, height=2 * kappa, alpha=alpha,
        eta=min(Fraction(2), p["eta_bar"]) if p["eta_bar"] >= 1 else Fraction(1),
        kappa=kappa, upsilon_radius=kappa, eta_bar=p["eta_bar"], kappa_bar=p["kappa_bar"])
