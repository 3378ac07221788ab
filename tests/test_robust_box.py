"""eq19's robust set R(t_k) (``edsr.robust_set.robust_box``), which both kernels use.

R(t_k) is the box the trigger (eq21) keeps the states in: each CAV and U within s_i of its
state at t_k, the HDV estimate within s_H, and eq18's bounds |e| <= w, |e_dot| <= nu; x_H =
xbar_H + e, so H's position half-width is s_H + w (only x, y of e enter the CBF rows).
Every bound distinct here, so a dropped term, a factor or another vehicle's box shows; kernel
parity cannot see it (the fast kernel takes its half-widths from this function).
"""

from __future__ import annotations

import numpy as np

from edsr import cbf
from edsr.robust_set import robust_box
from edsr.scenario import load_scenario

OVERRIDES = ["trigger.s_A=[0.01,0.02,0.03,0.04]", "trigger.s_B=[0.11,0.12,0.13,0.14]",
             "trigger.s_H=[0.21,0.22,0.23,0.24]", "trigger.s_U=[0.31,0.32,0.33,0.34]",
             "trigger.w=[0.41,0.42,0.43,0.44]", "trigger.nu=[0.51,0.52,0.53,0.54]"]
X = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)


def test_the_half_widths_are_eq19_s_i_plus_eq18_bounds() -> None:
    """Plants: s_H dropped from H's position (w alone), eq18's nu halved."""
    sc = load_scenario("paper", OVERRIDES)
    xbar = X[2] + [0.5, -0.25, 0.01, 0.3]
    centre, half = robust_box(X, xbar, sc)
    assert centre.shape == half.shape == (cbf.N_R,)
    np.testing.assert_array_equal(centre[:16], [*X[0], *X[1], *xbar, *X[3]])
    np.testing.assert_array_equal(centre[16:], 0.0)   # e_dot ranges over +-nu around 0
    tr = sc.trigger
    want = np.array([*tr.s_A, *tr.s_B, tr.s_H[0] + tr.w[0], tr.s_H[1] + tr.w[1], *tr.s_H[2:],
                     *tr.s_U, *tr.nu])
    np.testing.assert_allclose(half, want, rtol=1e-15)


def test_a_nominal_cbf_has_no_box() -> None:
    _, half = robust_box(X, X[2], load_scenario("paper", [*OVERRIDES, "cbf.robust=false"]))
    np.testing.assert_array_equal(half, 0.0)
