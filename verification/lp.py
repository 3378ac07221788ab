"""Handelman-style LP certificates: target = sum of non-negative multiples of hypothesis products.

For a claim ``g_1 >= 0, ..., g_n >= 0  =>  f >= 0`` search lambda >= 0 with
``f = sum_j lambda_j prod_{i in P_j} g_i`` over all products of at most ``degree`` factors,
by matching coefficients (an LP solved with HiGHS through :func:`scipy.optimize.linprog`).
HiGHS returns a vertex; the support's square system is then solved exactly over the rationals,
so an LP certificate is usually exact. The independent checker re-verifies it.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .certificates import LpCertificate
from .exact import rationalize, solve_consistent
from .poly import Monomial, Poly, product
from .spec import Claim

#: HiGHS status codes of scipy's linprog mapped to one of ``found``/``infeasible``/``failed``.
STATUS_MAP = {0: "found", 1: "failed", 2: "infeasible", 3: "failed", 4: "failed"}


@dataclass(frozen=True, slots=True, kw_only=True)
class LpResult:
    """Outcome of one LP search: ``status`` is found, infeasible or failed."""

    status: str
    degree: int
    certificate: LpCertificate | None
    solve_s: float
    message: str


def handelman_products(n_hypotheses: int, degree: int) -> list[tuple[int, ...]]:
    """All multisets of at most ``degree`` hypothesis indices, ``()`` (the constant 1) first."""
    out: list[tuple[int, ...]] = []
    for k in range(degree + 1):
        out.extend(itertools.combinations_with_replacement(range(n_hypotheses), k))
    return out


def _exact_multipliers(prods: list[Poly], target: Poly, x: np.ndarray,
                       monos: list[Monomial]) -> list[Fraction] | None:
    support = [j for j, xj in enumerate(x) if xj > 1e-9]
    rounded = [rationalize(float(xj), 10**6) if j in support else Fraction(0)
               for j, xj in enumerate(x)]
    total = Poly()
    for lam, pr in zip(rounded, prods, strict=True):
        if lam:
            total = total + pr * lam
    if (target - total).is_zero() and all(v >= 0 for v in rounded):
        return rounded
    a = [[prods[j].coefficient(m) for j in support] for m in monos]
    b = [target.coefficient(m) for m in monos]
    sol = solve_consistent(a, b)
    if sol is None or any(v < 0 for v in sol):
        return None
    out = [Fraction(0)] * len(prods)
    for j, val in zip(support, sol, strict=True):
        out[j] = val
    return out


def solve_lp(claim: Claim, *, degree: int) -> LpResult:
    """Search a Handelman certificate with products of at most ``degree`` hypotheses.

    Parameters
    ----------
    claim : Claim
        An inequality claim (``relation == ">="``).
    degree : int
        Largest number of hypothesis factors in one product.

    Returns
    -------
    LpResult
        ``found`` with an exact (or, failing that, float-rounded) certificate, or
        ``infeasible``/``failed`` with the solver's message.

    Raises
    ------
    ValueError
        ``degree`` is not an int >= 0.
    """
    if type(degree) is not int or degree < 0:
        raise ValueError(f"degree must be an int >= 0 (factors per Handelman product), got "
                         f"degree={degree!r}")
    from scipy.optimize import linprog

    t0 = time.perf_counter()
    hyps = [h.poly for h in claim.hypotheses]
    combos = handelman_products(len(hyps), degree)
    prods = [product(hyps[i] for i in c) for c in combos]
    monos = sorted({m for p in (*prods, claim.target) for m, _ in p.terms})
    index = {m: i for i, m in enumerate(monos)}
    a_eq = np.zeros((len(monos), len(prods)))
    for j, p in enumerate(prods):
        for m, c in p.terms:
            a_eq[index[m], j] = float(c)
    b_eq = np.zeros(len(monos))
    for m, c in claim.target.terms:
        b_eq[index[m]] = float(c)
    res = linprog(np.ones(len(prods)), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    solve_s = time.perf_counter() - t0
    status = STATUS_MAP.get(res.status, "failed")
    if status != "found":
        return LpResult(status=status, degree=degree, certificate=None, solve_s=solve_s,
                        message=str(res.message))
    x = np.asarray(res.x, dtype=float)
    resid = float(np.abs(a_eq @ x - b_eq).max(initial=0.0))
    exact = _exact_multipliers(prods, claim.target, x, monos)
    mult = exact if exact is not None else [rationalize(float(v), 10**6) for v in x]
    keep = [j for j in range(len(prods)) if mult[j] != 0 or x[j] > 1e-12]
    cert = LpCertificate(claim=claim.name, degree=degree,
                         products=tuple(combos[j] for j in keep),
                         multipliers=tuple(mult[j] for j in keep),
                         float_multipliers=tuple(float(x[j]) for j in keep),
                         residual=resid, solve_s=solve_s)
    return LpResult(status="found", degree=degree, certificate=cert,
                    solve_s=time.perf_counter() - t0,
                    message="exact" if exact is not None else "float-rounded")
