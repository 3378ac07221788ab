"""The event trigger of eq21 on hand-built traces."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.scenario import Trigger
from edsr.trigger import reasons

T = Trigger()
Z4 = np.zeros(4)
Z24 = np.zeros((2, 4))


def test_nothing_fires_inside_every_bound():
    e = np.array(T.w) * 0.99
    e_dot = -np.array(T.nu) * 0.99
    x = np.array([T.s_A, T.s_B]) * 0.99
    assert reasons(e, e_dot, x, Z24, np.array(T.s_H) * 0.5, Z4, T) == ()


@pytest.mark.parametrize("k", range(4))
def test_each_error_component_fires_at_its_bound(k):
    e = np.zeros(4)
    e[k] = -T.w[k]          # |e_j| >= w_j, inclusive
    assert reasons(e, Z4, Z24, Z24, Z4, Z4, T) == ("e",)
    e_dot = np.zeros(4)
    e_dot[k] = T.nu[k]
    assert reasons(Z4, e_dot, Z24, Z24, Z4, Z4, T) == ("e_dot",)


def test_state_deviation_of_each_cav_and_the_estimate():
    x = np.zeros((2, 4))
    x[1, 0] = 0.011          # B moved 1.1 cm > s_B,x = 1 cm
    assert reasons(Z4, Z4, x, Z24, Z4, Z4, T) == ("state_B",)
    xbar = np.array([0.0, 0.0, 0.0, 1.0])  # |vbar - vbar(t_k)| >= s_H,v = 1 m/s
    assert reasons(Z4, Z4, Z24, Z24, xbar, Z4, T) == ("estimate_H",)


def test_trace_fires_first_when_the_error_crosses():
    """A drifting error e_x(t) = 0.05 t triggers first at t = 4 (w_x = 0.2)."""
    fired = [t for t in np.arange(0, 6, 0.5)
             if reasons(np.array([0.05 * t, 0, 0, 0]), Z4, Z24, Z24, Z4, Z4, T)]
    assert fired[0] == pytest.approx(4.0)


def test_trigger_fires_wherever_eq21_holds() -> None:
    """``trigger_fires``: no sample without an event at which eq21's conditions hold. The
    positive control is edsr_repaired on paper_drivable (49 samples without an event, none
    due; its lookahead fires early, so an event taken out of it may not be due yet); the
    negatives are the deliberately broken trigger (``trigger.mode = "never"``), which the audit
    called a Theorem 1 counterexample with every hypothesis held, and an event that eq21's
    state rows called for taken out of an EDSR run (a kernel that skips one)."""
    import dataclasses

    from edsr.properties import trigger_fires
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate
    from verification.audit import audit_trajectory

    good = simulate(load_scenario("paper_drivable"), "edsr_repaired", seed=0)
    res = trigger_fires(good)
    assert res.held and not res.vacuous and res.margin > 0
    k = int(np.flatnonzero(~good.triggered)[3])
    e_pre = good.e_pre.copy()
    e_pre[k, 1] = np.nan  # a value the trigger cannot have judged: a violation, not exit 3
    res = trigger_fires(dataclasses.replace(good, e_pre=e_pre))
    assert not res.held and res.first_violation_t == good.sample_t[k]
    broken = simulate(load_scenario("paper_drivable", ["trigger.mode=never"]), "edsr", seed=0)
    res = trigger_fires(broken)
    assert not res.held and res.first_violation_t is not None and res.margin < 0
    assert "eq21_events" in audit_trajectory(broken).violated
    paper = simulate(load_scenario("paper_drivable"), "edsr", seed=0)  # eq21 without lookahead
    assert trigger_fires(paper).vacuous  # an event at every sample: nothing to check
    k = 5
    assert "state_A" in paper.reasons[k]
    triggered = paper.triggered.copy()
    triggered[k] = False
    res = trigger_fires(dataclasses.replace(paper, triggered=triggered))
    assert not res.held and res.first_violation_t == paper.sample_t[k]
