"""The second checker of `edsr certify` (z3 + arb): it agrees on the real claims, and catches
planted wrong verdicts, wrong refutations, false claims and checker bugs (negative controls)."""

from __future__ import annotations

import dataclasses
import json
from fractions import Fraction as F

import pytest
from click.testing import CliRunner

from verification import ball, checker, claims, expected, smt
from verification.certify import ClaimReport, certify_claim
from verification.claims import CLAIMS, claim_named
from verification.cli import certify
from verification.crosscheck import CrossCheck, cross_check
from verification.errors import MissingDependency
from verification.poly import Poly
from verification.spec import Claim
from verification.status import Status

#: What the second checker must say about every claim of the proof (pinned like EXPECTED): a
#: cell certificate (repaired_backup_feasible) has no polynomial form for z3 either.
_TRAJECTORY_LEVEL = ("rho_hat_integral", "uub", "strong_dominance")
PINNED = {c.name: (CrossCheck.NOT_APPLICABLE if c.condition in _TRAJECTORY_LEVEL
                   or c.cells is not None else CrossCheck.AGREES) for c in CLAIMS}


def _report(claim: Claim, status: Status, kind: str = "lp", refutation: dict | None = None
            ) -> ClaimReport:
    return ClaimReport(name=claim.name, equation=claim.equation, status=status, kind=kind,
                       refutation=refutation)


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: c.name)
def test_every_claim_of_the_proof_is_cross_checked(claim: Claim) -> None:
    rep = certify_claim(claim)
    assert rep.cross_check is PINNED[claim.name], rep.cross_check_detail
    detail = rep.cross_check_detail
    assert detail is not None and detail["message"]
    if claim.is_polynomial:  # z3 decided it from the polynomial forms
        want = "fails" if rep.status is Status.REFUTED else "holds"
        assert detail["smt"]["verdict"] == want
    if rep.status is Status.REFUTED:  # and arb re-checked the refutation
        assert detail["ball"]["verdict"] == "confirmed"


def test_smt_models_of_the_refuted_claims_check_exactly() -> None:
    for name in ("t1_dominance_pointwise", "vdot_nonpositive_outside_upsilon"):
        res = smt.decide(claim_named(name), mode="strict")
        assert res.verdict == "fails" and res.model_checked, res


# ---- negative controls: each plants one mistake and must get `disagrees` ---------------------


def test_false_inequality_reported_verified_disagrees() -> None:
    """eq29_drop_clf_terms without its hypothesis |eps| >= sqrt(delta/c3) is false; a pipeline
    (or checker) that calls it verified is caught, with an exactly checked counterexample."""
    good = claim_named("eq29_drop_clf_terms")
    bad = dataclasses.replace(good, hypotheses=tuple(
        h for h in good.hypotheses if not h.name.startswith("choice")))
    res = cross_check(bad, _report(bad, Status.VERIFIED))
    assert res.value is CrossCheck.DISAGREES
    assert res.smt is not None and res.smt.verdict == "fails" and res.smt.model_checked
    assert cross_check(good, _report(good, Status.VERIFIED)).value is CrossCheck.AGREES


def test_false_identity_reported_verified_disagrees() -> None:
    c = claim_named("eq29_common_fraction")
    wrong = dataclasses.replace(c, target=c.target + Poly.var("r") * Poly.var("s"))
    assert cross_check(wrong, _report(wrong, Status.VERIFIED, "identity")).value \
        is CrossCheck.DISAGREES


def test_true_claim_reported_refuted_disagrees() -> None:
    """A refutation of a claim whose polynomial relaxation holds must be wrong."""
    c = claim_named("eq29_compensator_and_attack")
    point = {"point": {v.name: {"exact": "1", "float": 1.0} for v in c.original_variables}}
    res = cross_check(c, _report(c, Status.REFUTED, "refutation", point))
    assert res.value is CrossCheck.DISAGREES
    assert res.smt is not None and res.smt.verdict == "holds"
    assert res.ball is not None and res.ball.verdict == "contradicted"


def test_tampered_refuting_point_disagrees() -> None:
    c = claim_named("t1_dominance_pointwise")
    rep = certify_claim(c, cross_check=False)
    assert cross_check(c, rep).value is CrossCheck.AGREES
    ref = json.loads(json.dumps(rep.refutation))
    ref["point"]["gamma"]["exact"] = "-2"  # |gamma| < exp(rho_hat): the target now holds
    res = cross_check(c, dataclasses.replace(rep, refutation=ref))
    assert res.value is CrossCheck.DISAGREES and res.ball.verdict == "contradicted"
    assert "target" in res.ball.message


def test_refuting_point_on_a_strict_boundary_disagrees() -> None:
    """|eps| = kappa exactly is not outside Upsilon (a strict hypothesis): contradicted."""
    c = claim_named("t1_dominance_pointwise")
    rep = certify_claim(c, cross_check=False)
    ref = json.loads(json.dumps(rep.refutation))
    ref["point"]["eps"]["exact"] = str(c.params["kappa"])
    res = cross_check(c, dataclasses.replace(rep, refutation=ref))
    assert res.value is CrossCheck.DISAGREES and res.ball.verdict == "contradicted"
    assert "outside Upsilon" in res.ball.message


def test_margin_below_arb_resolution_is_undecided_and_disagrees() -> None:
    """gamma = -exp(rho_hat) to 400 digits: the target margin |eps|(exp(rho_hat) - |gamma|) is
    ~1e-400, which no precision up to MAX_BITS can sign (and the decimal checker rejects)."""
    import decimal

    c = claim_named("t1_dominance_pointwise")
    e = decimal.Context(prec=400).exp(decimal.Decimal(1))
    pt = {"eps": F(10), "gamma": -F(e), "rho_hat": F(1), "t": F(4)}
    res = ball.recheck_point(c, pt)
    assert res.verdict == "undecided" and res.bits == ball.MAX_BITS
    assert "target" in res.message


def test_refuted_without_a_refutation_disagrees() -> None:
    c = claim_named("vdot_nonpositive_outside_upsilon")
    assert cross_check(c, _report(c, Status.REFUTED, "refutation")).value \
        is CrossCheck.DISAGREES


@pytest.mark.parametrize(("field", "value"), [("kappa", "0"), ("eta", "1/2"),
                                              ("height_mps", "1/4"), ("alpha", "2")])
def test_tampered_pulse_train_disagrees(field: str, value: str) -> None:
    c = claim_named("t1_dominance_exists")
    rep = certify_claim(c, cross_check=False)
    ref = json.loads(json.dumps(rep.refutation))
    ref["trajectory"][field] = value
    res = cross_check(c, dataclasses.replace(rep, refutation=ref))
    assert res.value is CrossCheck.DISAGREES, res.message


def test_unknown_from_z3_is_a_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    c = claim_named("eq16_speed_clf")
    monkeypatch.setattr(smt, "decide", lambda claim, **kw: smt.SmtResult(
        verdict="unknown", mode=kw["mode"], seconds=0.0, reason="timeout"))
    res = cross_check(c, _report(c, Status.VERIFIED))
    assert res.value is CrossCheck.TIMEOUT and "timeout" in res.message


def test_inconclusive_verdict_is_not_applicable_but_reports_z3() -> None:
    c = claim_named("eq16_speed_clf")
    res = cross_check(c, _report(c, Status.INCONCLUSIVE))
    assert res.value is CrossCheck.NOT_APPLICABLE and "holds" in res.message


# ---- the command ----------------------------------------------------------------------------


def _plant_false_identity(monkeypatch: pytest.MonkeyPatch) -> str:
    """A false identity in the claim list, a checker bug that accepts every identity, and a pin
    that matches the buggy verdict: only the second checker can notice."""
    r, s = Poly.var("r"), Poly.var("s")
    base = claim_named("eq29_common_fraction")
    planted = dataclasses.replace(base, name="planted_false_identity", target=r * s - s)
    monkeypatch.setattr(claims, "CLAIMS", (*claims.CLAIMS, planted))
    monkeypatch.setitem(expected.EXPECTED, planted.name, (Status.VERIFIED, "identity"))
    monkeypatch.setattr(checker, "check_identity", lambda claim, cert: checker.CheckResult(
        status=Status.VERIFIED, exact=True, message="planted bug: every identity holds"))
    return planted.name


def test_cli_exits_1_on_a_planted_disagreement(monkeypatch: pytest.MonkeyPatch) -> None:
    name = _plant_false_identity(monkeypatch)
    res = CliRunner().invoke(certify, ["--json", "--claim", name, "--claim", "eq16_speed_clf"])
    assert res.exit_code == 1, res.output
    out = {c["name"]: c for c in json.loads(res.stdout)["claims"]}
    assert out[name]["status"] == "verified" and out[name]["cross_check"] == "disagrees"
    assert out["eq16_speed_clf"]["cross_check"] == "agrees"
    assert "DISAGREES" in res.stderr and name in res.stderr


def test_cli_without_the_plant_exits_0() -> None:
    res = CliRunner().invoke(certify, ["--json", "--claim", "eq29_common_fraction"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["claims"][0]["cross_check"] == "agrees"


@pytest.mark.parametrize(("module", "loader", "package"), [(smt, "_z3", "z3-solver"),
                                                           (ball, "_flint", "python-flint")])
def test_cli_missing_dependency_exits_2_with_the_install_line(
        monkeypatch: pytest.MonkeyPatch, module: object, loader: str, package: str) -> None:
    def missing() -> None:
        raise MissingDependency(f"needs it: pip install {package}")

    monkeypatch.setattr(module, loader, missing)
    claim = "t1_dominance_exists" if package == "python-flint" else "eq16_speed_clf"
    res = CliRunner().invoke(certify, ["--claim", claim])
    assert res.exit_code == 2, res.output
    assert f"pip install {package}" in res.stderr and "Traceback" not in res.output


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e400", "4294968", "abc"])
def test_cli_rejects_a_bad_smt_timeout(value: str) -> None:
    """nan passed click's FloatRange (exit 3 in decide), 1e400 is inf (exit 3, an
    OverflowError), and z3 takes at most 2^32 - 1 ms."""
    res = CliRunner().invoke(certify, ["--smt-timeout", value, "--claim", "eq16_speed_clf"])
    assert res.exit_code == 2 and "--smt-timeout" in res.output
    assert "Traceback" not in res.output and "internal error" not in res.output


def test_decide_refuses_a_trajectory_claim_and_a_bad_timeout() -> None:
    with pytest.raises(ValueError, match="trajectory"):
        smt.decide(claim_named("uub_conclusion"))
    with pytest.raises(ValueError, match="timeout_s"):
        smt.decide(claim_named("eq16_speed_clf"), timeout_s=0)


def test_ball_recheck_of_exact_point_values() -> None:
    c = claim_named("t1_dominance_pointwise")
    pt = {"eps": F(10), "gamma": F(-20), "rho_hat": F(1082, 363), "t": F(4)}
    assert ball.recheck_point(c, pt).verdict == "confirmed"
    assert ball.recheck_point(c, {**pt, "gamma": F(-2)}).verdict == "contradicted"
    assert ball.recheck_point(c, {"eps": F(1)}).verdict == "contradicted"


def test_strict_hypotheses_stay_strict_in_strict_mode() -> None:
    """x > 0 and -x >= 0 meet only at x = 0, which the strict hypothesis excludes: a target
    that fails everywhere fails on the closure, and holds (vacuously) on the strict set."""
    from verification.spec import Hypothesis, Variable

    x = Poly.var("x")
    c = Claim(name="boundary_only", equation="test", statement="test",
              variables=(Variable(name="x", meaning="test", domain="real"),),
              hypotheses=(Hypothesis(name="x > 0", poly=x, source="test", strict=True),
                          Hypothesis(name="-x >= 0", poly=-x, source="test")),
              target=Poly.const(-1), polynomialization="test")
    assert smt.decide(c, mode="closure").verdict == "fails"
    assert smt.decide(c, mode="strict").verdict == "holds"
