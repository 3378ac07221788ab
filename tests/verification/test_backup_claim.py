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
