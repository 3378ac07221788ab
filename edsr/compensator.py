"""The attack compensator of eq22-eq25, each law once (numba-compilable, called by both kernels).

eps_i = v_i - v_d (eq22); u_i = u_i^s - gamma_hat_i (eq23);
gamma_hat_i = eps_i / (|eps_i| + exp(-c_i t^2)) * exp(rho_hat_i) (eq24);
rho_hat_i' = alpha_i |eps_i| (eq25).

Two options that are not the paper's (both 0 in the paper, where they leave eq24 and eq25
bit-identical): ``compensator.boundary_layer`` eps_bl (m/s) floors eq24's exp(-c t^2) at eps_bl,
so that near eps = 0 the relay is the linear law eps exp(rho_hat) / eps_bl rather than a sign
function (its chatter no longer escapes, F13); ``compensator.rho_drift`` r (1/s) adds a constant
to eq25, rho_hat' = alpha |eps| + r, so that with r = kappa_bar the gain follows Assumption 1's
envelope, exp(rho_hat(t)) >= exp(rho_hat(0) + kappa_bar t) (docs/REPAIR.md, F14).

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
>>> round(gamma_hat(0.0, 1.0, 0.0, 1.0, 0.0), 6)   # eps / (|eps| + 1) * exp(0)
0.5
>>> gamma_hat(30.0, 0.0, 0.0, 1.0, 0.0)             # exp(-900) underflows: 0/0 in the formula
0.0
>>> round(gamma_hat(30.0, 0.5, 0.0, 1.0, 0.5), 6)   # boundary layer 0.5: 0.5 / (0.5 + 0.5)
0.5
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
def gamma_hat_of(eps: float, decay: float, rho_hat: float, floor: float) -> float:
    """eq24 given its time part ``decay`` = exp(-c t^2): the one implementation of eq24.

    ``floor`` is ``compensator.boundary_layer`` (m/s; 0 in the paper): the time part is
    max(decay, floor), so with floor > 0 the relay is linear, slope exp(rho_hat)/floor, near
    eps = 0 and never a sign function.
    """
    if eps == 0.0:
        return eps  # the formula's limit (0, with eps's sign of zero); 0/0 when decay == 0
    if math.isinf(eps):
        return math.copysign(exp_capped(rho_hat), eps)
    return eps / (abs(eps) + max(decay, floor)) * exp_capped(rho_hat)


@njit(inline=True)
def gamma_hat(t: float, eps: float, rho_hat: float, c: float, floor: float) -> float:
    """eq24: the compensating signal for one CAV at time t (s) (``floor``: the boundary
    layer of :func:`gamma_hat_of`)."""
    return gamma_hat_of(eps, eq24_decay(t, c), rho_hat, floor)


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
def rho_hat_rate(eps: float, alpha: float, drift: float) -> float:
    """eq25: the adaptive gain's rate for one CAV, plus ``compensator.rho_drift`` (1/s; 0 in
    the paper, where alpha |eps| + 0.0 is alpha |eps| exactly)."""
    return alpha * abs(eps) + drift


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
