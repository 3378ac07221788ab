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

from .dynamics import unicycle_rates
from .jit import njit
from .scenario import Scenario, Trigger

REASONS = ("e", "e_dot", "state_A", "state_B", "estimate_H", "state_U")
#: Trigger reasons as bits (the fast kernel records the mask): the two forced ones, then eq21's,
#: then U (watched only by ``trigger.lookahead``).
REASON_BITS = (("initial", 1), ("sample", 2), ("e", 4), ("e_dot", 8), ("state_A", 16),
               ("state_B", 32), ("estimate_H", 64), ("state_U", 128))


@njit(inline=True)
def eq21_bits(e: float, e_dot: float, d_a: float, d_b: float, d_h: float, w: float,
              nu: float, s_a: float, s_b: float, s_h: float) -> int:
    """eq21 for one state component: the :data:`REASON_BITS` of the conditions that fire.

    ``d_a``, ``d_b``, ``d_h`` are the component's change since the last event of x_A, x_B and
    xbar_H; ``w``, ``nu``, ``s_a``, ``s_b``, ``s_h`` its thresholds. The one implementation of
    the rule: both kernels OR it over the four components.
    """
    bits = 0
    if abs(e) >= w:
        bits |= 4
    if abs(e_dot) >= nu:
        bits |= 8
    if abs(d_a) >= s_a:
        bits |= 16
    if abs(d_b) >= s_b:
        bits |= 32
    if abs(d_h) >= s_h:
        bits |= 64
    return bits


def reasons(e: np.ndarray, e_dot: np.ndarray, x_cav: np.ndarray, x_cav_event: np.ndarray,
            xbar_h: np.ndarray, xbar_h_event: np.ndarray, spec: Trigger) -> tuple[str, ...]:
    """Which conditions of eq21 fire now (empty: no event). x_cav is (2, 4) for A, B."""
    mask = 0
    for q in range(4):
        mask |= eq21_bits(float(e[q]), float(e_dot[q]), float(x_cav[0, q] - x_cav_event[0, q]),
                          float(x_cav[1, q] - x_cav_event[1, q]),
                          float(xbar_h[q] - xbar_h_event[q]), spec.w[q], spec.nu[q],
                          spec.s_A[q], spec.s_B[q], spec.s_H[q])
    return reason_names(mask)


def reason_names(mask: int) -> tuple[str, ...]:
    """The reasons of a :data:`REASON_BITS` mask, in that order."""
    return tuple(name for name, bit in REASON_BITS if mask & bit)


@njit(inline=True)
def ahead(dev: float, rate: float, ts: float) -> float:
    """|dev| one sample ahead to first order, |dev| + Ts |rate| (``trigger.lookahead``)."""
    return abs(dev) + ts * abs(rate)


@njit(inline=True)
def e_dot_rate(ed_x: float, ed_y: float, ed_th: float, ed_v: float, v_h: float, th_h: float,
               q: int) -> float:
    """First-order drift of e_dot_q over a sample (``trigger.lookahead``): (J e_dot)_q, with
    J the Jacobian in (theta, v) of eq14's position rows v cos(theta), v sin(theta) (eq1's at
    zero steering) at the HDV's true heading and speed ``th_h``, ``v_h``:
    x: cos(th_h) e_dot_v - v_h sin(th_h) e_dot_theta, y: sin(th_h) e_dot_v +
    v_h cos(th_h) e_dot_theta. A heading or speed error turns into a position-rate error
    within a sample.

    It is d/dt e_dot_q, e_dot = xdot_H - f_a(xbar_H), with the HDV's input and disturbance
    and h held, to first order only: it leaves out the terms in the HDV's steering phi_H
    (eq1's position rows carry v phi) and the change of the Jacobian between x_H and xbar_H
    (of order |e|). Heading and speed rows: 0. For speed that is exact (u_H, d_v and h_v held);
    for heading it is not: theta_H' changes at phi_H v_H' / L_w, and eq14's heading row (with
    ``estimator.heading_model = "paper"``) at h_v / L_w, both left out (no trig computed).
    """
    if q == 0:
        return math.cos(th_h) * ed_v - v_h * math.sin(th_h) * ed_th
    if q == 1:
        return math.sin(th_h) * ed_v + v_h * math.cos(th_h) * ed_th
    return 0.0  # heading and speed: no first-order drift (no trig computed for them)


@njit(inline=True)
def lookahead_bits(e: float, e_dot: float, e_dot_drift: float,
                   moved: tuple[float, float, float, float],
                   rates: tuple[float, float, float, float], ts: float,
                   bounds: tuple[float, float, float, float, float, float]) -> int:
    """eq21 one sample ahead for one component (``trigger.lookahead``, not the paper's): the
    :data:`REASON_BITS` of the conditions whose quantity, extrapolated to first order with its
    rate (:func:`ahead`), reaches its bound; U's change too (bit 128). Both kernels.

    ``moved`` is how far A, B, the HDV estimate and U moved since the last event in this
    component, ``rates`` their rates now, ``bounds`` = (w, nu, s_A, s_B, s_H, s_U)."""
    w, nu, s_a, s_b, s_h, s_u = bounds
    bits = eq21_bits(ahead(e, e_dot, ts), ahead(e_dot, e_dot_drift, ts),
                     ahead(moved[0], rates[0], ts), ahead(moved[1], rates[1], ts),
                     ahead(moved[2], rates[2], ts), w, nu, s_a, s_b, s_h)
    if ahead(moved[3], rates[3], ts) >= s_u:
        bits |= 128
    return bits


def lookahead_reasons(e: np.ndarray, e_dot: np.ndarray, x: np.ndarray, x_event: np.ndarray,
                      xbar_h: np.ndarray, xbar_h_event: np.ndarray, xi: np.ndarray,
                      h: np.ndarray, scenario: Scenario) -> tuple[str, ...]:
    """eq21 one sample ahead (``trigger.lookahead``): :func:`lookahead_bits` over the four
    components, with the QP's model rates now (eq1 with v' = u^s under the input in force
    ``xi`` for A and B, eq14's f_a for the HDV estimate, constant velocity for U). x is
    (4, 4) [A, B, H, U]."""
    from .estimator import adaptive_rates

    spec = scenario.trigger
    ts, lw = scenario.sim.ts_s, scenario.cav.wheelbase_m
    r_a = unicycle_rates(float(x[0, 3]), float(x[0, 2]), float(xi[0]), float(xi[1]), lw)
    r_b = unicycle_rates(float(x[1, 3]), float(x[1, 2]), float(xi[2]), float(xi[3]), lw)
    r_u = unicycle_rates(float(x[3, 3]), float(x[3, 2]), 0.0, 0.0, lw)
    r_h = adaptive_rates(xbar_h, h, scenario.estimator, lw)
    ed = [float(v) for v in e_dot]
    mask = 0
    for q in range(4):
        drift = e_dot_rate(ed[0], ed[1], ed[2], ed[3], float(x[2, 3]), float(x[2, 2]), q)
        moved = (float(x[0, q] - x_event[0, q]), float(x[1, q] - x_event[1, q]),
                 float(xbar_h[q] - xbar_h_event[q]), float(x[3, q] - x_event[3, q]))
        rates = (float(r_a[q]), float(r_b[q]), float(r_h[q]), float(r_u[q]))
        bounds = (float(spec.w[q]), float(spec.nu[q]), float(spec.s_A[q]), float(spec.s_B[q]),
                  float(spec.s_H[q]), float(spec.s_U[q]))
        mask |= lookahead_bits(float(e[q]), ed[q], drift, moved, rates, ts, bounds)
    return reason_names(mask)
