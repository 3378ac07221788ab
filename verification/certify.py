"""Certification pipeline: for each claim, LP first, SOS if the LP fails, then refutation search.

Every certificate or refutation goes through the independent checker; a solver's "optimal" is
never reported as a proof. The kind says what decided the claim: ``identity`` (exact
expansion), ``lp``, ``sos``, ``refutation`` (point or trajectory) or ``condition`` (left to the
audit along runs). Each verdict is then cross-checked by z3 and arb
(:mod:`verification.crosscheck`), which see only the claim, never the certificate.

Example
-------
>>> from verification.claims import claim_named
>>> certify_claim(claim_named("eq16_speed_clf")).status
<Status.VERIFIED: 'verified'>
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from .certificates import IdentityCertificate
from .checker import CheckResult, check
from .claims import CLAIMS
from .crosscheck import CrossCheck
from .spec import Claim
from .status import Status

#: Handelman degrees (number of factors per product) tried, in order.
LP_DEGREES = (1, 2, 3)
#: Putinar relaxation orders tried, in order.
SOS_ORDERS = (1, 2)


@dataclass(frozen=True, slots=True, kw_only=True)
class ClaimReport:
    """What ``edsr certify`` reports for one claim."""

    name: str
    equation: str
    status: Status
    kind: str
    residual: float | None = None
    min_eig: float | None = None
    solve_s: float = 0.0
    check_s: float = 0.0
    refutation: dict[str, Any] | None = None
    message: str = ""
    condition: str | None = None
    cross_check: CrossCheck | None = None
    cross_check_detail: dict[str, Any] | None = None
    cross_check_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The JSON object of the CLI contract (exactly its keys)."""
        return {"name": self.name, "equation": self.equation, "status": self.status.value,
                "kind": self.kind, "residual": self.residual, "min_eig": self.min_eig,
                "solve_s": round(self.solve_s, 6), "check_s": round(self.check_s, 6),
                "refutation": self.refutation,
                "cross_check": None if self.cross_check is None else self.cross_check.value,
                "cross_check_detail": self.cross_check_detail,
                "cross_check_s": round(self.cross_check_s, 6)}


def with_cross_check(claim: Claim, report: ClaimReport, *,
                     smt_timeout_s: float | None = None) -> ClaimReport:
    """``report`` with its :func:`verification.crosscheck.cross_check` filled in."""
    from .crosscheck import cross_check

    t0 = time.perf_counter()
    res = cross_check(claim, report, timeout_s=smt_timeout_s)
    return dataclasses.replace(report, cross_check=res.value, cross_check_detail=res.to_json(),
                               cross_check_s=time.perf_counter() - t0)


def _report(claim: Claim, kind: str, res: CheckResult, solve_s: float, extra: str = ""
            ) -> ClaimReport:
    return ClaimReport(name=claim.name, equation=claim.equation, status=res.status, kind=kind,
                       residual=res.residual, min_eig=res.min_eig, solve_s=solve_s,
                       check_s=res.check_s, refutation=res.refutation,
                       message=(res.message + extra).strip(), condition=claim.condition)


def certify_claim(claim: Claim, *, backends: Sequence[str] | None = None,
                  lp_degrees: Iterable[int] = LP_DEGREES, sos_orders: Iterable[int] = SOS_ORDERS,
                  seed: int = 0, cross_check: bool = True,
                  smt_timeout_s: float | None = None) -> ClaimReport:
    """Decide one claim (identity, LP, SOS, refutation, or the audit), then cross-check it.

    Parameters
    ----------
    claim : Claim
        The claim.
    backends : sequence of str, optional
        SOS backends to try in order (default: every installed one); the next one is tried
        only when a backend fails (not when it reports infeasible).
    lp_degrees, sos_orders : iterable of int
        Degrees/orders tried.
    seed : int
        Seed of the counterexample search.
    cross_check : bool
        Also run :func:`with_cross_check` (z3 and arb; needs z3-solver and python-flint).
    smt_timeout_s : float, optional
        z3's time limit for the claim (default :data:`verification.smt.TIMEOUT_S`).
    """
    report = _decide(claim, backends=backends, lp_degrees=lp_degrees, sos_orders=sos_orders,
                     seed=seed)
    return with_cross_check(claim, report, smt_timeout_s=smt_timeout_s) if cross_check \
        else report


def _decide(claim: Claim, *, backends: Sequence[str] | None, lp_degrees: Iterable[int],
            sos_orders: Iterable[int], seed: int) -> ClaimReport:
    if claim.relation == "==":
        res = check(claim, IdentityCertificate(claim=claim.name))
        return _report(claim, "identity", res, 0.0)
    if claim.cells is not None:
        from .cells import build_cells
        from .claims import CELL_GRID, cell_problem

        t0 = time.perf_counter()
        cert = build_cells(cell_problem(claim), *CELL_GRID, claim=claim.name)
        res = check(claim, cert)
        return _report(claim, "cells", res, time.perf_counter() - t0)
    if claim.trajectory:
        if claim.refuter == "pulse_train":
            from .refute import pulse_refutation

            t0 = time.perf_counter()
            ref = pulse_refutation(claim)
            res = check(claim, ref)
            return _report(claim, "refutation", res, time.perf_counter() - t0,
                           f" (audit condition: {claim.condition})")
        return ClaimReport(name=claim.name, equation=claim.equation,
                           status=Status.INCONCLUSIVE, kind="condition",
                           message=f"trajectory-level; checked along runs by the audit as "
                                   f"condition {claim.condition!r}", condition=claim.condition)
    from .lp import solve_lp

    solve_s = 0.0
    notes = []
    for deg in lp_degrees:
        lp = solve_lp(claim, degree=deg)
        solve_s += lp.solve_s
        if lp.certificate is not None:
            res = check(claim, lp.certificate)
            if res.status in (Status.VERIFIED, Status.NUMERICALLY_CERTIFIED):
                return _report(claim, "lp", res, solve_s, f" (degree {deg})")
        notes.append(f"LP degree {deg}: {lp.status}")
    from .sos import installed_backends, solve_sos

    tried_sos = False
    for order in sos_orders:
        if 2 * order < claim.target.degree():
            continue
        for backend in backends if backends is not None else installed_backends():
            tried_sos = True
            sos = solve_sos(claim, order=order, backend=backend)
            solve_s += sos.solve_s
            if sos.certificate is not None:
                res = check(claim, sos.certificate)
                if res.status in (Status.VERIFIED, Status.NUMERICALLY_CERTIFIED):
                    return _report(claim, "sos", res, solve_s,
                                   f" (order {order}, {backend})")
            notes.append(f"SOS order {order} {backend}: {sos.status}")
            if sos.status in ("infeasible", "found"):
                break
    from .refute import search_point

    t0 = time.perf_counter()
    point = search_point(claim, seed=seed)
    solve_s += time.perf_counter() - t0
    if point is not None:
        res = check(claim, point)
        return _report(claim, "refutation", res, solve_s, " after " + "; ".join(notes))
    return ClaimReport(name=claim.name, equation=claim.equation, status=Status.INCONCLUSIVE,
                       kind="sos" if tried_sos else "lp", solve_s=solve_s,
                       message="no certificate and no checked counterexample: "
                               + "; ".join(notes), condition=claim.condition)


def certify_all(claims: Iterable[Claim] = CLAIMS, **options: Any) -> tuple[ClaimReport, ...]:
    """:func:`certify_claim` over every claim (default: the whole proof)."""
    return tuple(certify_claim(c, **options) for c in claims)
