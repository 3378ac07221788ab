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
