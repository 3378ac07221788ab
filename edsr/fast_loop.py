"""The fast closed loop (``sim.kernel = "fast"``): the whole run in one compiled call.

Same model, same order of operations as :func:`edsr.simulator.simulate_reference` and
:class:`edsr.controllers.event_qp.EventDrivenQp`, restructured for speed:

* with the default backend ``goldfarb_idnani`` the QP is solved inside the compiled loop
  (:func:`_run_samples` calls :func:`edsr.qp.goldfarb_idnani.gi_solve`), so a run is one numba
  call (one per sample when a recorder may ask the run to stop); any other backend is called
  from Python once per triggered sample, between compiled calls. The in-loop solves are not
  timed one by one (``solve_s`` is NaN for them);
* per sample, :func:`_advance` applies the QP outcome of sample k
  (fallback of ``qp.on_infeasible``, the eq19 margin), integrates the plant over the sample
  (:func:`edsr.integrate.integrate_sample`), then prepares sample k+1: completion test, the HDV
  derivative, e and e_dot (eq11), the trigger (eq21), the estimator reset (eq13), the robust
  rows of eq19 (:mod:`edsr.robust_bounds`, the exact corner minimum) and the QP;
* the QP of eq20 is written in **vertex form**: each robust row
  c + sum_k min(gmin_k xi_k, gmax_k xi_k) >= 0 becomes one linear row per choice of gmin/gmax
  on its uncertain columns (2, 4 or 8 rows), exactly as :func:`edsr.safety_qp.assemble` does
  for the reference kernel (a min of a sum of independent mins is the min over the choices),
  with 8 variables only, so P is positive definite.
  The shape is fixed per scenario: a row whose choice picks gmax on a column that happens to be
  certain (gmax = gmin) is written as the inert row 0 <= 1;
* HDV draws and disturbances for the whole horizon are taken from :class:`edsr.hdv.HdvDriver`
  up front (the drivable policy's feedback is applied inside the compiled call);
* every buffer is allocated once per run; the grid signals (gamma, gamma_hat, the applied u,
  e_dot) are recorded during integration from each step's first stage
  (:data:`edsr.integrate.SIGNALS`), not recomputed afterwards.

Only the registered ``edsr`` and ``baseline`` controllers have a compiled form; other controller
objects run on the reference kernel (:func:`edsr.simulator.simulate` decides).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from . import cbf
from .hdv import HdvDriver
from .integrate import (
    N_SIG,
    N_WORK,
    S_EDOT,
    S_UAPP,
    fill_time_rows,
    gamma_hat,
    integrate_sample,
    plant_params,
    point_signals,
    time_table,
)
from .jit import njit
from .qp.goldfarb_idnani import (
    GI_INFEASIBLE,
    GI_MAX_ITER,
    GI_OPTIMAL,
    GoldfarbIdnaniBackend,
    gi_factor,
    gi_solve,
    gi_workspace,
)
from .qp.problem import QpProblem, QpStatus, get_backend
from .robust import robust_box
from .robust_bounds import (
    K_ELLIPSE,
    K_LANE_HI,
    K_LANE_LO,
    bound_params,
    constraint_spec,
    rows_kernel,
)
from .scenario import Scenario

#: Trigger reasons as bits, in :data:`edsr.trigger.REASONS` order after the two forced ones.
REASON_BITS = (("initial", 1), ("sample", 2), ("e", 4), ("e_dot", 8), ("state_A", 16),
               ("state_B", 32), ("estimate_H", 64))
STATUS_CODES = tuple(QpStatus)
HELD = -1
S_OPTIMAL, S_INFEASIBLE, S_MAX_ITER, S_NUMERICAL, S_INVALID = (
    STATUS_CODES.index(QpStatus.OPTIMAL), STATUS_CODES.index(QpStatus.INFEASIBLE),
    STATUS_CODES.index(QpStatus.MAX_ITER), STATUS_CODES.index(QpStatus.NUMERICAL_ERROR),
    STATUS_CODES.index(QpStatus.INVALID_INPUT))
#: Samples per compiled call when a recorder may ask the run to stop (polled in between, so
#: every sample, as on the reference kernel; a call costs a few microseconds).
STOP_POLL_SAMPLES = 1

# codes returned by _advance
C_HOLD, C_SOLVE, C_COMPLETED, C_STOP, C_DIVERGED, C_HORIZON = range(6)

# per-sample record columns
R_US, R_PHI, R_H, R_XIH, R_D, R_TRIG, R_REASONS, R_DELTA, R_E, R_EDOT, R_MARGIN, R_STATUS = (
    0, 2, 4, 8, 10, 14, 15, 16, 20, 24, 28, 29)
N_REC = 30

# memory layout
M_XEV, M_XBEV, M_H, M_XI, M_XBN, M_HN, M_XDH, M_E, M_ED = 0, 16, 20, 24, 28, 32, 36, 40, 44
N_MEM = 48

# controller float params
(F_LW, F_L, F_SIGMA, F_VD, F_C3, F_UMIN, F_DT, F_TS, F_KY, F_KTH, F_NOISE, F_LANEY, F_PLO,
 F_PHI) = range(14)
F_W, F_NU, F_SA, F_SB, F_SH = 14, 18, 22, 26, 30
N_F = 34
# controller int params
(J_K, J_M, J_MODE, J_HUPD, J_PAPER, J_EXACT, J_BOTH, J_STOPC, J_FALLBACK, J_DRIVABLE,
 J_NCBF) = range(11)
N_J = 11
MODES = {"event": 0, "every_sample": 1, "never": 2}
FALLBACKS = {"terminate": 0, "hold": 1, "brake": 2}


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class FastRun:
    """Everything :func:`simulate_fast` produced, ready for :func:`edsr.simulator.build`."""

    grid: np.ndarray        # (N, 22)
    sig: np.ndarray         # (N, N_SIG): :data:`edsr.integrate.SIGNALS`
    rec: np.ndarray         # (K, N_REC)
    solve_s: np.ndarray     # (K,)
    termination: str
    t_complete: float | None


def _possible_columns(kind: int, i: int, j: int) -> tuple[int, ...]:
    if kind == K_ELLIPSE:
        return (2 * i, 2 * i + 1, 2 * j + 1) if j < 2 else (2 * i, 2 * i + 1)
    if kind in (K_LANE_LO, K_LANE_HI):
        return (2 * i + 1,)
    return (2 * i,)


def qp_layout(scenario: Scenario) -> tuple[np.ndarray, int]:
    """(n_cbf, 4) possible L_g columns per CBF row (-1 padded) and the QP's row count."""
    spec = constraint_spec(scenario)
    cols = np.full((spec.shape[0], 4), -1, dtype=np.int64)
    n_rows = 0
    exact = scenario.cbf.lg_sign == "exact"
    for r, (kind, i, j) in enumerate(spec):
        pc = _possible_columns(int(kind), int(i), int(j))
        cols[r, :len(pc)] = pc
        n_rows += 2 ** len(pc) if exact else 1
    n_clf = 4 * (2 if scenario.clf.channels == "both" else 1)
    return cols, n_rows + n_clf


def _controller_params(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    sc = scenario
    f = np.zeros(N_F)
    f[F_LW], f[F_L], f[F_SIGMA] = sc.cav.wheelbase_m, sc.road.lane_width_m, sc.sim.sigma_m
    f[F_VD], f[F_C3], f[F_UMIN] = sc.cav.v_desired_mps, sc.clf.c3, sc.cav.u_min
    f[F_DT], f[F_TS] = sc.sim.inner_dt_s, sc.sim.ts_s
    f[F_KY], f[F_KTH], f[F_NOISE] = sc.hdv.drivable_k_y, sc.hdv.drivable_k_theta, \
        sc.hdv.drivable_noise
    f[F_LANEY], f[F_PLO], f[F_PHI] = sc.hdv.lane_y_m, sc.hdv.phi_range[0], sc.hdv.phi_range[1]
    f[F_W:F_W + 4], f[F_NU:F_NU + 4] = sc.trigger.w, sc.trigger.nu
    f[F_SA:F_SA + 4], f[F_SB:F_SB + 4], f[F_SH:F_SH + 4] = (sc.trigger.s_A, sc.trigger.s_B,
                                                          sc.trigger.s_H)
    j = np.zeros(N_J, dtype=np.int64)
    j[J_K], j[J_M] = sc.sim.n_samples, sc.sim.inner_steps
    j[J_MODE] = MODES[sc.trigger.mode]
    j[J_HUPD] = sc.estimator.h_update == "increment"
    j[J_PAPER] = sc.estimator.heading_model == "paper"
    j[J_EXACT] = sc.cbf.lg_sign == "exact"
    j[J_BOTH] = sc.clf.channels == "both"
    j[J_STOPC] = sc.sim.stop_on_completion
    j[J_FALLBACK] = FALLBACKS[sc.qp.on_infeasible]
    j[J_DRIVABLE] = sc.hdv.policy == "drivable"
    j[J_NCBF] = len(cbf.constraint_names(sc))
    return f, j


def qp_constant_parts(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """P, q, lb, ub of the vertex-form eq20 (they do not change during a run)."""
    qp, cav = scenario.qp, scenario.cav
    w = [qp.alpha_u[0], qp.steer_weight, qp.alpha_u[1], qp.steer_weight, *qp.p]
    P = np.diag(2.0 * np.asarray(w, dtype=float))
    lb, ub = np.full(8, -np.inf), np.full(8, np.inf)
    lb[[0, 2]], ub[[0, 2]] = cav.u_min, cav.u_max
    lb[[1, 3]], ub[[1, 3]] = cav.phi_min, cav.phi_max
    return P, np.zeros(8), lb, ub


@njit(inline=True)
def _hdv_inputs(k: int, y: np.ndarray, draws: np.ndarray, f: np.ndarray, j: np.ndarray,
                out: np.ndarray) -> None:
    if j[J_DRIVABLE] == 1:
        # HdvDriver.inputs, drivable policy; draws[k] holds the literal (u_rand, phi_rand)
        steer = -f[F_KY] * (y[9] - f[F_LANEY]) - f[F_KTH] * y[10] + f[F_NOISE] * draws[k, 1]
        out[0] = draws[k, 0]
        out[1] = min(max(steer, f[F_PLO]), f[F_PHI])
    else:
        out[0], out[1] = draws[k, 0], draws[k, 1]


@njit
def _prepare(k: int, y: np.ndarray, mem: np.ndarray, rec: np.ndarray, draws: np.ndarray,
             dist: np.ndarray, f: np.ndarray, j: np.ndarray, spec: np.ndarray,
             bprm: np.ndarray, half: np.ndarray, cols: np.ndarray, rows: np.ndarray,
             G: np.ndarray, hq: np.ndarray, centre: np.ndarray) -> int:
    """Sample k up to the QP: returns C_COMPLETED, C_HOLD or C_SOLVE (G, hq filled)."""
    if j[J_STOPC] == 1 and k > 0 and abs(y[5] - f[F_L]) <= f[F_SIGMA]:
        return C_COMPLETED
    lw = f[F_LW]
    xih = rec[k, R_XIH:R_XIH + 2]
    _hdv_inputs(k, y, draws, f, j, xih)
    d = rec[k, R_D:R_D + 4]
    d[:] = dist[k]
    # true HDV derivative (hdv_rates)
    v, th = y[11], y[10]
    c, s = math.cos(th), math.sin(th)
    xdh = mem[M_XDH:M_XDH + 4]
    xdh[0] = v * c - v * s * xih[1] + d[0]
    xdh[1] = v * s + v * c * xih[1] + d[1]
    xdh[2] = v / lw * xih[1] + d[2]
    xdh[3] = xih[0] + d[3]
    # e, e_dot (estimator.errors) with f_a of eq14
    h = mem[M_H:M_H + 4]
    vb, tb = y[19], y[18]
    head = vb / lw if j[J_PAPER] == 1 else 0.0
    fa0, fa1 = vb * math.cos(tb) + h[0], vb * math.sin(tb) + h[1]
    fa2, fa3 = head + h[2], h[3]
    e = rec[k, R_E:R_E + 4]
    ed = rec[k, R_EDOT:R_EDOT + 4]
    for q in range(4):
        e[q] = y[8 + q] - y[16 + q]
    ed[0], ed[1], ed[2], ed[3] = xdh[0] - fa0, xdh[1] - fa1, xdh[2] - fa2, xdh[3] - fa3
    # trigger (eq21)
    mask = 0
    mode = j[J_MODE]
    if k == 0:
        mask = 1
    elif mode == 1:
        mask = 2
    elif mode == 0:
        for q in range(4):
            if abs(e[q]) >= f[F_W + q]:
                mask |= 4
            if abs(ed[q]) >= f[F_NU + q]:
                mask |= 8
            if abs(y[q] - mem[M_XEV + q]) >= f[F_SA + q]:
                mask |= 16
            if abs(y[4 + q] - mem[M_XEV + 4 + q]) >= f[F_SB + q]:
                mask |= 32
            if abs(y[16 + q] - mem[M_XBEV + q]) >= f[F_SH + q]:
                mask |= 64
    rec[k, R_REASONS] = mask
    rec[k, R_TRIG] = 1.0 if mask else 0.0
    if mask == 0:
        return C_HOLD
    # estimator reset (eq13)
    xbn = mem[M_XBN:M_XBN + 4]
    hn = mem[M_HN:M_HN + 4]
    for q in range(4):
        xbn[q] = y[8 + q]
    if k == 0:
        hn[:] = 0.0
    elif j[J_HUPD] == 1:
        for q in range(4):
            hn[q] = h[q] + ed[q]
    else:
        vh, thh = y[11], y[10]
        hh = vh / lw if j[J_PAPER] == 1 else 0.0
        hn[0] = xdh[0] - (vh * math.cos(thh) + 0.0)
        hn[1] = xdh[1] - (vh * math.sin(thh) + 0.0)
        hn[2] = xdh[2] - (hh + 0.0)
        hn[3] = xdh[3] - 0.0
    # robust rows of eq19 at the box centred on (x_A, x_B, xbar_H, x_U)
    centre[0:8] = y[0:8]
    centre[8:12] = xbn
    centre[12:16] = y[12:16]
    centre[16:20] = 0.0
    nc = spec.shape[0]
    rows_kernel(centre, half, hn, bprm, spec, rows[:, 0], rows[:, 1], rows[:, 2:6],
                rows[:, 6:10])
    # vertex-form QP rows
    G[:, :] = 0.0
    row = 0
    exact = j[J_EXACT] == 1
    for r in range(nc):
        gmin, gmax = rows[r, 2:6], rows[r, 6:10]
        if not exact:
            for q in range(4):
                G[row, q] = -(gmin[q] if mem[M_XI + q] >= 0 else gmax[q])
            hq[row] = rows[r, 1]
            row += 1
            continue
        npc = 0
        while npc < 4 and cols[r, npc] >= 0:
            npc += 1
        for choice in range(1 << npc):
            inert = False
            for q in range(4):
                G[row, q] = -gmin[q]
            for b in range(npc):
                if (choice >> b) & 1:
                    col = cols[r, b]
                    if not gmax[col] - gmin[col] > 0.0:
                        inert = True
                    G[row, col] = -gmax[col]
            if inert:
                for q in range(4):
                    G[row, q] = 0.0
                hq[row] = 1.0
            else:
                hq[row] = rows[r, 1]
            row += 1
    # CLF rows (eq16), as clf.clf_rows
    vd, l, c3 = f[F_VD], f[F_L], f[F_C3]
    for jj in range(4):
        kk = 1 if jj == 0 or jj == 2 else 0
        base = 4 * kk
        if jj < 2:
            err = y[base + 3] - vd
            V, lf, lg_own, lg_other = err * err, 0.0, 2.0 * err, 0.0
            own, other = 2 * kk, 2 * kk + 1
        else:
            err = y[base + 1] - l
            vv, tt = y[base + 3], y[base + 2]
            V = err * err
            lf = 2.0 * err * vv * math.sin(tt)
            lg_own, lg_other = 2.0 * err * vv * math.cos(tt), 0.0
            own, other = 2 * kk + 1, 2 * kk
        rhs = -(lf + c3 * V)
        G[row, own] = lg_own
        G[row, 4 + jj] = -1.0
        hq[row] = rhs
        row += 1
        if j[J_BOTH] == 1:
            G[row, other] = lg_other
            G[row, 4 + jj] = -1.0
            hq[row] = rhs
            row += 1
    return C_SOLVE


@njit(inline=True)
def _held_of(rec_row: np.ndarray, held: np.ndarray) -> None:
    """The plant's held inputs (:mod:`edsr.integrate`'s ``held`` layout) of a sample record."""
    held[0], held[1] = rec_row[R_US], rec_row[R_PHI]
    held[2], held[3] = rec_row[R_US + 1], rec_row[R_PHI + 1]
    held[4:6] = rec_row[R_XIH:R_XIH + 2]
    held[6:10] = rec_row[R_D:R_D + 4]
    held[10:14] = rec_row[R_H:R_H + 4]


@njit
def _advance(k: int, outcome: int, z: np.ndarray, y: np.ndarray, mem: np.ndarray,
             rec: np.ndarray, draws: np.ndarray, dist: np.ndarray, f: np.ndarray,
             j: np.ndarray, spec: np.ndarray, bprm: np.ndarray, half: np.ndarray,
             cols: np.ndarray, rows: np.ndarray, G: np.ndarray, hq: np.ndarray,
             centre: np.ndarray, comp: np.ndarray, pprm: np.ndarray, piprm: np.ndarray,
             ttab: np.ndarray, tfill: np.ndarray, knots: np.ndarray, vals: np.ndarray,
             grid: np.ndarray, sig: np.ndarray, n_grid: np.ndarray, work: np.ndarray,
             held: np.ndarray) -> int:
    """Finish sample k (``outcome``: -2 no QP, -1 QP unusable, 1 usable with solution z),
    integrate it, and prepare sample k+1. Returns the code of what happens next."""
    xi = mem[M_XI:M_XI + 4]
    if outcome != -2:
        if outcome == 1:
            xi[:] = z[:4]
            rec[k, R_DELTA:R_DELTA + 4] = z[4:8]
        else:
            rec[k, R_DELTA:R_DELTA + 4] = math.nan
            if j[J_FALLBACK] == 2:
                xi[0], xi[1], xi[2], xi[3] = f[F_UMIN], 0.0, f[F_UMIN], 0.0
        # eq19 margin at the applied input (robust_margin), min over rows
        m = math.nan
        for r in range(spec.shape[0]):
            acc = 0.0
            for q in range(4):
                acc += min(rows[r, 2 + q] * xi[q], rows[r, 6 + q] * xi[q])
            val = rows[r, 1] + acc
            if r == 0 or val < m:
                m = val
        rec[k, R_MARGIN] = m
        mem[M_XEV:M_XEV + 16] = y[0:16]
        mem[M_XBEV:M_XBEV + 4] = mem[M_XBN:M_XBN + 4]
        mem[M_H:M_H + 4] = mem[M_HN:M_HN + 4]
        stop = outcome != 1 and j[J_FALLBACK] == 0
        if not stop:
            y[16:20] = mem[M_XBEV:M_XBEV + 4]
    else:
        stop = False
        rec[k, R_DELTA:R_DELTA + 4] = math.nan
        rec[k, R_MARGIN] = math.nan
    rec[k, R_US], rec[k, R_US + 1] = xi[0], xi[2]
    rec[k, R_PHI], rec[k, R_PHI + 1] = xi[1], xi[3]
    rec[k, R_H:R_H + 4] = mem[M_H:M_H + 4]
    if stop:
        return C_STOP
    _held_of(rec[k], held)
    t_k = k * f[F_TS]
    use_held = piprm[3] == 1
    if use_held:
        vd = f[F_VD]
        if piprm[2] == 1:
            ea, eb = y[3] - vd, y[7] - vd
            from_a = gamma_hat(t_k, ea, y[20], pprm[4])
            from_b = gamma_hat(t_k, eb, y[21], pprm[5])
            comp[0], comp[1] = from_a, from_b
            comp[2], comp[3] = pprm[6] * abs(ea), pprm[7] * abs(eb)
        else:
            comp[:] = 0.0
    n0 = n_grid[0]
    M = j[J_M]
    fill_time_rows(k, f[F_TS], f[F_DT], M, pprm, piprm, knots, vals, ttab, tfill)
    done = integrate_sample(y, f[F_DT], M, held, comp, use_held, pprm, piprm, ttab, grid, sig,
                            n0, work)
    if done < M:
        n_grid[0] = n0 + done + 1
        return C_DIVERGED
    n_grid[0] = n0 + M
    if k + 1 >= j[J_K]:
        return C_HORIZON
    return _prepare(k + 1, y, mem, rec, draws, dist, f, j, spec, bprm, half, cols, rows, G,
                    hq, centre)


@njit
def _run_samples(k: int, code: int, k_end: int, J0: np.ndarray, z0: np.ndarray,
                 gi_work: np.ndarray, gi_active: np.ndarray, gi_aux: np.ndarray,
                 z_full: np.ndarray,
                 lb: np.ndarray, ub: np.ndarray, z: np.ndarray, y: np.ndarray,
                 mem: np.ndarray, rec: np.ndarray, draws: np.ndarray, dist: np.ndarray,
                 f: np.ndarray, j: np.ndarray, spec: np.ndarray, bprm: np.ndarray,
                 half: np.ndarray, cols: np.ndarray, rows: np.ndarray, G: np.ndarray,
                 hq: np.ndarray, centre: np.ndarray, comp: np.ndarray, pprm: np.ndarray,
                 piprm: np.ndarray, ttab: np.ndarray, tfill: np.ndarray, knots: np.ndarray,
                 vals: np.ndarray, grid: np.ndarray, sig: np.ndarray, n_grid: np.ndarray,
                 work: np.ndarray, held: np.ndarray, out: np.ndarray) -> None:
    """Samples k, k+1, ... up to ``k_end`` with the QP solved in the loop by
    :func:`edsr.qp.goldfarb_idnani.gi_solve`: no Python between samples.

    ``code`` is what :func:`_prepare` returned for sample k. On return out[0] is the code of
    what happens next and out[1] the next sample index (C_COMPLETED at sample out[1]; a
    prepared sample out[1] when the run reached ``k_end``; C_STOP, C_DIVERGED or C_HORIZON
    after sample out[1] - 1).
    """
    while True:
        if code == C_COMPLETED or k >= k_end:
            break
        outcome = -2
        if code == C_SOLVE:
            finite = True
            for r in range(G.shape[0]):
                if not math.isfinite(hq[r]):
                    finite = False
                for c in range(G.shape[1]):
                    if not math.isfinite(G[r, c]):
                        finite = False
            if not finite:
                rec[k, R_STATUS] = S_INVALID
                outcome = -1
            else:
                gi = gi_solve(J0, z0, G, hq, lb, ub, z_full, gi_work, gi_active, gi_aux)
                if gi == GI_OPTIMAL:
                    rec[k, R_STATUS] = S_OPTIMAL
                    for i in range(8):
                        z[i] = z_full[i]
                    outcome = 1
                else:
                    rec[k, R_STATUS] = (S_INFEASIBLE if gi == GI_INFEASIBLE else
                                        S_MAX_ITER if gi == GI_MAX_ITER else S_NUMERICAL)
                    outcome = -1
        code = _advance(k, outcome, z, y, mem, rec, draws, dist, f, j, spec, bprm, half, cols,
                        rows, G, hq, centre, comp, pprm, piprm, ttab, tfill, knots, vals, grid,
                        sig, n_grid, work, held)
        k += 1
        if code == C_STOP or code == C_DIVERGED or code == C_HORIZON:
            break
    out[0], out[1] = code, k


def _hdv_tables(scenario: Scenario, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """HDV (u, phi) per sample (literal draws for ``drivable``) and disturbances, (K+1, .)."""
    driver = HdvDriver(scenario.hdv, n_samples=scenario.sim.n_samples,
                       ts_s=scenario.sim.ts_s, seed=np.random.SeedSequence(seed))
    return driver.tables()


def simulate_fast(scenario: Scenario, compensates: bool, *, seed: int = 0,
                  backend: Any = None, stop_requested: Any = None,
                  progress: Any = None) -> FastRun:
    """Run the closed loop on the fast kernel; see the module docstring.

    ``progress(k_done, window)``, when given, is called every sample (a recorder writing as
    the run goes); ``window(k0, k1)`` is the FastRun of samples k0..k1-1 (views of the
    buffers, whose rows of finished samples never change again).
    """
    sc = scenario
    backend = backend if backend is not None else get_backend(sc.qp.backend)
    K, M = sc.sim.n_samples, sc.sim.inner_steps
    f, j = _controller_params(sc)
    spec = constraint_spec(sc)
    bprm = bound_params(sc)
    veh = sc.vehicles
    x0 = np.array([veh.A, veh.B, veh.H, veh.U], dtype=float)
    _, half = robust_box(x0, x0[2], sc)
    cols, n_rows = qp_layout(sc)
    P, q, lb, ub = qp_constant_parts(sc)
    pprm, piprm, knots, vals = plant_params(sc, compensates)
    ttab, tfill = time_table(sc, pprm, piprm, knots, vals)
    draws, dist = _hdv_tables(sc, seed)
    y = np.array([*x0.ravel(), *veh.H, *sc.compensator.rho0], dtype=float)
    mem = np.zeros(N_MEM)
    mem[M_XEV:M_XEV + 16] = x0.ravel()
    mem[M_XBEV:M_XBEV + 4] = x0[2]
    rec = np.zeros((K + 1, N_REC))
    rec[:, R_STATUS] = HELD
    solve_s = np.zeros(K + 1)
    rows = np.zeros((spec.shape[0], 10))
    G = np.zeros((n_rows, 8))
    hq = np.zeros(n_rows)
    centre = np.zeros(cbf.N_R)
    comp = np.zeros(4)
    grid = np.empty((K * M + 1, 22))
    sig = np.empty((K * M + 1, N_SIG))
    n_grid = np.zeros(1, dtype=np.int64)
    work = np.zeros((5, N_WORK))
    held = np.zeros(14)
    z = np.zeros(8)
    problem = QpProblem(P=P, q=q, G=G, h=hq, lb=lb, ub=ub)
    termination, t_complete = "horizon", None

    def window(k0: int, k1: int) -> FastRun:
        return FastRun(grid=grid[k0 * M:k1 * M], sig=sig[k0 * M:k1 * M], rec=rec[k0:k1],
                       solve_s=solve_s[k0:k1], termination="stopped", t_complete=None)

    code = _prepare(0, y, mem, rec, draws, dist, f, j, spec, bprm, half, cols, rows, G, hq,
                    centre)
    k = 0
    if isinstance(backend, GoldfarbIdnaniBackend):
        # the QP solved inside the compiled loop: one call per run (or per STOP_POLL_SAMPLES
        # samples when a recorder may ask to stop); solve_s is not timed per solve (NaN)
        J0, z0 = np.empty((8, 8)), np.empty(8)
        if gi_factor(P, q, J0, z0) != GI_OPTIMAL:
            raise ValueError("eq20's P is not positive definite; see [qp] steer_weight")
        gi_work, gi_active, gi_aux = gi_workspace(8, G.shape[0])
        z_full, out = np.empty(8), np.zeros(2, dtype=np.int64)
        ends = {C_STOP: "qp_infeasible", C_DIVERGED: "diverged", C_HORIZON: "horizon"}
        while True:
            if code == C_COMPLETED:
                termination, t_complete = "completed", k * sc.sim.ts_s
                break
            if code in ends:
                termination = ends[code]
                break
            if progress is not None:
                progress(k, window)
            if stop_requested is not None and stop_requested():
                termination = "stopped"
                break
            k_end = (K + 1 if stop_requested is None and progress is None
                     else k + STOP_POLL_SAMPLES)
            _run_samples(k, code, k_end, J0, z0, gi_work, gi_active, gi_aux, z_full, lb, ub, z, y,
                         mem, rec, draws, dist, f, j, spec, bprm, half, cols, rows, G, hq,
                         centre, comp, pprm, piprm, ttab, tfill, knots, vals, grid, sig, n_grid,
                         work, held, out)
            code, k_next = int(out[0]), int(out[1])
            solve_s[k:k_next][rec[k:k_next, R_STATUS] != HELD] = math.nan
            k = k_next
        return _finish(sc, grid, sig, n_grid, y, rec, solve_s, k, termination, t_complete,
                       (comp, pprm, piprm, knots, vals, work))
    status_index = {s: i for i, s in enumerate(STATUS_CODES)}
    while True:
        if code == C_COMPLETED:
            termination, t_complete = "completed", k * sc.sim.ts_s
            break
        if progress is not None:
            progress(k, window)
        if stop_requested is not None and stop_requested():
            termination = "stopped"
            break
        outcome = -2
        if code == C_SOLVE:
            res = backend.solve(problem)
            rec[k, R_STATUS] = status_index[res.status]
            solve_s[k] = res.solve_s
            if res.status.usable:
                z[:] = res.z[:8]
                outcome = 1
            else:
                outcome = -1
        code = _advance(k, outcome, z, y, mem, rec, draws, dist, f, j, spec, bprm, half, cols,
                        rows, G, hq, centre, comp, pprm, piprm, ttab, tfill, knots, vals, grid,
                        sig, n_grid, work, held)
        k += 1
        if code == C_STOP:
            termination = "qp_infeasible"
            break
        if code == C_DIVERGED:
            termination = "diverged"
            break
        if code == C_HORIZON:
            break
    return _finish(sc, grid, sig, n_grid, y, rec, solve_s, k, termination, t_complete,
                   (comp, pprm, piprm, knots, vals, work))


def _finish(sc: Scenario, grid: np.ndarray, sig: np.ndarray, n_grid: np.ndarray,
            y: np.ndarray, rec: np.ndarray, solve_s: np.ndarray, k: int, termination: str,
            t_complete: float | None, plant: tuple[np.ndarray, ...]) -> FastRun:
    """The FastRun, with the end state appended to the grid (unless the run diverged).

    The end point's signals use the inputs of the last recorded sample, as at every other
    grid point. A gamma_hat held over Ts is the last one applied (``comp``: a run stopped by
    an infeasible QP applies nothing over its stopping sample), as on the reference kernel.
    """
    comp, pprm, piprm, knots, vals, work = plant
    n = int(n_grid[0])
    if termination != "diverged" or n == 0:
        grid[n] = y
        use_held = piprm[3] == 1
        held = np.zeros(14)
        if k:
            _held_of(rec[k - 1], held)
        M = sc.sim.inner_steps
        t_n = (n // M) * sc.sim.ts_s + (n % M) * sc.sim.inner_dt_s  # as the time table's
        point_signals(y, t_n, held, comp, use_held, pprm, piprm, knots, vals, sig[n], work)
        if not k:  # nothing was applied yet
            sig[n, S_UAPP:S_UAPP + 2] = 0.0
            sig[n, S_EDOT:S_EDOT + 4] = 0.0
        n += 1
    return FastRun(grid=grid[:n], sig=sig[:n], rec=rec[:k], solve_s=solve_s[:k],
                   termination=termination, t_complete=t_complete)


def reasons_texts(masks: np.ndarray) -> tuple[str, ...]:
    """Comma-joined trigger reasons of every recorded bit mask (the reference's
    ``SampleRecord.reasons``)."""
    return tuple(map(_REASON_TEXT.__getitem__, masks.astype(int).tolist()))


def status_texts(codes: np.ndarray) -> tuple[str, ...]:
    """QpStatus value of every recorded status code, or 'held'."""
    return tuple(map(_STATUS_OR_HELD.__getitem__, codes.astype(int).tolist()))


# every mask's text, built once (a run asks for one per sample)
_REASON_TEXT = tuple(",".join(name for name, bit in REASON_BITS if mask & bit)
                     for mask in range(2 ** len(REASON_BITS)))
_STATUS_OR_HELD = {HELD: "held", **{i: s.value for i, s in enumerate(STATUS_CODES)}}
