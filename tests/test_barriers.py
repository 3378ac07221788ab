"""Barrier values at hand-computed states and gradients against finite differences (eq2-eq4)."""

from __future__ import annotations

import numpy as np
import pytest

from edsr import barriers

X0 = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)


@pytest.mark.parametrize(
    ("pair", "expected"),
    [
        # b_ij = dx^2/(a v_i)^2 + dy^2/(b v_i)^2 - 1 at the paper's t0 (a=0.6, b=0.1)
        ("A-B", 30**2 / (0.6 * 29) ** 2 + 4**2 / (0.1 * 29) ** 2 - 1),
        ("A-U", 10**2 / (0.6 * 29) ** 2 + 4**2 / (0.1 * 29) ** 2 - 1),
        ("A-H", 40**2 / (0.6 * 29) ** 2 - 1),
        ("B-A", 30**2 / 15**2 + 4**2 / 2.5**2 - 1),
        ("B-U", 40**2 / 15**2 - 1),
        ("B-H", 10**2 / 15**2 + 4**2 / 2.5**2 - 1),
    ],
)
def test_ellipse_values_at_paper_initial_state(paper, pair, expected):
    b = barriers.all_barriers(X0, paper)[pair]
    assert b == pytest.approx(expected, rel=1e-12)


def test_ellipse_values_by_hand():
    xi = np.array([0.0, 0.0, 0.0, 10.0])
    # on the ellipse boundary: dx = a v = 6
    assert barriers.ellipse(xi, np.array([6.0, 0, 0, 0]), 0.6, 0.1) == pytest.approx(0.0)
    # coincident vehicles: the global minimum -1 (so eq4 can never reach -140)
    assert barriers.ellipse(xi, xi.copy(), 0.6, 0.1) == pytest.approx(-1.0)
    assert barriers.ellipse(xi, np.array([0.0, 0.5, 0, 0]), 0.6, 0.1) == pytest.approx(-0.75)


def test_lane_and_speed_bounds(paper):
    b = barriers.all_barriers(X0, paper)
    assert b["lane_lo_B"] == pytest.approx(2.0)   # y_B + l/2
    assert b["lane_hi_A"] == pytest.approx(2.0)   # 3l/2 - y_A
    assert b["v_min_A"] == pytest.approx(14.0)
    assert b["v_max_B"] == pytest.approx(10.0)


def test_ellipse_gradient_matches_finite_differences(rng):
    for _ in range(50):
        xi = rng.uniform([-50, -2, -0.5, 10], [50, 6, 0.5, 35])
        xj = rng.uniform([-50, -2, -0.5, 10], [50, 6, 0.5, 35])
        gi, gj = barriers.ellipse_grad(xi, xj, 0.6, 0.1)
        for k in range(4):
            step = 1e-6 * max(1.0, abs(xi[k]))
            d = np.zeros(4)
            d[k] = step
            fd_i = (barriers.ellipse(xi + d, xj, 0.6, 0.1)
                    - barriers.ellipse(xi - d, xj, 0.6, 0.1)) / (2 * step)
            fd_j = (barriers.ellipse(xi, xj + d, 0.6, 0.1)
                    - barriers.ellipse(xi, xj - d, 0.6, 0.1)) / (2 * step)
            assert gi[k] == pytest.approx(fd_i, rel=1e-5, abs=1e-6)
            assert gj[k] == pytest.approx(fd_j, rel=1e-5, abs=1e-6)
