"""Negative controls of the exact certificate checks that no other test had (a probe by helper
82, 2026-12-25): one-line plants in verification/exact.py and verification/checker.py passed
every test of tests/verification until these were written. Each test has its positive control
beside it, so a checker that refuses everything fails too."""
from __future__ import annotations

from fractions import Fraction as F

import pytest

from verification.certificates import LpCertificate, SosBlock, SosCertificate
from verification.checker import check
from verification.errors import MalformedCertificate
from verification.exact import is_psd
from verification.poly import Poly
from verification.spec import Claim, Hypothesis, Variable
from verification.status import Status

_r = Poly.var("r")
_R = (Variable(name="r", meaning="r", domain="real"),)


def _claim(target: Poly, *hyps: Poly) -> Claim:
    return Claim(name="plant", equation="-", statement="-", variables=_R,
                 hypotheses=tuple(Hypothesis(name=f"h{i}", poly=h, source="-")
                                  for i, h in enumerate(hyps)),
                 target=target, polynomialization="already polynomial")


def _sos(*blocks: tuple[int, tuple, tuple]) -> SosCertificate:
    return SosCertificate(claim="plant", order=1, residual=0.0, min_eig=0.0, solve_s=0.0,
                          backend="hand", blocks=tuple(
        SosBlock(hypothesis=h, basis=basis, gram=gram,
                 float_gram=tuple(tuple(float(x) for x in row) for row in gram))
        for h, basis, gram in blocks))


def _lp(products: tuple, multipliers: tuple) -> LpCertificate:
    return LpCertificate(claim="plant", degree=1, products=products, multipliers=multipliers,
                         float_multipliers=tuple(float(x) for x in multipliers), residual=0.0,
                         solve_s=0.0)


def test_exact_psd_refuses_a_negative_pivot_of_any_size() -> None:
    # plant: ``d < 0`` -> ``d < -1`` (every other test's negative pivot was <= -1)
    assert is_psd([[F(1), F(1)], [F(1), F(1)]])  # the control: singular, PSD
    assert not is_psd([[F(1), F(1)], [F(1), 1 - F(1, 10**9)]])  # eigenvalue ~ -5e-10
    assert not is_psd([[F(-1, 2)]])


def test_exact_psd_carries_the_off_diagonal_updates() -> None:
    # plant: the Schur-complement update of row i only at j = i: this matrix (det -1/2) has
    # its negative eigenvalue only through the updated entry m[2][1]
    assert is_psd([[F(1), F(1), F(1)], [F(1), F(2), F(0)], [F(1), F(0), F(2)]])  # D = 1, 1, 0
    assert not is_psd([[F(1), F(1), F(1)], [F(1), F(2), F(0)], [F(1), F(0), F(3, 2)]])


def test_sigma0_gram_that_is_not_psd_is_refused() -> None:
    # plant: PSD test over cert.blocks[1:] (sigma_0 is block 0): -r^2 = r * (-1) * r "proved"
    # -r^2 >= 0 exactly
    assert check(_claim(_r * _r), _sos((-1, ((("r", 1),),), ((F(1),),)))).status \
        is Status.VERIFIED
    res = check(_claim(-_r * _r), _sos((-1, ((("r", 1),),), ((F(-1),),))))
    assert res.status is Status.INCONCLUSIVE and not res.exact


def test_sos_identity_is_checked_on_every_monomial() -> None:
    # plant: the identity compared only on the target's monomials; sigma_0 = (1 + r/2)^2 +
    # 3 r^2 / 4 = 1 + r + r^2 agrees with the target r on r and "proved" r >= 0
    basis = ((), (("r", 1),))
    gram = ((F(1), F(1, 2)), (F(1, 2), F(1)))
    assert check(_claim(1 + _r + _r * _r), _sos((-1, basis, gram))).status is Status.VERIFIED
    res = check(_claim(_r), _sos((-1, basis, gram)))
    assert res.status is Status.INCONCLUSIVE and not res.exact


def test_lp_identity_is_checked_on_every_monomial() -> None:
    # plant: the identity compared only on the target's monomials; 1 * (1 + r) agrees with
    # the target r on r and "proved" r >= -1 => r >= 0 (false at r = -1/2)
    cert = _lp(((0,),), (F(1),))
    assert check(_claim(1 + _r, 1 + _r), cert).status is Status.VERIFIED
    res = check(_claim(_r, 1 + _r), cert)
    assert res.status is Status.INCONCLUSIVE and not res.exact


def test_float_identity_is_checked_on_every_monomial() -> None:
    # plant: the float residual taken over the target's monomials only; floats 1 * (1 + r)
    # for the target r were numerically_certified (the exact multipliers are floats here, so
    # only the numerical fallback decides)
    cert = LpCertificate(claim="plant", degree=1, products=((0,),), multipliers=(1.0,),
                         float_multipliers=(1.0,), residual=0.0, solve_s=0.0)
    assert check(_claim(1 + _r, 1 + _r), cert).status is Status.NUMERICALLY_CERTIFIED
    assert check(_claim(_r, 1 + _r), cert).status is Status.INCONCLUSIVE


@pytest.mark.parametrize("index", [-1, 1])
def test_lp_product_index_outside_the_hypotheses_is_malformed(index: int) -> None:
    # plant: ``i < 0`` dropped from the index check (-1 silently meant the last hypothesis)
    with pytest.raises(MalformedCertificate, match="hypothesis indices"):
        check(_claim(1 + _r, 1 + _r), _lp(((index,),), (F(1),)))


def test_sos_block_hypothesis_below_minus_one_is_malformed() -> None:
    # plant: ``< -1`` -> ``< -2`` (-2 silently meant hypothesis n - 2)
    cert = _sos((-2, ((),), ((F(1),),)))
    with pytest.raises(MalformedCertificate, match="names hypothesis -2"):
        check(_claim(1 + _r, 1 + _r, 1 + _r), cert)


@pytest.mark.parametrize("drop, extra", [("t", {}), (None, {"z": F(0)})])
def test_a_refuting_point_must_give_exactly_the_original_variables(drop, extra) -> None:
    # plant: ``set(point) != names`` -> ``not set(point) <= names`` (a point missing a
    # variable was evaluated as far as it went)
    from verification.certificates import PointRefutation
    from verification.claims import claim_named

    cl = claim_named("vdot_nonpositive_outside_upsilon")
    point = {v.name: F(1) for v in cl.original_variables if v.name != drop} | extra
    with pytest.raises(MalformedCertificate, match="original variables"):
        check(cl, PointRefutation(claim=cl.name, point=tuple(point.items())))


@pytest.mark.parametrize("value", [-1, 1.5, True, None])
def test_solve_lp_refuses_a_degree_that_is_not_a_non_negative_int(value) -> None:
    # degree=-1 failed inside scipy ("c must be a 1-D array"), 1.5 in itertools: neither
    # message named the argument
    from verification.claims import claim_named
    from verification.lp import solve_lp

    with pytest.raises(ValueError, match=f"degree={value!r}"):
        solve_lp(claim_named("eq16_speed_clf"), degree=value)


@pytest.mark.parametrize("value", [-1, 1.5, True, None])
def test_solve_sos_refuses_an_order_that_is_not_a_non_negative_int(value) -> None:
    # order=-1 was solved (an empty sigma_0 basis) and reported "infeasible", a solver outcome
    # for a bad argument
    from verification.claims import claim_named
    from verification.sos import solve_sos

    with pytest.raises(ValueError, match=f"order={value!r}"):
        solve_sos(claim_named("eq16_speed_clf"), order=value)


def test_a_pulse_whose_gap_exponent_falls_refutes_nothing() -> None:
    # plant: the all-periods gap argument dropped; with ramps of 13/50 s the exponent
    # log 2 + x0 + k slope (x0 = 11/100, slope = -1/50) is > 0 at the 12 sampled plateau
    # starts but < 0 from k = 40 on: the samples alone "refuted" the existence of t1
    import dataclasses

    from verification.claims import claim_named
    from verification.refute import pulse_refutation

    cl = claim_named("t1_dominance_exists")
    good = pulse_refutation(cl)
    assert check(cl, good).status is Status.REFUTED
    res = check(cl, dataclasses.replace(good, ramp=F(13, 50)))
    assert res.status is Status.INCONCLUSIVE and "gap argument fails" in res.message


@pytest.mark.parametrize("float_gram", [(), ((1.0,), (2.0,)), ((1.0, 0.0), (0.0, 1.0))])
def test_a_float_gram_of_the_wrong_shape_is_malformed(float_gram) -> None:
    # () raised IndexError (an internal error); a 2x1 float Gram for a 1x1 basis was
    # broadcast by (fg + fg.T) / 2 into a 2x2 matrix whose eigenvalue became min_eig
    block = SosBlock(hypothesis=-1, basis=((("r", 1),),), gram=((F(1),),),
                     float_gram=float_gram)
    cert = SosCertificate(claim="plant", order=1, blocks=(block,), residual=0.0, min_eig=0.0,
                          solve_s=0.0, backend="hand")
    with pytest.raises(MalformedCertificate, match="float Gram"):
        check(_claim(_r * _r), cert)


@pytest.mark.parametrize("over", [{"delta": F(-1)}, {"rho_hat": F(10**7)}])
def test_a_point_outside_the_original_expressions_domain_refutes_nothing(over) -> None:
    # sqrt(delta) at delta = -1 raised decimal.InvalidOperation, exp(10^7) decimal.Overflow,
    # out of check() (an internal error for a point that is simply no counterexample)
    from verification.certificates import PointRefutation
    from verification.claims import claim_named

    cl = claim_named("vdot_nonpositive_outside_upsilon")
    point = {v.name: F(1) for v in cl.original_variables} | over
    res = check(cl, PointRefutation(claim=cl.name, point=tuple(point.items())))
    assert res.status is Status.INCONCLUSIVE and "cannot be evaluated" in res.message


def test_a_certificate_for_another_claim_is_malformed() -> None:
    # plant: check() without its claim-name test (a certificate is checked only against the
    # claim it was made for)
    import dataclasses

    cert = _lp(((0,),), (F(1),))
    assert check(_claim(1 + _r, 1 + _r), cert).status is Status.VERIFIED
    with pytest.raises(MalformedCertificate, match="not for claim 'plant'"):
        check(_claim(1 + _r, 1 + _r), dataclasses.replace(cert, claim="other"))


# -- the pipeline (verification.certify) checks what the producers hand it --------------------
# plants: certify_claim taking a producer's certificate or refutation without check() (status
# set to verified / refuted) passed every test: the producers only ever handed it good ones.
# Here each producer is replaced by one that hands over a slightly wrong one.


def _no_search(monkeypatch: pytest.MonkeyPatch) -> None:
    import verification.refute

    monkeypatch.setattr(verification.refute, "search_point", lambda claim, seed=0: None)


def _tamper_lp(cert: LpCertificate) -> LpCertificate:
    import dataclasses

    j = next(i for i, lam in enumerate(cert.multipliers) if lam)
    mult, fl = list(cert.multipliers), list(cert.float_multipliers)
    mult[j] += F(1, 10**9)
    fl[j] += 1e-3
    return dataclasses.replace(cert, multipliers=tuple(mult), float_multipliers=tuple(fl))


def test_certify_checks_the_lp_certificate_it_is_handed(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    import verification.lp
    from verification.certify import certify_claim
    from verification.claims import claim_named

    claim = claim_named("eq16_speed_clf")
    _no_search(monkeypatch)
    opts = {"lp_degrees": (1, 2), "sos_orders": (), "cross_check": False}
    control = certify_claim(claim, **opts)
    assert (control.status, control.kind) == (Status.VERIFIED, "lp")
    real = verification.lp.solve_lp

    def wrong(claim: Claim, *, degree: int) -> verification.lp.LpResult:
        res = real(claim, degree=degree)
        return res if res.certificate is None else dataclasses.replace(
            res, certificate=_tamper_lp(res.certificate))

    monkeypatch.setattr(verification.lp, "solve_lp", wrong)
    res = certify_claim(claim, **opts)
    # and a certificate that does not check ends nothing: the next degree is tried (plant:
    # an inconclusive check accepted as the LP's answer)
    assert res.status is Status.INCONCLUSIVE and "LP degree 2: found" in res.message


def test_certify_checks_the_sos_certificate_it_is_handed(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    import dataclasses

    import verification.sos
    from verification.certify import certify_claim
    from verification.claims import claim_named

    claim = claim_named("attack_term_vanishes")
    _no_search(monkeypatch)
    opts = {"lp_degrees": (), "sos_orders": (2,), "cross_check": False,
            "backends": verification.sos.installed_backends()[:1]}
    real = verification.sos.solve_sos
    results = []

    def wrong(claim: Claim, *, order: int, backend: str) -> verification.sos.SosResult:
        res = real(claim, order=order, backend=backend)
        results.append(res)
        assert res.certificate is not None
        blk = res.certificate.blocks[0]
        gram = [list(row) for row in blk.gram]
        gram[0][0] += F(1, 10**9)
        bad = dataclasses.replace(blk, gram=tuple(tuple(r) for r in gram),
                                  float_gram=((blk.float_gram[0][0] + 1e-3,
                                               *blk.float_gram[0][1:]), *blk.float_gram[1:]))
        return dataclasses.replace(res, certificate=dataclasses.replace(
            res.certificate, blocks=(bad, *res.certificate.blocks[1:])))

    monkeypatch.setattr(verification.sos, "solve_sos", wrong)
    assert certify_claim(claim, **opts).status is Status.INCONCLUSIVE
    # the control: the untampered certificate of the same solve verifies
    assert check(claim, results[0].certificate).status is Status.VERIFIED


def test_certify_checks_the_refuting_point_it_is_handed(monkeypatch: pytest.MonkeyPatch) -> None:
    import verification.refute
    from verification.certificates import PointRefutation
    from verification.certify import certify_claim
    from verification.claims import claim_named

    claim = claim_named("vdot_nonpositive_outside_upsilon")
    good = verification.refute.search_point(claim, seed=0)
    assert good is not None
    # the found point with delta raised by 1: eq16's margin and the choice |eps| >= sqrt(delta)
    # are no longer met
    bad = PointRefutation(claim=claim.name, point=tuple(
        (k, v + 1 if k == "delta" else v) for k, v in good.point))
    assert verification.refute.check_point_refutation(claim, bad).status is Status.INCONCLUSIVE
    opts = {"lp_degrees": (), "sos_orders": (), "cross_check": False}
    monkeypatch.setattr(verification.refute, "search_point", lambda claim, seed=0: good)
    assert certify_claim(claim, **opts).status is Status.REFUTED          # the control
    monkeypatch.setattr(verification.refute, "search_point", lambda claim, seed=0: bad)
    assert certify_claim(claim, **opts).status is Status.INCONCLUSIVE


def test_certify_checks_the_pulse_train_it_is_handed(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    import verification.refute
    from verification.certify import certify_claim
    from verification.claims import claim_named

    claim = claim_named("t1_dominance_exists")
    real = verification.refute.pulse_refutation
    assert certify_claim(claim, cross_check=False).status is Status.REFUTED   # the control
    monkeypatch.setattr(verification.refute, "pulse_refutation",
                        lambda claim: dataclasses.replace(real(claim), ramp=F(13, 50)))
    assert certify_claim(claim, cross_check=False).status is Status.INCONCLUSIVE


def test_certify_expands_a_false_identity_and_does_not_verify_it() -> None:
    # plant: certify_claim reporting an identity claim verified without check(): every
    # identity of the proof is true, so nothing noticed
    import dataclasses

    from verification.certify import certify_claim
    from verification.claims import claim_named

    cl = claim_named("eq29_expansion")
    assert certify_claim(cl, cross_check=False).status is Status.VERIFIED    # the control
    false = dataclasses.replace(cl, target=cl.target + Poly.var("eps"))
    res = certify_claim(false, cross_check=False)
    assert (res.status, res.kind) == (Status.INCONCLUSIVE, "identity")
