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

from .scenario import Trigger

REASONS = ("e", "e_dot", "state_A", "state_B", "estimate_H")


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
