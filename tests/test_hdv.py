"""The HDV driver: the whole-horizon tables the fast kernel uses equal the per-sample calls."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edsr.hdv import HdvDriver, held_knot
from edsr.scenario import Hdv


def _driver(spec: Hdv, seed: int = 7) -> HdvDriver:
    return HdvDriver(spec, n_samples=40, ts_s=0.05, seed=np.random.SeedSequence(seed))


@pytest.mark.parametrize("policy", ["literal", "constant", "scripted"])
def test_tables_equal_per_sample_inputs(policy: str) -> None:
    script = {"script_knots_s": (0.0, 0.7), "script_u": (0.5, -1.0),
              "script_phi": (0.01, -0.02)} if policy == "scripted" else {}
    spec = dataclasses.replace(Hdv(), policy=policy, **script)
    inputs, dist = _driver(spec).tables()
    one = _driver(spec)
    x_h = np.array([10.0, 4.0, 0.01, 28.0])
    for k in range(41):
        np.testing.assert_array_equal(inputs[k], one.inputs(k, x_h))
        np.testing.assert_array_equal(dist[k], one.disturbance(k))


def test_drivable_table_holds_the_literal_draws() -> None:
    drivable = dataclasses.replace(Hdv(), policy="drivable")
    literal = dataclasses.replace(Hdv(), policy="literal")
    np.testing.assert_array_equal(_driver(drivable).tables()[0], _driver(literal).tables()[0])


def test_literal_draws_are_the_policy_stream_scaled_to_the_ranges() -> None:
    """Independent of the driver's code: uniform draws from the first stream spawned from the
    run's SeedSequence, scaled to u_range and phi_range (what every recorded run relies on)."""
    spec = dataclasses.replace(Hdv(), policy="literal")
    inputs, _ = _driver(spec, seed=7).tables()
    unit = np.random.default_rng(np.random.SeedSequence(7).spawn(2)[0]).random((41, 2))
    (ulo, uhi), (plo, phi_hi) = spec.u_range, spec.phi_range
    np.testing.assert_array_equal(inputs[:, 0], ulo + (uhi - ulo) * unit[:, 0])
    np.testing.assert_array_equal(inputs[:, 1], plo + (phi_hi - plo) * unit[:, 1])
    assert (inputs[:, 0] >= ulo).all() and (inputs[:, 0] <= uhi).all()
    assert (inputs[:, 1] >= plo).all() and (inputs[:, 1] <= phi_hi).all()


def _accel(**kw: object) -> Hdv:
    return dataclasses.replace(Hdv(), policy="drivable", accel_script=(1.5, -1.0),
                               accel_script_knots_s=(0.0, 1.0), **kw)


@pytest.mark.parametrize("interp", ["constant", "linear"])
def test_accel_script_replaces_only_the_acceleration_draw(interp: str) -> None:
    """The script is column 0 of the drivable table; the steering draws (column 1) and the
    disturbances are the unscripted run's, so the lane keeping sees the same stream."""
    scripted, plain = _driver(_accel(accel_script_interp=interp)), _driver(_accel().__class__(
        policy="drivable"))
    table, dist = scripted.tables()
    ref_table, ref_dist = plain.tables()
    t = np.arange(41) * 0.05
    want = (np.where(t < 1.0 - 1e-12, 1.5, -1.0) if interp == "constant"
            else np.interp(t, [0.0, 1.0], [1.5, -1.0]))
    np.testing.assert_allclose(table[:, 0], want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(table[:, 1], ref_table[:, 1])
    np.testing.assert_array_equal(dist, ref_dist)
    x_h = np.array([10.0, 4.3, 0.01, 28.0])
    for k in range(41):
        np.testing.assert_array_equal(table[k, 0], scripted.inputs(k, x_h)[0])


def test_a_held_knot_is_the_last_at_or_before_t() -> None:
    """The one lookup of both scripts (u_H/phi_H and the drivable HDV's acceleration): held
    before the first knot and after the last, a knot reached from 1e-12 s before it."""
    knots = (0.0, 2.5, 5.0)
    t = np.array([-1.0, 0.0, 2.5 - 1e-9, 2.5 - 1e-13, 2.5, 4.99, 5.0, 7.0])
    assert held_knot(knots, t).tolist() == [0, 0, 0, 1, 1, 1, 2, 2]
    assert int(held_knot((0.0, 0.15), 3 * 0.05)) == 1  # a scalar time gives one index


def test_accel_script_is_checked() -> None:
    from edsr.errors import InvalidScenario as ScenarioError

    with pytest.raises(ScenarioError, match=r"accel_script.*one value per knot"):
        dataclasses.replace(Hdv(), policy="drivable", accel_script=(1.0,),
                            accel_script_knots_s=(0.0, 1.0))
    with pytest.raises(ScenarioError, match=r"accel_script.*drivable"):
        dataclasses.replace(Hdv(), policy="literal", accel_script=(1.0,),
                            accel_script_knots_s=(0.0,))
    with pytest.raises(ScenarioError, match="accel_script_interp"):
        _accel(accel_script_interp="cubic")


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_accel_script_moves_the_speed_while_the_drivable_law_keeps_the_lane(kernel: str) -> None:
    """Without disturbances v_H' = u_H exactly, so v_H follows the script's integral; the
    drivable steering keeps y_H near the lane centre. Control: the `scripted` policy with the
    same acceleration and no lane keeping (phi_H held at 0.02 rad) leaves the lane."""
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    common = ["hdv.disturbance_hold=\"zero\"", "sim.stop_on_completion=false",
              "sim.t_final_s=3.0", 'qp.on_infeasible="hold"', f'sim.kernel="{kernel}"']
    sc = load_scenario("safe", overrides=[*common, 'hdv.policy="drivable"',
                                          "hdv.accel_script=[1.5,-1.0]",
                                          "hdv.accel_script_knots_s=[0.0,1.0]"])
    tr = simulate(sc, "baseline", seed=4)
    v0, lane = tr.x[0, 2, 3], sc.hdv.lane_y_m
    for t, dv in ((0.5, 0.75), (1.0, 1.5), (2.0, 0.5), (3.0, -0.5)):
        i = int(np.argmin(np.abs(tr.t - t)))
        assert abs(tr.x[i, 2, 3] - (v0 + dv)) < 1e-6, (t, tr.x[i, 2, 3])
    assert np.max(np.abs(tr.x[:, 2, 1] - lane)) < 0.3
    drift = load_scenario("safe", overrides=[*common, 'hdv.policy="scripted"',
                                             "hdv.script_knots_s=[0.0,1.0]",
                                             "hdv.script_u=[1.5,-1.0]",
                                             "hdv.script_phi=[0.02,0.02]"])
    tr2 = simulate(drift, "baseline", seed=4)
    np.testing.assert_allclose(tr2.x[-1, 2, 3], tr.x[-1, 2, 3], atol=1e-6)
    assert np.max(np.abs(tr2.x[:, 2, 1] - lane)) > 1.0
