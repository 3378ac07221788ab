"""eq19's robust set R(t_k) and the robust CBF rows over it: min of L_f b + alpha(b), L_g b bounds.

"Robust" in this package means eq19's set R(t_k) and nothing else (the fast corner minimum is
:mod:`edsr.eq19_bounds`); a run's safety margin, which the falsifier and the gate score, is
:mod:`edsr.run_margins`.

R(t_k) is the box the trigger (eq21) keeps the states in until the next event: each CAV and U
within s_i of its state at t_k, the HDV estimate within s_H, and the estimation error within
eq18's bounds, |e| <= w and |e_dot| <= nu. In the robust variable space of :mod:`edsr.cbf` the
HDV position box is xbar_H(t_k) +- (s_H + w) (x_H = xbar_H + e).

``corners`` (the reference): evaluate every corner of the box over the coordinates a constraint
depends on, take the min of L_f b + alpha(b) and the min/max of each L_g b column. The terms
are not multilinear, so this is the literal recipe, not a rigorous bound (MODEL_CHOICES.md).

Example
-------
>>> import numpy as np
>>> corner_matrix(2).tolist()
[[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from . import cbf
from .scenario import Scenario

Array = np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class RobustRow:
    """One robust CBF constraint: c + sum_k min(gmin_k xi_k, gmax_k xi_k) >= 0 (eq19)."""

    name: str
    b: float          # barrier value at the centre of R(t_k)
    c: float          # min over R(t_k) of L_f b + alpha(b)
    gmin: Array       # (4,) min over R(t_k) of each L_g b column
    gmax: Array       # (4,) max over R(t_k)


@functools.cache
def corner_matrix(d: int) -> Array:
    """All 2^d corners of the unit box, shape (2^d, d); no rows when d = 0 (nothing varies)."""
    if d == 0:
        return np.zeros((0, 0))
    return np.array(list(itertools.product((0.0, 1.0), repeat=d)), dtype=float).reshape(-1, d)


def robust_box(x: Array, xbar_h: Array, scenario: Scenario) -> tuple[Array, Array]:
    """Centre and half-widths of R(t_k) in the robust variable space (20,).

    ``x`` is the (4, 4) stacked measured state [A, B, H, U]; ``xbar_h`` the HDV estimate after
    the event reset. With ``[cbf] robust = false`` the half-widths are zero (nominal CBF).
    """
    tr = scenario.trigger
    centre = np.zeros(cbf.N_R)
    centre[0:4], centre[4:8], centre[12:16] = x[0], x[1], x[3]
    centre[8:12] = xbar_h
    half = np.zeros(cbf.N_R)
    if scenario.cbf.robust:
        half[0:4], half[4:8], half[12:16] = tr.s_A, tr.s_B, tr.s_U
        half[8:12] = tr.s_H
        half[8:10] += np.asarray(tr.w[:2])
        half[16:20] = tr.nu
    return centre, half


def robust_row(name: str, centre: Array, half: Array, h: Array,
               scenario: Scenario) -> RobustRow:
    """One constraint's eq19 row, by ``cbf.robust_min``: corner enumeration (``corners``,
    :func:`corners_by_enumeration`) or the rigorous interval enclosure (``interval``,
    :func:`interval_row`)."""
    if scenario.cbf.robust_min == "interval":
        return interval_row(name, centre, half, h, scenario)
    return corners_by_enumeration(name, centre, half, h, scenario)


def corners_by_enumeration(name: str, centre: Array, half: Array, h: Array,
                           scenario: Scenario) -> RobustRow:
    """eq19's corner minimum by evaluating :mod:`edsr.cbf`'s terms at every corner of R(t_k)
    (over the row's dependency dims) and its centre: the reference kernel's rows, and the
    deliberate oracle of the fast kernel's x/y split (:func:`edsr.eq19_bounds.rows_kernel`,
    compared in ``tests/test_eq19_bounds.py``)."""
    deps = [d for d in cbf.dependencies(name) if half[d] > 0]
    corners = corner_matrix(len(deps))
    pts = np.repeat(centre[None, :], corners.shape[0] + 1, axis=0)
    if deps:
        lo = centre[deps] - half[deps]
        pts[1:, deps] = lo + 2.0 * half[deps] * corners
    b, lf, lg = cbf.constraint_terms(name, pts, h, scenario)
    return RobustRow(name=name, b=float(b[0]), c=float(lf.min()), gmin=lg.min(axis=0),
                     gmax=lg.max(axis=0))


def interval_row(name: str, centre: Array, half: Array, h: Array,
                 scenario: Scenario) -> RobustRow:
    """eq19's row with a rigorous bound: :mod:`edsr.cbf`'s own formulas evaluated on intervals.

    Each coordinate the row depends on ranges over [centre - half, centre + half]; c is the
    lower end of the enclosure of L_f b + alpha b, and [gmin_k, gmax_k] encloses column k of
    L_g b. Then c + sum_k min(gmin_k xi_k, gmax_k xi_k) >= 0 implies L_f b + alpha b + L_g b xi
    >= 0 at *every* point of R(t_k), not only at the corners. b is the barrier at the centre.
    """
    from .interval import Interval

    r = np.empty((1, cbf.N_R), dtype=object)
    for d in range(cbf.N_R):
        r[0, d] = Interval.of(float(centre[d]))
    for d in cbf.dependencies(name):
        if half[d] > 0:
            lo = float(centre[d] - half[d])
            r[0, d] = Interval(lo, float(lo + 2.0 * half[d]))
    b, _, _ = cbf.constraint_terms(name, centre[None, :], h, scenario)
    _, lf, lg = cbf.constraint_terms(name, r, h, scenario)
    cols = [Interval.of(v) for v in lg[0]]
    return RobustRow(name=name, b=float(b[0]), c=Interval.of(lf[0]).lo,
                     gmin=np.array([c.lo for c in cols]), gmax=np.array([c.hi for c in cols]))


def robust_rows(x: Array, xbar_h: Array, h: Array, scenario: Scenario) -> list[RobustRow]:
    """Every CBF row of the QP at an event, per eq19."""
    centre, half = robust_box(x, xbar_h, scenario)
    return [robust_row(n, centre, half, h, scenario) for n in cbf.constraint_names(scenario)]
