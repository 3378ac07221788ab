"""edsr_repaired (docs/REPAIR.md), the suite's positive control: Theorem 1''s properties as
ordinary tests under the suite's strategies (Assumption 1, the HDV disturbance bounds).

UUB is checked on the error eq24 is fed (v - v_ref, :func:`edsr.properties.compensator_error`),
which is what Theorem 1' bounds; v - v_d is not bounded by any safe controller here (B waits
behind U for a gap: docs/REPAIR.md).
"""

from __future__ import annotations

import functools

import pytest
from hypothesis import given, note

from edsr.properties import (
    PropertyResult,
    forward_invariance,
    qp_feasibility,
    speed_error_uub,
    trigger_promise,
)
from edsr.simulator import simulate
from property_tests.strategies import Case, cases

CONTROLLER = "edsr_repaired"

CHECKS = {
    "forward_invariance": forward_invariance,
    "speed_error_uub": lambda traj: speed_error_uub(traj, signal="compensator"),
    "trigger_promise": trigger_promise,
    "qp_feasibility": qp_feasibility,
}


@functools.lru_cache(maxsize=256)
def _results(case: Case) -> dict[str, PropertyResult]:
    traj = simulate(case.scenario(), CONTROLLER, seed=case.seed)
    return {name: check(traj) for name, check in CHECKS.items()}


#: What does not hold for edsr_repaired (docs/FINDINGS.md F11-F13, found by this test under the
#: ci profile; the counterexamples are the first failing generated cases).
FINDINGS = {
    "forward_invariance": "F11: paper scenario, constant HDV, piecewise attack, seed 460: "
                          "3 infeasible QPs, then (hold) v_min_B < 0 at t = 1.768 s",
    "trigger_promise": "F12: e_dot_y up to 2.8-5 x nu_y between samples (the HDV's "
                       "disturbance redraw at a sample without an event)",
    "qp_feasibility": "F13: eq20 is infeasible on some generated cases (first at t = 0.15 s); "
                      "no feasibility guarantee",
}


def _params() -> list[object]:
    return [pytest.param(p, id=p, marks=[pytest.mark.xfail(strict=True, reason=FINDINGS[p])]
                         if p in FINDINGS else []) for p in CHECKS]


@pytest.mark.parametrize("prop", _params())
@given(case=cases())
def test_repaired_property(prop: str, case: Case) -> None:
    result = _results(case)[prop]
    note(f"{CONTROLLER}: {result}")
    assert result.held, (f"{prop} violated for {CONTROLLER}: {result.detail}\n"
                         f"reproduce: {case.command(CONTROLLER)}")
