"""Cell certificates: a claim over a box of states proved cell by cell with exact intervals.

Used by ``repaired_backup_feasible`` (docs/REPAIR.md, "The backup law"): for every state of a
CAV in its own-safe set (eq2's speed and eq3's lane barriers >= 0, heading within
``theta_bar``), the hard rows of level 2 of ``qp.on_infeasible = "backup"`` (the CAV's own eq19
speed and lane rows over the trigger's box R(t_k), :func:`edsr.cbf.constraint_terms`) admit an
input within eq2's bounds. The level-2 QP is then feasible: its pair rows are soft (one slack
t >= 0 without upper bound), its CLF rows have free slacks, and the own rows of A and B
involve disjoint inputs (u_i for the speed rows, phi_i for the lane rows).

The state box (b_lo = y + l/2 in [0, 2 l], theta in [-theta_bar, theta_bar], v in [v_min,
v_max]) is cut into a grid of cells; the certificate gives per cell one rational input (u*,
phi*). :func:`check_cells` (no solver, no floats: :class:`fractions.Fraction` only) re-checks
that the grid tiles the box and that in every cell

- eq19's lane rows hold at phi* for every state of the cell: c + min(gmin phi*, gmax phi*) >= 0
  with c bounded below, and [gmin, gmax] enclosed, by exact interval arithmetic over the cell
  widened by the trigger's half-widths (s_y, s_theta, s_v): eq19's row at any state of the cell
  has c at least that bound and [gmin, gmax] inside that enclosure (its corners or its
  interval enclosure lie in the widened cell), and the row's left side is monotone in c, gmin
  and gmax for a fixed phi*;
- eq19's speed rows hold at u*: k (v - s_v - v_min) + u* >= 0 and k (v_max - v - s_v) - u* >= 0
  on the cell (linear, so at its ends);
- u* and phi* are within eq2's bounds.

sin and cos are enclosed by their Taylor polynomials with the Lagrange remainder bound (|x| <= 1
here), using that sin is increasing and cos unimodal on [-pi/2, pi/2]. Negative controls:
``tests/verification/test_backup_claim.py``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction

F = Fraction
Iv = tuple[Fraction, Fraction]
#: Taylor terms of the sin / cos enclosures (remainder |x|^(2n+1) / (2n+1)! at |x| <= 1).
TAYLOR_TERMS = 8


@dataclass(frozen=True, slots=True, kw_only=True)
class CellProblem:
    """What a cell certificate is about: one CAV's own rows, exact parameters."""

    lane_width: Fraction      # l (m): b_lo = y + l/2, b_hi = 3l/2 - y, b_lo + b_hi = 2 l
    alpha: Fraction           # cbf.alpha_gain (1/s)
    s_y: Fraction             # trigger half-widths of R(t_k) (m, rad, m/s)
    s_theta: Fraction
    s_v: Fraction
    v_min: Fraction           # eq2 (m/s)
    v_max: Fraction
    u_min: Fraction           # eq2 input box
    u_max: Fraction
    phi_min: Fraction
    phi_max: Fraction
    theta_bar: Fraction       # heading bound of the set (rad)
    v_lo: Fraction            # lowest speed of the set (m/s), >= v_min: see claims.backup_v_lo


@dataclass(frozen=True, slots=True, kw_only=True)
class CellCertificate:
    """A grid over (b_lo, theta, v) and one input per cell, ``inputs[i][j][m] = (u*, phi*)``."""

    claim: str
    b_edges: tuple[Fraction, ...]
    theta_edges: tuple[Fraction, ...]
    v_edges: tuple[Fraction, ...]
    inputs: tuple[tuple[tuple[tuple[Fraction, Fraction], ...], ...], ...]


def _taylor(x: Fraction, odd: bool) -> Iv:
    """Enclosure of sin x (odd) or cos x for |x| <= 1."""
    if abs(x) > 1:
        raise ValueError(f"Taylor enclosure needs |x| <= 1, got x={x}")
    acc, term, k = F(0), (x if odd else F(1)), (1 if odd else 0)
    for n in range(TAYLOR_TERMS):
        acc += term if n % 2 == 0 else -term
        term = term * x * x / ((k + 1) * (k + 2))
        k += 2
    rem = abs(term)   # |x|^k / k!, the next term bounds the remainder of an alternating tail
    return acc - rem, acc + rem


def sin_iv(lo: Fraction, hi: Fraction) -> Iv:
    """Enclosure of sin over [lo, hi] within [-1, 1] (sin is increasing there)."""
    return _taylor(lo, True)[0], _taylor(hi, True)[1]


def cos_iv(lo: Fraction, hi: Fraction) -> Iv:
    """Enclosure of cos over [lo, hi] within [-1, 1] (increasing below 0, decreasing above)."""
    a, b = _taylor(lo, False), _taylor(hi, False)
    top = F(1) if lo <= 0 <= hi else max(a[1], b[1])
    return min(a[0], b[0]), top


def mul(a: Iv, b: Iv) -> Iv:
    """Interval product."""
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return min(p), max(p)


def lane_rows(pb: CellProblem, b: Iv, th: Iv, v: Iv) -> tuple[Fraction, Iv, Fraction, Iv]:
    """(c_lo bound, [gmin, gmax] of lane_lo, c_hi bound, [gmin, gmax] of lane_hi) over the
    cell b x th x v widened by the trigger's box (:func:`edsr.cbf.constraint_terms`: lane_lo
    c = v sin(theta) + k b_lo, L_g = v cos(theta); lane_hi c = -v sin(theta) + k b_hi,
    L_g = -v cos(theta))."""
    bw = (b[0] - pb.s_y, b[1] + pb.s_y)
    tw = (th[0] - pb.s_theta, th[1] + pb.s_theta)
    vw = (v[0] - pb.s_v, v[1] + pb.s_v)
    vs = mul(vw, sin_iv(*tw))
    vc = mul(vw, cos_iv(*tw))
    b_hi = (2 * pb.lane_width - bw[1], 2 * pb.lane_width - bw[0])
    return (vs[0] + pb.alpha * bw[0], vc, -vs[1] + pb.alpha * b_hi[0], (-vc[1], -vc[0]))


def row_holds(c: Fraction, g: Iv, x: Fraction) -> bool:
    """eq19 at input x: c + min(gmin x, gmax x) >= 0."""
    return c + min(g[0] * x, g[1] * x) >= 0


def cell_holds(pb: CellProblem, b: Iv, th: Iv, v: Iv, u: Fraction, phi: Fraction) -> bool:
    """Every level-2 row of the cell holds at (u, phi), and (u, phi) is within eq2's box."""
    c_lo, g_lo, c_hi, g_hi = lane_rows(pb, b, th, v)
    k = pb.alpha
    speed = (k * (v[0] - pb.s_v - pb.v_min) + u >= 0 and k * (pb.v_max - v[1] - pb.s_v) - u >= 0)
    return (speed and row_holds(c_lo, g_lo, phi) and row_holds(c_hi, g_hi, phi)
            and pb.u_min <= u <= pb.u_max and pb.phi_min <= phi <= pb.phi_max)


def _tiles(edges: tuple[Fraction, ...], lo: Fraction, hi: Fraction) -> bool:
    return (len(edges) >= 2 and edges[0] == lo and edges[-1] == hi
            and all(a < b for a, b in itertools.pairwise(edges)))


def check_cells(pb: CellProblem, cert: CellCertificate) -> tuple[bool, str]:
    """Re-check a cell certificate exactly: (holds, what failed or the cell count). Every
    number of the problem and the certificate must be a Fraction: a float would make the
    arithmetic a float's (F(1, 10) + (-0.1) is 0.0, an exact -5.6e-18)."""
    bad = not_fractions(pb, cert)
    if bad:
        return False, f"{bad}: every number must be a fractions.Fraction"
    domain = ((cert.b_edges, F(0), 2 * pb.lane_width, "b_lo"),
              (cert.theta_edges, -pb.theta_bar, pb.theta_bar, "theta"),
              (cert.v_edges, pb.v_lo, pb.v_max, "v"))
    for edges, lo, hi, name in domain:
        if not _tiles(edges, lo, hi):
            return False, f"the {name} edges do not tile [{lo}, {hi}]"
    n_b, n_t, n_v = (len(e) - 1 for e in (cert.b_edges, cert.theta_edges, cert.v_edges))
    if len(cert.inputs) != n_b or any(len(r) != n_t or any(len(c) != n_v for c in r)
                                      for r in cert.inputs):
        return False, "one input per cell is required"
    for i in range(n_b):
        for j in range(n_t):
            for m in range(n_v):
                u, phi = cert.inputs[i][j][m]
                cell = ((cert.b_edges[i], cert.b_edges[i + 1]),
                        (cert.theta_edges[j], cert.theta_edges[j + 1]),
                        (cert.v_edges[m], cert.v_edges[m + 1]))
                if not cell_holds(pb, *cell, u, phi):
                    return False, (f"cell b_lo {[float(x) for x in cell[0]]}, theta "
                                   f"{[float(x) for x in cell[1]]}, v "
                                   f"{[float(x) for x in cell[2]]}: no row-wise proof at "
                                   f"u*={float(u)}, phi*={float(phi)}")
    return True, f"{n_b * n_t * n_v} cells"


def not_fractions(pb: CellProblem, cert: CellCertificate) -> str:
    """The first number of ``pb`` or ``cert`` that is not a :class:`fractions.Fraction`
    (named), or ''."""
    for name in CellProblem.__dataclass_fields__:
        if type(getattr(pb, name)) is not Fraction:
            return f"the problem's {name} = {getattr(pb, name)!r}"
    for name in ("b_edges", "theta_edges", "v_edges"):
        edges = getattr(cert, name)
        if not isinstance(edges, tuple) or any(type(x) is not Fraction for x in edges):
            return f"the certificate's {name}"
    flat = [x for row in cert.inputs for col in row for cell in col for x in cell] if all(
        isinstance(r, tuple) and all(isinstance(c, tuple) and all(
            isinstance(cell, tuple) and len(cell) == 2 for cell in c) for c in r)
        for r in cert.inputs) else None
    if flat is None or any(type(x) is not Fraction for x in flat):
        return "the certificate's inputs (a pair (u*, phi*) per cell)"
    return ""


def _witness(pb: CellProblem, b: Iv, th: Iv, v: Iv) -> tuple[Fraction, Fraction]:
    """A candidate input for a cell (the middle of the rows' feasible intervals; floats only
    choose it, :func:`check_cells` decides)."""
    k = float(pb.alpha)
    u_lo = max(float(pb.u_min), -k * float(v[0] - pb.s_v - pb.v_min))
    u_hi = min(float(pb.u_max), k * float(pb.v_max - v[1] - pb.s_v))
    c_lo_f, g_lo, c_hi_f, _ = lane_rows(pb, b, th, v)
    c_lo, c_hi = float(c_lo_f), float(c_hi_f)
    gl, gh = float(g_lo[0]), float(g_lo[1])
    lo, hi = float(pb.phi_min), float(pb.phi_max)
    if gl > 0:
        # lane_lo: c_lo + min(gl phi, gh phi) >= 0; lane_hi: c_hi - max(gl phi, gh phi) >= 0
        lo = max(lo, -c_lo / (gl if c_lo <= 0 else gh))
        hi = min(hi, c_hi / (gh if c_hi >= 0 else gl))
    return (F(0.5 * (u_lo + u_hi)).limit_denominator(10**6),
            F(0.5 * (lo + hi)).limit_denominator(10**6))


def build_cells(pb: CellProblem, n_b: int, n_theta: int, n_v: int,
                claim: str) -> CellCertificate:
    """A uniform grid and a witness per cell (the producer; :func:`check_cells` checks)."""
    def edges(lo: Fraction, hi: Fraction, n: int) -> tuple[Fraction, ...]:
        return tuple(lo + (hi - lo) * F(i, n) for i in range(n + 1))

    be = edges(F(0), 2 * pb.lane_width, n_b)
    te = edges(-pb.theta_bar, pb.theta_bar, n_theta)
    ve = edges(pb.v_lo, pb.v_max, n_v)
    inputs = tuple(tuple(tuple(_witness(pb, (be[i], be[i + 1]), (te[j], te[j + 1]),
                                        (ve[m], ve[m + 1])) for m in range(n_v))
                         for j in range(n_theta)) for i in range(n_b))
    return CellCertificate(claim=claim, b_edges=be, theta_edges=te, v_edges=ve, inputs=inputs)


def q(x: float) -> Fraction:
    """A float parameter as the exact decimal it was written as."""
    if not math.isfinite(x):
        raise ValueError(f"parameter must be finite, got {x!r}")
    return F(str(x))
