"""The second, independent checker of ``edsr certify``: does an SMT solver / ball arithmetic agree?

For each claim the verdict of the certification pipeline (LP / SOS / identity / refutation,
checked by :mod:`verification.checker`) is compared with what two procedures that share none of
its code find on their own:

- every pointwise polynomial claim is decided by z3 (:mod:`verification.smt`) from the claim's
  polynomial forms, never from a certificate: a ``verified`` claim must have an unsat negation,
  a ``refuted`` one a sat negation with the strict hypotheses kept strict (the polynomial form
  is a relaxation, so if it held, the original claim would hold too and the refutation would be
  wrong);
- every refutation is re-checked in arb ball arithmetic (:mod:`verification.ball`): the point in
  the original variables, or the pulse train's parameters.

The result, :class:`CrossCheck`, is ``agrees``, ``disagrees`` (``edsr certify`` then exits 1),
``timeout`` (z3 reached its limit; nothing contradicts the verdict) or ``not_applicable``
(nothing to compare: a trajectory-level condition left to the audit, or an ``inconclusive``
verdict, which claims nothing; z3's answer is still reported).

Example
-------
>>> from verification.certify import certify_claim
>>> from verification.claims import claim_named
>>> claim = claim_named("eq29_drop_clf_terms")
>>> cross_check(claim, certify_claim(claim, cross_check=False)).value
<CrossCheck.AGREES: 'agrees'>
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from .spec import Claim
from .status import Status

if TYPE_CHECKING:
    from .ball import BallResult
    from .certify import ClaimReport
    from .smt import SmtResult


class CrossCheck(StrEnum):
    """How the second checker's finding compares with the pipeline's verdict."""

    AGREES = "agrees"
    DISAGREES = "disagrees"
    TIMEOUT = "timeout"
    NOT_APPLICABLE = "not_applicable"

    @property
    def message(self) -> str:
        """What the value means and what to do about it."""
        return _MESSAGES[self]


_MESSAGES = {
    CrossCheck.AGREES: "z3 and/or arb reach the same verdict from the claim's own forms",
    CrossCheck.DISAGREES: "the second checker contradicts the verdict: a certificate, the "
                          "checker or a refutation is wrong; read cross_check_detail",
    CrossCheck.TIMEOUT: "z3 reached its time limit; raise --smt-timeout",
    CrossCheck.NOT_APPLICABLE: "nothing to compare: a trajectory-level condition (checked by "
                               "the audit) or an inconclusive verdict",
}

_ORDER = (CrossCheck.DISAGREES, CrossCheck.TIMEOUT, CrossCheck.AGREES)


@dataclass(frozen=True, slots=True, kw_only=True)
class CrossCheckResult:
    """The cross-check of one claim: its value, and what z3 and arb found."""

    value: CrossCheck
    message: str
    smt: SmtResult | None = None
    ball: BallResult | None = None

    def to_json(self) -> dict[str, Any]:
        return {"message": self.message,
                "smt": None if self.smt is None else self.smt.to_json(),
                "ball": None if self.ball is None else self.ball.to_json()}


def _smt_part(claim: Claim, status: Status, timeout_s: float
              ) -> tuple[CrossCheck, str, SmtResult]:
    from .smt import decide

    if status is Status.REFUTED:
        res = decide(claim, mode="strict", timeout_s=timeout_s)
        value = {"fails": CrossCheck.AGREES, "holds": CrossCheck.DISAGREES,
                 "unknown": CrossCheck.TIMEOUT}[res.verdict]
        text = {"fails": "z3: the polynomial form fails too (sat)",
                "holds": "z3: the polynomial form HOLDS (negation unsat), so the original "
                         "claim holds and the refutation is wrong",
                "unknown": f"z3: unknown ({res.reason})"}[res.verdict]
        return value, text, res
    res = decide(claim, mode="closure", timeout_s=timeout_s)
    if status in (Status.VERIFIED, Status.NUMERICALLY_CERTIFIED):
        value = {"holds": CrossCheck.AGREES, "fails": CrossCheck.DISAGREES,
                 "unknown": CrossCheck.TIMEOUT}[res.verdict]
        text = {"holds": "z3: negation unsat",
                "fails": f"z3: the claim FAILS at {res.model}"
                         + (" (checked exactly)" if res.model_checked else ""),
                "unknown": f"z3: unknown ({res.reason})"}[res.verdict]
        return value, text, res
    return CrossCheck.NOT_APPLICABLE, f"verdict {status.value} claims nothing; z3 says " \
                                      f"the claim {res.verdict}", res


def _ball_part(claim: Claim, refutation: dict[str, Any] | None
               ) -> tuple[CrossCheck, str, BallResult | None]:
    from .ball import recheck_point, recheck_pulse

    if not refutation:
        return CrossCheck.DISAGREES, "refuted without a refutation to re-check", None
    if "point" in refutation:
        try:
            point = {k: Fraction(v["exact"]) for k, v in refutation["point"].items()}
        except (KeyError, TypeError, ValueError, ZeroDivisionError) as exc:
            return CrossCheck.DISAGREES, f"unreadable refuting point: {exc!r}", None
        res = recheck_point(claim, point)
    elif "trajectory" in refutation:
        res = recheck_pulse(claim, refutation["trajectory"])
    else:
        return CrossCheck.DISAGREES, "refutation of an unknown form", None
    value = CrossCheck.AGREES if res.verdict == "confirmed" else CrossCheck.DISAGREES
    return value, f"arb ({res.bits} bits): {res.message}", res


def cross_check(claim: Claim, report: ClaimReport, *, timeout_s: float | None = None
                ) -> CrossCheckResult:
    """Compare ``report`` (the pipeline's verdict on ``claim``) with z3 and arb.

    Parameters
    ----------
    claim : Claim
        The claim; its polynomial and original forms are all that z3 and arb see.
    report : ClaimReport
        The pipeline's verdict: its status, and for a refutation its point or trajectory.
    timeout_s : float, optional
        z3's limit for this claim (default :data:`verification.smt.TIMEOUT_S`).

    Raises
    ------
    MissingDependency
        z3 or python-flint is not installed (the message says how to install them).
    """
    from .smt import TIMEOUT_S

    limit = TIMEOUT_S if timeout_s is None else timeout_s
    parts: list[tuple[CrossCheck, str]] = []
    smt = ball = None
    if claim.is_polynomial:
        value, text, smt = _smt_part(claim, report.status, limit)
        parts.append((value, text))
    if report.status is Status.REFUTED:
        value, text, ball = _ball_part(claim, report.refutation)
        parts.append((value, text))
    if not parts and claim.cells is not None:
        return CrossCheckResult(value=CrossCheck.NOT_APPLICABLE,
                                message=f"cell certificate, verdict {report.status.value}: no "
                                        "polynomial form for z3 (re-checked exactly by "
                                        "verification.cells.check_cells)")
    if not parts:
        return CrossCheckResult(value=CrossCheck.NOT_APPLICABLE,
                                message=f"trajectory-level, verdict {report.status.value}: "
                                        "no polynomial form and no refutation to re-check")
    found = {v for v, _ in parts}
    value = next((v for v in _ORDER if v in found), CrossCheck.NOT_APPLICABLE)
    return CrossCheckResult(value=value, message="; ".join(t for _, t in parts), smt=smt,
                            ball=ball)
