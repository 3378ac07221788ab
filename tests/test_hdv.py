"""The HDV driver: the whole-horizon tables the fast kernel uses equal the per-sample calls."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edsr.hdv import HdvDriver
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
