"""The fast kernel against the reference kernel; determinism; the batch API."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.scenario import load_scenario
from edsr.simulator import simulate, simulate_many
from edsr.trajectory import summary

FULL = ["qp.on_infeasible=hold", "sim.stop_on_completion=false", "sim.t_final_s=2.0"]
GRID_FIELDS = ("t", "x", "xbar_h", "rho_hat", "gamma", "gamma_hat", "u_applied", "e", "e_dot")
SAMPLE_FIELDS = ("u_s", "phi", "delta", "h", "xi_h", "disturbance", "triggered", "e_pre",
                 "e_dot_pre", "min_margin")


#: B starts inside its target lane (y_B = l): no completion before the first sample.
IN_LANE = ["vehicles.B=[20.0, 4.0, 0.0, 25.0]", "vehicles.A=[60.0, 4.0, 0.0, 29.0]"]


def _same_bits(a: object, b: object) -> None:
    for f in GRID_FIELDS + SAMPLE_FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    for f in ("reasons", "qp_status", "termination", "t_complete", "t_end"):
        assert getattr(a, f) == getattr(b, f), f


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
@pytest.mark.parametrize("overrides", [
    [], FULL, ["qp.backend=quadprog", *FULL], ["qp.input_bounds=saturate_applied", *FULL],
    ["trigger.mode=every_sample", *FULL],
    ["cbf.lg_sign=previous", *FULL], ["clf.channels=both", *FULL],
    ["compensator.evaluation=hold", *FULL], ["qp.on_infeasible=brake", "sim.t_final_s=2.0"],
    # a run ended by an infeasible QP with gamma_hat held over Ts: the end point's gamma_hat
    ["compensator.evaluation=hold"], ["compensator.evaluation=hold", "hdv.policy=drivable"],
    ["estimator.h_update=increment", *FULL],
    # B starts in its target lane: completion is tested from the first sample k >= 1 on
    IN_LANE,
])
def test_fast_kernel_matches_reference_kernel(controller: str, overrides: list[str]) -> None:
    """Same (exact, active-set) backend on both kernels, which build the same vertex-form QP:
    the only differences are rounding (row order, corner-min decomposition)."""
    ov = list(overrides)
    fast = simulate(load_scenario("paper", ov), controller, seed=1)
    ref = simulate(load_scenario("paper", [*ov, "sim.kernel=reference"]), controller, seed=1)
    assert fast.termination == ref.termination
    assert fast.steps == ref.steps and fast.t_end == ref.t_end
    assert fast.qp_status == ref.qp_status and fast.reasons == ref.reasons
    np.testing.assert_allclose(fast.x, ref.x, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(fast.u_s, ref.u_s, rtol=1e-3, atol=1e-3)
    # recorded during the compiled integration vs computed from the held inputs afterwards
    for f in ("gamma", "gamma_hat", "u_applied", "e_dot"):
        np.testing.assert_allclose(getattr(fast, f), getattr(ref, f), rtol=1e-3, atol=1e-3,
                                   err_msg=f)
    sf, sr = summary(fast), summary(ref)
    assert abs(sf["min_barrier"] - sr["min_barrier"]) <= 1e-3 * max(1, abs(sr["min_barrier"]))


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
@pytest.mark.parametrize("overrides", [[], ["hdv.policy=drivable"]])
def test_default_matches_cvxpy_reference_path(controller: str, overrides: list[str]) -> None:
    """The acceptance check: default `edsr simulate` vs cvxpy + corners + Python loop."""
    for seed in (0, 3):
        fast = summary(simulate(load_scenario("paper", overrides), controller, seed=seed))
        ref = summary(simulate(load_scenario("paper", [*overrides, "qp.backend=cvxpy",
                                                       "sim.kernel=reference"]),
                               controller, seed=seed))
        for key in ("termination", "steps", "qp_solves", "qp_infeasible", "completed"):
            assert fast[key] == ref[key], key
        assert abs(fast["min_barrier"] - ref["min_barrier"]) <= 1e-3


def test_repeatable_bit_for_bit() -> None:
    sc = load_scenario("paper", FULL)
    _same_bits(simulate(sc, "edsr", seed=4), simulate(sc, "edsr", seed=4))


def test_simulate_many_matches_one_by_one_serial_and_in_a_pool() -> None:
    sc = load_scenario("paper", FULL)
    pairs = [(sc, s) for s in (0, 1, 2)]
    one = [simulate(sc, "edsr", seed=s) for _, s in pairs]
    serial = simulate_many(pairs, controller="edsr")
    pooled = simulate_many(pairs, controller="edsr", workers=2)
    for a, b, c in zip(one, serial, pooled, strict=True):
        _same_bits(a, b)
        _same_bits(a, c)


def test_simulate_many_rejects_zero_workers() -> None:
    with pytest.raises(ValueError, match="workers"):
        simulate_many([], workers=0)


def test_recorder_stop_hook_on_fast_kernel() -> None:
    class Stopper:
        def __init__(self) -> None:
            self.calls = 0
            self.traj = None

        def stop_requested(self) -> bool:
            self.calls += 1
            return self.calls > 3

        def write(self, traj: object) -> None:
            self.traj = traj

    rec = Stopper()
    traj = simulate(load_scenario("paper", FULL), "edsr", seed=0, recorder=rec)
    assert traj.termination == "stopped" and traj.steps == 3 and rec.traj is traj


def test_default_backend_solves_inside_the_compiled_loop() -> None:
    """The default path never returns to Python per solve (its solves are not timed: NaN);
    a Python-level backend on the same kernel is timed per solve."""
    sc = load_scenario("paper", FULL)
    assert sc.qp.backend == "goldfarb_idnani" and sc.sim.kernel == "fast"
    inloop = simulate(sc, "edsr", seed=2)
    solved = np.array([s != "held" for s in inloop.qp_status])
    assert solved.sum() > 10
    assert np.isnan(inloop.solve_s[solved]).all() and (inloop.solve_s[~solved] == 0).all()
    python = simulate(load_scenario("paper", [*FULL, "qp.backend=quadprog"]), "edsr", seed=2)
    assert (python.solve_s[solved] > 0).all()
    np.testing.assert_allclose(inloop.x, python.x, rtol=0, atol=1e-9)


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_a_run_never_completes_before_its_first_sample(kernel: str) -> None:
    """With B already in its target lane, a planted ``k >= 0`` in the fast kernel's completion
    test (helper 35, 2026-12-24) made EDSR "complete" at t = 0 with no QP solved, where the
    reference kernel solves one (infeasible); no gate case or test started B in the lane."""
    sc = load_scenario("paper_drivable", [*IN_LANE, f"sim.kernel={kernel}"])
    edsr = simulate(sc, "edsr", seed=0)
    assert (edsr.termination, edsr.steps, edsr.qp_solves) == ("qp_infeasible", 1, 1)
    repaired = simulate(sc, "edsr_repaired", seed=0)
    assert repaired.completed and repaired.t_complete == sc.sim.ts_s and repaired.steps == 1
