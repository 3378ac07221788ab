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

import numpy as np

from .jit import njit
from .scenario import Trigger

REASONS = ("e", "e_dot", "state_A", "state_B", "estimate_H")
#: Trigger reasons as bits (the fast kernel records the mask): the two forced ones, then eq21's.
REASON_BITS = (("initial", 1), ("sample", 2), ("e", 4), ("e_dot", 8), ("state_A", 16),
               ("state_B", 32), ("estimate_H", 64))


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
