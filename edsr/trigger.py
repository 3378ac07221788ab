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

from .jit import njit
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



@njit(inline=True)
def ahead(dev: float, rate: float, ts: float) -> float:
    """|dev| one sample ahead to first order, |dev| + Ts |rate| (``trigger.lookahead``)."""
    return abs(dev) + ts * abs(rate)


@njit(inline=True)
def e_dot_rate(e_dot: np.ndarray, v_h: float, th_h: float, q: int) -> float:
    """First-order drift of e_dot_q between samples (``trigger.lookahead``): with the inputs
    held, d/dt (f(x_H) - f_a(xbar)) ~ J e_dot, J the Jacobian of eq1's position rows at the
    HDV's state: a heading or speed error turns into a position-rate error within a sample."""
    c, s = math.cos(th_h), math.sin(th_h)
    if q == 0:
        return c * e_dot[3] - v_h * s * e_dot[2]
    if q == 1:
        return s * e_dot[3] + v_h * c * e_dot[2]
    return 0.0


def lookahead_reasons(e: np.ndarray, e_dot: np.ndarray, x: np.ndarray, x_event: np.ndarray,
                      xbar_h: np.ndarray, xbar_h_event: np.ndarray, xi: np.ndarray,
                      h: np.ndarray, scenario: Scenario) -> tuple[str, ...]:
    """eq21 one sample ahead (``trigger.lookahead``, not the paper's).

    Each condition of eq21 fires when its quantity, extrapolated to the next sample to first
    order (:func:`ahead`), reaches its bound: e with rate e_dot, e_dot with
    :func:`e_dot_rate`, each state with the QP's model rate now (eq1 with v' = u^s under the
    input in force ``xi`` for A and B, eq14's f_a for the HDV estimate, constant velocity for
    U, which eq21 itself does not watch). x is (4, 4) [A, B, H, U].
    """
    from .estimator import adaptive_rates

    spec = scenario.trigger
    ts, lw = scenario.sim.ts_s, scenario.cav.wheelbase_m
    fired: list[str] = []
    v_h, th_h = float(x[2, 3]), float(x[2, 2])
    if any(ahead(e[q], e_dot[q], ts) >= spec.w[q] for q in range(4)):
        fired.append("e")
    if any(ahead(e_dot[q], e_dot_rate(e_dot, v_h, th_h, q), ts) >= spec.nu[q]
           for q in range(4)):
        fired.append("e_dot")
    rates = (cav_rates(x[0], xi[0], xi[1], lw), cav_rates(x[1], xi[2], xi[3], lw))
    for idx, (name, s) in enumerate((("state_A", spec.s_A), ("state_B", spec.s_B))):
        if any(ahead(x[idx, q] - x_event[idx, q], rates[idx][q], ts) >= s[q] for q in range(4)):
            fired.append(name)
    fa = adaptive_rates(xbar_h, h, scenario.estimator, lw)
    if any(ahead(xbar_h[q] - xbar_h_event[q], fa[q], ts) >= spec.s_H[q] for q in range(4)):
        fired.append("estimate_H")
    ru = cav_rates(x[3], 0.0, 0.0, lw)
    if any(ahead(x[3, q] - x_event[3, q], ru[q], ts) >= spec.s_U[q] for q in range(4)):
        fired.append("state_U")
    return tuple(fired)


def cav_rates(x: np.ndarray, u_s: float, phi: float, lw: float) -> np.ndarray:
    """eq1's rates of one vehicle under the QP's model v' = u^s (U: u_s = phi = 0)."""
    out = np.empty(4)
    vehicle_rates(float(x[3]), float(x[2]), u_s, phi, lw, out)
    return out


@njit(inline=True)
def vehicle_rates(v: float, th: float, u_s: float, phi: float, lw: float,
                  out: np.ndarray) -> None:
    """eq1's rates [x', y', theta', v'] under the QP's model v' = u^s, into ``out``."""
    c, s = math.cos(th), math.sin(th)
    out[0] = v * c - v * s * phi
    out[1] = v * s + v * c * phi
    out[2] = v / lw * phi
    out[3] = u_s
