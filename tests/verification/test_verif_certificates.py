"""Certificates: true claims verify, false ones are refuted (never verified), on every backend."""

import dataclasses
from fractions import Fraction

import pytest

from verification.certificates import PointRefutation
from verification.certify import certify_claim
from verification.checker import check
from verification.claims import claim_named
from verification.lp import solve_lp
from verification.precision import decimal_backend
from verification.refute import pulse_refutation, search_point
from verification.sos import BACKENDS, installed_backends, solve_sos
from verification.status import Status

BACKEND_PARAMS = [pytest.param(b, marks=pytest.mark.skipif(b not in installed_backends(),
                                                          reason=f"{b} not installed"))
                  for b in BACKENDS]

TRUE_SOS = "attack_term_vanishes"
FALSE = "vdot_nonpositive_outside_upsilon"


@pytest.mark.parametrize("backend", BACKEND_PARAMS)
def test_known_true_claim_verified_by_sos(backend):
    claim = claim_named(TRUE_SOS)
    res = solve_sos(claim, order=2, backend=backend)
    assert res.status == "found"
    assert check(claim, res.certificate).status is Status.VERIFIED


@pytest.mark.parametrize("backend", BACKEND_PARAMS)
@pytest.mark.parametrize("name", [FALSE, "t1_dominance_pointwise"])
def test_known_false_claim_refuted_never_verified(backend, name):
    claim = claim_named(name)
    for order in (1, 2):
        res = solve_sos(claim, order=order, backend=backend)
        if res.certificate is not None:
            assert check(claim, res.certificate).status is not Status.VERIFIED
    report = certify_claim(claim, backends=[backend])
    assert report.status is Status.REFUTED
    assert report.kind == "refutation"


def test_lp_certificate_verified_and_tampering_fails():
    claim = claim_named("vdot_nonpositive_repaired")
    cert = solve_lp(claim, degree=3).certificate
    assert check(claim, cert).status is Status.VERIFIED
    j = next(i for i, lam in enumerate(cert.multipliers) if lam)
    mult = list(cert.multipliers)
    mult[j] += Fraction(1, 10**9)
    tampered = dataclasses.replace(cert, multipliers=tuple(mult))
    res = check(claim, tampered)
    assert res.status is not Status.VERIFIED and not res.exact
    fl = list(cert.float_multipliers)
    fl[j] += 1e-3
    both = dataclasses.replace(tampered, float_multipliers=tuple(fl))
    assert check(claim, both).status is Status.INCONCLUSIVE


def test_sos_tampering_fails():
    claim = claim_named(TRUE_SOS)
    cert = solve_sos(claim, order=2, backend=installed_backends()[0]).certificate
    blk = cert.blocks[0]
    gram = [list(row) for row in blk.gram]
    gram[0][0] += Fraction(1, 10**9)
    bad = dataclasses.replace(blk, gram=tuple(tuple(r) for r in gram))
    tampered = dataclasses.replace(cert, blocks=(bad, *cert.blocks[1:]))
    res = check(claim, tampered)
    assert res.status is not Status.VERIFIED and not res.exact


def test_refuting_point_rechecks_in_original_expressions():
    claim = claim_named(FALSE)
    ref = search_point(claim, seed=0)
    assert ref is not None
    m = decimal_backend(80)
    x = {k: m.num(v) for k, v in ref.point}
    # eq27 and eq24 written out again here, independently of claims.py
    s = m.exp(-x["t"] * x["t"])
    gh = x["eps"] / (abs(x["eps"]) + s) * m.exp(x["rho_hat"])
    vdot = 2 * x["eps"] * (x["u_s"] - gh + x["gamma"])
    assert vdot > 0
    assert x["delta"] - x["eps"] ** 2 - 2 * x["eps"] * x["u_s"] >= 0  # eq16 with c3 = 1
    assert abs(x["eps"]) >= m.sqrt(x["delta"]) and abs(x["eps"]) > m.num(Fraction(1, 2))
    assert abs(x["gamma"]) <= m.exp(x["rho_hat"])  # the t1 step holds at the point


def test_a_non_refuting_point_is_not_accepted():
    claim = claim_named(FALSE)
    pt = PointRefutation(claim=claim.name, point=(
        ("eps", Fraction(1)), ("u_s", Fraction(-1)), ("delta", Fraction(0)),
        ("gamma", Fraction(0)), ("rho_hat", Fraction(0)), ("t", Fraction(1))))
    assert check(claim, pt).status is Status.INCONCLUSIVE


def test_pulse_train_refutes_t1_and_tampering_fails():
    claim = claim_named("t1_dominance_exists")
    ref = pulse_refutation(claim)
    assert check(claim, ref).status is Status.REFUTED
    too_long = dataclasses.replace(ref, ramp=Fraction(1, 3))  # most of the period outside
    assert check(claim, too_long).status is Status.INCONCLUSIVE
    wrong_alpha = dataclasses.replace(ref, alpha=Fraction(2))
    assert check(claim, wrong_alpha).status is Status.INCONCLUSIVE


def test_final_step_fails_at_large_t_too():
    """lim exp(-c t^2)|gamma| = 0 does not rescue Vdot <= 0: a checked point at t = 3 s."""
    claim = claim_named(FALSE)
    pt = PointRefutation(claim=claim.name, point=(
        ("eps", Fraction(1)), ("u_s", Fraction(-1, 10**7)), ("delta", 1 - Fraction(1, 10**7)),
        ("gamma", 1 - Fraction(1, 10**6)), ("rho_hat", Fraction(1, 10**9)), ("t", Fraction(3))))
    res = check(claim, pt)
    assert res.status is Status.REFUTED
    assert res.refutation["target_margin"] < -2e-4
