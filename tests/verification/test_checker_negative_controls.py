"""Negative controls of the certificate checkers (a probe by helper 52, 2026-12-25).

One-line plants in verification/checker.py, exact.py, cells.py and crosscheck.py that no
other test caught, and a point refutation outside Assumption 1."""
from __future__ import annotations

import dataclasses
from fractions import Fraction as F

from verification.certificates import PointRefutation, SosBlock, SosCertificate
from verification.checker import check
from verification.claims import claim_named
from verification.poly import var
from verification.refute import pulse_refutation
from verification.spec import Claim, Hypothesis, OriginalCondition, Variable
from verification.status import Status

(_t,) = var("t")
# t >= 0  =>  -t >= 0: false (t = 1)
FALSE = Claim(name="false_neg_t", equation="-", statement="t >= 0 => -t >= 0",
              variables=(Variable(name="t", meaning="t", domain="real"),),
              hypotheses=(Hypothesis(name="t >= 0", poly=_t, source="-"),), target=-_t,
              polynomialization="already polynomial")


def _sos(gram_hyp, float_hyp, exact=True):
    g0 = ((F(0),),) if exact else ((0.0,),)
    return SosCertificate(claim=FALSE.name, order=1, residual=0.0, min_eig=0.0, solve_s=0.0,
                          backend="hand", blocks=(
        SosBlock(hypothesis=-1, basis=((),), gram=g0, float_gram=((0.0,),)),
        SosBlock(hypothesis=0, basis=((),), gram=gram_hyp, float_gram=float_hyp)))


def test_sos_identity_exact_but_one_gram_not_psd_is_refused() -> None:
    # -t = 0 * 1 + (-1) * t exactly; sigma_1 = [[-1]] is not PSD (plant: all -> any)
    assert check(FALSE, _sos(((F(-1),),), ((-1.0,),))).status is Status.INCONCLUSIVE


def test_sos_float_gram_not_psd_is_no_numerical_certificate() -> None:
    # floats only: the float identity holds exactly, the float Gram has eigenvalue -1
    # (plant: min_eig >= -eig_tol dropped from the numerical fallback)
    cert = _sos(((-1.0,),), ((-1.0,),), exact=False)
    assert check(FALSE, cert).status is Status.INCONCLUSIVE


def _always_violated(name: str, value: F = F(-1)) -> Claim:
    cl = claim_named(name)
    return dataclasses.replace(cl, original_target=OriginalCondition(
        name="forced", margin=lambda x, m: m.num(value)))


POINT = {"eps": F(1), "u_s": F(-1), "delta": F(1), "gamma": F(0), "rho_hat": F(1, 2),
         "t": F(1, 2)}  # meets every original hypothesis of eq29_compensator_and_attack


def _ref(cl: Claim, **over: F) -> PointRefutation:
    return PointRefutation(claim=cl.name, point=tuple({**POINT, **over}.items()))


def test_a_hypothesis_violated_by_less_than_the_tolerance_is_not_met() -> None:
    cl = _always_violated("eq29_compensator_and_attack")
    assert check(cl, _ref(cl)).status is Status.REFUTED            # the control
    # t >= 0 violated by 1e-46 (plant: mv > tol -> mv > -tol)
    assert check(cl, _ref(cl, t=-F(1, 10**46))).status is Status.INCONCLUSIVE


def test_every_original_hypothesis_is_evaluated() -> None:
    cl = _always_violated("eq29_compensator_and_attack")
    # eq16 (the first hypothesis) violated by 3 (plant: original_hypotheses[1:])
    assert check(cl, _ref(cl, u_s=F(1), delta=F(0))).status is Status.INCONCLUSIVE


def test_a_target_that_holds_by_less_than_the_tolerance_is_not_violated() -> None:
    cl = _always_violated("eq29_compensator_and_attack", F(1, 10**50))
    # plant: target < -tol -> target < tol
    assert check(cl, _ref(cl)).status is Status.INCONCLUSIVE


def test_a_point_outside_assumption_1_refutes_nothing() -> None:
    # attack_term_vanishes is true (SOS-verified); eta = 1000 > eta_bar = 5 is outside
    # Assumption 1, k = 50 > kappa_bar likewise
    cl = claim_named("attack_term_vanishes")
    for pt in ({"t": F(1, 100), "eta": F(1000), "k": F(0)},
               {"t": F(1, 100), "eta": F(5), "k": F(50)}):
        ref = PointRefutation(claim=cl.name, point=tuple(pt.items()))
        assert check(cl, ref).status is not Status.REFUTED, pt


def test_a_pulse_with_kappa_above_kappa_bar_refutes_nothing() -> None:
    cl = claim_named("t1_dominance_exists")
    ref = pulse_refutation(cl)
    assert check(cl, ref).status is Status.REFUTED
    bad = dataclasses.replace(ref, kappa=cl.params["kappa_bar"] * F(3, 2))
    assert check(cl, bad).status is Status.INCONCLUSIVE


def test_a_pulse_on_the_upsilon_boundary_refutes_nothing() -> None:
    cl = claim_named("t1_dominance_exists")
    ref = pulse_refutation(cl)
    bad = dataclasses.replace(ref, height=ref.upsilon_radius)  # |eps| = kappa: not outside
    assert check(cl, bad).status is Status.INCONCLUSIVE


def test_a_false_identity_is_not_verified_by_the_checker() -> None:
    from verification.certificates import IdentityCertificate
    from verification.poly import Poly

    cl = claim_named("eq29_expansion")
    false = dataclasses.replace(cl, target=cl.target + Poly.var("eps"))
    assert check(false, IdentityCertificate(claim=cl.name)).status is Status.INCONCLUSIVE


def test_float_pieces_overshooting_the_target_are_no_numerical_certificate() -> None:
    from verification.certificates import LpCertificate

    # -t = lambda * t needs lambda = -1; the floats say +1 (residual |-1 - 1| = 2)
    cert = LpCertificate(claim=FALSE.name, degree=1, products=((0,),), multipliers=(1.0,),
                         float_multipliers=(1.0,), residual=0.0, solve_s=0.0)
    assert check(FALSE, cert).status is Status.INCONCLUSIVE


def test_a_pulse_with_its_own_upsilon_radius_refutes_nothing() -> None:
    cl = claim_named("t1_dominance_exists")
    ref = pulse_refutation(cl)
    inside = dataclasses.replace(ref, upsilon_radius=F(0), height=F(1, 10))  # inside Upsilon
    assert check(cl, inside).status is Status.INCONCLUSIVE


def test_a_cell_grid_that_starts_above_the_box_is_no_cover() -> None:
    from verification.cells import CellCertificate, build_cells, check_cells
    from verification.claims import backup_claim, cell_problem

    claim = backup_claim()
    pb = cell_problem(claim)
    from verification.claims import CELL_GRID

    cert = build_cells(pb, *CELL_GRID, claim=claim.name)
    assert check_cells(pb, cert)[0]
    # drop the first b_lo cell: the grid covers [l/16, 2 l], not [0, 2 l]
    short = CellCertificate(claim=cert.claim, b_edges=cert.b_edges[1:],
                            theta_edges=cert.theta_edges, v_edges=cert.v_edges,
                            inputs=cert.inputs[1:])
    assert not check_cells(pb, short)[0]
    slow = CellCertificate(claim=cert.claim, b_edges=cert.b_edges,   # speeds from v_lo left out
                           theta_edges=cert.theta_edges, v_edges=cert.v_edges[1:],
                           inputs=tuple(tuple(c[1:] for c in r) for r in cert.inputs))
    assert not check_cells(pb, slow)[0]


def test_a_row_violated_by_a_little_does_not_hold() -> None:
    from verification.cells import row_holds

    assert row_holds(F(0), (F(1), F(2)), F(0))
    assert not row_holds(F(-1, 1000), (F(1), F(2)), F(0))
    # the row's worst case over L_g b in [gmin, gmax]: -1 + (-1) * 1 < 0 (max would give +1)
    assert not row_holds(F(-1), (F(-1), F(2)), F(1))


def test_a_contradicted_refutation_disagrees_even_when_z3_times_out(monkeypatch) -> None:
    import json

    from verification import smt
    from verification.certify import certify_claim
    from verification.crosscheck import CrossCheck, cross_check

    c = claim_named("t1_dominance_pointwise")
    rep = certify_claim(c, cross_check=False)
    ref = json.loads(json.dumps(rep.refutation))
    ref["point"]["gamma"]["exact"] = "-2"  # the target holds there: arb contradicts
    monkeypatch.setattr(smt, "decide", lambda claim, **kw: smt.SmtResult(
        verdict="unknown", mode=kw.get("mode", "strict"), seconds=0.0, reason="timeout"))
    res = cross_check(c, dataclasses.replace(rep, refutation=ref))
    assert res.value is CrossCheck.DISAGREES


def _middle_cell():
    from verification.cells import build_cells
    from verification.claims import CELL_GRID, backup_claim, cell_problem

    pb = cell_problem(backup_claim())
    cert = build_cells(pb, *CELL_GRID, claim="x")
    i, j, m = CELL_GRID[0] // 2, CELL_GRID[1] // 2, CELL_GRID[2] - 1   # top speed cell
    cell = ((cert.b_edges[i], cert.b_edges[i + 1]), (cert.theta_edges[j],
            cert.theta_edges[j + 1]), (cert.v_edges[m], cert.v_edges[m + 1]))
    return pb, cell, cert.inputs[i][j][m]


def test_the_upper_speed_row_is_checked_at_the_cells_top_speed() -> None:
    from verification.cells import cell_holds

    pb, cell, (u, phi) = _middle_cell()
    assert cell_holds(pb, *cell, u, phi)
    v_lo, v_hi = cell[2]
    # holds at the cell's lowest speed, fails by 1/100 at its top speed
    u_bad = pb.alpha * (pb.v_max - v_hi - pb.s_v) + F(1, 100)
    assert pb.alpha * (pb.v_max - v_lo - pb.s_v) - u_bad >= 0 and pb.u_min <= u_bad
    assert not cell_holds(pb, *cell, u_bad, phi)


def test_a_steering_input_outside_eq2_is_refused() -> None:
    from verification.cells import cell_holds, lane_rows, row_holds

    pb, _, (_u, _) = _middle_cell()
    # the lowest b_lo cell at the lowest speed: the lane rows alone allow phi past phi_max
    cell = ((F(0), F(1, 4)), (F(-1, 40), F(1, 40)), (pb.v_lo, pb.v_lo + F(1, 10)))
    c_lo, g_lo, c_hi, g_hi = lane_rows(pb, *cell)
    phi = pb.phi_max + F(1, 1000)
    assert row_holds(c_lo, g_lo, phi) and row_holds(c_hi, g_hi, phi)
    assert cell_holds(pb, *cell, pb.u_max, pb.phi_max)        # the control
    assert not cell_holds(pb, *cell, pb.u_max, phi)
