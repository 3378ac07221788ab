"""eq16's CLF terms (``edsr.clf``), which both kernels call, against the model they differentiate.

V_1..V_4 of Section III (speed (v - v_d)^2, lane (y - l)^2): L_f V + L_g V [u, phi] must be
dV/dt along eq1 (``dynamics.unicycle_rates``, the one implementation of eq1), checked by a
central difference, and the row eq16 writes is L_g V xi - delta_j <= -(L_f V + c3 V). Kernel
parity cannot see a bug here: the fast kernel inlines the same clf_*_terms.
"""

from __future__ import annotations

import numpy as np
import pytest

from edsr.clf import CLFS, clf_lane_terms, clf_rows, clf_speed_terms
from edsr.dynamics import unicycle_rates
from edsr.scenario import load_scenario

WHEELBASE = 2.8
LANE_Y, V_D = 4.0, 27.0


def _v_lane(s: tuple[float, float, float, float]) -> float:
    return (s[1] - LANE_Y) ** 2


def _v_speed(s: tuple[float, float, float, float]) -> float:
    return (s[3] - V_D) ** 2


def _dv_dt(V, s: np.ndarray, u: float, phi: float) -> float:  # type: ignore[no-untyped-def]
    rate = np.array(unicycle_rates(s[3], s[2], u, phi, WHEELBASE))
    step = 1e-6
    return float((V(s + step * rate) - V(s - step * rate)) / (2 * step))


@pytest.mark.parametrize("kind", ["lane", "speed"])
def test_clf_terms_are_the_time_derivative_along_eq1(kind: str) -> None:
    """Plants: the lane CLF's L_f V without its factor 2, its L_g V along phi without v."""
    rng = np.random.default_rng(16)
    for _ in range(200):
        s = rng.uniform([0.0, -1.0, -0.4, 15.0], [80.0, 6.0, 0.4, 32.0])
        u, phi = rng.uniform(-7.0, 3.3), rng.uniform(-0.7, 0.7)
        if kind == "lane":
            V, lf, lg_u, lg_phi = clf_lane_terms(s[1], s[2], s[3], LANE_Y)
            assert V == pytest.approx(_v_lane(s), rel=1e-15)
            fd = _dv_dt(_v_lane, s, u, phi)
        else:
            V, lf, lg_u, lg_phi = clf_speed_terms(s[3], V_D)
            assert V == pytest.approx(_v_speed(s), rel=1e-15)
            fd = _dv_dt(_v_speed, s, u, phi)
        assert lf + lg_u * u + lg_phi * phi == pytest.approx(fd, rel=1e-6, abs=1e-6), (kind, s)


@pytest.mark.parametrize("channels", ["split", "both"])
def test_clf_rows_are_eq16(channels: str) -> None:
    """eq16 row by row: V_1 (B's speed), V_2 (A's), V_3 (B's lane), V_4 (A's), each
    L_g V xi - delta_j <= -(L_f V + c3 V) on its channel (``split``) or both (``both``)."""
    sc = load_scenario("paper", ["clf.c3=0.75", f"clf.channels={channels}"])
    x = np.array([[50, 3.1, 0.05, 29], [20, 0.4, -0.1, 25], [10, 4, 0, 28], [60, 0, 0, 20]],
                 float)
    vd, lane = sc.cav.v_desired_mps, sc.road.lane_width_m
    rows = clf_rows(x, sc)
    want = []
    for j, k, kind in CLFS:
        y, th, v = x[k, 1], x[k, 2], x[k, 3]
        if kind == "speed":
            V, lf, own, other = (v - vd) ** 2, 0.0, (2 * k, 2 * (v - vd)), (2 * k + 1, 0.0)
        else:
            V = (y - lane) ** 2
            lf = 2 * (y - lane) * v * np.sin(th)
            own, other = (2 * k + 1, 2 * (y - lane) * v * np.cos(th)), (2 * k, 0.0)
        want.append((j, *own, -(lf + 0.75 * V), V))
        if channels == "both":
            want.append((j, *other, -(lf + 0.75 * V), V))
    got = [(r.j, r.column, r.lg, r.rhs, r.value) for r in rows]
    assert [g[:2] for g in got] == [w[:2] for w in want]
    np.testing.assert_allclose([g[2:] for g in got], [w[2:] for w in want], rtol=1e-13,
                               atol=1e-12)
