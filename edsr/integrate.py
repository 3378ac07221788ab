"""Compiled plant integration between samples: eq1 for A, B, H, U, eq14 for xbar_H, eq25 for rho.

The same closed-loop right-hand side and RK4/Euler steps as :mod:`edsr.simulator`'s readable
Python loop (``sim.kernel = "reference"``), written over float arrays and compiled by numba
(:mod:`edsr.jit`) so that one sample's ``inner_steps`` steps cost no Python overhead. Every
floating-point operation is done in the reference's order and with the same libm calls, so
given the same held inputs both kernels produce bit-identical states
(``tests/test_fast_integrate.py``).

What varies only with time (the attack gamma_i(t) of eq5/eq30, exp(-c_i t^2) of eq24) is
tabulated per scenario at every stage time, as runs reach it (:func:`time_table`, kept across
runs). U keeps its heading and speed (eq1 without input: its heading and speed rows are 0), so
its velocity is formed once per sample.

Every formula is the model module's, compiled and inlined here; this module only lays them out
over the state vector: :func:`edsr.dynamics.unicycle_rates` (eq1),
:func:`edsr.hdv.hdv_rates_of` (the HDV's truth), :func:`edsr.estimator.adaptive_rates_of`
(eq14), :func:`edsr.compensator.applied_input` (eq23), :func:`edsr.compensator.gamma_hat_of`
(eq24), :func:`edsr.compensator.rho_hat_rate` (eq25), :func:`edsr.attacks.eq5_gamma` and
:func:`edsr.attacks.eq30_eta` (eq5, eq30), :func:`edsr.numerics.diverged_state`.

Every flat array is an :class:`edsr.layout.Layout` declared below, its offsets bound as module
constants (numba compiles them in): the state ``y`` (:data:`STATE`, 22,): [A(4), B(4), H(4),
U(4), xbar_H(4), rho_A, rho_B]; the grid signals ``sig`` (:data:`SIG`, derived from
:data:`edsr.trajectory.GRID_SIGNALS`); the held inputs (:data:`HELD`, 17,); the plant
parameters (:data:`PRM`, :data:`IPRM`; :func:`plant_params` fills them).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np

from .attacks import eq5_gamma, eq30_eta
from .compensator import (
    applied_input,
    eq24_decay,
    gamma_hat_of,
    reference_speed,
    rho_hat_rate,
)
from .dynamics import unicycle_rates
from .estimator import adaptive_rates_of
from .hdv import hdv_rates_of
from .jit import njit
from .layout import Layout
from .numerics import N_Y, diverged_state
from .scenario import Scenario
from .trajectory import GRID_SIGNALS

#: Grid signals of :data:`edsr.trajectory.GRID_SIGNALS` that are not columns of ``sig``: t is
#: n dt, x, xbar_h and rho_hat are the state ``y`` itself (:data:`STATE`), e = x_H - xbar_H.
STATE_SIGNALS = ("x", "xbar_h", "rho_hat")
UNRECORDED = ("t", *STATE_SIGNALS, "e")
#: The state ``y``'s layout, by the declared grid signals (x is A, B, H, U, 4 each).
STATE = Layout(*((n, s) for n, s in GRID_SIGNALS if n in STATE_SIGNALS))
#: Named entries of ``y``: vehicle v's (x, y, theta, v) at STATE.x + 4 v + (0, 1, 2, 3) for
#: v = A, B, H, U; the HDV estimate xbar_H's at STATE.xbar_h + (0..3); rho_hat_A, rho_hat_B.
Y_X_A, Y_X_B, Y_X_H, Y_X_U, Y_X_XBAR = (STATE.x, STATE.x + 4, STATE.x + 8, STATE.x + 12,
                                        STATE.xbar_h)
Y_THETA_A, Y_V_A = STATE.x + 2, STATE.x + 3
Y_Y_B, Y_THETA_B, Y_V_B = STATE.x + 5, STATE.x + 6, STATE.x + 7
Y_Y_H, Y_THETA_H, Y_V_H = STATE.x + 9, STATE.x + 10, STATE.x + 11
Y_THETA_U, Y_V_U = STATE.x + 14, STATE.x + 15
Y_THETA_XBAR, Y_V_XBAR = STATE.xbar_h + 2, STATE.xbar_h + 3
Y_RHO_A, Y_RHO_B = STATE.rho_hat, STATE.rho_hat + 1
#: ... and as slices: each vehicle's 4 entries, the estimate's, the two gains.
Y_A, Y_B, Y_H, Y_U = (slice(STATE.x + 4 * i, STATE.x + 4 * i + 4) for i in range(4))
Y_XBAR, Y_RHO = STATE.slice("xbar_h"), STATE.slice("rho_hat")
#: Grid signals recorded at every integration point from the step's first stage (``sig``):
#: every other declared grid signal, in the declaration's order: gamma (eq5), gamma_hat (eq24),
#: the applied u = u^s - gamma_hat, and e_dot = xdot_H - f_a.
SIG = Layout.of(GRID_SIGNALS, without=UNRECORDED)
SIGNALS = SIG.names
S_GAMMA, S_GHAT, S_UAPP, S_EDOT = SIG.gamma, SIG.gamma_hat, SIG.u_applied, SIG.e_dot
N_SIG = SIG.size
if STATE.size != N_Y:  # pragma: no cover - a declaration edited without the other
    raise AssertionError(f"GRID_SIGNALS' state fields span {STATE.size} values, N_Y = {N_Y}")
#: _rhs's output: the state's derivative, then the stage's signals at N_Y + S_* (e_dot unused).
N_WORK = N_Y + N_SIG

#: The float plant parameters (``Plant.prm``; :func:`plant_params` fills them), per CAV
#: (A, B) where the width is 2.
PRM = Layout("wheelbase", "v_desired", "u_min", "u_max", ("c", 2), ("alpha", 2), ("eta", 2),
             ("kappa", 2), ("omega", 2), ("phase", 2), ("onset", 2), ("boundary_layer", 2),
             ("rho_drift", 2))
P_LW, P_VD, P_ULO, P_UHI = PRM.wheelbase, PRM.v_desired, PRM.u_min, PRM.u_max
P_CA, P_CB, P_ALA, P_ALB = PRM.c, PRM.c + 1, PRM.alpha, PRM.alpha + 1
P_ETA, P_KAPPA, P_OMEGA, P_PHASE, P_ONSET = PRM.eta, PRM.kappa, PRM.omega, PRM.phase, PRM.onset
#: compensator.boundary_layer and compensator.rho_drift (0 in the paper; docs/REPAIR.md)
P_BLA, P_BLB, P_DRA, P_DRB = (PRM.boundary_layer, PRM.boundary_layer + 1, PRM.rho_drift,
                              PRM.rho_drift + 1)
N_PRM = PRM.size
#: The int plant parameters (``Plant.iprm``): flags and option codes.
IPRM = Layout("saturate", "paper_heading", "compensates", "hold_comp", "scheme", "attack",
              "ref_model")
I_SATURATE, I_PAPER_HEADING, I_COMPENSATES = IPRM.saturate, IPRM.paper_heading, IPRM.compensates
I_HOLD_COMP, I_SCHEME, I_ATTACK, I_REFMODEL = (IPRM.hold_comp, IPRM.scheme, IPRM.attack,
                                               IPRM.ref_model)
N_IPRM = IPRM.size
#: ``held``, a sample's inputs to the plant: the QP's (u^s, phi) of A and B, the HDV's inputs
#: and disturbances, h of eq14, then v_ref_A, v_ref_B and t_k (``compensator.error =
#: "reference_model"``; unused otherwise). The reference kernel's held tuple has the same layout.
HELD = Layout("us_a", "phi_a", "us_b", "phi_b", ("xi_h", 2), ("d", 4), ("h", 4), ("v_ref", 2),
              "t_k")
H_USA, H_PHIA, H_USB, H_PHIB, H_XIH, H_D, H_H = (HELD.us_a, HELD.phi_a, HELD.us_b, HELD.phi_b,
                                                 HELD.xi_h, HELD.d, HELD.h)
H_VREF, H_TK = HELD.v_ref, HELD.t_k
N_HELD = HELD.size
ATTACK_CODES = {"sinusoid": 0, "piecewise": 1, "none": 2}

#: A run's plant parameters and time table, as one bundle for the compiled kernels:
#: ``prm``/``iprm`` of :func:`plant_params` (float and int, offsets ``P_*``/``I_*``), the
#: piecewise attack's ``knots`` and ``vals``, and :func:`time_table`'s ``ttab``, ``tfill``.
Plant = namedtuple("Plant", ["prm", "iprm", "knots", "vals", "ttab", "tfill"])
#: Where a run's grid goes: the states ``grid`` (N, N_Y) and the :data:`SIGNALS` ``sig``.
Record = namedtuple("Record", ["grid", "sig"])
#: The scalar constants of :func:`_rhs`, read once per sample from :class:`Plant`'s prm/iprm.
RhsConsts = namedtuple("RhsConsts", ["lw", "vd", "al_a", "al_b", "u_lo", "u_hi", "saturate",
                                     "paper_heading", "compensates", "bl_a", "bl_b", "dr_a",
                                     "dr_b"])


def plant_params(scenario: Scenario, compensates: bool) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray, np.ndarray]:
    """(float params, int params, knots, [eta_A, eta_B, kappa_A, kappa_B] values) of a run."""
    cav, att, comp = scenario.cav, scenario.attack, scenario.compensator
    prm = np.zeros(N_PRM)
    prm[P_LW], prm[P_VD] = cav.wheelbase_m, cav.v_desired_mps
    prm[P_ULO], prm[P_UHI] = cav.u_min, cav.u_max
    prm[P_CA], prm[P_CB] = comp.c
    prm[P_ALA], prm[P_ALB] = comp.alpha
    prm[P_ETA:P_ETA + 2] = att.eta
    prm[P_KAPPA:P_KAPPA + 2] = att.kappa
    prm[P_OMEGA:P_OMEGA + 2] = att.omega
    prm[P_PHASE:P_PHASE + 2] = att.phase
    prm[P_ONSET:P_ONSET + 2] = att.onset_s
    prm[P_BLA], prm[P_BLB] = comp.boundary_layer
    prm[P_DRA], prm[P_DRB] = comp.rho_drift
    iprm = np.zeros(N_IPRM, dtype=np.int64)
    iprm[I_SATURATE] = scenario.qp.input_bounds == "saturate_applied"
    iprm[I_PAPER_HEADING] = scenario.estimator.heading_model == "paper"
    iprm[I_COMPENSATES] = bool(compensates)
    iprm[I_HOLD_COMP] = scenario.compensator.evaluation == "hold"
    iprm[I_SCHEME] = 0 if scenario.sim.integrator == "rk4" else 1
    iprm[I_ATTACK] = ATTACK_CODES[att.kind]
    iprm[I_REFMODEL] = comp.error == "reference_model"
    knots = np.array(att.knots_s, dtype=float)
    vals = np.array([att.eta_values_A, att.eta_values_B, att.kappa_values_A,
                     att.kappa_values_B], dtype=float).reshape(4, len(att.knots_s))
    return prm, iprm, knots, vals


@njit(inline=True)
def _knot_index(knots: np.ndarray, t: float) -> int:
    """The last k with knots[k] <= t (-1 if none), knots increasing: np.searchsorted(knots, t,
    side="right") - 1, written out (numba's searchsorted costs seconds of compile time)."""
    lo, hi = 0, knots.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if knots[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@njit(inline=True)
def gamma(i: int, t: float, prm: np.ndarray, iprm: np.ndarray, knots: np.ndarray,
          vals: np.ndarray) -> float:
    """gamma_i(t) (eq5), as :meth:`edsr.attacks.AttackSignal.gamma`."""
    kind = iprm[I_ATTACK]
    if kind == 2:
        return 0.0
    if kind == 0:
        if t < prm[P_ONSET + i]:
            return 0.0
        eta = eq30_eta(prm[P_ETA + i], prm[P_OMEGA + i], prm[P_PHASE + i], t)
        kappa = prm[P_KAPPA + i]
    else:
        k = _knot_index(knots, t)
        if k < 0:
            return 0.0
        eta = vals[i, k]
        kappa = vals[2 + i, k]
    return eq5_gamma(eta, kappa, t)


@njit(inline=True)
def _time_part(t: float, prm: np.ndarray, iprm: np.ndarray, knots: np.ndarray,
               vals: np.ndarray, out: np.ndarray, n: int, o: int) -> None:
    """out[n, o:o + 4] = [gamma_A, gamma_B, exp(-c_A t^2), exp(-c_B t^2)] at t."""
    for i in range(2):   # A, B (a loop: one inlined copy of gamma, for compile time)
        out[n, o + i] = gamma(i, t, prm, iprm, knots, vals)
    out[n, o + 2] = eq24_decay(t, prm[P_CA])
    out[n, o + 3] = eq24_decay(t, prm[P_CB])


@njit(inline=True)
def rhs_consts(prm: np.ndarray, iprm: np.ndarray) -> Any:
    """The :class:`RhsConsts` of a run's parameter vectors."""
    return RhsConsts(prm[P_LW], prm[P_VD], prm[P_ALA], prm[P_ALB], prm[P_ULO], prm[P_UHI],
                     iprm[I_SATURATE] == 1, iprm[I_PAPER_HEADING] == 1,
                     iprm[I_COMPENSATES] == 1, prm[P_BLA], prm[P_BLB], prm[P_DRA],
                     prm[P_DRB])


@njit(inline=True)
def _rhs(y: np.ndarray, held: np.ndarray, tp: np.ndarray, o: int, comp: np.ndarray,
         use_held: bool, fu0: float, fu1: float, kc: Any, vd_a: float, vd_b: float,
         out: np.ndarray) -> None:
    """The closed-loop right-hand side into out[:22]; tp[o:o + 4] is the stage's time part.

    out[22:28] gets the stage's gamma, gamma_hat and applied u^s - gamma_hat (the grid
    signals of :data:`SIGNALS`). eq24 and eq25 are fed eps_i = v_i - vd_i: vd_i is v_d (eq22)
    or the reference model's v_ref,i at the stage time (``compensator.error``).

    Scalar parameters (``kc``: :class:`RhsConsts`) and unrolled vehicles (not loops over
    views): inlined into :func:`integrate_sample`, this is what makes a step cheap. The
    arithmetic is the reference's (:func:`edsr.simulator._make_rhs`), operation for operation.
    """
    lw, paper_heading = kc.lw, kc.paper_heading
    if use_held:
        ga, gb, ra, rb = comp[0], comp[1], comp[2], comp[3]
    elif kc.compensates:
        ea, eb = y[Y_V_A] - vd_a, y[Y_V_B] - vd_b
        ga = gamma_hat_of(ea, tp[o + 2], y[Y_RHO_A], kc.bl_a)
        gb = gamma_hat_of(eb, tp[o + 3], y[Y_RHO_B], kc.bl_b)
        ra, rb = rho_hat_rate(ea, kc.al_a, kc.dr_a), rho_hat_rate(eb, kc.al_b, kc.dr_b)
    else:
        ga, gb, ra, rb = 0.0, 0.0, 0.0, 0.0
    ua = applied_input(held[H_USA], ga, kc.saturate, kc.u_lo, kc.u_hi)
    ub = applied_input(held[H_USB], gb, kc.saturate, kc.u_lo, kc.u_hi)
    out[N_Y + S_GAMMA], out[N_Y + S_GAMMA + 1] = tp[o], tp[o + 1]
    out[N_Y + S_GHAT], out[N_Y + S_GHAT + 1] = ga, gb
    out[N_Y + S_UAPP], out[N_Y + S_UAPP + 1] = ua, ub
    ua += tp[o]
    ub += tp[o + 1]
    out[Y_X_A], out[Y_X_A + 1], out[Y_X_A + 2], out[Y_X_A + 3] = unicycle_rates(
        y[Y_V_A], y[Y_THETA_A], ua, held[H_PHIA], lw)
    out[Y_X_B], out[Y_X_B + 1], out[Y_X_B + 2], out[Y_X_B + 3] = unicycle_rates(
        y[Y_V_B], y[Y_THETA_B], ub, held[H_PHIB], lw)
    out[Y_X_H], out[Y_X_H + 1], out[Y_X_H + 2], out[Y_X_H + 3] = hdv_rates_of(
        y[Y_V_H], y[Y_THETA_H], held[H_XIH], held[H_XIH + 1], held[H_D], held[H_D + 1],
        held[H_D + 2], held[H_D + 3], lw)
    out[Y_X_U], out[Y_X_U + 1], out[Y_X_U + 2], out[Y_X_U + 3] = fu0, fu1, 0.0, 0.0
    out[Y_X_XBAR], out[Y_X_XBAR + 1], out[Y_X_XBAR + 2], out[Y_X_XBAR + 3] = adaptive_rates_of(
        y[Y_V_XBAR], y[Y_THETA_XBAR], held[H_H], held[H_H + 1], held[H_H + 2], held[H_H + 3], lw,
        paper_heading)
    out[Y_RHO_A], out[Y_RHO_B] = ra, rb


@njit(inline=True)
def _diverged(y: np.ndarray) -> bool:
    for i in range(N_Y):
        if not math.isfinite(y[i]):
            return True
    return diverged_state(y[Y_V_A], y[Y_V_B], y[Y_RHO_A], y[Y_RHO_B])


def make_plant(scenario: Scenario, compensates: bool) -> Any:
    """The run's :class:`Plant`: :func:`plant_params` and the (shared) :func:`time_table`."""
    prm, iprm, knots, vals = plant_params(scenario, compensates)
    ttab, tfill = time_table(scenario, prm, iprm, knots, vals)
    return Plant(prm, iprm, knots, vals, ttab, tfill)


_TABLES: dict[tuple[Any, ...], tuple[np.ndarray, np.ndarray]] = {}
_TABLES_MAX = 8


def time_table(scenario: Scenario, prm: np.ndarray, iprm: np.ndarray, knots: np.ndarray,
               vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The time-only parts of the right-hand side at every RK4 stage time of a run.

    Returns ``(table, filled)``. ``table`` (K * M, 12): for step n = k M + m at t = k Ts + m dt,
    columns 0:4 at t, 4:8 at t + dt/2 and 8:12 at t + dt hold [gamma_A, gamma_B,
    exp(-c_A t^2), exp(-c_B t^2)]. Its rows are filled lazily, sample by sample, as runs reach
    them (:func:`fill_time_rows`; ``filled[0]`` samples so far): a run that ends at 0.05 s, as
    most falsification points of the paper scenario do, pays for 50 rows, not 15000. The values
    depend on the scenario only (not on the seed or the state), so the table is kept per
    (attack, compensator, time grid) for the next runs of the process.
    """
    sim = scenario.sim
    key = (prm.tobytes(), iprm.tobytes(), knots.tobytes(), vals.tobytes(), sim.n_samples,
           sim.inner_steps, sim.ts_s, sim.inner_dt_s)
    entry = _TABLES.get(key)
    if entry is None:
        entry = (np.empty((sim.n_samples * sim.inner_steps, 12)), np.zeros(1, dtype=np.int64))
        if len(_TABLES) >= _TABLES_MAX:
            _TABLES.pop(next(iter(_TABLES)))
        _TABLES[key] = entry
    return entry


def stage_times(scenario: Scenario, t_end: float) -> np.ndarray:
    """Every time at which a run's steps evaluate its time-only inputs (the attack gamma_i of
    eq5, exp(-c_i t^2) of eq24), sorted: t, t + dt/2 and t + dt of each step that starts before
    ``t_end`` (s), with t = k Ts + m dt formed as :func:`fill_time_rows` forms it. A check of
    the attack on these times sees what the plant felt; the integration grid holds only the
    first of the three, so an attack that lives between grid points (a knot interval inside
    one step, a sinusoid aliased to the grid) is invisible there."""
    sim = scenario.sim
    k = np.arange(sim.n_samples, dtype=float)[:, None] * sim.ts_s
    t = (k + np.arange(sim.inner_steps, dtype=float)[None, :] * sim.inner_dt_s).ravel()
    t = t[t < t_end]
    return np.unique(np.concatenate([t, t + 0.5 * sim.inner_dt_s, t + sim.inner_dt_s]))


@njit
def fill_time_rows(k: int, ts: float, dt: float, M: int, plant: Any) -> None:
    """Make sure the :func:`time_table` rows of samples 0..k are filled (in order, once)."""
    prm, iprm, knots, vals, tab, filled = (plant.prm, plant.iprm, plant.knots, plant.vals,
                                           plant.ttab, plant.tfill)
    h2 = 0.5 * dt
    while filled[0] <= k:
        kk = filled[0]
        t_k = kk * ts
        for m in range(M):
            t = t_k + m * dt
            n = kk * M + m
            for st in range(3):   # t, t + dt/2, t + dt (one inlined _time_part)
                _time_part(t if st == 0 else (t + h2 if st == 1 else t + dt), prm, iprm, knots,
                           vals, tab, n, 4 * st)
        filled[0] = kk + 1   # after the rows: a reader that sees kk + 1 sees them


@njit
def integrate_sample(y: np.ndarray, dt: float, n_steps: int, held: np.ndarray,
                     comp: np.ndarray, use_held: bool, plant: Any, record: Any, n0: int,
                     work: np.ndarray) -> int:
    """Integrate one sample in place; ``record.grid[n0 + m]`` gets y before step m,
    ``record.sig[n0 + m]`` the :data:`SIGNALS` there (from the step's first stage, so at no
    extra cost).

    ``plant`` is the run's :class:`Plant` (its ``ttab`` the :func:`time_table`) and ``n0`` the
    global index of the sample's first step. Returns the number of steps taken; fewer than
    ``n_steps`` means the state diverged (non-finite, |v| > 1e6 or rho_hat > 600) and ``y`` is
    left at the last good point.

    ``work`` is a (5, N_WORK) scratch array (k1..k4 and the stage state).
    """
    k1, k2, k3, k4, ys = work[0], work[1], work[2], work[3], work[4]
    grid, sig, ttab = record.grid, record.sig, plant.ttab
    kc = rhs_consts(plant.prm, plant.iprm)
    fu0, fu1, _, _ = unicycle_rates(y[Y_V_U], y[Y_THETA_U], 0.0, 0.0, kc.lw)  # U: no input
    rk4 = plant.iprm[I_SCHEME] == 0
    ref = plant.iprm[I_REFMODEL] == 1
    ra0, rb0 = (held[H_VREF], held[H_VREF + 1]) if ref else (kc.vd, kc.vd)
    t_k = held[H_TK]
    dua, dub = (held[H_USA], held[H_USB]) if ref else (0.0, 0.0)
    h2 = 0.5 * dt
    sixth = dt / 6.0
    for m in range(n_steps):
        n = n0 + m
        for i in range(N_Y):
            grid[n, i] = y[i]
        tp = ttab[n]
        # v_ref(t) = v_ref(t_k) + u^s (t - t_k) at the stage times (v_d when not ref), with
        # the stage times formed as the reference kernel's _step forms them
        t_m = t_k + m * dt
        tau = t_m - t_k
        tau2 = (t_m + h2) - t_k
        tau3 = (t_m + dt) - t_k
        _rhs(y, held, tp, 0, comp, use_held, fu0, fu1, kc, reference_speed(ra0, dua, tau),
             reference_speed(rb0, dub, tau), k1)
        _store_signals(k1, sig[n])
        if not rk4:
            for i in range(N_Y):
                ys[i] = y[i] + dt * k1[i]
        else:
            # stages 2-4 in a loop: one inlined copy of _rhs instead of three (compile time);
            # ys = y + h2 k1, y + h2 k2, y + dt k3 at t + dt/2, t + dt/2, t + dt
            for st in range(1, 4):
                last = st == 3
                c = dt if last else h2
                prev = work[st - 1]
                for i in range(N_Y):
                    ys[i] = y[i] + c * prev[i]
                tau_s = tau3 if last else tau2
                _rhs(ys, held, tp, 8 if last else 4, comp, use_held, fu0, fu1, kc,
                     reference_speed(ra0, dua, tau_s), reference_speed(rb0, dub, tau_s),
                     work[st])
            for i in range(N_Y):
                ys[i] = y[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if _diverged(ys):
            return m
        for i in range(N_Y):
            y[i] = ys[i]
    return n_steps


@njit
def point_signals(y: np.ndarray, t: float, held: np.ndarray, comp: np.ndarray,
                  use_held: bool, plant: Any, sig_row: np.ndarray, work: np.ndarray) -> None:
    """The :data:`SIGNALS` at one point (a run's last, where no step starts)."""
    _time_part(t, plant.prm, plant.iprm, plant.knots, plant.vals, work, 1, 0)
    tp = work[1]
    kc = rhs_consts(plant.prm, plant.iprm)
    fu0, fu1, _, _ = unicycle_rates(y[Y_V_U], y[Y_THETA_U], 0.0, 0.0, kc.lw)
    out = work[0]
    if plant.iprm[I_REFMODEL] == 1:
        vd_a = reference_speed(held[H_VREF], held[H_USA], t - held[H_TK])
        vd_b = reference_speed(held[H_VREF + 1], held[H_USB], t - held[H_TK])
    else:
        vd_a, vd_b = kc.vd, kc.vd
    _rhs(y, held, tp, 0, comp, use_held, fu0, fu1, kc, vd_a, vd_b, out)
    _store_signals(out, sig_row)


@njit(inline=True)
def _store_signals(deriv: np.ndarray, sig_row: np.ndarray) -> None:
    """The :data:`SIGNALS` of one point from :func:`_rhs`'s output there: gamma, gamma_hat
    and the applied input (its extra outputs past the state rates) and e_dot = x_H' - xbar'."""
    for i in range(2):
        sig_row[S_GAMMA + i] = deriv[N_Y + S_GAMMA + i]
        sig_row[S_GHAT + i] = deriv[N_Y + S_GHAT + i]
        sig_row[S_UAPP + i] = deriv[N_Y + S_UAPP + i]
    for i in range(4):
        sig_row[S_EDOT + i] = deriv[Y_X_H + i] - deriv[Y_X_XBAR + i]
