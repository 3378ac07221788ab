"""The compiled plant step (edsr.integrate) is bit-identical to the reference Python step."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.attacks import AttackSignal
from edsr.controllers.event_qp import BaselineController, EdsrController
from edsr.integrate import (
    N_SIG,
    N_WORK,
    Record,
    fill_time_rows,
    integrate_sample,
    make_plant,
)
from edsr.scenario import load_scenario
from edsr.simulator import _make_rhs, _step


@pytest.mark.parametrize("overrides", [
    [], ["sim.integrator=euler"], ["qp.input_bounds=saturate_applied"],
    ["attack.kind=piecewise", "attack.knots_s=[0.0, 0.02]", "attack.eta_values_A=[1.0, -2.0]",
     "attack.eta_values_B=[0.5, 3.0]", "attack.kappa_values_A=[0.1, 0.4]",
     "attack.kappa_values_B=[0.0, 0.5]"],
    ["attack.kind=none", "estimator.heading_model=zero"],
    ["compensator.error=reference_model"],
])
@pytest.mark.parametrize("ctrl_cls", [EdsrController, BaselineController])
def test_one_sample_bitwise(overrides: list[str], ctrl_cls: type) -> None:
    sc = load_scenario("paper", ["sim.t_final_s=0.2", *overrides])
    ctrl = ctrl_cls(sc)
    rng = np.random.default_rng(3)
    y0 = [50, 4, 0.01, 29, 20, 0, -0.02, 25, 10, 4, 0.03, 28, 60, 0, 0.001, 20,
          10.1, 4.02, 0.02, 27.9, 0.3, 0.1]
    k, M, dt = 2, sc.sim.inner_steps, sc.sim.inner_dt_s
    t_k = k * sc.sim.ts_s
    # the 14 inputs, then v_ref_A, v_ref_B, t_k (N_HELD; the reference model's)
    held = (*(float(v) for v in rng.normal(size=14) * 0.3), 29.2, 24.9, t_k)
    rhs = _make_rhs(sc, ctrl, AttackSignal(sc.attack))
    ref = [list(map(float, y0))]
    y = list(map(float, y0))
    for m in range(M):
        y = _step(rhs, sc.sim.integrator, t_k + m * dt, y, dt, held, None)
        ref.append(y)
    plant = make_plant(sc, ctrl_cls is EdsrController)
    fill_time_rows(k, sc.sim.ts_s, dt, M, plant)
    yf = np.array(y0, dtype=float)
    grid = np.zeros((sc.sim.n_samples * M, 22))
    sig = np.zeros((sc.sim.n_samples * M, N_SIG))
    done = integrate_sample(yf, dt, M, np.array(held), np.zeros(4), False, plant,
                            Record(grid, sig), k * M, np.zeros((5, N_WORK)))
    assert done == M
    np.testing.assert_array_equal(grid[k * M:(k + 1) * M], np.array(ref[:-1]))
    np.testing.assert_array_equal(yf, np.array(ref[-1]))


@pytest.mark.parametrize("other", [
    ["attack.knots_s=[0.0, 1.0]"],                     # same values, other knots
    ["attack.eta_values_A=[0.5, 2.0]"],                # other values
    ["compensator.c=[2.0, 2.0]"],                      # exp(-c t^2)
    ["sim.inner_dt_s=0.0005"],                         # another time grid
])
def test_the_time_table_cache_tells_scenarios_apart(other: list[str]) -> None:
    """The fast kernel keeps each run's time-only inputs (gamma, exp(-c t^2)) per process,
    keyed by what they depend on. A planted key without the attack's knots (helper 35,
    2026-12-24) passed the gate and every test: a run after one with other knots read its
    gamma. Each run here, after another that filled the cache, equals the same run alone."""
    import edsr.integrate as integ
    from edsr.simulator import simulate

    base = ["sim.t_final_s=1.5", "attack.kind=piecewise", "attack.knots_s=[0.0, 0.5]",
            "attack.eta_values_A=[2.0, 0.5]", "attack.kappa_values_A=[0.1, 0.3]",
            "attack.eta_values_B=[1.0, 1.0]", "attack.kappa_values_B=[0.2, 0.2]"]
    first = load_scenario("paper_drivable", base)
    then = first.with_overrides(other)
    integ._TABLES.clear()
    simulate(first, "edsr", seed=0)
    after = simulate(then, "edsr", seed=0)
    integ._TABLES.clear()
    alone = simulate(then, "edsr", seed=0)
    assert np.array_equal(after.gamma, alone.gamma) and np.array_equal(after.x, alone.x)
    assert not np.array_equal(simulate(first, "edsr", seed=0).x, alone.x)   # they differ
