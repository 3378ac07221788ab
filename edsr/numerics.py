"""Numerical limits of the model, declared once and shared by both kernels.

``EXP_MAX`` caps the argument of every exponential of the model (eq5/eq30's exp(kappa t),
eq24's exp(rho_hat)): exp(700) ~ 1e304 is finite, so a blow-up is a recorded outcome (the run
stops as ``diverged``), never an OverflowError or an inf that turns into NaN downstream.
``V_DIVERGE`` and ``RHO_DIVERGE`` are the divergence rule of both kernels
(:func:`diverged_state`); ``N_Y`` is the width of the closed-loop state
``[A(4), B(4), H(4), U(4), xbar_H(4), rho_A, rho_B]``.

Example
-------
>>> exp_capped(1e9) == exp_capped(EXP_MAX)
True
>>> diverged_state(30.0, 29.0, 1.0, 1.0), diverged_state(2e6, 29.0, 1.0, 1.0)
(False, True)
"""

from __future__ import annotations

import math

from .jit import njit

#: exp() overflows a float64 above ~709.78; the model's exponentials saturate here instead.
EXP_MAX = 700.0
#: A CAV speed above this (m/s) ends the run as ``diverged``.
V_DIVERGE = 1e6
#: An adaptive gain rho_hat above this ends the run as ``diverged`` (exp(600) ~ 4e260).
RHO_DIVERGE = 600.0
#: Width of the closed-loop state vector y (both kernels, the run grid).
N_Y = 22


@njit(inline=True)
def exp_capped(x: float) -> float:
    """exp(min(x, EXP_MAX)); NaN stays NaN (a non-finite state is reported, not hidden)."""
    if EXP_MAX < x:
        x = EXP_MAX
    return math.exp(x)


@njit(inline=True)
def diverged_state(v_a: float, v_b: float, rho_a: float, rho_b: float) -> bool:
    """The divergence thresholds on the CAV speeds and gains (finiteness is checked apart)."""
    return (abs(v_a) > V_DIVERGE or abs(v_b) > V_DIVERGE or rho_a > RHO_DIVERGE
            or rho_b > RHO_DIVERGE)
