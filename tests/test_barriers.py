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


def test_an_ellipse_crossed_between_two_grid_points_is_marked() -> None:
    """A vehicle that moves further in one step than the ellipse is long is outside it at both
    grid points: the grid's barrier missed the pass (A drove through H, exit 0). The crossing
    is marked at the step's end (never at t0), and a pass the grid sees is left as it is."""
    import numpy as np

    from edsr.barriers import VEHICLE_INDEX, all_barriers, with_crossings
    from edsr.scenario import load_scenario

    sc = load_scenario("paper", ["cav.ellipse_a=[1e-4, 1e-4]", "cav.ellipse_b=[1e-4, 1e-4]"])
    x = np.zeros((3, 4, 4))
    x[:, :, 3] = 20.0
    x[:, :, 1] = [0.0, -10.0, 4.0, -20.0]  # A, B, H, U in their lanes (y)
    x[:, VEHICLE_INDEX["H"], 0] = 100.0
    x[:, VEHICLE_INDEX["H"], 1] = 0.0        # H stands on A's line
    x[:, VEHICLE_INDEX["A"], 0] = [99.0, 100.9, 102.0]  # A passes H within the first step
    bars = all_barriers(x, sc)
    assert (bars["A-H"] > 0).all()
    marked = with_crossings(bars, x, sc)
    assert marked["A-H"][1] < 0 and marked["A-H"][0] == bars["A-H"][0]
    assert marked["A-H"][2] == bars["A-H"][2]
    assert all((marked[k] == bars[k]).all() for k in bars if k != "A-H")
    # the paper's ellipse (0.6 s x 20 m/s = 12 m long) is seen by the grid: nothing is marked
    paper = load_scenario("paper")
    grid = all_barriers(x, paper)
    assert all((with_crossings(grid, x, paper)[k] == grid[k]).all() for k in grid)


def test_a_run_that_drives_through_a_vehicle_between_grid_points_is_unsafe() -> None:
    """The probe's case: H stands on A's line, eq4's ellipse is 3 mm long, A at 29 m/s covers
    29 mm per step; both kernels called the run safe (exit 0)."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate
    from edsr.trajectory import summary

    for kernel in ("fast", "reference"):
        sc = load_scenario("safe", [
            "vehicles.A=[0.0,4.0,0.0,29.0]", "vehicles.H=[100.015,4.0,0.0,0.0]",
            "cav.ellipse_a=[1e-4,1e-4]", "cav.ellipse_b=[1e-4,1e-4]", "sim.t_final_s=6",
            "sim.stop_on_completion=false", f"sim.kernel={kernel}"])
        out = summary(simulate(sc, "edsr_repaired", seed=0))
        assert out["min_barrier_by_pair"]["A-H"] < 0 and "A-H" in out["unsafe_intervals"]


def test_a_crossing_in_the_first_step_does_not_make_forward_invariance_vacuous() -> None:
    """A crossing inside the first step, marked at t0, made the safe initial state look
    unsafe, so forward invariance passed "vacuously" on a run in which U drove through B
    (edsr simulate said min_barrier -1610.6, exit 1). The step's end is marked instead."""
    from edsr.barriers import all_barriers
    from edsr.properties import forward_invariance
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    sc = load_scenario("paper_drivable", ["cav.ellipse_a=[1e-4,1e-4]", "cav.ellipse_b=[1e-4,1e-4]",
                                          "vehicles.U=[20.003,0.0,0.0,18.0]",
                                          "qp.on_infeasible='hold'"])
    traj = simulate(sc, "baseline", seed=0)
    assert all_barriers(traj.x[:1], sc)["B-U"][0] >= 0  # x(t0) is in the safe set
    assert traj.barriers()["B-U"][0] == all_barriers(traj.x[:1], sc)["B-U"][0]
    res = forward_invariance(traj)
    assert not res.held and not res.vacuous and res.margin < 0


@pytest.mark.parametrize("override, field", [
    ("cav.ellipse_a=[1e-160, 2e-160]", "ellipse_a"), ("cav.ellipse_b=[0.1, 1e-101]", "ellipse_b"),
    ("vehicles.H=[-400.0, 4.0, 0.0, 1e160]", "H"), ("vehicles.A=[50.0, 4.0, 0.0, 2e6]", "A")])
def test_inputs_whose_crossing_test_would_overflow_are_refused(override, field) -> None:
    """The probe's two runs called safe while A went through H (exit 0): eq4 axes of 1e-160 s,
    where dd^2 / a^2 overflowed and the crossing was dropped, and H at 1e160 m/s. Both are
    bad input now (exit 2 naming the field); 1e-4 s axes and road speeds stay valid."""
    from edsr.errors import InvalidScenario
    from edsr.scenario import load_scenario

    with pytest.raises(InvalidScenario, match=f"{field} must"):
        load_scenario("safe", [override])
    load_scenario("safe", ["cav.ellipse_a=[1e-100, 1e-4]", "vehicles.H=[-400.0, 4.0, 0.0, 1e6]"])


def _overflowing_pass(dy: float) -> tuple:
    """A grid where H passes A in one step of 2e157 m (squares overflow), ``dy`` m aside."""
    import numpy as np

    from edsr.barriers import VEHICLE_INDEX, all_barriers
    from edsr.scenario import load_scenario

    sc = load_scenario("paper")
    x = np.zeros((3, 4, 4))
    x[:, :, 3] = 29.0
    x[:, :, 1] = [4.0, -10.0, 4.0 + dy, -20.0]
    x[:, VEHICLE_INDEX["A"], 0] = 50.0
    x[:, VEHICLE_INDEX["H"], 0] = [-1e157, 1e157, 3e157]
    with np.errstate(all="ignore"):
        bars = all_barriers(x, sc)
    return sc, x, bars


def test_a_pass_whose_squares_overflow_is_not_called_safe() -> None:
    """A step so long that eq4's quadratic overflows (the crossing test's s was NaN and the
    pass dropped): through the ellipse, the closest approach is known only to ~1e141 m of a
    17 m ellipse, so the step is marked NaN (every verdict reads it as unsafe); a pass 1e150 m
    aside is a clear miss and nothing is marked."""
    import numpy as np

    from edsr.barriers import with_crossings

    sc, x, bars = _overflowing_pass(0.0)
    assert (bars["A-H"] >= 0).all()
    marked = with_crossings(bars, x, sc)
    assert np.isnan(marked["A-H"][1]) and marked["A-H"][0] == bars["A-H"][0]
    assert marked["A-H"][2] == bars["A-H"][2]
    sc, x, bars = _overflowing_pass(1e150)
    assert all((with_crossings(bars, x, sc)[k] == bars[k]).all() for k in bars)


@pytest.mark.parametrize("off", [1e-9, 1e-8])
@pytest.mark.parametrize("hx", [35.3, 35.37, 35.41, 35.45, 35.5])
def test_a_clear_miss_of_a_tiny_ellipse_is_left_alone(off: float, hx: float) -> None:
    """Axes of 1e-20 s (a 3e-19 m ellipse at 30 m/s), H 1e-9 m beside A's path: a miss by
    3e9 ellipse sizes, resolved far above the positions' rounding (~1e-17 m), was marked a
    crossing of -8.4e19 on some steps: qc - qb^2 / (4 qa) cancels there (a review by helper
    49). Such steps are judged as the overflowing ones now; a pass through H's centre is
    still not called safe."""
    import numpy as np

    from edsr.barriers import all_barriers, with_crossings
    from edsr.scenario import load_scenario

    sc = load_scenario("paper", ["cav.ellipse_a=[1e-20, 1e-20]", "cav.ellipse_b=[1e-20, 1e-20]"])
    x = np.zeros((2, 4, 4))
    x[:, :, 3] = 30.0
    x[:, 1, :2] = (0.0, -1e3)
    x[:, 3, :2] = (0.0, 1e3)
    x[0, 0, :2], x[1, 0, :2] = (35.2, 4.0), (35.6, 4.0)
    x[:, 2, :2] = (hx, 4.0 + off)
    with np.errstate(all="ignore"):
        bars = all_barriers(x, sc)
    assert (with_crossings(bars, x, sc)["A-H"] == bars["A-H"]).all()
    x[:, 2, :2] = (hx, 4.0)   # on A's path: a pass, or NaN where rounding cannot tell
    with np.errstate(all="ignore"):
        bars = all_barriers(x, sc)
    assert not with_crossings(bars, x, sc)["A-H"][1] >= 0
