"""The fast eq19 rows (edsr.eq19_bounds) against the corner enumeration (edsr.robust_set).

Property: over random states and random boxes R(t_k), the fast row is never less conservative
than the corner minimum (c <= c_ref, gmin <= gmin_ref, gmax >= gmax_ref) and equals it up to
the documented rounding margin; the barrier value at the centre is bit-identical.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from edsr import cbf
from edsr.eq19_bounds import robust_arrays
from edsr.robust_set import robust_box, robust_row
from edsr.scenario import Scenario, load_scenario

SC = Scenario()
NAMES = cbf.constraint_names(SC)


@st.composite
def boxes(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    x = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)
    x += rng.normal(size=x.shape) * [8, 2, 0.5, 6]
    x[:, 3] = np.abs(x[:, 3]) + 1.0
    xbar = x[2] + rng.normal(size=4) * 0.2
    h = rng.normal(size=4) * draw(st.sampled_from([0.0, 1.0, 10.0]))
    centre, half = robust_box(x, xbar, SC)
    scale = draw(st.sampled_from([0.0, 0.3, 1.0, 5.0]))
    half = half * rng.uniform(0, 1, size=20) * scale
    if draw(st.booleans()):
        half[rng.integers(0, 20, size=5)] = 0.0  # some dims without uncertainty
    return centre, half, h


@settings(max_examples=150, deadline=None)
@given(box=boxes())
def test_fast_rows_are_the_corner_minimum_never_looser(box: tuple) -> None:
    centre, half, h = box
    b, c, gmin, gmax = robust_arrays(centre, half, h, SC)
    for r, name in enumerate(NAMES):
        ref = robust_row(name, centre, half, h, SC)
        assert b[r] == ref.b
        assert c[r] <= ref.c
        assert np.all(gmin[r] <= ref.gmin) and np.all(gmax[r] >= ref.gmax)
        tol = 1e-11 * (1 + abs(ref.c))
        assert ref.c - c[r] <= tol, (name, ref.c, c[r])
        np.testing.assert_allclose(gmin[r], ref.gmin, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(gmax[r], ref.gmax, rtol=1e-11, atol=1e-11)


def test_nan_state_gives_nan_rows() -> None:
    x = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)
    x[0, 0] = np.nan
    centre, half = robust_box(x, x[2], SC)
    _, c, _, _ = robust_arrays(centre, half, np.zeros(4), SC)
    assert np.isnan(c[NAMES.index("A-B")])


#: Scenarios with small class-K gains: alpha b is then small beside the eq4 drift terms.
GAIN_SC = {k: load_scenario("paper", [f"cbf.alpha_gain={k}"]) for k in (1e-4, 1e-2, 1.0)}


@st.composite
def cancelling_boxes(draw: st.DrawFn) -> tuple[Scenario, np.ndarray, np.ndarray]:
    """j drives exactly as i does (same heading and speed, no uncertainty in them), beside it
    in y with no lateral uncertainty: eq4's drift terms -ddx v_i cos(theta_i) and ddx v_j
    cos(theta_j) cancel, so L_f b + alpha b is a small sum of large terms. The reference sums
    them in another order than the split; only the rounding margin keeps the fast row below."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    sc = GAIN_SC[draw(st.sampled_from(sorted(GAIN_SC)))]
    x = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)
    x += rng.normal(size=x.shape) * [8, 2, 0.5, 6]
    x[:, 3] = np.abs(x[:, 3]) + 1.0
    i, j = draw(st.sampled_from([(0, 1), (0, 3), (1, 0), (1, 3)]))
    x[j, 1:] = x[i, 1:]
    x[j, 0] = x[i, 0] + draw(st.sampled_from([-8.0, -2.0, 0.5, 3.0, 10.0])) * rng.uniform(0.5, 1)
    centre, half = robust_box(x, x[2], sc)
    half[[4 * i + 1, 4 * i + 2, 4 * i + 3, 4 * j + 1, 4 * j + 2, 4 * j + 3]] = 0.0
    return sc, centre, half


@settings(max_examples=60, deadline=None)
@given(box=cancelling_boxes())
def test_fast_rows_never_looser_where_the_drift_terms_cancel(box: tuple) -> None:
    """The rounding margin scales with the terms that formed a minimum, not with the minimum:
    a margin taken from |t1 + t2 + t3| instead of |t1| + |t2| + |t3| passed the test above."""
    sc, centre, half = box
    names = cbf.constraint_names(sc)
    b, c, gmin, gmax = robust_arrays(centre, half, np.zeros(4), sc)
    for r, name in enumerate(names):
        ref = robust_row(name, centre, half, np.zeros(4), sc)
        assert b[r] == ref.b
        assert c[r] <= ref.c, (name, c[r], ref.c)
        assert np.all(gmin[r] <= ref.gmin) and np.all(gmax[r] >= ref.gmax), name
        assert ref.c - c[r] <= 1e-11 * (1 + abs(ref.c)), (name, ref.c, c[r])
