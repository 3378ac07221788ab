"""A second decision procedure for polynomial claims: z3's nonlinear real arithmetic (nlsat).

The claim's own polynomial forms (hypotheses and target, exact rationals) are translated into
an SMT formula and its negation is decided: ``unsat`` means the claim holds on the whole
semialgebraic set, ``sat`` comes with a model that violates it. Nothing from the LP or SOS
solvers is used, so a wrong certificate, a wrong checker verdict or a wrong refutation shows up
as a disagreement. This is the only module that imports z3 (``pip install z3-solver``).

Two questions, because a strict hypothesis (``s > 0``) is relaxed to its closure for
certificates (:class:`verification.spec.Hypothesis`):

- ``closure``: every hypothesis ``>= 0`` and the target ``< 0`` (``!= 0`` for an identity).
  ``unsat`` is the statement a certificate proves.
- ``strict``: strict hypotheses ``> 0``, the others ``>= 0``, target ``< 0``. ``sat`` is a
  genuine polynomial counterexample (not one on a boundary the original domain excludes).

Example
-------
>>> from verification.claims import claim_named
>>> decide(claim_named("eq16_speed_clf")).verdict
'holds'
>>> res = decide(claim_named("t1_dominance_pointwise"), mode="strict")
>>> res.verdict, res.model_checked
('fails', True)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Literal

from .errors import MissingDependency
from .poly import Poly
from .spec import Claim

#: Default per-claim limit of the SMT solver (s).
TIMEOUT_S = 10.0
#: The longest limit z3 takes: its ``timeout`` is an unsigned 32-bit count of milliseconds.
TIMEOUT_MAX_S = (2**32 - 1) / 1000

INSTALL = ("pip install z3-solver (a dependency of edsr-suite: `pip install -e .` installs "
           "it)")


def _z3() -> Any:
    try:
        import z3
    except ImportError:
        raise MissingDependency(f"the SMT cross-check of `edsr certify` needs z3: {INSTALL}"
                                ) from None
    return z3


@dataclass(frozen=True, slots=True, kw_only=True)
class SmtResult:
    """What z3 decided for one claim.

    Attributes
    ----------
    verdict
        ``holds`` (negation unsat), ``fails`` (negation sat, ``model`` violates the claim) or
        ``unknown`` (time limit or solver gave up; ``reason`` says which).
    mode
        ``closure`` or ``strict`` (module docstring).
    model
        A violating point, exact rationals as strings (``fails`` only). Coordinates that are
        irrational algebraic numbers are given as z3 prints them.
    model_checked
        The model has rational coordinates and the claim's polynomials, evaluated exactly at
        it, satisfy the hypotheses and violate the target (``fails`` only).
    seconds
        Solver time.
    """

    verdict: Literal["holds", "fails", "unknown"]
    mode: str
    seconds: float
    reason: str = ""
    model: dict[str, str] = field(default_factory=dict)
    model_checked: bool = False

    def to_json(self) -> dict[str, Any]:
        return {"verdict": self.verdict, "mode": self.mode, "seconds": round(self.seconds, 6),
                "reason": self.reason, "model": self.model, "model_checked": self.model_checked}


def _to_z3(poly: Poly, names: dict[str, Any], z3: Any, ctx: Any) -> Any:
    """The polynomial as a z3 real term, coefficient by coefficient (exact rationals)."""
    terms = []
    for mono, coef in poly.terms:
        term = z3.Q(coef.numerator, coef.denominator, ctx)
        for var, exp in mono:
            term = term * (names[var] ** exp if exp > 1 else names[var])
        terms.append(term)
    if not terms:
        return z3.RealVal(0, ctx)
    return terms[0] if len(terms) == 1 else z3.Sum(terms)


def _exact_model(claim: Claim, model: Any, names: dict[str, Any], z3: Any,
                 strict: bool) -> tuple[dict[str, str], bool]:
    shown: dict[str, str] = {}
    point: dict[str, Fraction] = {}
    rational = True
    for name, ref in names.items():
        val = model.eval(ref, model_completion=True)
        if z3.is_rational_value(val):
            q = Fraction(val.numerator_as_long(), val.denominator_as_long())
            point[name] = q
            shown[name] = str(q)
        else:
            rational = False
            shown[name] = str(val)
    if not rational:
        return shown, False
    hyps_ok = all((h.poly.evaluate(point) > 0) if (strict and h.strict)
                  else (h.poly.evaluate(point) >= 0) for h in claim.hypotheses)
    tv = claim.target.evaluate(point)
    return shown, hyps_ok and (tv != 0 if claim.relation == "==" else tv < 0)


def decide(claim: Claim, *, mode: Literal["closure", "strict"] = "closure",
           timeout_s: float = TIMEOUT_S) -> SmtResult:
    """Decide the negation of a pointwise polynomial claim with z3 (QF_NRA, nlsat).

    Parameters
    ----------
    claim : Claim
        A pointwise claim (``claim.is_polynomial``).
    mode : {"closure", "strict"}
        How strict hypotheses enter (module docstring).
    timeout_s : float
        z3's time limit for this claim (s); reaching it gives ``unknown``.

    Raises
    ------
    MissingDependency
        z3 is not installed (the message says how to install it).
    """
    if not claim.is_polynomial:
        raise ValueError(f"claim {claim.name} is trajectory-level: no polynomial form to decide")
    if not 0 < timeout_s <= TIMEOUT_MAX_S:
        raise ValueError(f"timeout_s must be in (0, {TIMEOUT_MAX_S:.10g}], got "
                         f"timeout_s={timeout_s!r}")
    z3 = _z3()
    ctx = z3.Context()
    names = {v.name: z3.Real(v.name, ctx) for v in claim.variables}
    solver = z3.SolverFor("QF_NRA", ctx=ctx)
    solver.set("timeout", max(1, round(timeout_s * 1000)))
    for h in claim.hypotheses:
        g = _to_z3(h.poly, names, z3, ctx)
        solver.add(g > 0 if (mode == "strict" and h.strict) else g >= 0)
    target = _to_z3(claim.target, names, z3, ctx)
    solver.add(target != 0 if claim.relation == "==" else target < 0)
    t0 = time.perf_counter()
    answer = solver.check()
    seconds = time.perf_counter() - t0
    if answer == z3.unsat:
        return SmtResult(verdict="holds", mode=mode, seconds=seconds)
    if answer == z3.sat:
        shown, checked = _exact_model(claim, solver.model(), names, z3, mode == "strict")
        return SmtResult(verdict="fails", mode=mode, seconds=seconds, model=shown,
                         model_checked=checked)
    return SmtResult(verdict="unknown", mode=mode, seconds=seconds,
                     reason=str(solver.reason_unknown()))

