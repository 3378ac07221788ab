"""eq19's margin, eq20's vertex rows, cost and box, and the backup's soft QP
(``edsr.safety_qp``), the one implementation both kernels call, against the formulas written
out by hand (kernel parity cannot see a bug in code both kernels share)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from edsr.qp.problem import QpProblem, get_backend
from edsr.safety_qp import (
    eq19_margin,
    eq20_cost_and_box,
    previous_picks,
    soft_problem,
    vertex_row,
)
from edsr.scenario import load_scenario

GMIN = (-1.0, 0.5, -2.0, 0.0)
GMAX = (1.0, 1.5, -1.0, 3.0)


def test_eq19_margin_takes_the_worse_coefficient_per_input_sign() -> None:
    xi = (2.0, -1.0, 0.5, 0.0)
    # c + min(-2, 2) + min(-0.5, -1.5) + min(-1, -0.5) + 0
    assert eq19_margin(4.0, GMIN, GMAX, xi) == pytest.approx(4.0 - 2.0 - 1.5 - 1.0)
    assert eq19_margin(4.0, GMIN, GMAX, (0.0, 0.0, 0.0, 0.0)) == 4.0
    # a min taken as a max would give 4 + 2 - 0.5 - 0.5 = 5: not what the margin says
    assert eq19_margin(4.0, GMIN, GMAX, xi) != pytest.approx(5.0)


def test_eq19_margin_is_nan_on_an_undefined_term() -> None:
    assert math.isnan(eq19_margin(1.0, (-math.inf, 0.0, 0.0, 0.0), GMAX, (0.0, 0.0, 0.0, 0.0)))


def test_every_vertex_row_holds_where_the_margin_does() -> None:
    """The vertex rows of eq20 are eq19 exactly: xi satisfies all 16 rows iff its margin >= 0."""
    for xi in itertools.product((-1.0, -0.25, 0.0, 0.5, 2.0), repeat=4):
        rows = [vertex_row(0.3, GMIN, GMAX, picks) for picks in range(16)]
        holds = all(sum(r[k] * xi[k] for k in range(4)) <= r[4] + 1e-12 for r in rows)
        assert holds == (eq19_margin(0.3, GMIN, GMAX, xi) >= -1e-12), xi


def test_previous_picks_gmax_where_the_input_was_negative() -> None:
    assert previous_picks((1.0, -1.0, 0.0, -0.5)) == 0b1010
    assert previous_picks((math.nan, 1.0, 1.0, 1.0)) == 0b0001
    assert vertex_row(2.0, GMIN, GMAX, 0b1010) == (1.0, -1.5, 2.0, -3.0, 2.0)


def test_previous_picks_reads_a_rounding_level_input_as_zero() -> None:
    """An input zero up to the QP's rounding picks as 0 does: the fast kernel's steering of
    -1.7e-18 rad where the reference's was 0.0 took the other vertex, and the kernels' runs
    parted by 1e-4 rad the next sample (property_tests/test_options.py, helper 83)."""
    assert previous_picks((-1.7e-18, -1e-12, 0.0, -0.0)) == previous_picks((0.0,) * 4) == 0
    # the backup's level-2 QP fixes phi to ~1e-6 only: -6.8e-7 against the other kernel's
    # +2.5e-6 took the other vertex (PREVIOUS_SOFT_PAIRS_SIGN), so below 1e-5 is 0 too
    assert previous_picks((-6.8e-7, -9.9e-6, 2.5e-6, 0.0)) == 0
    assert previous_picks((-1.1e-5, 1e-6, -1.0, 0.0)) == 0b0101


def test_eq19_margin_is_nan_where_only_the_upper_bound_is_undefined() -> None:
    """An infinite gmax at a zero input is as undefined as an infinite gmin (0 * inf): the
    margin says NaN, not the finite gmin term (plant: the NaN test made ``lo != lo`` alone)."""
    assert math.isnan(eq19_margin(1.0, GMIN, (math.inf, 1.5, -1.0, 3.0), (0.0, 0.0, 0.0, 0.0)))
    assert math.isnan(eq19_margin(1.0, GMIN, (1.0, 1.5, -1.0, math.nan), (1.0, 1.0, 1.0, 1.0)))


def test_eq20_cost_weighs_each_input_and_slack_by_its_own_weight() -> None:
    """eq20: sum_i alpha_u_i (u_i^s)^2 + sum_j p_j delta_j^2 (+ steer_weight phi_i^2, the
    tie-break of docs/MODEL_CHOICES.md) as 1/2 z'Pz over z = (u_A, phi_A, u_B, phi_B,
    delta_1..4), and eq2's box on u^s and phi. Every weight distinct, so a swapped or
    reordered one shows (plants: p reversed, alpha_u of A and B swapped)."""
    sc = load_scenario("paper", ["qp.alpha_u=[1.5,2.5]", "qp.p=[3,5,7,11]",
                                 "qp.steer_weight=0.125"])
    P, q, lb, ub = eq20_cost_and_box(sc)
    np.testing.assert_array_equal(P, np.diag([3.0, 0.25, 5.0, 0.25, 6.0, 10.0, 14.0, 22.0]))
    np.testing.assert_array_equal(q, np.zeros(8))
    cav = sc.cav
    np.testing.assert_array_equal(lb[:4], [cav.u_min, cav.phi_min, cav.u_min, cav.phi_min])
    np.testing.assert_array_equal(ub[:4], [cav.u_max, cav.phi_max, cav.u_max, cav.phi_max])
    assert np.isneginf(lb[4:]).all() and np.isposinf(ub[4:]).all()


@pytest.mark.parametrize("backend", ["goldfarb_idnani", "clarabel"])
def test_the_backup_qp_prices_its_slack_at_1e4_t_squared(backend: str) -> None:
    """The backup law's soft row G xi - t <= h with cost 1e4 t^2 (docs/MODEL_CHOICES.md,
    "QP infeasible"; :func:`edsr.safety_qp.soft_problem`), solved where the optimum is known:
    min x^2 + W t^2 s.t. x + t >= 1, t >= 0 has t = 1 / (1 + W), x = W / (1 + W). A hard row
    gets no slack. Plants: the weight 10x smaller, P's factor 2 dropped (W t^2 / 2), the slack
    column's sign flipped (G xi + t <= h, the row tightened instead of relaxed)."""
    W = 1e4
    hard = QpProblem(P=np.diag([2.0, 2.0]), q=np.zeros(2), G=np.array([[-1.0, 0.0],
                                                                     [0.0, -1.0]]),
                     h=np.array([-1.0, -1.0]), lb=np.full(2, -np.inf), ub=np.full(2, np.inf))
    soft = soft_problem(hard, np.array([True, False]))
    assert soft.n == 3 and soft.lb[2] == 0.0 and soft.ub[2] == np.inf
    res = get_backend(backend).solve(soft)
    assert res.status.usable, res.status
    x0, x1, t = res.z
    assert t == pytest.approx(1.0 / (1.0 + W), rel=1e-6, abs=1e-12)
    assert x0 == pytest.approx(W / (1.0 + W), rel=1e-7)
    assert x1 == pytest.approx(1.0, rel=1e-7)   # the hard row: x1 >= 1 exactly, no slack
    assert res.objective == pytest.approx(x0 ** 2 + W * t ** 2 + x1 ** 2, rel=1e-6)
