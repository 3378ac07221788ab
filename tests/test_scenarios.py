"""The reference scenarios of scenarios/ have the outcomes they promise."""

from __future__ import annotations

import pytest

from edsr.run_margins import safety_margin
from edsr.scenario import builtin_scenarios, load_scenario
from edsr.simulator import simulate


def test_library_lists_the_reference_scenarios():
    assert {"paper", "paper_drivable", "safe", "unsafe"} <= set(builtin_scenarios())


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_safe_scenario_is_safe(controller):
    traj = simulate(load_scenario("safe"), controller, seed=0)
    assert traj.completed
    assert safety_margin(traj) > 0


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_unsafe_scenario_is_unsafe_at_t0(controller):
    traj = simulate(load_scenario("unsafe"), controller, seed=0)
    assert traj.barriers()["B-H"][0] < 0
    assert safety_margin(traj) < 0


def test_paper_drivable_differs_only_in_the_hdv_policy():
    a, b = load_scenario("paper"), load_scenario("paper_drivable")
    assert b.hdv.policy == "drivable"
    assert a.replace(hdv=b.hdv, name=b.name, description=b.description) == b
