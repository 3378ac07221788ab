"""Assembly of the event-time QP of eq20 from robust CBF rows (eq19) and CLF rows (eq16).

Decision vector z = [u_A^s, phi_A, u_B^s, phi_B, delta_1..delta_4]. The cost is
alpha_u (u_A^2 + u_B^2) + sum_j p_j delta_j^2 (eq20) plus ``steer_weight`` (phi_A^2 + phi_B^2),
a tie-break eq20 lacks (it leaves phi undetermined; MODEL_CHOICES.md). Input bounds (eq2) box
u^s and phi.

Each robust CBF row asks c + sum_k min(gmin_k xi_k, gmax_k xi_k) >= 0. With ``lg_sign =
'exact'`` this is written in *vertex form*: one linear row c + sum_k g_k xi_k >= 0 for every
choice g_k in {gmin_k, gmax_k} over the row's uncertain columns (gmin_k < gmax_k). A sum of
independent minima is the minimum over these choices, so the rows are exactly "L_g b by the
sign of each control direction" without guessing the sign, and the QP keeps its 8 variables
(P positive definite when ``steer_weight > 0``, which active-set solvers need). ``previous``
picks gmin or gmax by the sign of the previous input instead (one row per constraint).
Both kernels write a row with :func:`vertex_row` (the choice as :func:`previous_picks` or one
vertex of the uncertain columns) and evaluate eq19 at an input with :func:`eq19_margin`; the
fast kernel (:mod:`edsr.fast_loop`) inlines them into its compiled loop.

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Scenario
>>> from edsr.robust_set import robust_rows
>>> x = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)
>>> qp = assemble(robust_rows(x, x[2], np.zeros(4), Scenario()), x, Scenario(), np.zeros(4))
>>> qp.problem.n >= 8
True
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .clf import clf_rows
from .jit import njit
from .qp.problem import QpProblem
from .robust_set import RobustRow
from .scenario import Scenario

N_XI = 4
N_MAIN = 8  # xi (4) + delta (4)
UNCERTAIN_TOL = 0.0


Quad = tuple[float, float, float, float]


@njit(inline=True)
def vertex_row(c: float, gmin: Quad, gmax: Quad,
               picks: int) -> tuple[float, float, float, float, float]:
    """One linear row of eq20's vertex form of an eq19 row: (G_0..G_3, h) of G xi <= h.

    The row is c + sum_k g_k xi_k >= 0 with g_k = gmax_k where bit k of ``picks`` is set and
    gmin_k elsewhere, written as -g xi <= c. Both kernels (``lg_sign = 'exact'``: one call per
    vertex of the uncertain columns; ``'previous'``: :func:`previous_picks`)."""
    g0 = gmax[0] if picks & 1 else gmin[0]
    g1 = gmax[1] if picks & 2 else gmin[1]
    g2 = gmax[2] if picks & 4 else gmin[2]
    g3 = gmax[3] if picks & 8 else gmin[3]
    return -g0, -g1, -g2, -g3, c


#: ``lg_sign = 'previous'``: a previous input within this of 0 (m/s^2, rad) counts as 0. The
#: QP returns an inactive input as 0 up to its rounding, whose sign differs between the
#: kernels (-1.7e-18 rad on one, 0.0 on the other): read as a sign, it picked the other vertex
#: and the two kernels' runs parted by 1e-4 rad one sample later. 1e-5, not 1e-9 (until
#: 2026-12-25): the backup's level-2 QP fixes phi to ~1e-6 only, and -6.8e-7 rad on one kernel
#: against +2.5e-6 on the other parted u^s by 0.043 (property_tests/test_options.py,
#: PREVIOUS_SOFT_PAIRS_SIGN).
PREVIOUS_ZERO = 1e-5


@njit(inline=True)
def previous_picks(xi_prev: Quad) -> int:
    """``lg_sign = 'previous'``: the :func:`vertex_row` picks, gmax where the previous input is
    negative (below -:data:`PREVIOUS_ZERO`) or NaN, gmin where it is >= -PREVIOUS_ZERO (0 up
    to rounding counts as 0). Both kernels."""
    picks = 0
    for k in range(4):
        if not xi_prev[k] >= -PREVIOUS_ZERO:
            picks |= 1 << k
    return picks


@njit(inline=True)
def eq19_margin(c: float, gmin: Quad, gmax: Quad, xi: Quad) -> float:
    """Left side of eq19 at input xi: c + sum_k min(gmin_k xi_k, gmax_k xi_k) (>= 0 holds).

    A NaN term (an infinite bound at a zero input) makes the margin NaN. Both kernels
    (:func:`eq19_row_margin`, ``fast_loop._advance``)."""
    acc = 0.0
    for k in range(4):
        lo, hi = gmin[k] * xi[k], gmax[k] * xi[k]
        if lo != lo or hi != hi:
            return math.nan
        acc += hi if hi < lo else lo
    return c + acc


def _quad(a: np.ndarray) -> Quad:
    return float(a[0]), float(a[1]), float(a[2]), float(a[3])


@dataclass(frozen=True, slots=True, kw_only=True)
class AssembledQp:
    """The QP and what its rows are (for recording and for checking a solution)."""

    problem: QpProblem
    cbf_rows: tuple[str, ...]
    n_cbf_inequalities: int
    row_names: tuple[str, ...] = ()   # the CBF row of each inequality ('' for a CLF row)


def assemble(rows: Sequence[RobustRow], x: np.ndarray, scenario: Scenario,
             xi_prev: np.ndarray) -> AssembledQp:
    """eq20 at one event from its CBF rows, the state x (4, 4) and the previous input."""
    exact = scenario.cbf.lg_sign == "exact"
    n = N_MAIN
    G_rows: list[np.ndarray] = []
    h_vals: list[float] = []
    names: list[str] = []
    for r in rows:
        gmin, gmax = _quad(r.gmin), _quad(r.gmax)
        if exact:
            uncertain = [k for k in range(N_XI) if r.gmax[k] - r.gmin[k] > UNCERTAIN_TOL]
            choices = [sum(1 << k for k, pick in zip(uncertain, choice, strict=True) if pick)
                       for choice in itertools.product((0, 1), repeat=len(uncertain))]
        else:
            choices = [previous_picks(_quad(xi_prev))]
        for picks in choices:
            *g, h = vertex_row(float(r.c), gmin, gmax, picks)
            row = np.zeros(n)
            row[:N_XI] = g
            G_rows.append(row)
            h_vals.append(h)
            names.append(r.name)
    n_cbf = len(G_rows)
    for c in clf_rows(x, scenario):
        row = np.zeros(n)
        row[c.column] = c.lg
        row[N_XI + c.j - 1] = -1.0
        G_rows.append(row)
        h_vals.append(c.rhs)
    P, q, lb, ub = eq20_cost_and_box(scenario)
    problem = QpProblem(P=P, q=q, G=np.array(G_rows).reshape(-1, n),
                        h=np.array(h_vals), lb=lb, ub=ub)
    return AssembledQp(problem=problem, cbf_rows=tuple(r.name for r in rows),
                       n_cbf_inequalities=n_cbf,
                       row_names=(*names, *([""] * (len(G_rows) - n_cbf))))


# ``qp.on_infeasible = "backup"``: the CBF rows each level makes soft, by the vehicle pair a
# row involves (:func:`backup_softens`). Level 1 softens the rows with H (the one vehicle the
# CAVs can neither predict nor influence); level 2 softens every pair row, so that only each
# CAV's own rows, eq2's speed and eq3's lane barriers, stay hard: their feasibility within
# eq2's input box is the claim ``repaired_backup_feasible`` (docs/REPAIR.md, "The backup
# law"). A soft row is G xi <= h + t with one shared slack t >= 0 costing
# :data:`BACKUP_SOFT_WEIGHT` t^2 (the least uniform violation: best effort, not a guarantee).
# The CLF rows (with their slacks) and the input box are kept at every level. Both kernels
# (:func:`backup_softens`, :func:`soft_problem`, ``fast_loop.backup_slack_columns``).

#: Weight of the soft rows' slack t in the backup QP's cost (w t^2; the inputs weigh ~1).
BACKUP_SOFT_WEIGHT = 1e4


def eq20_cost_and_box(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """P, q, lb, ub of eq20 over (u_A, phi_A, u_B, phi_B, delta_1..4), both kernels: the cost
    sum_i alpha_u_i (u_i^s)^2 + steer_weight phi_i^2 + sum_j p_j delta_j^2 (as 1/2 x'Px) and
    eq2's input box on u^s, phi (``qp.input_bounds = "u_s"``; docs/MODEL_CHOICES.md)."""
    qp, cav = scenario.qp, scenario.cav
    w = [qp.alpha_u[0], qp.steer_weight, qp.alpha_u[1], qp.steer_weight, *qp.p]
    P = np.diag(2.0 * np.asarray(w, dtype=float))
    lb, ub = np.full(N_MAIN, -np.inf), np.full(N_MAIN, np.inf)
    lb[[0, 2]], ub[[0, 2]] = cav.u_min, cav.u_max
    lb[[1, 3]], ub[[1, 3]] = cav.phi_min, cav.phi_max
    return P, np.zeros(N_MAIN), lb, ub


def backup_softens(name: str, level: int) -> bool:
    """Whether backup level ``level`` (1 or 2) makes the CBF row ``name`` (of
    :func:`edsr.cbf.constraint_names`) soft: level 1 the ellipse rows around H, level 2 every
    ellipse row; a CAV's own speed (``v_*``) or lane (``lane_*``) row never."""
    if name.startswith(("v_", "lane_")):
        return False
    return level == 2 or name.endswith("-H")


def backup_soft_mask(row_names: Sequence[str], level: int) -> np.ndarray:
    """Which inequalities of an :class:`AssembledQp` (its ``row_names``) backup level ``level``
    softens; a CLF row ('') never."""
    return np.array([bool(n) and backup_softens(n, level) for n in row_names], dtype=bool)


def soft_problem(problem: QpProblem, soft: np.ndarray) -> QpProblem:
    """``problem`` with one more variable t >= 0 (cost :data:`BACKUP_SOFT_WEIGHT` t^2) that
    relaxes the inequalities where ``soft`` is True: G xi - t <= h. Both kernels' backup QP."""
    n, m = problem.n, problem.G.shape[0]
    P = np.zeros((n + 1, n + 1))
    P[:n, :n] = problem.P
    P[n, n] = 2.0 * BACKUP_SOFT_WEIGHT
    G = np.zeros((m, n + 1))
    G[:, :n] = problem.G
    G[:, n] = np.where(soft, -1.0, 0.0)
    return QpProblem(P=P, q=np.append(problem.q, 0.0), G=G, h=problem.h.copy(),
                     lb=np.append(problem.lb, 0.0), ub=np.append(problem.ub, np.inf))


def eq19_row_margin(row: RobustRow, xi: np.ndarray) -> float:
    """Left side of eq19 at input xi: c + sum_k min(gmin_k xi_k, gmax_k xi_k) (>= 0 holds).

    NaN when a bound is infinite at a zero input (``cbf.robust_min = "interval"`` once a
    speed's interval reaches 0: the eq4 terms divide by it and the enclosure is unbounded).
    """
    return float(eq19_margin(float(row.c), _quad(row.gmin), _quad(row.gmax), _quad(xi)))
