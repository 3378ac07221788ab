"""Interval arithmetic (edsr.interval) and the rigorous eq19 rows (cbf.robust_min = interval).

Enclosure is the whole contract: every value the expression takes at points of the input box
lies inside the computed interval. It is checked on random points, and against the corner
recipe, which the lane rows show is not rigorous (cos theta peaks inside the box).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsr import cbf
from edsr.interval import Interval
from edsr.robust_set import interval_row, robust_box, robust_row
from edsr.scenario import load_scenario

finite = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def boxes(draw: st.DrawFn) -> tuple[Interval, float]:
    """An interval and a point inside it."""
    a, b = sorted((draw(finite), draw(finite)))
    u = draw(st.floats(0.0, 1.0))
    return Interval(a, b), min(b, max(a, a + u * (b - a)))


@settings(max_examples=300, deadline=None)
@given(x=boxes(), y=boxes())
def test_operations_enclose_their_values(x: tuple[Interval, float],
                                         y: tuple[Interval, float]) -> None:
    (X, px), (Y, py) = x, y
    assert (X + Y).contains(px + py)
    assert (X - Y).contains(px - py)
    assert (X * Y).contains(px * py)
    assert (X * X).contains(px * px) and (X * X).lo >= 0.0
    assert (X ** 2).contains(px ** 2)
    assert (2.5 * X - 1.0).contains(2.5 * px - 1.0)
    assert X.cos().contains(math.cos(px)) and X.sin().contains(math.sin(px))
    if not Y.contains(0.0):
        assert (X / Y).contains(px / py)
    else:
        assert (X / Y).lo == -math.inf and (X / Y).hi == math.inf


def test_cos_finds_interior_extrema() -> None:
    c = Interval(-0.1, 0.1).cos()
    assert c.hi == 1.0 and c.lo <= math.cos(0.1)
    s = Interval(1.5, 1.7).sin()
    assert s.hi == 1.0
    assert Interval(3.0, 3.3).cos().lo == -1.0
    assert Interval(0.0, 7.0).cos() == Interval(-1.0, 1.0)


def _paper_box(overrides: list[str]) -> tuple[np.ndarray, np.ndarray, object]:
    sc = load_scenario("paper", overrides)
    v = sc.vehicles
    x = np.array([v.A, v.B, v.H, v.U], dtype=float)
    centre, half = robust_box(x, x[2], sc)
    return centre, half, sc


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), shift=st.floats(-3.0, 3.0))
def test_interval_rows_enclose_every_point_of_the_box(seed: int, shift: float) -> None:
    """At random points of R(t_k), every constraint's L_f b + alpha b and L_g b lie inside the
    interval row; and the interval row is never tighter than the corner row."""
    centre, half, sc = _paper_box(["cbf.robust_min=interval"])
    corners_sc = load_scenario("paper")
    centre = centre.copy()
    centre[0] += shift  # move A along the road: other rows become the binding ones
    rng = np.random.default_rng(seed)
    h = rng.normal(size=4) * 0.1
    for name in cbf.constraint_names(sc):
        row = interval_row(name, centre, half, h, sc)
        ref = robust_row(name, centre, half, h, corners_sc)
        assert row.c <= ref.c and np.all(row.gmin <= ref.gmin) and np.all(row.gmax >= ref.gmax)
        pts = centre + half * rng.uniform(-1.0, 1.0, size=(200, cbf.N_R))
        _, lf, lg = cbf.constraint_terms(name, pts, h, sc)
        assert np.all(lf >= row.c), name
        assert np.all(lg >= row.gmin) and np.all(lg <= row.gmax), name


def test_corner_rows_are_not_rigorous_but_interval_rows_are() -> None:
    """lane_lo_A's L_g b = v cos(theta) peaks at theta = 0, inside the box: the corners miss it."""
    centre, half, sc = _paper_box([])
    h = np.zeros(4)
    corner = robust_row("lane_lo_A", centre, half, h, sc)
    pts = np.repeat(centre[None, :], 101, axis=0)
    pts[:, 3] = centre[3] + half[3]                                  # fastest v
    pts[:, 2] = centre[2] + half[2] * np.linspace(-1.0, 1.0, 101)    # theta through 0
    _, _, lg = cbf.constraint_terms("lane_lo_A", pts, h, sc)
    assert lg[:, 1].max() > corner.gmax[1]
    rigorous = interval_row("lane_lo_A", centre, half, h,
                            load_scenario("paper", ["cbf.robust_min=interval"]))
    assert lg[:, 1].max() <= rigorous.gmax[1]


def test_interval_runs_on_the_reference_kernel() -> None:
    from edsr.simulator import simulate

    fast = simulate(load_scenario("paper", ["cbf.robust_min=interval"]), "edsr", seed=0)
    ref = simulate(load_scenario("paper", ["cbf.robust_min=interval", "sim.kernel=reference"]),
                   "edsr", seed=0)
    assert fast.termination == ref.termination and fast.steps == ref.steps
    np.testing.assert_array_equal(fast.x, ref.x)


def test_interval_rows_are_nan_at_a_nan_state() -> None:
    """A NaN coordinate makes every row that depends on it NaN, as the corner rows are (a NaN
    speed used to raise ZeroDivisionError: (a v)^2 of [nan, nan] was [0, nan])."""
    centre0, half, sc = _paper_box(["cbf.robust_min=interval"])
    for d in range(cbf.N_R):
        centre = centre0.copy()
        centre[d] = math.nan
        for name in cbf.constraint_names(sc):
            if d in cbf.dependencies(name):
                with np.errstate(invalid="ignore"):
                    row = interval_row(name, centre, half, np.zeros(4), sc)
                assert math.isnan(row.c), (d, name, row.c)


def test_an_inverted_interval_is_refused() -> None:
    """lo > hi is no set of reals; a swapped min/max would otherwise pass unnoticed."""
    with pytest.raises(ValueError, match="lo <= hi"):
        Interval(1.0, 0.0)
    assert Interval(0.0, -0.0) == Interval(0.0, -0.0)  # equal ends of either sign are a point
