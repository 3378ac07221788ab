"""Fast eq19 rows: the corner minimum over :mod:`edsr.robust_set`'s R(t_k) without enumerating.

The reference (:func:`edsr.robust_set.robust_row`) evaluates every corner of R(t_k) over a
constraint's dependency dims (2^10 = 1024 points for an ellipse around the HDV) plus the centre.
This module computes **the same minimum exactly** (up to rounding, see below) from the terms'
structure:

* speed (eq2) and lane (eq3) rows have 1 and 3 dependency dims: enumerated directly (3, 9 points).
* an ellipse row b_ij (eq4) depends on the positions only through dx = x_j - x_i and
  dy = y_j - y_i, and for fixed "outer" values o = (v_i, theta_i, v_j, theta_j) it splits as

      L_f b + alpha b = X(dx [, e_dot_x]; o) + Y(dy [, e_dot_y]; o) - alpha,
      X = k dx^2/(a v_i)^2 + (2 dx/(a v_i)^2) (f_jx - v_i cos theta_i),

  (Y alike with b, dy and sin), where f_jx is v_j cos theta_j (CAV, U) or
  v_H cos theta_H + h_x + e_dot_x (HDV, eq12). The corner set is a product set, so the min over
  corners of X + Y is min_o (min X + min Y): 16 outer corners x (4 + 4) or (8 + 8) inner values
  instead of 256 or 1024 full evaluations. The L_g columns split the same way (the u_i column
  -2 (dx^2/a^2 + dy^2/b^2)/v_i^3 is monotone in each square; the phi columns are linear in dx
  and dy for fixed o). The u_j column of eq4 is identically 0.

Rounding: the split sums the same products in a different order, so the result can differ from
the enumeration by a few ulps of the terms' magnitudes. To stay *never less conservative* than
the reference, each minimum is lowered (each maximum raised) by ``ROUND_MARGIN`` times the sum
of the magnitudes of the terms that formed it (~50 ulps): the row is at most ~1e-14 relatively
tighter than the enumeration, and never looser. ``tests/test_eq19_bounds.py`` checks
c <= c_ref, gmin <= gmin_ref, gmax >= gmax_ref and closeness over random boxes (hypothesis).

Layout of the outputs, per constraint row r (in :func:`edsr.cbf.constraint_names` order):
``b[r]`` (barrier at the centre), ``c[r]``, ``gmin[r, 0:4]``, ``gmax[r, 0:4]``.

Example
-------
>>> import numpy as np
>>> from edsr.scenario import Scenario
>>> from edsr.robust_set import robust_box, robust_rows
>>> sc = Scenario()
>>> x = np.array([[50, 4, 0, 29], [20, 0, 0, 25], [10, 4, 0, 28], [60, 0, 0, 20]], float)
>>> centre, half = robust_box(x, x[2], sc)
>>> b, c, gmin, gmax = robust_arrays(centre, half, np.zeros(4), sc)
>>> ref = robust_rows(x, x[2], np.zeros(4), sc)
>>> bool(np.all(c <= [r.c for r in ref])), bool(np.allclose(c, [r.c for r in ref], rtol=1e-12))
(True, True)
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np

from . import cbf
from .jit import njit
from .layout import Layout
from .scenario import Scenario

#: Relative widening of every computed min/max (in units of the terms' magnitudes).
ROUND_MARGIN = 1e-14

#: Constraint kinds in :func:`constraint_spec`.
K_VMIN, K_VMAX, K_LANE_LO, K_LANE_HI, K_ELLIPSE = 0, 1, 2, 3, 4
_VEH = {"A": 0, "B": 1, "H": 2, "U": 3}


def constraint_spec(scenario: Scenario) -> np.ndarray:
    """(n_rows, 3) int array [kind, i, j] for :func:`edsr.cbf.constraint_names`."""
    spec = []
    for name in cbf.constraint_names(scenario):
        if name.startswith("v_min_"):
            spec.append((K_VMIN, _VEH[name[-1]], -1))
        elif name.startswith("v_max_"):
            spec.append((K_VMAX, _VEH[name[-1]], -1))
        elif name.startswith("lane_lo_"):
            spec.append((K_LANE_LO, _VEH[name[-1]], -1))
        elif name.startswith("lane_hi_"):
            spec.append((K_LANE_HI, _VEH[name[-1]], -1))
        else:
            i, j = name.split("-")
            spec.append((K_ELLIPSE, _VEH[i], _VEH[j]))
    return np.array(spec, dtype=np.int64).reshape(-1, 3)


#: The kernel's float parameters (:func:`bound_params`): the CBF gain, wheelbase L_w, lane
#: width l, eq2's speed bounds and eq4's ellipse half-axes (a_i, b_i) of A and B.
BPRM = Layout("k_alpha", "wheelbase", "lane_width", "v_min", "v_max", "a_A", "b_A", "a_B",
              "b_B")
B_KALPHA, B_LANE, B_VMIN, B_VMAX = BPRM.k_alpha, BPRM.lane_width, BPRM.v_min, BPRM.v_max
B_AA, B_BA, B_AB, B_BB = BPRM.a_A, BPRM.b_A, BPRM.a_B, BPRM.b_B


def bound_params(scenario: Scenario) -> np.ndarray:
    """Float parameters of the kernel, laid out as :data:`BPRM`."""
    cav = scenario.cav
    prm = np.zeros(BPRM.size)
    prm[BPRM.k_alpha], prm[BPRM.wheelbase] = scenario.cbf.alpha_gain, cav.wheelbase_m
    prm[BPRM.lane_width] = scenario.road.lane_width_m
    prm[B_VMIN], prm[B_VMAX] = cav.v_min, cav.v_max
    prm[B_AA], prm[B_BA] = cav.ellipse_a[0], cav.ellipse_b[0]
    prm[B_AB], prm[B_BB] = cav.ellipse_a[1], cav.ellipse_b[1]
    return prm


def robust_arrays(centre: np.ndarray, half: np.ndarray, h: np.ndarray,
                  scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """eq19 rows (b, c, gmin, gmax) for every constraint of the scenario, as arrays."""
    spec = constraint_spec(scenario)
    n = spec.shape[0]
    b, c = np.empty(n), np.empty(n)
    gmin, gmax = np.empty((n, 4)), np.empty((n, 4))
    rows_kernel(np.asarray(centre, float), np.asarray(half, float), np.asarray(h, float),
                bound_params(scenario), spec, b, c, gmin, gmax)
    return b, c, gmin, gmax


@njit(inline=True)
def _lo_hi(centre: np.ndarray, half: np.ndarray, d: int) -> tuple[float, float]:
    # exactly the reference's corner coordinates: lo and lo + 2 half
    lo = centre[d] - half[d]
    return lo, lo + 2.0 * half[d]


@njit
def _widen_min(m: float, mag: float) -> float:
    return m - ROUND_MARGIN * mag


@njit
def _widen_max(m: float, mag: float) -> float:
    return m + ROUND_MARGIN * mag


@njit
def rows_kernel(centre: np.ndarray, half: np.ndarray, h: np.ndarray, prm: np.ndarray,
                spec: np.ndarray, out_b: np.ndarray, out_c: np.ndarray, out_gmin: np.ndarray,
                out_gmax: np.ndarray) -> None:
    """Fill (b, c, gmin, gmax) for every row of ``spec``; see the module docstring."""
    scratch = np.empty((6, 4))  # the ellipse rows' corner tables, allocated once per call
    for r in range(spec.shape[0]):
        kind, i, j = spec[r, 0], spec[r, 1], spec[r, 2]
        for col in range(4):
            out_gmin[r, col] = 0.0
            out_gmax[r, col] = 0.0
        if kind == K_VMIN or kind == K_VMAX:
            _speed_row(r, kind, i, centre, half, prm, out_b, out_c, out_gmin, out_gmax)
        elif kind == K_LANE_LO or kind == K_LANE_HI:
            _lane_row(r, kind, i, centre, half, prm, out_b, out_c, out_gmin, out_gmax)
        else:
            _ellipse_row(r, i, j, centre, half, h, prm, out_b, out_c, out_gmin, out_gmax,
                         scratch)


@njit
def _speed_row(r: int, kind: int, i: int, centre: np.ndarray, half: np.ndarray,
               prm: np.ndarray, out_b: np.ndarray, out_c: np.ndarray, out_gmin: np.ndarray,
               out_gmax: np.ndarray) -> None:
    k_alpha = prm[B_KALPHA]
    sign = 1.0 if kind == K_VMIN else -1.0
    bound = prm[B_VMIN] if kind == K_VMIN else prm[B_VMAX]
    d = 4 * i + 3
    lo, hi = _lo_hi(centre, half, d)
    out_b[r] = sign * (centre[d] - bound)
    c = k_alpha * out_b[r]
    for v in (lo, hi):
        val = k_alpha * (sign * (v - bound))
        if val < c or val != val:
            c = val
    out_c[r] = c  # exact: one linear term, no reordering
    out_gmin[r, 2 * i] = sign
    out_gmax[r, 2 * i] = sign


@njit
def _lane_row(r: int, kind: int, i: int, centre: np.ndarray, half: np.ndarray,
              prm: np.ndarray, out_b: np.ndarray, out_c: np.ndarray, out_gmin: np.ndarray,
              out_gmax: np.ndarray) -> None:
    k_alpha, l_w = prm[B_KALPHA], prm[B_LANE]
    sign = 1.0 if kind == K_LANE_LO else -1.0
    s = 4 * i
    y0, th0, v0 = centre[s + 1], centre[s + 2], centre[s + 3]
    b0 = y0 + l_w / 2 if sign > 0 else 1.5 * l_w - y0
    out_b[r] = b0
    c = sign * v0 * math.sin(th0) + k_alpha * b0
    g_lo = sign * v0 * math.cos(th0)
    g_hi = g_lo
    nan = c != c or g_lo != g_lo
    ylo, yhi = _lo_hi(centre, half, s + 1)
    tlo, thi = _lo_hi(centre, half, s + 2)
    vlo, vhi = _lo_hi(centre, half, s + 3)
    for y in (ylo, yhi):
        b = y + l_w / 2 if sign > 0 else 1.5 * l_w - y
        for th in (tlo, thi):
            sn, cs = math.sin(th), math.cos(th)
            for v in (vlo, vhi):
                lf = sign * v * sn + k_alpha * b
                g = sign * v * cs
                nan = nan or lf != lf or g != g
                c = min(c, lf)
                g_lo = min(g_lo, g)
                g_hi = max(g_hi, g)
    # each value is evaluated exactly as the reference does: no widening needed
    out_c[r] = math.nan if nan else c
    out_gmin[r, 2 * i + 1] = math.nan if nan else g_lo
    out_gmax[r, 2 * i + 1] = math.nan if nan else g_hi


@njit
def _ellipse_row(r: int, i: int, j: int, centre: np.ndarray, half: np.ndarray, h: np.ndarray,
                 prm: np.ndarray, out_b: np.ndarray, out_c: np.ndarray, out_gmin: np.ndarray,
                 out_gmax: np.ndarray, scratch: np.ndarray) -> None:
    k_alpha = prm[B_KALPHA]
    a = prm[B_AA] if i == 0 else prm[B_AB]
    bb = prm[B_BA] if i == 0 else prm[B_BB]
    si, sj = 4 * i, 4 * j
    is_h = j == 2
    is_cav = j < 2
    # --- the centre point, evaluated in full (the reference includes it in every min) ---
    dx0 = centre[sj] - centre[si]
    dy0 = centre[sj + 1] - centre[si + 1]
    vi0, thi0 = centre[si + 3], centre[si + 2]
    vj0, thj0 = centre[sj + 3], centre[sj + 2]
    ex0 = centre[16] if is_h else 0.0
    ey0 = centre[17] if is_h else 0.0
    b0 = dx0 * dx0 / (a * vi0) ** 2 + dy0 * dy0 / (bb * vi0) ** 2 - 1.0
    out_b[r] = b0
    lf0, gu0, gpi0, gpj0, mag0 = _ellipse_point(
        dx0, dy0, vi0, math.cos(thi0), math.sin(thi0), vj0, math.cos(thj0), math.sin(thj0),
        ex0, ey0, EllipseRow(h[0], h[1], a, bb, k_alpha, is_h, is_cav))
    nan = lf0 != lf0 or gu0 != gu0 or gpi0 != gpi0 or gpj0 != gpj0
    # --- corner values of each dependency dim ---
    dxs, dys, ddxs, ddys, kxs, kys = (scratch[0], scratch[1], scratch[2], scratch[3],
                                      scratch[4], scratch[5])
    xil, xih = _lo_hi(centre, half, si)
    xjl, xjh = _lo_hi(centre, half, sj)
    yil, yih = _lo_hi(centre, half, si + 1)
    yjl, yjh = _lo_hi(centre, half, sj + 1)
    dxs[0], dxs[1], dxs[2], dxs[3] = xjl - xil, xjh - xil, xjl - xih, xjh - xih
    dys[0], dys[1], dys[2], dys[3] = yjl - yil, yjh - yil, yjl - yih, yjh - yih
    vil, vih = _lo_hi(centre, half, si + 3)
    til, tih = _lo_hi(centre, half, si + 2)
    vjl, vjh = _lo_hi(centre, half, sj + 3)
    tjl, tjh = _lo_hi(centre, half, sj + 2)
    if is_h:
        exl, exh = _lo_hi(centre, half, 16)
        eyl, eyh = _lo_hi(centre, half, 17)
    else:
        exl, exh, eyl, eyh = 0.0, 0.0, 0.0, 0.0
    n_e = 2 if is_h else 1
    c_min, c_mag = lf0, mag0
    # L_g columns: u_i = dv (index 0), phi_i (1), phi_j (2)
    gmn0, gmn1, gmn2 = gu0, gpi0, gpj0
    gmx0, gmx1, gmx2 = gu0, gpi0, gpj0
    gmag_mn0, gmag_mn1, gmag_mn2 = abs(gu0), abs(gpi0), abs(gpj0)
    gmag_mx0, gmag_mx1, gmag_mx2 = gmag_mn0, gmag_mn1, gmag_mn2
    # cos/sin of theta_j's two corner values, once per row (not once per outer corner)
    cj_lo, sj_lo, cj_hi, sj_hi = math.cos(tjl), math.sin(tjl), math.cos(tjh), math.sin(tjh)
    a2, b2 = a * a, bb * bb
    # squares of dx, dy for the u_i column
    qx_lo, qx_hi = math.inf, -math.inf
    qy_lo, qy_hi = math.inf, -math.inf
    for q in range(4):
        qx = dxs[q] * dxs[q] / a2
        qy = dys[q] * dys[q] / b2
        qx_lo, qx_hi = min(qx_lo, qx), max(qx_hi, qx)
        qy_lo, qy_hi = min(qy_lo, qy), max(qy_hi, qy)
        nan = nan or qx != qx or qy != qy
    for vi in (vil, vih):
        av2 = (a * vi) ** 2
        bv2 = (bb * vi) ** 2
        v3 = vi ** 3
        for q in range(4):  # hoisted: the same expressions the inner loops would form
            ddxs[q] = 2.0 * dxs[q] / av2
            ddys[q] = 2.0 * dys[q] / bv2
            kxs[q] = k_alpha * (dxs[q] * dxs[q] / av2)
            kys[q] = k_alpha * (dys[q] * dys[q] / bv2)
        for Q in (qx_lo + qy_lo, qx_hi + qy_hi):
            g = -2.0 * Q / v3
            mag = abs(g)
            if g < gmn0:
                gmn0, gmag_mn0 = g, mag
            if g > gmx0:
                gmx0, gmag_mx0 = g, mag
            nan = nan or g != g
        for thi in (til, tih):
            ci, sn_i = math.cos(thi), math.sin(thi)
            # phi_i column: (-ddx)(-v s_i) + (-ddy)(v c_i) = ddx (v s_i) + ddy (-v c_i)
            g_lo, g_hi, m_lo, m_hi, bad = _corner_range(ddxs, ddys, vi * sn_i, -(vi * ci))
            nan = nan or bad
            if g_lo < gmn1:
                gmn1, gmag_mn1 = g_lo, m_lo
            if g_hi > gmx1:
                gmx1, gmag_mx1 = g_hi, m_hi
            for vj in (vjl, vjh):
                for cj, sj_ in ((cj_lo, sj_lo), (cj_hi, sj_hi)):
                    if is_h:
                        fjx0 = vj * cj + h[0]
                        fjy0 = vj * sj_ + h[1]
                    else:
                        fjx0 = vj * cj
                        fjy0 = vj * sj_
                    x_lo = math.inf
                    y_lo = math.inf
                    x_mag = 0.0
                    y_mag = 0.0
                    vci, vsi = vi * ci, vi * sn_i
                    for q in range(4):
                        ddx, ddy = ddxs[q], ddys[q]
                        t1 = -ddx * vci
                        u1 = -ddy * vsi
                        t2, u2 = kxs[q], kys[q]
                        for e in range(n_e):
                            fjx = fjx0 + (exl if e == 0 else exh) if is_h else fjx0
                            fjy = fjy0 + (eyl if e == 0 else eyh) if is_h else fjy0
                            t3 = ddx * fjx
                            X = t1 + t2 + t3
                            if X < x_lo or X != X:
                                x_lo, x_mag = X, abs(t1) + abs(t2) + abs(t3)
                            u3 = ddy * fjy
                            Y = u1 + u2 + u3
                            if Y < y_lo or Y != Y:
                                y_lo, y_mag = Y, abs(u1) + abs(u2) + abs(u3)
                    nan = nan or x_lo != x_lo or y_lo != y_lo
                    cand = x_lo + y_lo - k_alpha
                    if cand < c_min:
                        c_min, c_mag = cand, x_mag + y_mag + k_alpha
                    if is_cav and thi == til:
                        # phi_j column: ddx (-v_j s_j) + ddy (v_j c_j); independent of theta_i
                        g_lo, g_hi, m_lo, m_hi, bad = _corner_range(ddxs, ddys, -vj * sj_,
                                                                    vj * cj)
                        nan = nan or bad
                        if g_lo < gmn2:
                            gmn2, gmag_mn2 = g_lo, m_lo
                        if g_hi > gmx2:
                            gmx2, gmag_mx2 = g_hi, m_hi
    if nan:
        out_c[r] = math.nan
        for col in range(4):
            out_gmin[r, col] = math.nan
            out_gmax[r, col] = math.nan
        return
    out_c[r] = _widen_min(c_min, c_mag)
    out_gmin[r, 2 * i] = _widen_min(gmn0, gmag_mn0)
    out_gmax[r, 2 * i] = _widen_max(gmx0, gmag_mx0)
    out_gmin[r, 2 * i + 1] = _widen_min(gmn1, gmag_mn1)
    out_gmax[r, 2 * i + 1] = _widen_max(gmx1, gmag_mx1)
    if is_cav:
        out_gmin[r, 2 * j + 1] = _widen_min(gmn2, gmag_mn2)
        out_gmax[r, 2 * j + 1] = _widen_max(gmx2, gmag_mx2)


@njit(inline=True)
def _corner_range(ddxs: np.ndarray, ddys: np.ndarray, ax: float,
                  ay: float) -> tuple[float, float, float, float, bool]:
    """Bounds of a steering column ddx ax + ddy ay over the four (dx, dy) corners: each term
    is linear in its own coordinate, so its range is over the corners alone. Returns (low,
    high, the magnitudes of the low and the high terms for the rounding widening, any NaN)."""
    x_lo, x_hi, y_lo, y_hi = math.inf, -math.inf, math.inf, -math.inf
    bad = False
    for q in range(4):
        px = ddxs[q] * ax
        py = ddys[q] * ay
        x_lo, x_hi = min(x_lo, px), max(x_hi, px)
        y_lo, y_hi = min(y_lo, py), max(y_hi, py)
        bad = bad or px != px or py != py
    return (x_lo + y_lo, x_hi + y_hi, abs(x_lo) + abs(y_lo), abs(x_hi) + abs(y_hi), bad)


#: One ellipse row's constants for :func:`_ellipse_point`: the HDV model's h_x, h_y, the
#: ellipse a_i, b_i, the class-K gain, and whether j is the HDV or a CAV.
EllipseRow = namedtuple("EllipseRow", ["h_x", "h_y", "a", "bb", "k_alpha", "is_h", "is_cav"])


@njit
def _ellipse_point(dx: float, dy: float, vi: float, ci: float, si: float, vj: float, cj: float,
                   sj: float, ex: float, ey: float,
                   row: Any) -> tuple[float, float, float, float, float]:
    """(lf + alpha b, L_g u_i, L_g phi_i, L_g phi_j, magnitude) at one point, as cbf.py does
    (``row``: :class:`EllipseRow`)."""
    a, bb, k_alpha, is_cav = row.a, row.bb, row.k_alpha, row.is_cav
    av2 = (a * vi) ** 2
    bv2 = (bb * vi) ** 2
    ddx = 2.0 * dx / av2
    ddy = 2.0 * dy / bv2
    b = dx * dx / av2 + dy * dy / bv2 - 1.0
    dv = -2.0 * (dx * dx / (a * a) + dy * dy / (bb * bb)) / vi ** 3
    lf = -ddx * (vi * ci) + -ddy * (vi * si) + k_alpha * b
    mag = abs(ddx * vi * ci) + abs(ddy * vi * si) + abs(k_alpha * b) + k_alpha
    if row.is_h:
        t1 = ddx * (vj * cj + row.h_x + ex)
        t2 = ddy * (vj * sj + row.h_y + ey)
    else:
        t1 = ddx * (vj * cj)
        t2 = ddy * (vj * sj)
    lf += t1 + t2
    mag += abs(t1) + abs(t2)
    gpi = (-ddx) * (-vi * si) + (-ddy) * (vi * ci)
    gpj = ddx * (-vj * sj) + ddy * (vj * cj) if is_cav else 0.0
    return lf, dv, gpi, gpj, mag
