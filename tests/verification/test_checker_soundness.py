"""The exact checker never accepts something false when it is called directly (a probe of
2026-12-24 found four ways; ``edsr certify`` caught each only through its second checker)."""

from __future__ import annotations

import dataclasses
from fractions import Fraction as F

import pytest

from verification.certificates import LpCertificate, PointRefutation, SosBlock, SosCertificate
from verification.checker import check
from verification.claims import claim_named
from verification.errors import MalformedCertificate
from verification.poly import Poly
from verification.status import Status


def test_a_point_refutation_is_evaluated_at_the_stated_precision() -> None:
    """The backend rounded only its exp, sqrt and ln to 60 digits; + - * / ran in the default
    28-digit context, so this point (eq16 violated by 1e-50) got a hypothesis margin of
    +1e-40 and the true claim eq29_compensator_and_attack was "refuted"."""
    cl = claim_named("eq29_compensator_and_attack")
    eps = 1 + F(1, 10**20)
    point = {"eps": eps, "u_s": F(0), "delta": eps**2 - F(1, 10**50), "gamma": F(0),
             "rho_hat": F(223, 100), "t": F(107, 200)}
    res = check(cl, PointRefutation(claim=cl.name, point=tuple(point.items())))
    assert res.status != Status.REFUTED


def test_a_nan_in_the_float_certificate_is_no_numerical_certificate() -> None:
    """max() skipped the NaN the float multipliers produced: residual 0, and a claim false by
    1/10 was numerically_certified."""
    cl = claim_named("eq16_speed_clf")
    false = dataclasses.replace(cl, target=cl.target - F(1, 10))
    cert = LpCertificate(claim=cl.name, degree=1, products=((0,), ()),
                         multipliers=(F(1), F(0)), float_multipliers=(1.0, float("nan")),
                         residual=0.0, solve_s=0.0)
    assert check(false, cert).status == Status.INCONCLUSIVE


def test_a_basis_with_a_fractional_power_is_malformed() -> None:
    """(k^(1/2))^2 = k: a false claim (k >= 0 where k may be -1/4) was verified exactly."""
    cl = claim_named("attack_term_vanishes")
    false = dataclasses.replace(cl, target=Poly.var("k"))
    block = SosBlock(hypothesis=-1, basis=((("k", F(1, 2)),),), gram=((F(1),),),
                     float_gram=((1.0,),))
    cert = SosCertificate(claim=cl.name, order=1, blocks=(block,), residual=0, min_eig=1,
                          solve_s=0, backend="x")
    with pytest.raises(MalformedCertificate, match="positive integer powers"):
        check(false, cert)


def test_an_sos_certificate_proves_no_identity() -> None:
    """An SOS certificate (target >= 0) was accepted for an identity claim (target == 0)."""
    cl = claim_named("eq29_expansion")
    eps = Poly.var("eps")
    false = dataclasses.replace(cl, target=cl.target + eps * eps)
    block = SosBlock(hypothesis=-1, basis=((("eps", 1),),), gram=((F(1),),),
                     float_gram=((1.0,),))
    cert = SosCertificate(claim=cl.name, order=1, blocks=(block,), residual=0, min_eig=1,
                          solve_s=0, backend="x")
    with pytest.raises(MalformedCertificate, match="identity"):
        check(false, cert)


def test_a_basis_monomial_may_not_repeat_a_variable() -> None:
    """(r, r) squared was r^3 through mono_mul's dict (r*r collapsed to r, then r^2 added): the
    false claim r^3 >= 0 was verified exactly (a probe of 2026-12-24, helper 33)."""
    from verification.spec import Claim, Variable

    r = Poly.var("r")
    cl = Claim(name="x", equation="-", statement="r^3 >= 0",
               variables=(Variable(name="r", meaning="", domain=""),), target=r ** 3,
               polynomialization="-")
    block = SosBlock(hypothesis=-1, basis=((("r", 1), ("r", 1)),), gram=((F(1),),),
                     float_gram=((1.0,),))
    cert = SosCertificate(claim="x", order=2, blocks=(block,), residual=0.0, min_eig=1.0,
                          solve_s=0.0, backend="x")
    with pytest.raises(MalformedCertificate, match="repeats"):
        check(cl, cert)


def test_a_negative_lp_multiplier_verifies_nothing() -> None:
    """The rule "every multiplier >= 0" had no negative control: dropping it from the checker
    passed every test. -1 * (r >= 0) "proves" -r >= 0."""
    from verification.spec import Claim, Hypothesis, Variable

    r = Poly.var("r")
    cl = Claim(name="x", equation="-", statement="r >= 0 => -r >= 0",
               variables=(Variable(name="r", meaning="", domain=""),),
               hypotheses=(Hypothesis(name="h", poly=r, source="-"),), target=-r,
               polynomialization="-")
    cert = LpCertificate(claim="x", degree=1, products=((0,),), multipliers=(F(-1),),
                         float_multipliers=(-1.0,), residual=0.0, solve_s=0.0)
    res = check(cl, cert)
    assert res.status == Status.INCONCLUSIVE and not res.exact
    ok = LpCertificate(claim="x", degree=1, products=((0,),), multipliers=(F(1),),
                       float_multipliers=(1.0,), residual=0.0, solve_s=0.0)
    assert check(dataclasses.replace(cl, target=r), ok).status == Status.VERIFIED


def test_a_pulse_refutation_is_held_to_the_claims_assumption_1() -> None:
    """The attack's bounds were read from the refutation itself: eta 50, kappa 3 with its own
    eta_bar 100, kappa_bar 10 "refuted" t1_dominance_exists (claim: 5, 1/2)."""
    from verification.refute import pulse_refutation

    cl = claim_named("t1_dominance_exists")
    good = pulse_refutation(cl)
    assert check(cl, good).status == Status.REFUTED
    bad = dataclasses.replace(good, eta=F(50), kappa=F(3), eta_bar=F(100), kappa_bar=F(10))
    res = check(cl, bad)
    assert res.status != Status.REFUTED and "Assumption 1" in res.message
    mismatch = dataclasses.replace(good, eta_bar=F(100))
    assert check(cl, mismatch).status != Status.REFUTED


def test_a_pulse_refutation_needs_fraction_numbers() -> None:
    from verification.refute import pulse_refutation

    cl = claim_named("t1_dominance_exists")
    good = pulse_refutation(cl)
    with pytest.raises(MalformedCertificate, match="Fraction"):
        check(cl, dataclasses.replace(good, height=float(good.height)))
