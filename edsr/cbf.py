"""CBF constraint terms (eq9, eq12, eq15): b, L_f b + alpha(b) and L_g b for every constraint.

Terms are evaluated at points ``r`` of the controller's *robust variable* space, one point per
row of an ``(n, 20)`` array laid out as::

    r[0:4]   x_A      r[4:8]   x_B      r[8:12]  x_H (position incl. e; theta, v of xbar_H)
    r[12:16] x_U      r[16:20] e_dot

The input vector is xi = [u_A^s, phi_A, u_B^s, phi_B]. The QP's model of the CAVs is eq1 with
v_dot = u^s (the compensator of eq23 is meant to cancel the attack, so the QP does not see it);
the HDV moves by the adaptive model eq14 plus e_dot (eq12); U moves by eq1 with no input.

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Scenario
>>> r = np.zeros((1, 20)); r[0, 3] = 29.0            # A at rest position, 29 m/s
>>> b, lf, lg = constraint_terms("v_min_A", r, np.zeros(4), Scenario())
>>> float(b[0]), float(lf[0]), lg[0].tolist()
(14.0, 14.0, [1.0, 0.0, 0.0, 0.0])
"""

from __future__ import annotations

import numpy as np

from . import barriers, dynamics
from .scenario import Scenario

Array = np.ndarray
N_R = 20
SLOT = {"A": 0, "B": 4, "H": 8, "U": 12}
EDOT = 16
INPUT = {"A": (0, 1), "B": (2, 3)}  # (u column, phi column) in xi


def constraint_names(scenario: Scenario) -> tuple[str, ...]:
    """Names of the CBF rows the QP carries, honouring ``[cbf] enabled``."""
    fams = scenario.cbf.enabled
    names: list[str] = []
    for i in barriers.CAVS:
        if "speed" in fams:
            names += [f"v_min_{i}", f"v_max_{i}"]
        if "lane" in fams:
            names += [f"lane_lo_{i}", f"lane_hi_{i}"]
        if "ellipse" in fams:
            names += [f"{i}-{j}" for (ii, j) in barriers.PAIRS if ii == i]
    return tuple(names)


def dependencies(name: str) -> tuple[int, ...]:
    """Indices of r that constraint ``name`` depends on (the robust min only varies these)."""
    if name.startswith("v_"):
        return (SLOT[name[-1]] + 3,)
    if name.startswith("lane_"):
        s = SLOT[name[-1]]
        return (s + 1, s + 2, s + 3)
    i, j = name.split("-")
    deps = list(range(SLOT[i], SLOT[i] + 4))
    if j == "H":
        deps += [SLOT["H"], SLOT["H"] + 1, SLOT["H"] + 2, SLOT["H"] + 3, EDOT, EDOT + 1]
    else:  # CAV or U: position and the (theta, v) that move it
        deps += list(range(SLOT[j], SLOT[j] + 4))
    return tuple(deps)


def constraint_terms(name: str, r: Array, h: Array,
                     scenario: Scenario) -> tuple[Array, Array, Array]:
    """(b, L_f b + alpha(b), L_g b) of one constraint at the points r, shapes (n,), (n,), (n, 4).

    ``h`` holds the adaptive terms [h_x, h_y, h_theta, h_v] of eq14.
    """
    cav = scenario.cav
    k_alpha = scenario.cbf.alpha_gain
    lw = cav.wheelbase_m
    n = r.shape[0]
    lg = np.zeros((n, 4), dtype=r.dtype)  # object dtype: r holds intervals (edsr.interval)
    if name.startswith("v_"):
        i = name[-1]
        v = r[:, SLOT[i] + 3]
        sign = 1.0 if name.startswith("v_min") else -1.0
        b = sign * (v - (cav.v_min if sign > 0 else cav.v_max))
        lg[:, INPUT[i][0]] = sign
        return b, k_alpha * b, lg
    if name.startswith("lane_"):
        i = name[-1]
        xi = r[:, SLOT[i]:SLOT[i] + 4]
        sign = 1.0 if name.startswith("lane_lo") else -1.0
        l_w = scenario.road.lane_width_m
        b = barriers.lane_lower(xi, l_w) if sign > 0 else barriers.lane_upper(xi, l_w)
        v, th = xi[:, 3], xi[:, 2]
        lg[:, INPUT[i][1]] = sign * v * np.cos(th)
        return b, sign * v * np.sin(th) + k_alpha * b, lg
    i, j = name.split("-")
    k = barriers.VEHICLE_INDEX[i]
    xi = r[:, SLOT[i]:SLOT[i] + 4]
    xj = r[:, SLOT[j]:SLOT[j] + 4]
    a_i, b_i = cav.ellipse_a[k], cav.ellipse_b[k]
    b = barriers.ellipse(xi, xj, a_i, b_i)
    gi, gj = barriers.ellipse_grad(xi, xj, a_i, b_i)
    fi, Gi = dynamics.f(xi), dynamics.g(xi, lw)
    lf = np.einsum("nk,nk->n", gi, fi) + k_alpha * b
    lg[:, INPUT[i][0]:INPUT[i][1] + 1] = np.einsum("nk,nkm->nm", gi, Gi)
    if j in INPUT:
        fj, Gj = dynamics.f(xj), dynamics.g(xj, lw)
        lf += np.einsum("nk,nk->n", gj, fj)
        lg[:, INPUT[j][0]:INPUT[j][1] + 1] += np.einsum("nk,nkm->nm", gj, Gj)
    elif j == "H":
        # eq12: d/dt of x_H = xbar_H + e is f_a(xbar_H) + e_dot (only x, y rows enter b).
        v, th = xj[:, 3], xj[:, 2]
        edot = r[:, EDOT:EDOT + 4]
        lf += gj[:, 0] * (v * np.cos(th) + h[0] + edot[:, 0])
        lf += gj[:, 1] * (v * np.sin(th) + h[1] + edot[:, 1])
    else:
        v, th = xj[:, 3], xj[:, 2]
        lf += gj[:, 0] * v * np.cos(th) + gj[:, 1] * v * np.sin(th)
    return b, lf, lg
