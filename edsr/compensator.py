"""The attack compensator of eq22-eq25.

eps_i = v_i - v_d (eq22); u_i = u_i^s - gamma_hat_i (eq23);
gamma_hat_i = eps_i / (|eps_i| + exp(-c_i t^2)) * exp(rho_hat_i) (eq24);
rho_hat_i' = alpha_i |eps_i| (eq25).

exp(rho_hat) is capped at exp(700) (~1e304) so that a diverging run produces huge but finite
numbers, which the simulator then stops as ``diverged``, instead of an OverflowError.

Example
-------
>>> round(gamma_hat(0.0, 1.0, 0.0, 1.0), 6)   # eps / (|eps| + 1) * exp(0)
0.5
"""

from __future__ import annotations

import math

EXP_MAX = 700.0


def gamma_hat(t: float, eps: float, rho_hat: float, c: float) -> float:
    """eq24: the compensating signal for one CAV."""
    return eps / (abs(eps) + math.exp(-c * t * t)) * math.exp(min(rho_hat, EXP_MAX))


def rho_hat_rate(eps: float, alpha: float) -> float:
    """eq25: the adaptive gain's rate for one CAV."""
    return alpha * abs(eps)
