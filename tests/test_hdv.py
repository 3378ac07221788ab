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
