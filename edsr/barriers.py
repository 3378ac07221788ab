"""Barrier functions b(x) >= 0 of eq2 (speed), eq3 (lane) and eq4 (speed-dependent ellipse).

Pure functions of arrays with analytic gradients, broadcasting over leading axes. The ellipse
of eq4 is centred on the CAV i and scaled by its own speed:

    b_ij = (x_j - x_i)^2 / (a_i v_i)^2 + (y_j - y_i)^2 / (b_i v_i)^2 - 1,

so b_ij >= -1 always (it is -1 only when the two vehicles coincide): the paper's reported
b_BH of about -140 cannot come from eq4 as written (see docs/REPRODUCTION.md).

Example
-------
>>> import numpy as np
>>> xb, xh = np.array([20.0, 0.0, 0.0, 25.0]), np.array([10.0, 4.0, 0.0, 28.0])
>>> round(float(ellipse(xb, xh, 0.6, 0.1)), 6)   # b_BH at t0 of the paper's scenario
2.004444
"""

from __future__ import annotations

import numpy as np

from .jit import njit
from .scenario import Scenario

Array = np.ndarray
CAVS = ("A", "B")
#: Ordered pair names (i, j): the ellipse of CAV i around vehicle j (eq4).
PAIRS = (("A", "B"), ("A", "U"), ("A", "H"), ("B", "A"), ("B", "U"), ("B", "H"))
VEHICLE_INDEX = {"A": 0, "B": 1, "H": 2, "U": 3}


def ellipse(xi: Array, xj: Array, a: float, b: float) -> Array:
    """b_ij of eq4 for states ``(..., 4)``."""
    dx = xj[..., 0] - xi[..., 0]
    dy = xj[..., 1] - xi[..., 1]
    v = xi[..., 3]
    return dx * dx / (a * v) ** 2 + dy * dy / (b * v) ** 2 - 1.0


def ellipse_grad(xi: Array, xj: Array, a: float, b: float) -> tuple[Array, Array]:
    """Gradients of b_ij with respect to x_i and x_j, each ``(..., 4)``."""
    dx = xj[..., 0] - xi[..., 0]
    dy = xj[..., 1] - xi[..., 1]
    v = xi[..., 3]
    ddx = 2.0 * dx / (a * v) ** 2
    ddy = 2.0 * dy / (b * v) ** 2
    dv = -2.0 * (dx * dx / (a * a) + dy * dy / (b * b)) / v**3
    gi = np.zeros(np.broadcast_shapes(xi.shape, xj.shape), dtype=np.result_type(xi, xj))
    gj = np.zeros_like(gi)
    gi[..., 0], gi[..., 1], gi[..., 3] = -ddx, -ddy, dv
    gj[..., 0], gj[..., 1] = ddx, ddy
    return gi, gj


def lane_lower(x: Array, lane_width_m: float) -> Array:
    """eq3 lower bound y + l/2 >= 0."""
    return x[..., 1] + lane_width_m / 2


def lane_upper(x: Array, lane_width_m: float) -> Array:
    """eq3 upper bound 3l/2 - y >= 0."""
    return 1.5 * lane_width_m - x[..., 1]


def speed_lower(x: Array, v_min: float) -> Array:
    """eq2 lower speed bound v - v_min >= 0."""
    return x[..., 3] - v_min


def speed_upper(x: Array, v_max: float) -> Array:
    """eq2 upper speed bound v_max - v >= 0."""
    return v_max - x[..., 3]


def barrier_names() -> tuple[str, ...]:
    """Names of every state constraint, in a fixed order (ellipse pairs first)."""
    names = [f"{i}-{j}" for i, j in PAIRS]
    for i in CAVS:
        names += [f"lane_lo_{i}", f"lane_hi_{i}", f"v_min_{i}", f"v_max_{i}"]
    return tuple(names)


def with_crossings(bars: dict[str, Array], x: Array, scenario: Scenario, *,
                   before: Array | None = None) -> dict[str, Array]:
    """``bars`` (of :func:`all_barriers` on a run's grid ``x``, ``(N, 4, 4)``) with every eq4
    ellipse that a vehicle crosses between two grid points marked where it happens.

    The grid's barrier can miss a pass: where a vehicle moves further in one integration step
    than the ellipse is long (a tiny ``cav.ellipse_a``, a coarse ``sim.inner_dt_s``), it can
    be outside at both grid points and inside between them (a run called safe while A drove
    through H). With positions and speed linear across the step, ``b_ij v_i^2 = dx^2 / a^2 +
    dy^2 / b^2 - v_i^2`` is a quadratic in the step's fraction s; where its minimum over
    (0, 1) is negative while both ends are >= 0, the step's end gets the barrier's value there
    (< 0): never the first grid point, so that x(t0)'s barriers stay x(t0)'s (a crossing in the
    first step, marked at t0, made forward invariance vacuous: "initial state outside the safe
    set"). Nothing else changes: a grid that sees the ellipse keeps its values.

    ``before``: the grid row just before ``x`` (``(4, 4)``), when ``x`` is a window of a run
    (the recorder's): the step from it into ``x[0]`` is checked too."""
    if before is not None and x.ndim == 3 and len(x):
        first = all_barriers(before[None], scenario)
        joined = with_crossings({k: np.concatenate([first[k], v]) for k, v in bars.items()},
                                np.concatenate([before[None], x]), scenario)
        return {k: v[1:] for k, v in joined.items()}
    if x.ndim != 3 or x.shape[0] < 2:
        return bars
    cav = scenario.cav
    out = dict(bars)
    for i, j in PAIRS:
        k = VEHICLE_INDEX[i]
        b = bars[f"{i}-{j}"]
        a2, b2 = cav.ellipse_a[k] ** 2, cav.ellipse_b[k] ** 2
        v = x[:, k, 3]
        with np.errstate(all="ignore"):   # positions 1.7e308 m apart: d is inf, judged below
            d = x[:, VEHICLE_INDEX[j], :2] - x[:, k, :2]
            dd, dv = d[1:] - d[:-1], v[1:] - v[:-1]
            qa = dd[:, 0] ** 2 / a2 + dd[:, 1] ** 2 / b2 - dv ** 2
            qb = 2 * (d[:-1, 0] * dd[:, 0] / a2 + d[:-1, 1] * dd[:, 1] / b2 - v[:-1] * dv)
            qc = d[:-1, 0] ** 2 / a2 + d[:-1, 1] ** 2 / b2 - v[:-1] ** 2
            s = -qb / (2 * qa)
            ends_safe = (b[:-1] >= 0) & (b[1:] >= 0)
            vs = v[:-1] + s * dv
            # squares that overflow (axes near 1e-150, steps near 1e154 m), or a minimum
            # that qc - qb^2 / (4 qa) cancels to rounding (a miss of a 3e-19 m ellipse by
            # 1e-9 m came out -8e19): judged scaled instead
            big = ends_safe & ~(np.isfinite(qa) & np.isfinite(qc) & np.isfinite(qb ** 2))
            cand = (qa > 0) & (s > 0) & (s < 1) & ends_safe & ~big & (vs > 0)
            if not (cand.any() or big.any()):   # the usual run: no step dips toward the ellipse
                continue
            low = (qc - qb ** 2 / (4 * qa)) / vs ** 2
            cancel = np.abs(low * vs ** 2) <= CANCEL_EPS * (np.abs(qc) + qb ** 2 / (4 * qa))
            big |= cand & cancel
            hits = cand & ~cancel & (low < 0)
            if big.any():
                low[big] = _scaled_pass(d[:-1][big], d[1:][big], v[:-1][big], v[1:][big],
                                        cav.ellipse_a[k], cav.ellipse_b[k])
                hits[big] = ~(low[big] >= 0)   # negative, or NaN: cannot be judged
        hit = np.flatnonzero(hits)
        if not len(hit):
            continue
        marked = b.copy()
        at = hit + 1  # the step's end: the initial state stays the initial state
        marked[at] = np.where(np.isnan(low[hit]), np.nan, np.minimum(marked[at], low[hit]))
        out[f"{i}-{j}"] = marked
    return out


#: Relative rounding of eq4's minimum over a step, qc - qb^2 / (4 qa), below which its sign is
#: not known (64 ulps of the larger term: the quadratic's coefficients carry a few each).
CANCEL_EPS = 64 * float(np.finfo(float).eps)


def _scaled_pass(d0: Array, d1: Array, v0: Array, v1: Array, a: float, b: float) -> Array:
    """eq4's least value over steps whose squares overflow in :func:`with_crossings`: ``inf``
    where the step does not reach the ellipse, the value (< 0) where it passes inside, NaN
    where rounding cannot tell (the closest approach is known only to within the ellipse's
    size). Lengths are divided by the step's largest (a power of two, exact) and the axes by
    the larger axis, so no square overflows; the closest approach is compared with the
    ellipse's size without squaring (``hypot``), so none underflows either.

    ``d0``, ``d1``: (n, 2) relative positions at the step's ends (m); ``v0``, ``v1``: CAV speed
    (m/s); ``a``, ``b``: eq4's axes (s)."""
    c = max(a, b)
    al, be = a / c, b / c
    scale = np.maximum.reduce([np.abs(d0).max(axis=1), np.abs(d1).max(axis=1), c * v0, c * v1])
    scale = np.exp2(np.ceil(np.log2(np.where(scale > 0, scale, 1.0))))
    p0 = np.stack([d0[:, 0] / scale / al, d0[:, 1] / scale / be], axis=1)
    pd = np.stack([(d1[:, 0] - d0[:, 0]) / scale / al, (d1[:, 1] - d0[:, 1]) / scale / be],
                  axis=1)
    w0, wd = c * v0 / scale, c * (v1 - v0) / scale   # the ellipse's size in the same unit
    qa = (pd ** 2).sum(axis=1) - wd ** 2
    qb = 2 * ((p0 * pd).sum(axis=1) - w0 * wd)
    s = np.clip(-qb / (2 * qa), 0.0, 1.0)
    r = np.hypot(*(p0 + s[:, None] * pd).T)
    w = w0 + s * wd
    err = 8 * np.finfo(float).eps * (np.hypot(*p0.T) + np.hypot(*pd.T))
    out = np.where(r < w - err, (r / w) ** 2 - 1.0, np.where(r <= w + err, np.nan, np.inf))
    out[~((qa > 0) & (w > 0))] = np.inf   # no minimum inside the step, or no ellipse
    out[~np.isfinite(qa + qb)] = np.nan   # axes so unequal that even scaled squares overflow
    return out


def all_barriers(x: Array, scenario: Scenario) -> dict[str, Array]:
    """Every barrier of eq2-eq4 on stacked states ``x`` of shape ``(..., 4 vehicles, 4)``."""
    cav = scenario.cav
    out: dict[str, Array] = {}
    # axes so small that (a v)^2 underflows: +inf far apart, NaN (unsafe) on the centre
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        for i, j in PAIRS:
            k = VEHICLE_INDEX[i]
            out[f"{i}-{j}"] = ellipse(x[..., k, :], x[..., VEHICLE_INDEX[j], :],
                                      cav.ellipse_a[k], cav.ellipse_b[k])
    lw = scenario.road.lane_width_m
    for i in CAVS:
        xi = x[..., VEHICLE_INDEX[i], :]
        out[f"lane_lo_{i}"] = lane_lower(xi, lw)
        out[f"lane_hi_{i}"] = lane_upper(xi, lw)
        out[f"v_min_{i}"] = speed_lower(xi, cav.v_min)
        out[f"v_max_{i}"] = speed_upper(xi, cav.v_max)
    return out


def barrier_unit(name: str) -> str:
    """The unit of a barrier of :func:`all_barriers` (``"B-H"`` or ``"b_B-H"``, ``lane_lo_A``,
    ``v_max_B``): eq4's b_ij = (r/w)^2 - 1 is a ratio, eq3's lane bounds are lateral
    distances, eq2's speed bounds speeds."""
    pair = name.removeprefix("b_")
    if any(pair == f"{i}-{j}" for i, j in PAIRS):
        return "1 (dimensionless)"
    for prefix, unit in (("lane_lo_", "m"), ("lane_hi_", "m"), ("v_min_", "m/s"),
                         ("v_max_", "m/s")):
        if name.startswith(prefix) and name.removeprefix(prefix) in CAVS:
            return unit
    raise ValueError(f"no barrier is called {name!r}: a barrier is b_i-j (eq4), lane_lo_i, "
                     "lane_hi_i (eq3) or v_min_i, v_max_i (eq2)")


@njit(inline=True)
def lane_change_complete(k: int, y_b: float, lane_width_m: float, sigma_m: float) -> bool:
    """Section IV's end of the manoeuvre (both kernels): B within sigma of the fast lane's
    centre l, tested from the first sample after t0 on (k >= 1: a run whose B starts in the
    lane still solves its first QP; docs/MODEL_CHOICES.md, "termination")."""
    return k > 0 and abs(y_b - lane_width_m) <= sigma_m
