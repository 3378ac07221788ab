"""The checker's numerical tolerances at the scale of the claim's own target (a tolerance
audit of 2026-12-25, helper 93): a false claim with small coefficients must not be
``numerically_certified``, and a true one at that scale with a float certificate must be."""

from __future__ import annotations

from fractions import Fraction as F


def _claim(target: object, *hyps: object) -> object:
    from verification.spec import Claim, Hypothesis, Variable
    return Claim(name="plant", equation="-", statement="-",
                 variables=(Variable(name="r", meaning="r", domain="real"),),
                 hypotheses=tuple(Hypothesis(name=f"h{i}", poly=h, source="-")
                                  for i, h in enumerate(hyps)),
                 target=target, polynomialization="already polynomial")


def _lp(multiplier: float) -> object:
    from verification.certificates import LpCertificate
    return LpCertificate(claim="plant", degree=1, products=((0,),), multipliers=(multiplier,),
                         float_multipliers=(multiplier,), residual=0.0, solve_s=0.0)


def test_a_false_claim_with_small_coefficients_is_not_numerically_certified() -> None:
    """Defect: the float residual was compared with 1e-6 absolutely, so a claim whose target's
    coefficients are below 1e-6 was ``numerically_certified`` by any certificate, all
    multipliers 0 included: r >= 0 => -1e-7 r >= 0 (false at every r > 0) was certified
    with residual 1e-7."""
    from verification.checker import check
    from verification.poly import Poly
    from verification.status import Status

    r = Poly.var("r")
    false = _claim(r * F(-1, 10**7), r)
    assert check(false, _lp(0.0)).status is Status.INCONCLUSIVE         # was certified
    assert check(_claim(Poly.const(F(-5, 10**7)), r), _lp(0.0)).status is Status.INCONCLUSIVE
    # positive controls: the true claim at that scale with a float multiplier off in its
    # 12th digit, and a unit-scale one whose residual is just inside 1e-6
    true = _claim(r * F(1, 10**7), r)
    assert check(true, _lp(1e-7 * (1 + 1e-12))).status is Status.NUMERICALLY_CERTIFIED
    assert check(_claim(r, r), _lp(1.0 - 0.9e-6)).status is Status.NUMERICALLY_CERTIFIED
    assert check(_claim(r, r), _lp(1.0 - 1.1e-6)).status is Status.INCONCLUSIVE


def test_the_small_scale_tolerance_is_the_unit_one_times_the_target_s_scale() -> None:
    """The controls above leave the small-scale tolerance itself unchecked: a scale 1000 times
    too large (min(1, 1000 big)) passed them all, since the false claim's residual 1e-7 is
    10^6 times 1e-13 (review, helper 96, 2026-12-25). At the target's scale 1e-7 the residual
    may be 1e-13: 0.9e-13 is numerically_certified, 1.1e-13 is not."""
    from verification.checker import RESIDUAL_TOL, check, target_scale
    from verification.poly import Poly
    from verification.status import Status

    r = Poly.var("r")
    true = _claim(r * F(1, 10**7), r)
    assert target_scale(true.target) == 1e-7
    bound = RESIDUAL_TOL * 1e-7
    assert check(true, _lp(1e-7 - 0.9 * bound)).status is Status.NUMERICALLY_CERTIFIED
    assert check(true, _lp(1e-7 - 1.1 * bound)).status is Status.INCONCLUSIVE
