"""Ball-arithmetic (arb) re-check of refutations, independent of the 60-digit decimal checker.

A refutation says: at this point of the claim's ORIGINAL variables every hypothesis holds and
the target fails. Here the claim's original expressions are evaluated again in arb balls
(python-flint), which enclose the exact value rigorously, at increasing precision until every
margin's sign is certain: each hypothesis margin > 0 and the target margin < 0 (``confirmed``),
or some margin is certainly on the wrong side (``contradicted``). A margin whose ball still
contains 0 at :data:`MAX_BITS` is ``undecided``: the decimal checker accepted it only with
|margin| > 1e-45, so this too contradicts it. This is the only module that imports flint
(``pip install python-flint``).

The pulse-train refutation of "there exists t1" is re-checked from its parameters: the eq25
integral at the plateau starts is recomputed by exact trapezoids over the pulse's breakpoints
(exact for a piecewise-linear eps), the violation at each sampled plateau start is certified in
arb, and the all-periods argument is redone in its own form: the exponent
log|eta| + kappa t_k - rho_hat(t_k) is affine in k, certified > 0 at k = 0, with slope >= 0.

Example
-------
>>> from fractions import Fraction as F
>>> from verification.claims import claim_named
>>> res = recheck_point(claim_named("t1_dominance_pointwise"),
...                     {"eps": F(10), "gamma": F(-20), "rho_hat": F(1082, 363), "t": F(4)})
>>> res.verdict
'confirmed'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from itertools import pairwise
from typing import Any, Literal

from .errors import MissingDependency
from .precision import Num
from .spec import Claim

#: Working precisions tried in turn (bits).
PRECISIONS = (128, 256, 512, 1024)
#: The largest precision tried before a margin counts as ``undecided``.
MAX_BITS = PRECISIONS[-1]

INSTALL = ("pip install python-flint (a dependency of edsr-suite: `pip install -e .` "
           "installs it)")

Verdict = Literal["confirmed", "contradicted", "undecided"]


def _flint() -> Any:
    try:
        import flint
    except ImportError:
        raise MissingDependency("the ball-arithmetic cross-check of `edsr certify` needs "
                                f"python-flint: {INSTALL}") from None
    return flint


def arb_backend() -> Num:
    """A :class:`~verification.precision.Num` over arb balls (at flint's working precision)."""
    flint = _flint()

    def num(x: Any) -> Any:
        if isinstance(x, flint.arb):
            return x
        q = Fraction(x)
        return flint.arb(flint.fmpq(q.numerator, q.denominator))

    return Num(name="arb", num=num, exp=lambda a: a.exp(), sqrt=lambda a: a.sqrt(),
               abs=abs, log=lambda a: a.log())


@dataclass(frozen=True, slots=True, kw_only=True)
class BallResult:
    """Outcome of one arb re-check.

    Attributes
    ----------
    verdict
        ``confirmed``, ``contradicted`` or ``undecided`` (module docstring).
    bits
        Precision of the last evaluation.
    margins
        Each margin's ball as arb prints it (hypotheses by name, then ``target``).
    message
        What failed, if anything.
    """

    verdict: Verdict
    bits: int
    margins: dict[str, str] = field(default_factory=dict)
    message: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"verdict": self.verdict, "bits": self.bits, "margins": self.margins,
                "message": self.message}


def _signs(margins: Mapping[str, Any], negative: frozenset[str],
           closed: frozenset[str] = frozenset()) -> tuple[Verdict, list[str]]:
    """``confirmed`` when each margin is certainly > 0 (certainly < 0 for the ``negative``;
    exactly 0 is enough for the ``closed`` ones, non-strict hypotheses)."""
    wrong, unsure = [], []
    for name, ball in margins.items():
        want_neg = name in negative
        if (ball < 0) if want_neg else (ball > 0):
            continue
        if name in closed and ball.is_zero():
            continue
        if (ball >= 0) if want_neg else (ball <= 0):
            wrong.append(name)
        else:
            unsure.append(name)
    if wrong:
        return "contradicted", wrong
    return ("undecided", unsure) if unsure else ("confirmed", [])


def recheck_point(claim: Claim, point: Mapping[str, Fraction]) -> BallResult:
    """Re-check a point refutation of ``claim`` in arb (module docstring).

    Parameters
    ----------
    claim : Claim
        A claim with an original form.
    point : mapping of str to Fraction
        The refuting point, in the claim's original variables.
    """
    flint = _flint()
    if claim.original_target is None:
        return BallResult(verdict="contradicted", bits=0,
                          message=f"claim {claim.name} has no original form to refute")
    names = {v.name for v in claim.original_variables}
    if set(point) != names:
        return BallResult(verdict="contradicted", bits=0,
                          message=f"the point gives {sorted(point)}, the claim's original "
                                  f"variables are {sorted(names)}")
    m = arb_backend()
    verdict: Verdict = "undecided"
    shown: dict[str, str] = {}
    bad: list[str] = []
    bits = PRECISIONS[0]
    for bits in PRECISIONS:
        with flint.ctx.workprec(bits):
            x = {k: m.num(v) for k, v in point.items()}
            margins = {h.name: h.margin(x, m) for h in claim.original_hypotheses}
            margins["target"] = claim.original_target.margin(x, m)
            verdict, bad = _signs(margins, frozenset({"target"}), frozenset(
                h.name for h in claim.original_hypotheses if not h.strict))
            shown = {k: v.str(10, radius=True) for k, v in margins.items()}
        if verdict != "undecided":
            break
    message = {"confirmed": "every hypothesis margin certainly > 0 and the target margin "
                            "certainly < 0",
               "contradicted": f"certainly on the wrong side: {bad}",
               "undecided": f"sign not certain at {bits} bits: {bad}"}[verdict]
    return BallResult(verdict=verdict, bits=bits, margins=shown, message=message)


def _pulse_breaks(period: Fraction, ramp: Fraction, height: Fraction,
                  t_end: Fraction) -> list[tuple[Fraction, Fraction]]:
    """(t, eps) at every breakpoint of the pulse train on [0, t_end] (eps piecewise linear)."""
    out = []
    k = 0
    while k * period <= t_end:
        base = k * period
        for dt, val in ((0, 0), (period - 3 * ramp, 0), (period - 2 * ramp, height),
                        (period - ramp, height), (period, 0)):
            if base + dt <= t_end:
                out.append((base + dt, Fraction(val)))
        k += 1
    return out


def _integral(breaks: list[tuple[Fraction, Fraction]]) -> Fraction:
    return sum(((b - a) * (ya + yb) / 2 for (a, ya), (b, yb) in pairwise(breaks)), Fraction(0))


def recheck_pulse(claim: Claim, trajectory: Mapping[str, str], *, periods: int = 12
                  ) -> BallResult:
    """Re-check a pulse-train refutation of "there exists t1" from its parameters.

    Parameters
    ----------
    claim : Claim
        The trajectory-level claim (its ``alpha``, ``kappa``, ``eta_bar``, ``kappa_bar``).
    trajectory : mapping
        The refutation's ``trajectory`` record: ``period_s``, ``ramp_s``, ``height_mps``,
        ``alpha``, ``eta``, ``kappa`` as exact rationals in strings.
    periods : int
        Plateau starts t_k (k < periods) at which the violation is certified in arb.
    """
    flint = _flint()
    try:
        p, d, h, al, eta, kap = (Fraction(trajectory[k]) for k in (
            "period_s", "ramp_s", "height_mps", "alpha", "eta", "kappa"))
    except (KeyError, TypeError, ValueError, ZeroDivisionError) as exc:
        return BallResult(verdict="contradicted", bits=0,
                          message=f"unreadable pulse-train parameters: {exc!r}")
    params = claim.params
    problems = []
    if al != params.get("alpha"):
        problems.append(f"alpha={al} is not the claim's alpha={params.get('alpha')}")
    if abs(eta) > params["eta_bar"] or abs(kap) > params["kappa_bar"]:
        problems.append("eta or kappa outside Assumption 1")
    if not h > params["kappa"]:
        problems.append(f"height {h} not outside Upsilon (radius {params['kappa']})")
    if not (0 < 3 * d <= p):
        problems.append("pulse geometry: need 0 < 3 ramp <= period")
    if eta == 0:
        problems.append("eta = 0: no attack, no violation")
    if problems:
        return BallResult(verdict="contradicted", bits=0, message="; ".join(problems))

    def t_k(k: int) -> Fraction:
        return k * p + p - 2 * d

    breaks = [_pulse_breaks(p, d, h, t_k(k)) for k in range(max(periods, 3))]
    rho = [al * _integral(b) for b in breaks]
    if any(b[-1] != (t_k(k), h) for k, b in enumerate(breaks)):
        return BallResult(verdict="contradicted", bits=0,
                          message="eps at the plateau starts is not the pulse height")
    expo = [kap * t_k(k) - rho[k] for k in range(len(rho))]  # minus log|eta|
    slope = expo[1] - expo[0]
    if any(expo[k + 1] - expo[k] != slope for k in range(len(expo) - 1)):
        return BallResult(verdict="contradicted", bits=0,
                          message="kappa t_k - rho_hat(t_k) is not affine in k")
    if slope < 0:
        return BallResult(verdict="contradicted", bits=0,
                          message=f"exponent slope {slope} < 0: later periods do not violate")
    m = arb_backend()
    shown: dict[str, str] = {}
    verdict: Verdict = "undecided"
    bad: list[str] = []
    bits = PRECISIONS[0]
    for bits in PRECISIONS:
        with flint.ctx.workprec(bits):
            margins = {"exponent at k=0": m.log(m.num(abs(eta))) + m.num(expo[0])}
            for k in range(periods):
                # |eps||gamma| - |eps| exp(rho_hat) at t_k, with gamma = eta exp(kappa t)
                margins[f"violation at t={float(t_k(k)):g}"] = (
                    m.num(h) * m.num(abs(eta)) * m.exp(m.num(kap * t_k(k)))
                    - m.num(h) * m.exp(m.num(rho[k])))
            verdict, bad = _signs(margins, frozenset())
            shown = {k: v.str(10, radius=True) for k, v in margins.items()}
        if verdict != "undecided":
            break
    message = {"confirmed": f"violation certified at {periods} plateau starts; exponent "
                            f"affine in k, > 0 at k=0, slope {slope} >= 0: every period "
                            "violates",
               "contradicted": f"certainly on the wrong side: {bad}",
               "undecided": f"sign not certain at {bits} bits: {bad}"}[verdict]
    return BallResult(verdict=verdict, bits=bits, margins=shown, message=message)

