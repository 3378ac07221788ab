"""L_f b and L_g b of every CBF row against finite differences along the QP's model (eq12, eq15)."""

from __future__ import annotations

import numpy as np
import pytest

from edsr import cbf
from edsr.dynamics import unicycle_rates
from edsr.estimator import adaptive_rates_of

WHEELBASE = 2.8


def model_rates(r: np.ndarray, xi: np.ndarray, h: np.ndarray) -> np.ndarray:
    """d r / dt under the QP's model: eq1 for A, B with input xi; eq14 + e_dot for H; U cruises.

    Built from the one implementation of each equation (``dynamics.unicycle_rates``,
    ``estimator.adaptive_rates_of``), not retyped: the CBF rows restate eq1's drift and eq14's
    x, y rows in their own (vectorised, interval) forms, and this test is what ties those
    copies to the model the kernels integrate; a change of eq14 alone fails here."""
    out = np.zeros_like(r)
    for slot, (u, phi) in ((0, xi[0:2]), (4, xi[2:4])):
        th, v = r[slot + 2], r[slot + 3]
        out[slot:slot + 4] = unicycle_rates(v, th, u, phi, WHEELBASE)
    fa = adaptive_rates_of(r[11], r[10], *h, WHEELBASE, True)
    out[8], out[9] = fa[0] + r[16], fa[1] + r[17]
    xdot, ydot, _, _ = unicycle_rates(r[15], r[14], 0.0, 0.0, WHEELBASE)
    out[12], out[13] = xdot, ydot
    return out


def random_point(rng: np.random.Generator) -> np.ndarray:
    r = np.zeros(cbf.N_R)
    for slot in (0, 4, 8, 12):
        r[slot:slot + 4] = rng.uniform([0, -1, -0.3, 15], [80, 5, 0.3, 32])
    r[16:20] = rng.uniform(-0.5, 0.5, 4)
    return r


@pytest.mark.parametrize("name", cbf.constraint_names(
    __import__("edsr.scenario", fromlist=["Scenario"]).Scenario()))
def test_lie_derivatives_match_finite_differences(paper, rng, name):
    alpha = paper.cbf.alpha_gain
    for _ in range(20):
        r = random_point(rng)
        h = rng.uniform(-1, 1, 4)
        xi = rng.uniform([-7, -0.7, -7, -0.7], [3.3, 0.7, 3.3, 0.7])
        b, lf, lg = cbf.constraint_terms(name, r[None, :], h, paper)
        rate = model_rates(r, xi, h)
        step = 1e-6
        bp, _, _ = cbf.constraint_terms(name, (r + step * rate)[None, :], h, paper)
        bm, _, _ = cbf.constraint_terms(name, (r - step * rate)[None, :], h, paper)
        bdot_fd = (bp[0] - bm[0]) / (2 * step)
        bdot = lf[0] - alpha * b[0] + lg[0] @ xi
        assert bdot == pytest.approx(bdot_fd, rel=1e-5, abs=1e-5), name


def test_dependencies_cover_every_variable_the_row_uses(paper, rng):
    """Perturbing a coordinate outside a row's dependency list never changes the row."""
    for name in cbf.constraint_names(paper):
        deps = set(cbf.dependencies(name))
        r = random_point(rng)
        base = cbf.constraint_terms(name, r[None, :], np.zeros(4), paper)
        for k in set(range(cbf.N_R)) - deps:
            r2 = r.copy()
            r2[k] += 0.37
            out = cbf.constraint_terms(name, r2[None, :], np.zeros(4), paper)
            for a, c in zip(base, out, strict=True):
                np.testing.assert_array_equal(a, c, err_msg=f"{name} depends on r[{k}]")
