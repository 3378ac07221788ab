"""Negative controls of the second checker (z3 + arb) and of the solver status maps that no
other test had (a probe by helper 84, 2026-12-25, running helper 82's last plants): one-line
plants in verification/{crosscheck,smt,ball,lp,sos}.py passed every test of
tests/verification until these were written. Each test has its positive control beside it, so
a check that refuses everything fails too."""
from __future__ import annotations

import dataclasses
import decimal
import json
from fractions import Fraction as F

import pytest

from verification import ball, smt
from verification.certify import ClaimReport, certify_claim
from verification.claims import claim_named
from verification.crosscheck import CrossCheck, cross_check
from verification.poly import Poly
from verification.spec import Claim, Hypothesis, Variable
from verification.status import Status

_x = Poly.var("x")


def _claim(target: Poly, *hyps: tuple[Poly, bool]) -> Claim:
    return Claim(name="plant", equation="-", statement="-",
                 variables=(Variable(name="x", meaning="x", domain="real"),),
                 hypotheses=tuple(Hypothesis(name=f"h{i}", poly=h, source="-", strict=s)
                                  for i, (h, s) in enumerate(hyps)),
                 target=target, polynomialization="already polynomial")


def _report(claim: Claim, status: Status, kind: str = "lp", refutation: dict | None = None
            ) -> ClaimReport:
    return ClaimReport(name=claim.name, equation=claim.equation, status=status, kind=kind,
                       refutation=refutation)


def _arb_confirms(monkeypatch: pytest.MonkeyPatch) -> None:
    """A planted arb that confirms every refuting point: only z3 can object."""
    monkeypatch.setattr(ball, "recheck_point", lambda claim, point: ball.BallResult(
        verdict="confirmed", bits=0, message="planted: every point refutes"))


# ---- crosscheck.py -----------------------------------------------------------------------


def test_a_refutation_whose_polynomial_form_holds_disagrees_even_if_arb_confirms(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # plant: z3 "holds" on a refuted claim mapped to AGREES (arb contradicted the point in
    # every other test, so the z3 half of the verdict was never looked at)
    c = claim_named("eq29_compensator_and_attack")
    point = {"point": {v.name: {"exact": "1", "float": 1.0} for v in c.original_variables}}
    _arb_confirms(monkeypatch)
    res = cross_check(c, _report(c, Status.REFUTED, "refutation", point))
    assert res.smt is not None and res.smt.verdict == "holds"
    assert res.value is CrossCheck.DISAGREES and "HOLDS" in res.message
    t1 = claim_named("t1_dominance_pointwise")                       # the control
    assert cross_check(t1, certify_claim(t1, cross_check=False)).value is CrossCheck.AGREES


def test_a_refutation_is_decided_with_the_strict_hypotheses_kept_strict(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # plant: a refuted claim decided in closure mode; x > 0 and -x >= 0 meet only at the
    # excluded x = 0, so the only "counterexample" is on the boundary the claim excludes
    c = _claim(Poly.const(-1), (_x, True), (-_x, False))
    _arb_confirms(monkeypatch)
    res = cross_check(c, _report(c, Status.REFUTED, "refutation",
                                 {"point": {"x": {"exact": "0", "float": 0.0}}}))
    assert res.smt is not None and (res.smt.mode, res.smt.verdict) == ("strict", "holds")
    assert res.value is CrossCheck.DISAGREES
    real = _claim(Poly.const(-1), (_x, True))                         # the control: x = 1
    res = cross_check(real, _report(real, Status.REFUTED, "refutation",
                                    {"point": {"x": {"exact": "1", "float": 1.0}}}))
    assert res.smt is not None and (res.smt.mode, res.smt.verdict) == ("strict", "fails")
    assert res.value is CrossCheck.AGREES


def test_a_numerically_certified_false_claim_disagrees() -> None:
    # plant: only VERIFIED cross-checked; a "numerically_certified" (the solver's word) false
    # claim was then not_applicable, and no claim of the proof is numerically certified
    good = claim_named("eq29_drop_clf_terms")
    bad = dataclasses.replace(good, hypotheses=tuple(
        h for h in good.hypotheses if not h.name.startswith("choice")))
    res = cross_check(bad, _report(bad, Status.NUMERICALLY_CERTIFIED))
    assert res.value is CrossCheck.DISAGREES and res.smt is not None
    assert res.smt.verdict == "fails"
    assert cross_check(good, _report(good, Status.NUMERICALLY_CERTIFIED)).value \
        is CrossCheck.AGREES                                          # the control


def test_a_refuting_point_arb_cannot_sign_disagrees() -> None:
    # plant: arb's `undecided` mapped to AGREES (the undecided test called recheck_point only,
    # never cross_check); gamma = -exp(1) to 400 digits puts the target margin at ~1e-400
    c = claim_named("t1_dominance_pointwise")
    rep = certify_claim(c, cross_check=False)
    assert cross_check(c, rep).value is CrossCheck.AGREES             # the control
    ref = json.loads(json.dumps(rep.refutation))
    e = decimal.Context(prec=400).exp(decimal.Decimal(1))
    ref["point"] = {k: {"exact": str(v), "float": float(v)} for k, v in
                    {"eps": F(10), "gamma": -F(e), "rho_hat": F(1), "t": F(4)}.items()}
    res = cross_check(c, dataclasses.replace(rep, refutation=ref))
    assert res.ball is not None and res.ball.verdict == "undecided"
    assert res.value is CrossCheck.DISAGREES


# ---- smt.py: model_checked is the exact re-check of z3's model ----------------------------


def _translated_as(monkeypatch: pytest.MonkeyPatch, true: Poly, wrong: Poly) -> None:
    """A planted translation bug: ``true`` reaches z3 as ``wrong``."""
    real = smt._to_z3
    monkeypatch.setattr(smt, "_to_z3", lambda poly, names, z3, ctx: real(
        wrong if poly == true else poly, names, z3, ctx))


def test_a_model_where_the_target_is_zero_is_not_checked(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    # plant: `tv < 0` -> `tv <= 0`; z3's models always satisfy its own formula, so only a
    # wrong translation can hand model_checked a point where the true target is 0
    c = _claim(_x, (2 * _x, False), (-_x, False))  # x = 0 => x >= 0: holds
    assert smt.decide(c).verdict == "holds"                           # the control
    _translated_as(monkeypatch, _x, _x - 1)
    res = smt.decide(c)
    assert (res.verdict, res.model) == ("fails", {"x": "0"})
    assert res.model_checked is False


def test_a_model_outside_the_hypotheses_is_not_checked(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    # plant: model_checked without the hypotheses; x >= 1 and x <= 0 is empty (holds
    # vacuously), and a translation that drops the -1 lets z3 "refute" it at x = 0
    c = _claim(Poly.const(-1), (_x - 1, False), (-_x, False))
    assert smt.decide(c).verdict == "holds"                           # the control
    _translated_as(monkeypatch, _x - 1, _x)
    res = smt.decide(c)
    assert (res.verdict, res.model) == ("fails", {"x": "0"})
    assert res.model_checked is False
    ok = _claim(Poly.const(-1), (_x, False), (-_x, False))            # a real failure: checked
    assert smt.decide(ok).model_checked is True


# ---- ball.py ----------------------------------------------------------------------------


def test_arb_evaluates_every_original_hypothesis() -> None:
    # plant: the last original hypothesis (Assumption 1) dropped; eps = 10, t = 0, rho_hat = 0
    # and |gamma| = 6 > eta_bar = 5 violates it alone
    c = claim_named("t1_dominance_pointwise")
    pt = {"eps": F(10), "gamma": F(-6), "rho_hat": F(0), "t": F(0)}
    res = ball.recheck_point(c, pt)
    assert set(res.margins) == {h.name for h in c.original_hypotheses} | {"target"}
    assert res.verdict == "contradicted" and "Assumption 1" in res.message
    assert ball.recheck_point(c, {**pt, "gamma": F(-5)}).verdict == "confirmed"  # control


def _pulse(**change: str) -> dict[str, str]:
    c = claim_named("t1_dominance_exists")
    return {**certify_claim(c, cross_check=False).refutation["trajectory"], **change}


def test_arb_refuses_a_pulse_whose_gap_exponent_falls() -> None:
    # plant: `slope < 0` -> `slope < -100`; ramps of 13/50 s give slope -1/50 per period with
    # the 12 sampled plateau starts still violating (< 0 from k = 40 on)
    c = claim_named("t1_dominance_exists")
    assert ball.recheck_pulse(c, _pulse()).verdict == "confirmed"     # the control
    res = ball.recheck_pulse(c, _pulse(ramp_s="13/50"))
    assert res.verdict == "contradicted" and "slope -1/50 < 0" in res.message


def test_arb_refuses_a_pulse_on_the_upsilon_boundary() -> None:
    # plant: `h > kappa` -> `h >= kappa`; a height of exactly kappa is not outside Upsilon
    c = claim_named("t1_dominance_exists")
    kappa = str(c.params["kappa"])
    res = ball.recheck_pulse(c, _pulse(height_mps=kappa))
    assert res.verdict == "contradicted" and "not outside Upsilon" in res.message
    above = str(c.params["kappa"] + F(1, 10**6))                      # the control
    assert ball.recheck_pulse(c, _pulse(height_mps=above)).verdict == "confirmed"


# ---- status maps: the statuses each solver documents --------------------------------------

#: scipy.optimize.linprog ``status``: 0 optimal, 1 iteration limit, 2 infeasible,
#: 3 unbounded, 4 numerical difficulties.
LINPROG = {0: "found", 1: "failed", 2: "infeasible", 3: "failed", 4: "failed", 99: "failed"}


@pytest.mark.parametrize("code", sorted(LINPROG))
def test_lp_status_map(code: int) -> None:
    from verification.lp import STATUS_MAP

    assert STATUS_MAP.get(code, "failed") == LINPROG[code]


def test_an_infeasible_lp_is_reported_infeasible() -> None:
    # plant: HiGHS's 2 mapped to "failed" (certify_claim's notes then misreport the LP)
    from verification.lp import solve_lp

    false = _claim(_x, (_x + 1, False))          # x >= -1 => x >= 0: no multipliers exist
    assert solve_lp(false, degree=1).status == "infeasible"
    assert solve_lp(_claim(_x + 1, (_x, False)), degree=1).status == "found"   # control


def _cvxpy_statuses() -> dict[str, str]:
    s = pytest.importorskip("cvxpy").settings
    return {s.OPTIMAL: "found", s.OPTIMAL_INACCURATE: "found",  # the checker re-checks
            s.INFEASIBLE: "infeasible", s.INFEASIBLE_INACCURATE: "infeasible",
            s.UNBOUNDED: "failed", s.UNBOUNDED_INACCURATE: "failed",
            s.USER_LIMIT: "failed", s.SOLVER_ERROR: "failed",
            getattr(s, "INFEASIBLE_OR_UNBOUNDED", "infeasible_or_unbounded"): "failed"}


def test_an_infeasible_sos_program_is_reported_infeasible() -> None:
    from verification.sos import solve_sos

    assert solve_sos(_claim(Poly.const(-1), (_x, False)), order=1).status == "infeasible"
    assert solve_sos(_claim(_x * _x + 1), order=1).status == "found"   # the control


def test_sos_status_map() -> None:
    # plants: "optimal_inaccurate" -> "failed" (a usable Gram matrix thrown away: the claim
    # could end inconclusive) and "infeasible" -> "failed" (the next backend tried for nothing)
    from verification.sos import STATUS_MAP

    for status, want in _cvxpy_statuses().items():
        assert STATUS_MAP.get(status, "failed") == want, status


@pytest.mark.parametrize("trajectory", [{"period_s": None}, ["period_s"]], ids=["none", "list"])
def test_an_unreadable_pulse_train_disagrees_without_a_traceback(trajectory: object) -> None:
    # found with the plants: a None parameter or a non-mapping trajectory raised TypeError out
    # of cross_check (an internal error), where an unreadable point already disagreed
    c = claim_named("t1_dominance_exists")
    rec = trajectory if isinstance(trajectory, list) else {**_pulse(), **trajectory}
    res = cross_check(c, _report(c, Status.REFUTED, "refutation", {"trajectory": rec}))
    assert res.value is CrossCheck.DISAGREES and res.ball is not None
    assert res.ball.verdict == "contradicted" and "unreadable" in res.ball.message
