"""CLF constraints of eq16 for speed tracking (V1, V2) and lane keeping (V3, V4).

V1 = (v_B - v_d)^2, V2 = (v_A - v_d)^2, V3 = (y_B - l)^2, V4 = (y_A - l)^2, each relaxed by its
slack delta_j: L_f V_j + L_g V_j xi + c3 V_j <= delta_j. ``split`` (default) puts the speed CLFs
on the acceleration channel and the lateral ones on the steering channel; ``both`` writes both
rows for every V_j, as eq16's formula does with j in {1..4} (see MODEL_CHOICES.md).

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Scenario
>>> x = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)
>>> rows = clf_rows(x, Scenario())
>>> [(r.j, r.column, round(r.lg, 3), round(r.rhs, 3)) for r in rows][0]
(1, 2, -10.0, -25.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import njit
from .scenario import Scenario

#: (j, CAV index in x, kind) for V1..V4 of the paper.
CLFS = ((1, 1, "speed"), (2, 0, "speed"), (3, 1, "lane"), (4, 0, "lane"))


@dataclass(frozen=True, slots=True, kw_only=True)
class ClfRow:
    """lg * xi[column] - delta_j <= rhs (column -1: no input term)."""

    j: int
    column: int
    lg: float
    rhs: float
    value: float


@njit(inline=True)
def clf_speed_terms(v: float, v_desired: float) -> tuple[float, float, float, float]:
    """eq16's speed CLF V = (v - v_d)^2: (V, L_f V, L_g V along u, along phi)."""
    err = v - v_desired
    return err * err, 0.0, 2.0 * err, 0.0


@njit(inline=True)
def clf_lane_terms(y: float, th: float, v: float,
                   lane_y: float) -> tuple[float, float, float, float]:
    """eq16's lane CLF V = (y - l)^2: (V, L_f V, L_g V along u, along phi)."""
    err = y - lane_y
    return err * err, 2.0 * err * v * math.sin(th), 0.0, 2.0 * err * v * math.cos(th)


def clf_rows(x: np.ndarray, scenario: Scenario) -> list[ClfRow]:
    """The CLF rows of eq16 at the stacked state x (4, 4)."""
    vd, l, c3 = scenario.cav.v_desired_mps, scenario.road.lane_width_m, scenario.clf.c3
    rows: list[ClfRow] = []
    for j, k, kind in CLFS:
        xk = x[k]
        u_col, phi_col = 2 * k, 2 * k + 1
        if kind == "speed":
            V, lf, lg_u, lg_phi = clf_speed_terms(float(xk[3]), vd)
        else:
            V, lf, lg_u, lg_phi = clf_lane_terms(float(xk[1]), float(xk[2]), float(xk[3]), l)
        own = (u_col, lg_u) if kind == "speed" else (phi_col, lg_phi)
        rows.append(ClfRow(j=j, column=own[0], lg=own[1], rhs=-(lf + c3 * V), value=V))
        if scenario.clf.channels == "both":
            other = (phi_col, lg_phi) if kind == "speed" else (u_col, lg_u)
            rows.append(ClfRow(j=j, column=other[0], lg=other[1], rhs=-(lf + c3 * V), value=V))
    return rows
