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

from .scenario import Estimator


def adaptive_rates(xbar: np.ndarray, h: np.ndarray, spec: Estimator,
                   wheelbase_m: float) -> tuple[float, float, float, float]:
    """f_a(xbar) of eq14 with adaptive terms h = [h_x, h_y, h_theta, h_v]."""
    v, th = float(xbar[3]), float(xbar[2])
    heading = v / wheelbase_m if spec.heading_model == "paper" else 0.0
    return (v * math.cos(th) + h[0], v * math.sin(th) + h[1], heading + h[2], float(h[3]))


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
    fa_before = np.array(adaptive_rates(xbar_before, h_before, spec, wheelbase_m))
    if spec.h_update == "increment":
        h_after = h_before + (xdot_h - fa_before)
    else:
        fa_nominal = np.array(adaptive_rates(x_h, np.zeros(4), spec, wheelbase_m))
        h_after = xdot_h - fa_nominal
    return x_h.copy(), h_after


def errors(x_h: np.ndarray, xdot_h: np.ndarray, xbar: np.ndarray, h: np.ndarray,
           spec: Estimator, wheelbase_m: float) -> tuple[np.ndarray, np.ndarray]:
    """e = x_H - xbar_H (eq11) and e_dot = xdot_H - f_a(xbar_H)."""
    fa = np.array(adaptive_rates(xbar, h, spec, wheelbase_m))
    return x_h - xbar, xdot_h - fa
