"""``repaired_backup_feasible`` (docs/REPAIR.md, "The backup law"): the cell certificate, its
exact re-check, its negative controls, and its link to the rows the controller builds."""

from __future__ import annotations

import dataclasses
from fractions import Fraction

import numpy as np
import pytest

from edsr.cbf import constraint_names
from edsr.controllers.repaired import REPAIR
from edsr.qp.problem import get_backend
from edsr.robust_set import robust_box, robust_row
from edsr.safety_qp import assemble, backup_soft_mask, backup_softens, soft_problem
from edsr.scenario import Scenario
from verification.cells import build_cells, check_cells, lane_rows
from verification.certify import certify_claim
from verification.checker import check
from verification.claims import CELL_GRID, backup_claim, backup_parameters, cell_problem
from verification.status import Status

CLAIM = backup_claim()
OWN = ("v_min_B", "v_max_B", "lane_lo_B", "lane_hi_B")


def test_the_claim_is_verified_by_its_cell_certificate() -> None:
    """Positive control: the claim as stated (|theta| <= 0.4 rad, REPAIR's boxes) is verified."""
    report = certify_claim(CLAIM, cross_check=False)
    assert (report.status, report.kind) == (Status.VERIFIED, "cells")
    assert report.message == f"{CELL_GRID[0] * CELL_GRID[1] * CELL_GRID[2]} cells"


def test_a_heading_bound_past_the_lane_rows_limit_is_not_verified() -> None:
    """Negative control: at theta_bar = 0.7 rad (past the ~0.59 where the lane rows of a slow
    CAV at the lane edge need phi > pi/4) no cell certificate exists: inconclusive."""
    claim = backup_claim(backup_parameters(Fraction(7, 10)))
    report = certify_claim(claim, cross_check=False)
    assert report.status is Status.INCONCLUSIVE
    assert "no row-wise proof" in report.message


def test_the_checker_rejects_a_bad_certificate() -> None:
    """Negative controls of the exact checker: an input outside eq2's box, a witness moved to
    the wrong side, and a grid that leaves part of the box uncovered are each rejected."""
    claim = backup_claim(backup_parameters(Fraction(1, 10)))   # a coarse grid suffices here
    pb = cell_problem(claim)
    cert = build_cells(pb, 8, 4, 4, claim=claim.name)
    assert check_cells(pb, cert)[0]
    rows = [list(map(list, r)) for r in cert.inputs]
    rows[0][0][0] = [pb.u_max + 1, rows[0][0][0][1]]          # u* above u_max
    bad_u = dataclasses.replace(cert, inputs=tuple(tuple(tuple(map(tuple, c)) for c in r)
                                                   for r in rows))
    assert check(claim, bad_u).status is Status.INCONCLUSIVE
    rows[0][0][0] = [Fraction(0), pb.phi_min]                 # steer off the road at b_lo ~ 0
    bad_phi = dataclasses.replace(cert, inputs=tuple(tuple(tuple(map(tuple, c)) for c in r)
                                                     for r in rows))
    assert not check_cells(pb, bad_phi)[0]
    short = dataclasses.replace(cert, v_edges=cert.v_edges[:-1],
                                inputs=tuple(tuple(c[:-1] for c in r) for r in cert.inputs))
    holds, message = check_cells(pb, short)
    assert not holds and "do not tile" in message


def _states(n: int, theta_bar: float) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    sc = Scenario()
    out = []
    for _ in range(n):
        y = rng.uniform(-2.0, 6.0)
        th = rng.uniform(-theta_bar, theta_bar)
        v = rng.uniform(float(backup_parameters()["v_lo"]), sc.cav.v_max)
        x = np.array([[60.0, 4.0, 0.0, 28.0], [20.0, y, th, v], [-200.0, 4.0, 0.0, 25.0],
                      [300.0, 0.0, 0.0, 20.0]])
        out.append(x)
    return out


def test_the_controller_rows_lie_within_the_certified_enclosures() -> None:
    """The link between the claim and the code: at random own-safe states of B, every own row
    the controller builds (edsr.robust_set, REPAIR's scenario) has c >= the cell's lower bound
    and [gmin, gmax] within its enclosure, and the level-2 backup QP (edsr.safety_qp: every
    row of eq20, the pair rows soft; the backend of the run) is feasible."""
    sc = Scenario().with_overrides(REPAIR)
    pb = cell_problem(CLAIM)
    backend = get_backend(sc.qp.backend)
    for x in _states(200, float(backup_parameters()["theta_bar"])):
        centre, half = robust_box(x, x[2], sc)
        rows = {n: robust_row(n, centre, half, np.zeros(4), sc) for n in OWN}
        b, th, v = (Fraction(float(x[1, 1])) + 2, Fraction(float(x[1, 2])),
                    Fraction(float(x[1, 3])))
        c_lo, g_lo, c_hi, g_hi = lane_rows(pb, (b, b), (th, th), (v, v))
        assert rows["lane_lo_B"].c >= float(c_lo) - 1e-9
        assert rows["lane_hi_B"].c >= float(c_hi) - 1e-9
        assert float(g_lo[0]) - 1e-9 <= rows["lane_lo_B"].gmin[3] <= rows["lane_lo_B"].gmax[3] \
            <= float(g_lo[1]) + 1e-9
        assert float(g_hi[0]) - 1e-9 <= rows["lane_hi_B"].gmin[3] <= rows["lane_hi_B"].gmax[3] \
            <= float(g_hi[1]) + 1e-9
        every = [robust_row(n, centre, half, np.zeros(4), sc) for n in constraint_names(sc)]
        qp = assemble(every, x, sc, np.zeros(4))
        res = backend.solve(soft_problem(qp.problem, backup_soft_mask(qp.row_names, 2)))
        assert res.status.usable, (x[1], res.status)


def test_backup_levels_soften_the_documented_rows() -> None:
    """Level 1 softens exactly the rows with H; level 2 keeps exactly the own rows hard."""
    names = constraint_names(Scenario())
    assert [n for n in names if backup_softens(n, 1)] == ["A-H", "B-H"]
    assert [n for n in names if not backup_softens(n, 2)] == [
        "v_min_A", "v_max_A", "lane_lo_A", "lane_hi_A", "v_min_B", "v_max_B", "lane_lo_B",
        "lane_hi_B"]


@pytest.mark.parametrize("field", ["s_theta", "s_v"])
def test_wider_boxes_change_the_claim(field: str) -> None:
    """The certificate is for REPAIR's boxes: with a box ten times wider in theta or v the
    same grid no longer proves it (the parameters are part of the claim)."""
    params = dict(backup_parameters())
    params[field] = params[field] * 10
    claim = backup_claim(params)
    pb = cell_problem(claim)
    assert not check_cells(pb, build_cells(pb, *CELL_GRID, claim=claim.name))[0]


def test_the_speeds_below_v_lo_are_not_certifiable() -> None:
    """REPAIR's s_v = 1 m/s with alpha = 5: the robust v_min row asks u >= 5 (1 - (v - v_min))
    > u_max = 3.3 within 0.34 m/s of v_min, so the set stops at v_lo = v_min + 0.34 m/s, and
    extending it down to v_min makes the same grid fail (the gap is real, not the grid's)."""
    params = dict(backup_parameters())
    assert params["v_lo"] == params["v_min"] + params["s_v"] - params["u_max"] / params["alpha"]
    assert float(params["v_lo"] - params["v_min"]) == pytest.approx(0.34)
    params["v_lo"] = params["v_min"]
    pb = cell_problem(backup_claim(params))
    holds, message = check_cells(pb, build_cells(pb, *CELL_GRID, claim="x"))
    assert not holds and "v [15.0," in message


def _with_inputs(cert, pick):  # type: ignore[no-untyped-def]
    return dataclasses.replace(cert, inputs=tuple(
        tuple(tuple(pick(c) for c in col) for col in row) for row in cert.inputs))


def test_the_checker_rejects_steering_off_either_lane_edge() -> None:
    """Negative controls of each lane row: steering at phi_max everywhere breaks lane_hi
    (dropping that row from cell_holds passed every test here until 2026-12-24, a probe by
    helper 33), at phi_min everywhere lane_lo."""
    claim = backup_claim(backup_parameters(Fraction(1, 10)))
    pb = cell_problem(claim)
    cert = build_cells(pb, 8, 4, 4, claim=claim.name)
    assert check_cells(pb, cert)[0]
    for phi in (pb.phi_max, pb.phi_min):
        holds, message = check_cells(pb, _with_inputs(cert, lambda c, p=phi: (c[0], p)))
        assert not holds and "no row-wise proof" in message


def test_the_checker_takes_fractions_only() -> None:
    """A float input went through Fraction arithmetic as a float: F(1, 10) + (-0.1) rounds to
    0.0 >= 0, so a witness whose exact value (the float -0.1 is -0.1000...0555) misses the
    speed row at v = 1/10 by 5.6e-18 was verified (a probe of 2026-12-24, helper 33)."""
    from verification.errors import MalformedCertificate
    from verification.spec import Claim

    p = dict(lane_width=Fraction(4), alpha=Fraction(1), s_y=Fraction(0), s_theta=Fraction(0),
             s_v=Fraction(0), v_min=Fraction(0), v_max=Fraction(10), u_min=Fraction(-1),
             u_max=Fraction(-1, 10), phi_min=Fraction(-1), phi_max=Fraction(1),
             theta_bar=Fraction(1, 10**6), v_lo=Fraction(1, 10))
    claim: Claim = backup_claim(p)

    def cert(u: object) -> object:
        from verification.cells import CellCertificate
        return CellCertificate(
            claim=claim.name, b_edges=(Fraction(0), Fraction(4), Fraction(8)),
            theta_edges=(-p["theta_bar"], p["theta_bar"]), v_edges=(Fraction(1, 10),
                                                                      Fraction(10)),
            inputs=((((u, Fraction(1, 100)),),), (((u, Fraction(-1, 100)),),)))

    assert check(claim, cert(Fraction(-0.1))).status is Status.INCONCLUSIVE   # exact value
    assert check(claim, cert(Fraction(-1, 10))).status is Status.VERIFIED     # on the row
    with pytest.raises(MalformedCertificate, match="Fraction"):
        check(claim, cert(-0.1))
    holds, message = check_cells(cell_problem(claim), cert(-0.1))   # called directly
    assert not holds and "Fraction" in message


@pytest.mark.parametrize("lo, hi", [(-1, -1), (-1, 1), (Fraction(-1, 2), Fraction(1, 2)),
                                    (0, 0), (Fraction(1, 3), Fraction(2, 3)), (1, 1),
                                    (Fraction(-7, 10), Fraction(-1, 10)),
                                    (Fraction(-1, 10**6), Fraction(1, 10**6))])
def test_the_sin_and_cos_enclosures_are_rigorous(lo: Fraction, hi: Fraction) -> None:
    """Each enclosure contains sin and cos over its interval (sampled, in 600-bit ball
    arithmetic) and is tight (no test touched sin_iv, cos_iv or _taylor: a remainder of 0, or
    cos's top without the 1 at 0, passed every test)."""
    from flint import arb, ctx, fmpq

    from verification.cells import cos_iv, sin_iv

    lo, hi = Fraction(lo), Fraction(hi)
    s, c = sin_iv(lo, hi), cos_iv(lo, hi)

    def ab(x: Fraction) -> arb:
        return arb(fmpq(x.numerator, x.denominator))

    prec, ctx.prec = ctx.prec, 600
    try:
        for x in [lo + (hi - lo) * Fraction(i, 16) for i in range(17)] + (
                [Fraction(0)] if lo <= 0 <= hi else []):
            # the ball of sin x (cos x) lies inside the enclosure: the true value does
            assert ab(s[0]) <= ab(x).sin().lower() and ab(x).sin().upper() <= ab(s[1])
            assert ab(c[0]) <= ab(x).cos().lower() and ab(x).cos().upper() <= ab(c[1])
        assert ab(s[1]) - ab(s[0]) <= ab(hi).sin() - ab(lo).sin() + arb("1e-12")   # tight
    finally:
        ctx.prec = prec
    if lo != 0 or hi != 0:   # a remainder, even at a point (sin 0 = 0 and cos 0 = 1 exactly)
        assert s[1] - s[0] > 0 and c[1] - c[0] > 0
