"""The CAVs' adaptive model of the HDV (eq10, eq13, eq14) and its errors e, e_dot (eq11).

Between events the estimate follows eq14, xbar_dot = f_a(xbar) with
f_a = [vbar cos thbar + h_x, vbar sin thbar + h_y, vbar/L_w + h_th, h_v]. At an event t_k the
estimate is reset to the measurement (xbar(t_k) = x_H(t_k)) and the adaptive terms updated by
eq13, f_a(xbar(t_k+)) = f_a(xbar(t_k-)) + e_dot(t_k).

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Estimator
>>> fa = adaptive_rates(np.array([0.0, 4.0, 0.0, 28.0]), np.zeros(4), Estimator(), 2.8)
>>> round(fa[2], 6)   # eq14's heading row as printed: vbar / L_w
10.0
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .scenario import Estimator


@njit(inline=True)
def adaptive_rates_of(v: float, th: float, h0: float, h1: float, h2: float, h3: float,
                      wheelbase_m: float, paper_heading: bool
                      ) -> tuple[float, float, float, float]:
    """f_a(xbar) of eq14 at vbar, thbar with adaptive terms h (both kernels).

    ``paper_heading``: eq14's heading row as printed, vbar / L_w (no steering term);
    otherwise 0 (``estimator.heading_model = "zero"``).
    """
    heading = v / wheelbase_m if paper_heading else 0.0
    return (v * math.cos(th) + h0, v * math.sin(th) + h1, heading + h2, h3)


@njit(inline=True)
def h_after_event(h_before: float, xdot_h: float, fa_before: float, fa_nominal: float,
                  increment: bool) -> float:
    """eq13 for one component: the adaptive term right after an event (both kernels).

    ``increment``: h+ = h- + e_dot(t_k), e_dot = xdot_H - f_a(xbar(t_k-)) (``fa_before``).
    Otherwise (``match``) h+ = xdot_H - f_a^0(x_H), with ``fa_nominal`` f_a at the reset state
    and h = 0, so that f_a(xbar(t_k+)) = xdot_H(t_k).
    """
    if increment:
        return h_before + (xdot_h - fa_before)
    return xdot_h - fa_nominal


def adaptive_rates(xbar: np.ndarray, h: np.ndarray, spec: Estimator,
                   wheelbase_m: float) -> tuple[float, float, float, float]:
    """f_a(xbar) of eq14 with adaptive terms h = [h_x, h_y, h_theta, h_v]."""
    return adaptive_rates_of(float(xbar[3]), float(xbar[2]), float(h[0]), float(h[1]),
                             float(h[2]), float(h[3]), wheelbase_m,
                             spec.heading_model == "paper")


def reset(x_h: np.ndarray, xdot_h: np.ndarray, xbar_before: np.ndarray, h_before: np.ndarray,
          spec: Estimator, wheelbase_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Event update: xbar <- x_H(t_k); h by eq13. Returns (xbar, h) after the event.

    ``match`` (default): eq13 read as an equation between values of f_a,
    f_a(xbar(t_k+)) = f_a(xbar(t_k-)) + e_dot(t_k) = xdot_H(t_k), with
    e_dot(t_k) = xdot_H(t_k) - f_a(xbar(t_k-)); h+ is whatever makes it hold, so
    e_dot(t_k+) = 0 as the paper says after eq13. ``increment``: eq13 read as an update of the
    adaptive terms only, h+ = h- + e_dot(t_k); evaluated at the reset state this leaves
    f_a(xbar(t_k+)) != xdot_H(t_k).
    """
    fa_before = adaptive_rates(xbar_before, h_before, spec, wheelbase_m)
    fa_nominal = adaptive_rates(x_h, np.zeros(4), spec, wheelbase_m)
    increment = spec.h_update == "increment"
    h_after = np.array([h_after_event(float(h_before[q]), float(xdot_h[q]), fa_before[q],
                                      fa_nominal[q], increment) for q in range(4)])
    return x_h.copy(), h_after


def errors(x_h: np.ndarray, xdot_h: np.ndarray, xbar: np.ndarray, h: np.ndarray,
           spec: Estimator, wheelbase_m: float) -> tuple[np.ndarray, np.ndarray]:
    """e = x_H - xbar_H (eq11) and e_dot = xdot_H - f_a(xbar_H)."""
    fa = np.array(adaptive_rates(xbar, h, spec, wheelbase_m))
    return x_h - xbar, xdot_h - fa
