"""The event trigger of eq21: when must the QP be solved again?

A new event t_{k+1} is the first sample time at which any of these holds:
|e_j| >= w_j, |e_dot_j| >= nu_j (j in x, y, theta, v), |x_i - x_i(t_k)| >= s_i for a CAV i, or
|xbar_H - xbar_H(t_k)| >= s_H, all component-wise. In the paper's implementation the rule is
evaluated at the sampling instants t0 + k Ts (Section III's remark), which is what we do.

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Trigger
>>> z = np.zeros(4)
>>> reasons(z, np.array([0, 0, 0.2, 0]), np.zeros((2, 4)), np.zeros((2, 4)), z, z, Trigger())
('e_dot',)
"""

from __future__ import annotations

import math

import numpy as np

from .scenario import Scenario, Trigger

REASONS = ("e", "e_dot", "state_A", "state_B", "estimate_H", "state_U")


def reasons(e: np.ndarray, e_dot: np.ndarray, x_cav: np.ndarray, x_cav_event: np.ndarray,
            xbar_h: np.ndarray, xbar_h_event: np.ndarray, spec: Trigger) -> tuple[str, ...]:
    """Which conditions of eq21 fire now (empty: no event). x_cav is (2, 4) for A, B."""
    fired: list[str] = []
    if np.any(np.abs(e) >= np.asarray(spec.w)):
        fired.append("e")
    if np.any(np.abs(e_dot) >= np.asarray(spec.nu)):
        fired.append("e_dot")
    for idx, (name, s) in enumerate((("state_A", spec.s_A), ("state_B", spec.s_B))):
        if np.any(np.abs(x_cav[idx] - x_cav_event[idx]) >= np.asarray(s)):
            fired.append(name)
    if np.any(np.abs(xbar_h - xbar_h_event) >= np.asarray(spec.s_H)):
        fired.append("estimate_H")
    return tuple(fired)


def lookahead_reasons(e: np.ndarray, e_dot: np.ndarray, x: np.ndarray, x_event: np.ndarray,
                      xbar_h: np.ndarray, xbar_h_event: np.ndarray, xi: np.ndarray,
                      h: np.ndarray, scenario: Scenario) -> tuple[str, ...]:
    """eq21 one sample ahead (``trigger.lookahead``, not the paper's).

    The e, e_dot conditions are eq21's; a state condition fires when
    |x_i - x_i(t_k)| + Ts |x_i'| >= s_i, with x_i' the QP's model rate now (eq1 with v' = u^s
    under the input in force ``xi`` for A and B, eq14's f_a for the HDV estimate, constant
    velocity for U, which eq21 itself does not watch). x is (4, 4) [A, B, H, U].
    """
    from .estimator import adaptive_rates

    spec = scenario.trigger
    ts, lw = scenario.sim.ts_s, scenario.cav.wheelbase_m
    fired: list[str] = []
    if np.any(np.abs(e) >= np.asarray(spec.w)):
        fired.append("e")
    if np.any(np.abs(e_dot) >= np.asarray(spec.nu)):
        fired.append("e_dot")
    rates = (cav_rates(x[0], xi[0], xi[1], lw), cav_rates(x[1], xi[2], xi[3], lw))
    for idx, (name, s) in enumerate((("state_A", spec.s_A), ("state_B", spec.s_B))):
        if np.any(np.abs(x[idx] - x_event[idx]) + ts * np.abs(rates[idx]) >= np.asarray(s)):
            fired.append(name)
    fa = np.array(adaptive_rates(xbar_h, h, scenario.estimator, lw))
    if np.any(np.abs(xbar_h - xbar_h_event) + ts * np.abs(fa) >= np.asarray(spec.s_H)):
        fired.append("estimate_H")
    ru = cav_rates(x[3], 0.0, 0.0, lw)
    if np.any(np.abs(x[3] - x_event[3]) + ts * np.abs(ru) >= np.asarray(spec.s_U)):
        fired.append("state_U")
    return tuple(fired)


def cav_rates(x: np.ndarray, u_s: float, phi: float, lw: float) -> np.ndarray:
    """eq1's rates of one vehicle under the QP's model v' = u^s (U: u_s = phi = 0)."""
    v, th = float(x[3]), float(x[2])
    c, s = math.cos(th), math.sin(th)
    return np.array([v * c - v * s * phi, v * s + v * c * phi, v / lw * phi, u_s])
