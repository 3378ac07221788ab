"""The attack compensator of eq22-eq25, each law once (numba-compilable, called by both kernels).

eps_i = v_i - v_d (eq22); u_i = u_i^s - gamma_hat_i (eq23);
gamma_hat_i = eps_i / (|eps_i| + exp(-c_i t^2)) * exp(rho_hat_i) (eq24);
rho_hat_i' = alpha_i |eps_i| (eq25).

eq24 is :func:`gamma_hat_of` (the fast kernel tabulates the time part exp(-c t^2), which is
:func:`eq24_decay`, and passes it in); :func:`gamma_hat` is the same law as a function of t.
As written, eq24 is 0/0 where eps = 0 and exp(-c t^2) has underflowed to 0 (t > sqrt(745/c)):
the limit of the formula at eps = 0 is 0, which is what :func:`gamma_hat_of` returns there
(exactly, keeping the sign of a zero eps); elsewhere the quotient is the formula's, so its sign
is eps's, and once exp(-c t^2) = 0 it is exactly sign(eps). exp(rho_hat) is capped at
exp(:data:`edsr.numerics.EXP_MAX`) so that a diverging run produces huge but finite numbers,
which the simulator then stops as ``diverged``.

Example
-------
>>> round(gamma_hat(0.0, 1.0, 0.0, 1.0), 6)   # eps / (|eps| + 1) * exp(0)
0.5
>>> gamma_hat(30.0, 0.0, 0.0, 1.0)             # exp(-900) underflows: 0/0 in the formula
0.0
"""

from __future__ import annotations

import math
from typing import Any

from .jit import njit
from .numerics import EXP_MAX as EXP_MAX
from .numerics import exp_capped


@njit(inline=True)
def eq24_decay(t: float, c: float) -> float:
    """eq24's time part exp(-c t^2) (0 once it underflows, t > sqrt(745 / c))."""
    return math.exp(-c * t * t)


@njit(inline=True)
def gamma_hat_of(eps: float, decay: float, rho_hat: float) -> float:
    """eq24 given its time part ``decay`` = exp(-c t^2): the one implementation of eq24."""
    if eps == 0.0:
        return eps  # the formula's limit (0, with eps's sign of zero); 0/0 when decay == 0
    if math.isinf(eps):
        return math.copysign(exp_capped(rho_hat), eps)
    return eps / (abs(eps) + decay) * exp_capped(rho_hat)


@njit(inline=True)
def gamma_hat(t: float, eps: float, rho_hat: float, c: float) -> float:
    """eq24: the compensating signal for one CAV at time t (s)."""
    return gamma_hat_of(eps, eq24_decay(t, c), rho_hat)


@njit(inline=True)
def applied_input(u_s: float, gamma_hat: float, saturate: bool, u_min: float,
                  u_max: float) -> float:
    """eq23: u = u^s - gamma_hat, clipped to [u_min, u_max] with ``saturate`` (the option
    ``qp.input_bounds = "saturate_applied"``)."""
    u = u_s - gamma_hat
    if saturate:
        u = min(max(u, u_min), u_max)
    return u


@njit(inline=True)
def rho_hat_rate(eps: float, alpha: float) -> float:
    """eq25: the adaptive gain's rate for one CAV."""
    return alpha * abs(eps)


@njit(inline=True)
def reference_speed(v_ref_k: Any, u_s: Any, tau: Any) -> Any:
    """The reference model of ``compensator.error = "reference_model"`` (not the paper's):
    v_ref' = u^s held over the sample, so v_ref(t_k + tau) = v_ref(t_k) + u^s tau.

    With v_ref(t0) = v(t0), eq24 fed eps = v - v_ref sees only what the QP did not command,
    gamma - gamma_hat (docs/REPAIR.md, F1). ``reference_speed(v_d, 0.0, tau)`` is v_d exactly,
    which is how the paper's eq22 runs through the same code. Floats in the kernels; numpy
    arrays (broadcasting) where the reference kernel rebuilds eps on its grid.
    """
    return v_ref_k + u_s * tau
