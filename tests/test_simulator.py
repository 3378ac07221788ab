"""Closed-loop runs: contract of the result, determinism, integrator convergence, fallbacks."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import CONTRACT_KEYS as CONTRACT
from edsr.trajectory import summary


def _at_samples(traj):
    m = traj.scenario.sim.inner_steps
    idx = np.arange(0, traj.t.shape[0], m)
    return traj.x[idx]


def _metrics(traj):
    from edsr.barriers import all_barriers

    xs = _at_samples(traj)
    bars = all_barriers(xs, traj.scenario)
    eps = xs[:, :2, 3] - traj.scenario.cav.v_desired_mps
    return {"termination": traj.termination, "steps": traj.steps,
            "min_barrier": min(float(v.min()) for v in bars.values()),
            "eps": np.concatenate([eps.min(axis=0), eps.max(axis=0)])}


# Halving the inner step may change min barrier by <= 1e-3 and speed-error extremes by
# <= 0.05 m/s (at the sampling instants). The compensator of eq24 becomes a switching law
# sign(eps) exp(rho_hat) once exp(-c t^2) is small, so speed chatters with amplitude of order
# dt * exp(rho_hat): convergence in eps is first order, not RK4's fourth (MODEL_CHOICES.md).
CONVERGENCE = [
    ["qp.on_infeasible='hold'"],
    ["hdv.policy='drivable'"],
    ["hdv.policy='drivable'", "qp.on_infeasible='hold'", "sim.t_final_s=4.0"],
]


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
@pytest.mark.parametrize("overrides", CONVERGENCE, ids=["hold", "drivable", "drivable-hold"])
def test_default_inner_step_converges(controller, overrides):
    coarse = _metrics(simulate(load_scenario("paper", overrides), controller, seed=0))
    fine = _metrics(simulate(load_scenario("paper", [*overrides, "sim.inner_dt_s=0.0005"]),
                             controller, seed=0))
    assert coarse["termination"] == fine["termination"]
    assert coarse["steps"] == fine["steps"]
    assert coarse["min_barrier"] == pytest.approx(fine["min_barrier"], abs=1e-3)
    np.testing.assert_allclose(coarse["eps"], fine["eps"], atol=0.05)


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_summary_has_every_contract_key(paper, controller):
    out = summary(simulate(paper, controller, seed=0))
    for key in CONTRACT:
        assert key in out, key
    assert set(out["min_barrier_by_pair"]) == {"A-B", "A-U", "A-H", "B-A", "B-U", "B-H"}


def test_same_seed_same_trajectory_bit_for_bit():
    sc = load_scenario("paper", ["hdv.policy='drivable'", "sim.t_final_s=1.0"])
    a, b = simulate(sc, "edsr", seed=3), simulate(sc, "edsr", seed=3)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u_s, b.u_s)
    c = simulate(sc, "edsr", seed=4)
    assert not np.array_equal(a.x, c.x)


def test_infeasible_qp_is_recorded_not_raised(paper):
    traj = simulate(paper, "edsr", seed=0)  # the literal scenario: infeasible at t = 0.05 s
    assert traj.termination == "qp_infeasible"
    assert traj.qp_status[-1] == "infeasible"
    assert traj.qp_infeasible == 1
    assert traj.t_end == pytest.approx(0.05)


@pytest.mark.parametrize("fallback", ["hold", "brake"])
def test_fallbacks_keep_running(fallback):
    sc = load_scenario("paper", [f"qp.on_infeasible='{fallback}'", "sim.t_final_s=1.0",
                                 "sim.stop_on_completion=false"])
    traj = simulate(sc, "baseline", seed=0)
    assert traj.termination == "horizon"
    assert traj.steps == 20


def test_no_attack_no_hdv_far_apart_is_safe():
    sc = load_scenario("paper", [
        "attack.kind='none'", "hdv.policy='constant'", "hdv.disturbance_bound=[0,0,0,0]",
        "vehicles.A=[500, 4, 0, 30]", "vehicles.U=[900, 0, 0, 20]", "vehicles.H=[-400, 4, 0, 28]",
    ])
    for controller in ("edsr", "baseline"):
        traj = simulate(sc, controller, seed=0)
        assert traj.completed, traj.termination
        assert summary(traj)["min_barrier"] >= 0


def test_diverging_run_stops_cleanly():
    sc = load_scenario("paper", ["compensator.alpha=50", "attack.kappa=3", "attack.kappa_bar=3",
                                 "qp.on_infeasible='hold'", "sim.stop_on_completion=false",
                                 "sim.t_final_s=6"])
    traj = simulate(sc, "edsr", seed=0)
    assert traj.termination == "diverged"
    assert np.all(np.isfinite(traj.x))
    assert traj.t_end < 6.0


def test_simulate_many_refuses_more_than_four_workers_per_cpu(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Its own process pool is capped like every other (edsr.workers): 9 on 2 CPUs."""
    from edsr.errors import InvalidScenario
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate_many

    monkeypatch.setattr("os.cpu_count", lambda: 2)
    with pytest.raises(InvalidScenario, match="at most 8"):
        simulate_many([(load_scenario("safe"), 0)], workers=9)
