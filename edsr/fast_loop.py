"""The fast closed loop (``sim.kernel = "fast"``): the whole run in one compiled call.

Same model, same order of operations as :func:`edsr.simulator.simulate_reference` and
:class:`edsr.controllers.event_qp.EventDrivenQp`, restructured for speed:

* with the default backend ``goldfarb_idnani`` the QP is solved inside the compiled loop
  (:func:`_run_samples` calls :func:`edsr.qp.goldfarb_idnani.gi_solve`), so a run is one numba
  call (one per sample when a recorder may ask the run to stop); any other backend is called
  from Python once per triggered sample, between compiled calls. The in-loop solves are not
  timed one by one (``solve_s`` is NaN for them); an infeasible verdict is proved in the loop
  when it can be (:func:`_proved_in_loop`: the solver's Farkas combination through
  :func:`edsr.qp.checks.farkas_float`), else logged (:data:`VerdictLog`) and checked after the
  call as every Python-level one is (:func:`_check_logged`,
  :func:`edsr.qp.checks.wrongly_infeasible`);
* per sample, :func:`_advance` applies the QP outcome of sample k
  (fallback of ``qp.on_infeasible``, the eq19 margin), integrates the plant over the sample
  (:func:`edsr.integrate.integrate_sample`), then prepares sample k+1: completion test, the HDV
  derivative, e and e_dot (eq11), the trigger (eq21), the estimator reset (eq13), the robust
  rows of eq19 (:mod:`edsr.eq19_bounds`, the exact corner minimum) and the QP;
* ``qp.on_infeasible = "backup"``: after an unusable eq20 the same rows are re-solved with a
  slack column (9 variables, :func:`_backup_rows`, a second in-loop solver), H's rows soft,
  then every pair row soft, as :func:`edsr.safety_qp.soft_problem` on the reference kernel;
  the level used is the record's ``qp_backup`` code (:data:`edsr.trajectory.BACKUP_LABELS`);
  every Python-level solve goes through :func:`edsr.qp.checks.checked_solve`;
* the QP of eq20 is written in **vertex form**: each robust row
  c + sum_k min(gmin_k xi_k, gmax_k xi_k) >= 0 becomes one linear row per choice of gmin/gmax
  on its uncertain columns (2, 4 or 8 rows), each by :func:`edsr.safety_qp.vertex_row` as
  :func:`edsr.safety_qp.assemble` does for the reference kernel (a min of a sum of independent
  mins is the min over the choices), with 8 variables only, so P is positive definite.
  The shape is fixed per scenario: a row whose choice picks gmax on a column that happens to be
  certain (gmax = gmin) is written as the inert row 0 <= 1;
* HDV draws and disturbances for the whole horizon are taken from :class:`edsr.hdv.HdvDriver`
  up front (the drivable policy's feedback is applied inside the compiled call);
* every buffer is allocated once per run and travels in named bundles (namedtuples of arrays,
  which numba compiles like the arrays themselves): :data:`Consts`, :data:`Loop`,
  :data:`Scratch`, :data:`Solver` and :data:`edsr.integrate.Plant`, so no compiled function
  takes more than a handful of parameters; the grid signals (gamma, gamma_hat, the applied u,
  e_dot) are recorded during integration from each step's first stage
  (:data:`edsr.integrate.SIG`), not recomputed afterwards;
* every flat array is an :class:`edsr.layout.Layout` declared once, its offsets bound as module
  ints that numba compiles in (``R_US = REC.u_s``): the record row :data:`REC` is derived from
  :data:`edsr.trajectory.SAMPLE_SIGNALS` and read back by the same names
  (:func:`sample_arrays`), the memory :data:`MEM`, the constants :data:`FPRM` and
  :data:`JPRM`.

Only the registered ``edsr`` and ``baseline`` controllers have a compiled form; other controller
objects run on the reference kernel (:func:`edsr.simulator.simulate` decides).
"""

from __future__ import annotations

import dataclasses
import math
from collections import namedtuple
from collections.abc import Callable
from typing import Any

import numpy as np

from . import cbf
from .barriers import lane_change_complete
from .clf import clf_lane_terms, clf_speed_terms
from .compensator import gamma_hat, reference_speed, rho_hat_rate
from .dynamics import unicycle_rates
from .eq19_bounds import (
    K_ELLIPSE,
    K_LANE_HI,
    K_LANE_LO,
    bound_params,
    constraint_spec,
    rows_kernel,
)
from .estimator import adaptive_rates_of, h_after_event
from .hdv import HdvDriver, drivable_steer, hdv_rates_of
from .integrate import (
    H_D,
    H_H,
    H_PHIA,
    H_PHIB,
    H_TK,
    H_USA,
    H_USB,
    H_VREF,
    H_XIH,
    I_COMPENSATES,
    I_HOLD_COMP,
    I_REFMODEL,
    N_HELD,
    N_SIG,
    N_WORK,
    P_ALA,
    P_ALB,
    P_BLA,
    P_BLB,
    P_CA,
    P_CB,
    P_DRA,
    P_DRB,
    S_EDOT,
    S_UAPP,
    Y_RHO_A,
    Y_RHO_B,
    Y_THETA_A,
    Y_THETA_B,
    Y_THETA_H,
    Y_THETA_U,
    Y_THETA_XBAR,
    Y_V_A,
    Y_V_B,
    Y_V_H,
    Y_V_U,
    Y_V_XBAR,
    Y_X_A,
    Y_X_B,
    Y_X_H,
    Y_X_U,
    Y_X_XBAR,
    Y_Y_B,
    Y_Y_H,
    fill_time_rows,
    integrate_sample,
    make_plant,
    point_signals,
)
from .jit import njit
from .layout import Layout
from .numerics import N_Y
from .qp.checks import FARKAS_GAP, checked_solve, farkas_float, wrongly_infeasible
from .qp.goldfarb_idnani import (
    GI_INFEASIBLE,
    GI_MAX_ITER,
    GI_OPTIMAL,
    GoldfarbIdnaniBackend,
    gi_factor,
    gi_farkas_rows,
    gi_solve,
    gi_workspace,
)
from .qp.problem import QpProblem, QpStatus, get_backend
from .robust_set import robust_box
from .safety_qp import (
    backup_softens,
    eq19_margin,
    eq20_cost_and_box,
    previous_picks,
    soft_problem,
    vertex_row,
)
from .scenario import Scenario
from .trajectory import BACKUP_LABELS, SAMPLE_LABELS, SAMPLE_SIGNALS, Termination
from .trigger import REASON_BITS, e_dot_rate, eq21_bits, lookahead_bits, reason_names

STATUS_CODES = tuple(QpStatus)
HELD = -1
S_OPTIMAL, S_INFEASIBLE, S_MAX_ITER, S_NUMERICAL, S_INVALID = (
    STATUS_CODES.index(QpStatus.OPTIMAL), STATUS_CODES.index(QpStatus.INFEASIBLE),
    STATUS_CODES.index(QpStatus.MAX_ITER), STATUS_CODES.index(QpStatus.NUMERICAL_ERROR),
    STATUS_CODES.index(QpStatus.INVALID_INPUT))
S_MISREPORTED_INFEASIBLE = STATUS_CODES.index(QpStatus.MISREPORTED_INFEASIBLE)
#: Samples per compiled call when a recorder may ask the run to stop (polled in between, so
#: every sample, as on the reference kernel; a call costs a few microseconds).
STOP_POLL_SAMPLES = 1

# codes returned by _advance
C_HOLD, C_SOLVE, C_COMPLETED, C_STOP, C_DIVERGED, C_HORIZON = range(6)

#: Sample signals of :data:`edsr.trajectory.SAMPLE_SIGNALS` the kernel does not record:
#: t_k is k Ts, and ``solve_s`` is timed outside the compiled call (:attr:`FastRun.solve_s`).
UNRECORDED = ("sample_t", "solve_s")
#: A sample's record row: every other declared sample signal, in the declaration's order, then
#: the :data:`edsr.trajectory.SAMPLE_LABELS` as numeric codes (triggered 0/1, the trigger's
#: reason bit mask, the :data:`STATUS_CODES` index or :data:`HELD`; decoded by
#: :data:`LABEL_DECODERS`), then the kernel-internal v_ref_A, v_ref_B at t_k (the reference
#: model of ``compensator.error``). :func:`sample_arrays` reads it back by the same names.
REC = Layout.of(SAMPLE_SIGNALS, without=UNRECORDED).extend(*SAMPLE_LABELS, ("v_ref", 2))
R_US, R_PHI, R_H, R_XIH, R_D = REC.u_s, REC.phi, REC.h, REC.xi_h, REC.disturbance
R_DELTA, R_E, R_EDOT, R_MARGIN = REC.delta, REC.e_pre, REC.e_dot_pre, REC.min_margin
R_TRIG, R_REASONS, R_STATUS, R_VREF = REC.triggered, REC.reasons, REC.qp_status, REC.v_ref
R_BACKUP = REC.qp_backup
N_REC = REC.size

#: The controller's memory between samples: the state at the last event (x_A..x_U and
#: xbar_H), h of eq14, the applied xi = (u_A, phi_A, u_B, phi_B), the estimator reset's
#: pending xbar_H and h, the HDV's true derivative, and v_ref_A, v_ref_B at the current sample.
MEM = Layout(("xev", 16), ("xbev", 4), ("h", 4), ("xi", 4), ("xbn", 4), ("hn", 4),
             ("xdh", 4), ("vref", 2))
M_XEV, M_XBEV, M_H, M_XI, M_XBN, M_HN = MEM.xev, MEM.xbev, MEM.h, MEM.xi, MEM.xbn, MEM.hn
M_XDH, M_VREF = MEM.xdh, MEM.vref
N_MEM = MEM.size

#: The controller's float constants (``Consts.f``; :func:`_controller_params` fills them).
FPRM = Layout("wheelbase", "lane_width", "sigma", "v_desired", "c3", "u_min", "inner_dt", "ts",
              "k_y", "k_theta", "noise", "lane_y", "phi_lo", "phi_hi",
              ("w", 4), ("nu", 4), ("s_a", 4), ("s_b", 4), ("s_h", 4), ("s_u", 4))
F_LW, F_L, F_SIGMA, F_VD, F_C3 = (FPRM.wheelbase, FPRM.lane_width, FPRM.sigma, FPRM.v_desired,
                                  FPRM.c3)
F_UMIN, F_DT, F_TS, F_KY, F_KTH = FPRM.u_min, FPRM.inner_dt, FPRM.ts, FPRM.k_y, FPRM.k_theta
F_NOISE, F_LANEY, F_PLO, F_PHI = FPRM.noise, FPRM.lane_y, FPRM.phi_lo, FPRM.phi_hi
F_W, F_NU, F_SA, F_SB, F_SH, F_SU = FPRM.w, FPRM.nu, FPRM.s_a, FPRM.s_b, FPRM.s_h, FPRM.s_u
N_F = FPRM.size
#: The controller's int constants (``Consts.j``): counts, option codes and flags.
JPRM = Layout("n_samples", "inner_steps", "mode", "h_increment", "paper_heading", "exact_lg",
              "both_channels", "stop_on_completion", "fallback", "drivable", "n_cbf",
              "init_match", "lookahead")
J_K, J_M, J_MODE, J_HUPD, J_PAPER = (JPRM.n_samples, JPRM.inner_steps, JPRM.mode,
                                     JPRM.h_increment, JPRM.paper_heading)
J_EXACT, J_BOTH, J_STOPC, J_FALLBACK = (JPRM.exact_lg, JPRM.both_channels,
                                        JPRM.stop_on_completion, JPRM.fallback)
J_DRIVABLE, J_NCBF, J_INIT_MATCH, J_LOOKAHEAD = (JPRM.drivable, JPRM.n_cbf, JPRM.init_match,
                                                 JPRM.lookahead)
N_J = JPRM.size
MODES = {"event": 0, "every_sample": 1, "never": 2}

#: The kernel's buffers as named bundles (numba takes namedtuples of arrays):
#: the controller's constants (float ``f`` and int ``j`` params, offsets ``F_*``/``J_*``; eq19's
#: constraint ``spec``, bound params ``bprm``, box half-widths ``half``, uncertain ``cols``,
#: and each QP row's slack column at each backup level ``slack``, :func:`backup_slack_columns`),
Consts = namedtuple("Consts", ["f", "j", "spec", "bprm", "half", "cols", "slack"])
#: the run's state, inputs and outputs (plant state ``y``, controller memory ``mem`` at offsets
#: ``M_*``, per-sample record ``rec`` at ``R_*``, HDV ``draws`` and ``dist``, the grid and its
#: signals as :class:`edsr.integrate.Record` has them, grid points so far ``n_grid``),
Loop = namedtuple("Loop", ["y", "mem", "rec", "draws", "dist", "grid", "sig", "n_grid"])
#: per-sample scratch (eq19 ``rows``, the QP's ``G``, ``hq``, its solution ``z``, the box
#: ``centre``, held compensation ``comp``, the plant's held inputs and RK4 ``work``, and the
#: backup QP's rows ``Gb``, ``hb``),
Scratch = namedtuple("Scratch", ["rows", "G", "hq", "z", "centre", "comp", "held", "work",
                                 "Gb", "hb"])
#: and the in-loop Goldfarb-Idnani solver's factor and workspace.
Solver = namedtuple("Solver", ["J0", "z0", "work", "active", "aux", "z_full", "lb", "ub"])
#: The in-loop samples with an ``infeasible`` verdict that the loop could not prove itself
#: (:func:`_proved_in_loop`), kept for :func:`_check_logged` (up to :data:`VERDICT_LOG` of
#: them between compiled calls): sample ``k``, the ``status`` of eq20 and of backup levels 1
#: and 2 (:data:`STATUS_CODES` indices; -1 a level not solved, :data:`PROVED` an infeasible
#: verdict proved in the loop), eq20's rows ``G``, ``h`` at that sample, the count ``n``,
#: the multipliers' scratch ``y`` and ``prove`` (1: prove in the loop, 0: leave every
#: infeasible verdict to Python, :data:`PROVE_IN_LOOP`).
VerdictLog = namedtuple("VerdictLog", ["k", "status", "G", "h", "n", "y", "prove"])
#: Samples logged before the compiled loop returns to have them checked.
VERDICT_LOG = 8
#: A logged status: infeasible, and proved so in the loop by the solver's own Farkas
#: combination (:func:`edsr.qp.goldfarb_idnani.gi_farkas_rows`) passing
#: :func:`edsr.qp.checks.farkas_float`.
PROVED = -2
#: Whether the loop proves its infeasible verdicts itself (True) or hands every one to
#: Python's :func:`edsr.qp.checks.wrongly_infeasible` (False; the tests' way to exercise that
#: path on runs whose verdicts the loop would prove). Same statuses either way.
PROVE_IN_LOOP = True
FALLBACKS = {"terminate": 0, "hold": 1, "brake": 2, "backup": 3}
FALLBACK_BACKUP = FALLBACKS["backup"]
#: :data:`edsr.trajectory.BACKUP_LABELS` index recorded when no backup level was usable.
BACKUP_HELD = BACKUP_LABELS.index("held")
#: ... and when a level's verdict was contradicted (:func:`edsr.qp.checks.checked_solve`).
BACKUP_HELD_MISREPORTED = BACKUP_LABELS.index("held_misreported")


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class FastRun:
    """Everything :func:`simulate_fast` produced, ready for :func:`edsr.simulator.build`."""

    grid: np.ndarray        # (N, N_Y): :data:`edsr.integrate.STATE`
    sig: np.ndarray         # (N, N_SIG): :data:`edsr.integrate.SIG`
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


def backup_slack_columns(scenario: Scenario) -> np.ndarray:
    """(3, rows): the slack's column of every row of the vertex-form QP at backup level 1 and 2
    (row 0 unused), in :func:`_prepare`'s order (each CBF row's vertex rows, then the CLF
    rows): -1 where :func:`edsr.safety_qp.backup_softens`, else 0, as
    :func:`edsr.safety_qp.soft_problem` writes it."""
    cols, n_rows = qp_layout(scenario)
    exact = scenario.cbf.lg_sign == "exact"
    out = np.zeros((3, n_rows))
    row = 0
    for r, name in enumerate(cbf.constraint_names(scenario)):
        n = 2 ** int((cols[r] >= 0).sum()) if exact else 1
        for level in (1, 2):
            if backup_softens(name, level):
                out[level, row:row + n] = -1.0
        row += n
    return out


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
    f[F_SU:F_SU + 4] = sc.trigger.s_U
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
    j[J_INIT_MATCH] = sc.estimator.init == "match"
    j[J_LOOKAHEAD] = sc.trigger.lookahead
    return f, j



@njit(inline=True)
def _hdv_inputs(k: int, y: np.ndarray, draws: np.ndarray, f: np.ndarray, j: np.ndarray,
                out: np.ndarray) -> None:
    if j[J_DRIVABLE] == 1:
        # HdvDriver.inputs, drivable policy; draws[k] holds the literal (u_rand, phi_rand)
        out[0] = draws[k, 0]
        out[1] = drivable_steer(y[Y_Y_H], y[Y_THETA_H], draws[k, 1], f[F_KY], f[F_KTH], f[F_NOISE],
                                f[F_LANEY], f[F_PLO], f[F_PHI])
    else:
        out[0], out[1] = draws[k, 0], draws[k, 1]


@njit
def _lookahead_mask(y: np.ndarray, mem: np.ndarray, e: np.ndarray, ed: np.ndarray,
                    f: np.ndarray, fa0: float, fa1: float, fa2: float, fa3: float) -> int:
    """eq21 one sample ahead (``trigger.lookahead``): :func:`edsr.trigger.lookahead_bits`
    over the components, as :func:`edsr.trigger.lookahead_reasons`."""
    ts, lw = f[F_TS], f[F_LW]
    ra = unicycle_rates(y[Y_V_A], y[Y_THETA_A], mem[M_XI], mem[M_XI + 1], lw)
    rb = unicycle_rates(y[Y_V_B], y[Y_THETA_B], mem[M_XI + 2], mem[M_XI + 3], lw)
    ru = unicycle_rates(y[Y_V_U], y[Y_THETA_U], 0.0, 0.0, lw)
    rh = (fa0, fa1, fa2, fa3)
    mask = 0
    for q in range(4):
        drift = e_dot_rate(ed[0], ed[1], ed[2], ed[3], y[Y_V_H], y[Y_THETA_H], q)
        moved = (y[Y_X_A + q] - mem[M_XEV + q], y[Y_X_B + q] - mem[M_XEV + 4 + q],
                 y[Y_X_XBAR + q] - mem[M_XBEV + q], y[Y_X_U + q] - mem[M_XEV + 12 + q])
        bounds = (f[F_W + q], f[F_NU + q], f[F_SA + q], f[F_SB + q], f[F_SH + q], f[F_SU + q])
        mask |= lookahead_bits(e[q], ed[q], drift, moved, (ra[q], rb[q], rh[q], ru[q]), ts,
                               bounds)
    return mask


@njit
def _prepare(k: int, lp: Any, c: Any, s: Any) -> int:
    """Sample k up to the QP: returns C_COMPLETED, C_HOLD or C_SOLVE (s.G, s.hq filled)."""
    y, mem, rec, draws, dist = lp.y, lp.mem, lp.rec, lp.draws, lp.dist
    f, j, spec, bprm, half, cols = c.f, c.j, c.spec, c.bprm, c.half, c.cols
    rows, G, hq, centre = s.rows, s.G, s.hq, s.centre
    if j[J_STOPC] == 1 and lane_change_complete(k, y[Y_Y_B], f[F_L], f[F_SIGMA]):
        return C_COMPLETED
    lw = f[F_LW]
    xih = rec[k, R_XIH:R_XIH + 2]
    _hdv_inputs(k, y, draws, f, j, xih)
    d = rec[k, R_D:R_D + 4]
    for q in range(4):
        d[q] = dist[k, q]
    # true HDV derivative (hdv_rates)
    xdh = mem[M_XDH:M_XDH + 4]
    xdh[0], xdh[1], xdh[2], xdh[3] = hdv_rates_of(y[Y_V_H], y[Y_THETA_H], xih[0], xih[1], d[0],
                                                  d[1], d[2], d[3], lw)
    # e, e_dot (estimator.errors) with f_a of eq14
    h = mem[M_H:M_H + 4]
    paper = j[J_PAPER] == 1
    fa0, fa1, fa2, fa3 = adaptive_rates_of(y[Y_V_XBAR], y[Y_THETA_XBAR], h[0], h[1], h[2], h[3],
                                           lw, paper)
    e = rec[k, R_E:R_E + 4]
    ed = rec[k, R_EDOT:R_EDOT + 4]
    for q in range(4):
        e[q] = y[Y_X_H + q] - y[Y_X_XBAR + q]
    ed[0], ed[1], ed[2], ed[3] = xdh[0] - fa0, xdh[1] - fa1, xdh[2] - fa2, xdh[3] - fa3
    # trigger (eq21)
    mask = 0
    mode = j[J_MODE]
    if k == 0:
        mask = 1
    elif mode == 1:
        mask = 2
    elif mode == 0 and j[J_LOOKAHEAD] == 1:
        mask = _lookahead_mask(y, mem, e, ed, f, fa0, fa1, fa2, fa3)
    elif mode == 0:
        for q in range(4):
            mask |= eq21_bits(e[q], ed[q], y[Y_X_A + q] - mem[M_XEV + q],
                              y[Y_X_B + q] - mem[M_XEV + 4 + q],
                              y[Y_X_XBAR + q] - mem[M_XBEV + q], f[F_W + q], f[F_NU + q],
                              f[F_SA + q], f[F_SB + q], f[F_SH + q])
    rec[k, R_REASONS] = mask
    rec[k, R_TRIG] = 1.0 if mask else 0.0
    rec[k, R_BACKUP] = 0.0
    if mask == 0:
        return C_HOLD
    # estimator reset (eq13)
    xbn = mem[M_XBN:M_XBN + 4]
    hn = mem[M_HN:M_HN + 4]
    for q in range(4):
        xbn[q] = y[Y_X_H + q]
    if k == 0 and j[J_INIT_MATCH] == 0:
        hn[:] = 0.0   # Section IV: h(t0) = 0
    else:
        fn0, fn1, fn2, fn3 = adaptive_rates_of(y[Y_V_H], y[Y_THETA_H], 0.0, 0.0, 0.0, 0.0, lw,
                                               paper)
        inc = j[J_HUPD] == 1 and k > 0   # at t0 (estimator.init = "match"): the match
        hn[0] = h_after_event(h[0], xdh[0], fa0, fn0, inc)
        hn[1] = h_after_event(h[1], xdh[1], fa1, fn1, inc)
        hn[2] = h_after_event(h[2], xdh[2], fa2, fn2, inc)
        hn[3] = h_after_event(h[3], xdh[3], fa3, fn3, inc)
    # robust rows of eq19 at the box centred on (x_A, x_B, xbar_H, x_U)
    for q in range(16):
        centre[q] = y[Y_X_A + q]
    for q in range(4):
        centre[8 + q] = xbn[q]
        centre[16 + q] = 0.0
    nc = spec.shape[0]
    rows_kernel(centre, half, hn, bprm, spec, rows[:, 0], rows[:, 1], rows[:, 2:6],
                rows[:, 6:10])
    # vertex-form QP rows
    G[:, :] = 0.0
    row = 0
    exact = j[J_EXACT] == 1
    picks = previous_picks((mem[M_XI], mem[M_XI + 1], mem[M_XI + 2], mem[M_XI + 3]))
    for r in range(nc):
        gmin = (rows[r, 2], rows[r, 3], rows[r, 4], rows[r, 5])
        gmax = (rows[r, 6], rows[r, 7], rows[r, 8], rows[r, 9])
        if not exact:  # lg_sign = 'previous': one row per constraint, the same picks for all
            G[row, 0], G[row, 1], G[row, 2], G[row, 3], hq[row] = vertex_row(
                rows[r, 1], gmin, gmax, picks)
            row += 1
            continue
        npc = 0
        while npc < 4 and cols[r, npc] >= 0:
            npc += 1
        for choice in range(1 << npc):
            inert = False
            picks = 0
            for b in range(npc):
                if (choice >> b) & 1:
                    col = cols[r, b]
                    if not rows[r, 6 + col] - rows[r, 2 + col] > 0.0:
                        inert = True
                    picks |= 1 << col
            if inert:   # the fixed shape's stand-in for a vertex the reference does not write
                for q in range(4):
                    G[row, q] = 0.0
                hq[row] = 1.0
            else:
                G[row, 0], G[row, 1], G[row, 2], G[row, 3], hq[row] = vertex_row(
                    rows[r, 1], gmin, gmax, picks)
            row += 1
    # CLF rows (eq16), as clf.clf_rows
    vd, l, c3 = f[F_VD], f[F_L], f[F_C3]
    for jj in range(4):
        kk = 1 if jj == 0 or jj == 2 else 0
        base = 4 * kk
        if jj < 2:
            V, lf, lg_own, lg_other = clf_speed_terms(y[base + 3], vd)
            own, other = 2 * kk, 2 * kk + 1
        else:
            V, lf, lg_other, lg_own = clf_lane_terms(y[base + 1], y[base + 2], y[base + 3], l)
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
def _held_of(rec_row: np.ndarray, t_k: float, held: np.ndarray) -> None:
    """The plant's held inputs (:mod:`edsr.integrate`'s ``held`` layout) of a sample record."""
    held[H_USA], held[H_PHIA] = rec_row[R_US], rec_row[R_PHI]
    held[H_USB], held[H_PHIB] = rec_row[R_US + 1], rec_row[R_PHI + 1]
    for q in range(2):
        held[H_XIH + q] = rec_row[R_XIH + q]
        held[H_VREF + q] = rec_row[R_VREF + q]
    for q in range(4):
        held[H_D + q] = rec_row[R_D + q]
        held[H_H + q] = rec_row[R_H + q]
    held[H_TK] = t_k


@njit
def _advance(k: int, outcome: int, lp: Any, c: Any, s: Any, plant: Any) -> int:
    """Finish sample k (``outcome``: -2 no QP, -1 QP unusable, 1 usable with solution s.z),
    integrate it, and prepare sample k+1. Returns the code of what happens next."""
    y, mem, rec, n_grid = lp.y, lp.mem, lp.rec, lp.n_grid
    f, j, spec = c.f, c.j, c.spec
    rows, z, comp, held = s.rows, s.z, s.comp, s.held
    pprm, piprm = plant.prm, plant.iprm
    xi = mem[M_XI:M_XI + 4]
    if outcome != -2:
        if outcome == 1:
            for q in range(4):
                xi[q] = z[q]
                rec[k, R_DELTA + q] = z[4 + q]
        else:
            rec[k, R_DELTA:R_DELTA + 4] = math.nan
            if j[J_FALLBACK] == 2:
                xi[0], xi[1], xi[2], xi[3] = f[F_UMIN], 0.0, f[F_UMIN], 0.0
        # eq19 margin at the applied input (safety_qp.eq19_margin), min over rows
        m = math.nan
        xiq = (xi[0], xi[1], xi[2], xi[3])
        for r in range(spec.shape[0]):
            val = eq19_margin(rows[r, 1], (rows[r, 2], rows[r, 3], rows[r, 4], rows[r, 5]),
                              (rows[r, 6], rows[r, 7], rows[r, 8], rows[r, 9]), xiq)
            if r == 0 or val < m:
                m = val
        rec[k, R_MARGIN] = m
        for q in range(16):
            mem[M_XEV + q] = y[Y_X_A + q]
        for q in range(4):
            mem[M_XBEV + q] = mem[M_XBN + q]
            mem[M_H + q] = mem[M_HN + q]
        stop = outcome != 1 and j[J_FALLBACK] == 0
        if not stop:
            for q in range(4):
                y[Y_X_XBAR + q] = mem[M_XBEV + q]
    else:
        stop = False
        rec[k, R_DELTA:R_DELTA + 4] = math.nan
        rec[k, R_MARGIN] = math.nan
    rec[k, R_US], rec[k, R_US + 1] = xi[0], xi[2]
    rec[k, R_PHI], rec[k, R_PHI + 1] = xi[1], xi[3]
    for q in range(4):
        rec[k, R_H + q] = mem[M_H + q]
    rec[k, R_VREF], rec[k, R_VREF + 1] = mem[M_VREF], mem[M_VREF + 1]
    if stop:
        return C_STOP
    _held_of(rec[k], k * f[F_TS], held)
    t_k = k * f[F_TS]
    use_held = piprm[I_HOLD_COMP] == 1
    if use_held:
        vd = f[F_VD]
        if piprm[I_COMPENSATES] == 1:
            if piprm[I_REFMODEL] == 1:   # eps against v_ref(t_k)
                ea, eb = y[Y_V_A] - mem[M_VREF], y[Y_V_B] - mem[M_VREF + 1]
            else:
                ea, eb = y[Y_V_A] - vd, y[Y_V_B] - vd
            comp[0] = gamma_hat(t_k, ea, y[Y_RHO_A], pprm[P_CA], pprm[P_BLA])
            comp[1] = gamma_hat(t_k, eb, y[Y_RHO_B], pprm[P_CB], pprm[P_BLB])
            comp[2] = rho_hat_rate(ea, pprm[P_ALA], pprm[P_DRA])
            comp[3] = rho_hat_rate(eb, pprm[P_ALB], pprm[P_DRB])
        else:
            comp[:] = 0.0
    n0 = n_grid[0]
    M = j[J_M]
    fill_time_rows(k, f[F_TS], f[F_DT], M, plant)
    done = integrate_sample(y, f[F_DT], M, held, comp, use_held, plant, lp, n0, s.work)
    if done < M:
        n_grid[0] = n0 + done + 1
        return C_DIVERGED
    n_grid[0] = n0 + M
    # the reference model over the sample: v_ref' = u^s held (exact)
    mem[M_VREF] = reference_speed(mem[M_VREF], xi[0], M * f[F_DT])
    mem[M_VREF + 1] = reference_speed(mem[M_VREF + 1], xi[2], M * f[F_DT])
    if k + 1 >= j[J_K]:
        return C_HORIZON
    return _prepare(k + 1, lp, c, s)


@njit(inline=True)
def _backup_rows(level: int, G: np.ndarray, hq: np.ndarray, slack: np.ndarray, Gb: np.ndarray,
                 hb: np.ndarray) -> None:
    """The rows of backup level ``level`` (``qp.on_infeasible = "backup"``) on 9 variables, as
    :func:`edsr.safety_qp.soft_problem`: eq20's rows plus the slack's column
    (:func:`backup_slack_columns`)."""
    for r in range(G.shape[0]):
        for q in range(G.shape[1]):
            Gb[r, q] = G[r, q]
        Gb[r, G.shape[1]] = slack[level, r]
        hb[r] = hq[r]


@njit
def _gi_status(gi: Any, G: np.ndarray, hq: np.ndarray) -> int:
    """One in-loop solve of rows (G, hq): the :data:`STATUS_CODES` index (solution in
    gi.z_full); S_INVALID for a non-finite row, as the backends' input check."""
    for r in range(G.shape[0]):
        if not math.isfinite(hq[r]):
            return S_INVALID
        for q in range(G.shape[1]):
            if not math.isfinite(G[r, q]):
                return S_INVALID
    st = gi_solve(gi.J0, gi.z0, G, hq, gi.lb, gi.ub, gi.z_full, gi.work, gi.active, gi.aux)
    return (S_OPTIMAL if st == GI_OPTIMAL else S_INFEASIBLE if st == GI_INFEASIBLE else
            S_MAX_ITER if st == GI_MAX_ITER else S_NUMERICAL)


@njit
def _proved_in_loop(st: int, gi: Any, G: np.ndarray, hq: np.ndarray, log: Any) -> int:
    """``st``, or :data:`PROVED` for an infeasible verdict whose Farkas combination from the
    solver (:func:`edsr.qp.goldfarb_idnani.gi_farkas_rows`) passes the float check
    :func:`edsr.qp.checks.farkas_float`: then no feasible point exists to refute it."""
    if st != S_INFEASIBLE or log.prove[0] == 0:
        return st
    y = log.y[:G.shape[0]]
    gi_farkas_rows(G.shape[0], gi.work, gi.active, gi.aux, y)
    return PROVED if farkas_float(G, hq, y, gi.lb, gi.ub, FARKAS_GAP) else st


@njit
def _run_samples(k: int, code: int, k_end: int, gi: Any, gib: Any, lp: Any, c: Any, s: Any,
                 plant: Any, log: Any, out: np.ndarray) -> None:
    """Samples k, k+1, ... up to ``k_end`` with the QP solved in the loop by
    :func:`edsr.qp.goldfarb_idnani.gi_solve` (``gi``: :class:`Solver`; ``gib`` the backup
    QP's, 9 variables): no Python between samples.

    ``code`` is what :func:`_prepare` returned for sample k. On return out[0] is the code of
    what happens next and out[1] the next sample index (C_COMPLETED at sample out[1]; a
    prepared sample out[1] when the run reached ``k_end``; C_STOP, C_DIVERGED or C_HORIZON
    after sample out[1] - 1). Every unusable eq20 verdict is logged in ``log``
    (:data:`VerdictLog`); the call returns early, at a prepared sample, when the log is full.
    """
    G, hq, z, rec = s.G, s.hq, s.z, lp.rec
    while True:
        if code == C_COMPLETED or k >= k_end or log.n[0] == VERDICT_LOG:
            break
        outcome = -2
        if code == C_SOLVE:
            st = _gi_status(gi, G, hq)
            rec[k, R_STATUS] = st
            outcome = 1 if st == S_OPTIMAL else -1
            if outcome == -1:
                i = log.n[0]
                log.k[i] = k
                log.status[i, 0] = _proved_in_loop(st, gi, G, hq, log)
                log.status[i, 1], log.status[i, 2] = -1, -1
            if outcome == -1 and c.j[J_FALLBACK] == FALLBACK_BACKUP:
                rec[k, R_BACKUP] = BACKUP_HELD
                for level in range(1, 3):
                    _backup_rows(level, G, hq, c.slack, s.Gb, s.hb)
                    stb = _gi_status(gib, s.Gb, s.hb)
                    log.status[log.n[0], level] = _proved_in_loop(stb, gib, s.Gb, s.hb, log)
                    if stb == S_OPTIMAL:
                        rec[k, R_BACKUP] = level
                        outcome = 2
                        break
            if outcome != 1 and (log.status[log.n[0], 0] == S_INFEASIBLE
                                 or log.status[log.n[0], 1] == S_INFEASIBLE
                                 or log.status[log.n[0], 2] == S_INFEASIBLE):
                i = log.n[0]    # a verdict the loop did not prove: Python checks it
                log.G[i, :, :] = G
                log.h[i, :] = hq
                log.n[0] = i + 1
            if outcome >= 1:
                zs = gi.z_full if outcome == 1 else gib.z_full
                for i in range(8):
                    z[i] = zs[i]
                outcome = 1
        code = _advance(k, outcome, lp, c, s, plant)
        k += 1
        if code == C_STOP or code == C_DIVERGED or code == C_HORIZON:
            break
    out[0], out[1] = code, k


def new_buffers(n_samples: int, inner_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A run's record (K + 1, N_REC) (status :data:`HELD` until a QP is solved, the rest 0)
    and its grid (K M + 1, N_Y) and signal (K M + 1, N_SIG) buffers (uninitialised): the
    kernel writes every column of every sample and grid point it reaches
    (``tests/test_layout.py`` fills them with a sentinel to check that)."""
    rec = np.zeros((n_samples + 1, N_REC))
    rec[:, R_STATUS] = HELD
    n = n_samples * inner_steps + 1
    return rec, np.empty((n, N_Y)), np.empty((n, N_SIG))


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
    P, q, lb, ub = eq20_cost_and_box(sc)
    plant = make_plant(sc, compensates)
    draws, dist = _hdv_tables(sc, seed)
    y = np.array([*x0.ravel(), *veh.H, *sc.compensator.rho0], dtype=float)
    mem = np.zeros(N_MEM)
    mem[M_XEV:M_XEV + 16] = x0.ravel()
    mem[M_XBEV:M_XBEV + 4] = x0[2]
    mem[M_VREF], mem[M_VREF + 1] = x0[0, 3], x0[1, 3]
    rec, grid, sig = new_buffers(K, M)
    solve_s = np.zeros(K + 1)
    lp = Loop(y, mem, rec, draws, dist, grid, sig, np.zeros(1, dtype=np.int64))
    c = Consts(f, j, spec, bprm, half, cols, backup_slack_columns(sc))
    s = Scratch(np.zeros((spec.shape[0], 10)), np.zeros((n_rows, 8)), np.zeros(n_rows),
                np.zeros(8), np.zeros(cbf.N_R), np.zeros(4), np.zeros(N_HELD),
                np.zeros((5, N_WORK)), np.zeros((n_rows, 9)), np.zeros(n_rows))
    problem = QpProblem(P=P, q=q, G=s.G, h=s.hq, lb=lb, ub=ub)
    # eq20 plus the soft rows' slack t (safety_qp.soft_problem); its rows are written per level
    backup_problem = dataclasses.replace(
        soft_problem(problem, np.zeros(n_rows, dtype=bool)), G=s.Gb, h=s.hb)
    Pb, qb, lbb, ubb = backup_problem.P, backup_problem.q, backup_problem.lb, backup_problem.ub
    termination, t_complete = Termination.HORIZON, None

    def window(k0: int, k1: int) -> FastRun:
        return FastRun(grid=lp.grid[k0 * M:k1 * M], sig=lp.sig[k0 * M:k1 * M], rec=rec[k0:k1],
                       solve_s=solve_s[k0:k1], termination=Termination.STOPPED, t_complete=None)

    code = _prepare(0, lp, c, s)
    k = 0
    if isinstance(backend, GoldfarbIdnaniBackend):
        # the QP solved inside the compiled loop: one call per run (or per STOP_POLL_SAMPLES
        # samples when a recorder may ask to stop); solve_s is not timed per solve (NaN)
        J0, z0 = np.empty((8, 8)), np.empty(8)
        if gi_factor(P, q, J0, z0) != GI_OPTIMAL:
            raise ValueError("eq20's P is not positive definite; see [qp] steer_weight")
        gi = Solver(J0, z0, *gi_workspace(8, s.G.shape[0]), np.empty(8), lb, ub)
        J0b, z0b = np.empty((9, 9)), np.empty(9)
        if gi_factor(Pb, qb, J0b, z0b) != GI_OPTIMAL:
            raise ValueError("the backup QP's P is not positive definite; see [qp] steer_weight")
        gib = Solver(J0b, z0b, *gi_workspace(9, s.G.shape[0]), np.empty(9), lbb, ubb)
        out = np.zeros(2, dtype=np.int64)
        n_rows = s.G.shape[0]
        log = VerdictLog(np.zeros(VERDICT_LOG, dtype=np.int64),
                         np.zeros((VERDICT_LOG, 3), dtype=np.int64),
                         np.zeros((VERDICT_LOG, n_rows, 8)), np.zeros((VERDICT_LOG, n_rows)),
                         np.zeros(1, dtype=np.int64), np.zeros(n_rows),
                         np.array([int(PROVE_IN_LOOP)], dtype=np.int64))
        ends = {C_STOP: Termination.QP_INFEASIBLE, C_DIVERGED: Termination.DIVERGED,
                C_HORIZON: Termination.HORIZON}
        while True:
            if code == C_COMPLETED:
                termination, t_complete = Termination.COMPLETED, k * sc.sim.ts_s
                break
            if code in ends:
                termination = ends[code]
                break
            if progress is not None:
                progress(k, window)
            if stop_requested is not None and stop_requested():
                termination = Termination.STOPPED
                break
            k_end = (K + 1 if stop_requested is None and progress is None
                     else k + STOP_POLL_SAMPLES)
            _run_samples(k, code, k_end, gi, gib, lp, c, s, plant, log, out)
            _check_logged(log, problem, backup_problem, c.slack, rec)
            code, k_next = int(out[0]), int(out[1])
            solve_s[k:k_next][rec[k:k_next, R_STATUS] != HELD] = math.nan
            k = k_next
        return _finish(sc, lp, s, plant, solve_s, k, termination, t_complete)
    status_index = {st: i for i, st in enumerate(STATUS_CODES)}
    while True:
        if code == C_COMPLETED:
            termination, t_complete = Termination.COMPLETED, k * sc.sim.ts_s
            break
        if progress is not None:
            progress(k, window)
        if stop_requested is not None and stop_requested():
            termination = Termination.STOPPED
            break
        outcome = -2
        if code == C_SOLVE:
            res = checked_solve(backend, problem)
            rec[k, R_STATUS] = status_index[res.status]
            solve_s[k] = res.solve_s
            if not res.status.usable and sc.qp.on_infeasible == "backup":
                rec[k, R_BACKUP] = BACKUP_HELD
                for level in (1, 2):
                    _backup_rows(level, s.G, s.hq, c.slack, s.Gb, s.hb)
                    res = checked_solve(backend, backup_problem)
                    solve_s[k] += res.solve_s
                    if res.status.usable:
                        rec[k, R_BACKUP] = level
                        break
                    if res.status.misreported:
                        rec[k, R_BACKUP] = BACKUP_HELD_MISREPORTED
            if res.status.usable:
                s.z[:] = res.z[:8]
                outcome = 1
            else:
                outcome = -1
        code = _advance(k, outcome, lp, c, s, plant)
        k += 1
        if code == C_STOP:
            termination = Termination.QP_INFEASIBLE
            break
        if code == C_DIVERGED:
            termination = Termination.DIVERGED
            break
        if code == C_HORIZON:
            break
    return _finish(sc, lp, s, plant, solve_s, k, termination, t_complete)


def _check_logged(log: Any, problem: QpProblem, backup_problem: QpProblem, slack: np.ndarray,
                  rec: np.ndarray) -> None:
    """The in-loop verdicts of ``log`` re-checked as :func:`edsr.qp.checks.checked_solve`
    checks every Python-level solve, then the log emptied: an ``infeasible`` eq20 (or backup
    level) that :func:`edsr.qp.checks.wrongly_infeasible` contradicts is recorded as
    ``misreported_infeasible`` (``qp_backup = held_misreported`` when no level was usable).

    The trajectory does not change: a misreported and an infeasible verdict are both unusable,
    so the loop did the same with either. The in-loop ``optimal`` solutions are not re-checked
    per solve (the run's ``qp_solutions_valid`` judges each applied input against its rows).
    """
    for i in range(int(log.n[0])):
        k = int(log.k[i])
        G, h = log.G[i].copy(), log.h[i].copy()
        if log.status[i, 0] == S_INFEASIBLE and wrongly_infeasible(
                dataclasses.replace(problem, G=G, h=h)):
            rec[k, R_STATUS] = S_MISREPORTED_INFEASIBLE
        misreported = False
        for level in (1, 2):
            if log.status[i, level] != S_INFEASIBLE:
                continue
            Gb, hb = np.empty_like(backup_problem.G), np.empty_like(backup_problem.h)
            _backup_rows(level, G, h, slack, Gb, hb)
            if wrongly_infeasible(dataclasses.replace(backup_problem, G=Gb, h=hb)):
                misreported = True
        if misreported and rec[k, R_BACKUP] == BACKUP_HELD:
            rec[k, R_BACKUP] = BACKUP_HELD_MISREPORTED
    log.n[0] = 0


def _finish(sc: Scenario, lp: Any, s: Any, plant: Any, solve_s: np.ndarray, k: int,
            termination: str, t_complete: float | None) -> FastRun:
    """The FastRun, with the end state appended to the grid (unless the run diverged).

    The end point's signals use the inputs of the last recorded sample, as at every other
    grid point. A gamma_hat held over Ts is the last one applied (``s.comp``: a run stopped by
    an infeasible QP applies nothing over its stopping sample), as on the reference kernel.
    """
    grid, sig, y, rec = lp.grid, lp.sig, lp.y, lp.rec
    n = int(lp.n_grid[0])
    if termination != Termination.DIVERGED or n == 0:
        grid[n] = y
        use_held = plant.iprm[I_HOLD_COMP] == 1
        held = np.zeros(N_HELD)
        if k:
            _held_of(rec[k - 1], (k - 1) * sc.sim.ts_s, held)
        M = sc.sim.inner_steps
        t_n = (n // M) * sc.sim.ts_s + (n % M) * sc.sim.inner_dt_s  # as the time table's
        point_signals(y, t_n, held, s.comp, use_held, plant, sig[n], s.work)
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
_REASON_TEXT = tuple(",".join(reason_names(mask)) for mask in range(2 ** len(REASON_BITS)))
_STATUS_OR_HELD = {HELD: "held", **{i: s.value for i, s in enumerate(STATUS_CODES)}}


#: How each :data:`edsr.trajectory.SAMPLE_LABELS` entry is read from its record code column.
LABEL_DECODERS: dict[str, Callable[[np.ndarray], Any]] = {
    "triggered": lambda col: col > 0,
    "reasons": reasons_texts,
    "qp_status": status_texts,
    "qp_backup": lambda col: tuple(BACKUP_LABELS[int(v)] for v in col.tolist()),
}


def sample_arrays(run: FastRun) -> dict[str, Any]:
    """Every per-sample signal of a run's record, by the names of
    :data:`edsr.trajectory.SAMPLE_SIGNALS` and ``SAMPLE_LABELS`` (what
    :func:`edsr.simulator.build` takes), read at the :data:`REC` offsets: ``solve_s`` from the
    run's timings, the rest from its record (``sample_t`` is left to ``build``)."""
    rec = run.rec
    out: dict[str, Any] = {"solve_s": run.solve_s.copy()}
    for name, shape in SAMPLE_SIGNALS:
        if name not in UNRECORDED:
            out[name] = rec[:, REC.slice(name)].copy().reshape(rec.shape[0], *shape)
    for name in SAMPLE_LABELS:
        out[name] = LABEL_DECODERS[name](rec[:, REC.offset(name)])
    return out
