"""Deliberate second implementations (oracles) of eq5, eq22-eq25, checked on a run's grid.

Both kernels call the same model functions (each equation once, docs/MODEL_CHOICES.md), so
comparing the kernels with each other (``tests/test_kernel_parity.py``) cannot see a bug in a
shared function: both carry it. These oracles are written again, in numpy, from the paper's
formulas and docs/MODEL_CHOICES.md (not from ``edsr``'s code), and every recorded run must
satisfy them on its integration grid:

* eq5 / eq30: gamma_i(t) = eta_i exp(kappa_i t) sin(omega_i t + phase_i) for t >= onset_i
  (``sinusoid``), eta_i(t) exp(kappa_i(t) t) piecewise constant on the knots (``piecewise``);
* eq22 (or the reference model of ``compensator.error = "reference_model"``): the error the
  compensator is fed, e = v - v_d, or v - v_ref with v_ref(t0) = v(t0), v_ref' = u^s;
* eq24: gamma_hat = e / (|e| + exp(-c t^2)) exp(rho_hat) (``evaluation = "continuous"``),
  exp(-c t^2) floored at ``compensator.boundary_layer`` where that option is set;
* eq23: u = u^s - gamma_hat (without ``qp.input_bounds = "saturate_applied"``);
* eq25: rho_hat' = alpha |e| (+ ``compensator.rho_drift`` r where set), bracketed over each
  grid step: the increment lies between dt (alpha min(|e_n|, |e_n+1|) + r) and
  dt (alpha max(|e_n|, |e_n+1|) + r) (the min is 0 where e changes sign), with a slack of a
  fraction of the bracket and of the step's change of e (|e| need not be monotone within a
  step).

The baseline does not compensate: gamma_hat = 0 and rho_hat stays at rho0.

Where an option changes a law the oracle does not restate, that law is skipped (``laws``).
"""

from __future__ import annotations

import math

import numpy as np

from edsr.trajectory import Trajectory

#: Absolute and relative tolerance of the pointwise laws (eq5, eq23, eq24): float rounding.
TOL = 1e-9
#: eq25's bracket over one grid step, widened by a fraction of its width ...
EQ25_REL = 0.05
#: ... plus the increment of an error of EQ25_ABS_MPS (m/s): the kinks of e at the samples,
#: where u^s jumps, and an e that touches zero within a step.
EQ25_ABS_MPS = 1e-5


def _attack(traj: Trajectory) -> np.ndarray:
    a, t = traj.scenario.attack, traj.t
    out = np.zeros((t.size, 2))
    for i in (0, 1):
        if a.kind == "sinusoid":
            on = t >= a.onset_s[i]
            with np.errstate(over="ignore"):
                g = a.eta[i] * np.exp(a.kappa[i] * t) * np.sin(a.omega[i] * t + a.phase[i])
            out[:, i] = np.where(on, g, 0.0)
        elif a.kind == "piecewise":
            etas = a.eta_values_A if i == 0 else a.eta_values_B
            kappas = a.kappa_values_A if i == 0 else a.kappa_values_B
            k = np.searchsorted(np.asarray(a.knots_s, float), t, side="right") - 1
            eta = np.where(k >= 0, np.asarray(etas, float)[np.maximum(k, 0)], 0.0)
            kap = np.where(k >= 0, np.asarray(kappas, float)[np.maximum(k, 0)], 0.0)
            out[:, i] = eta * np.exp(kap * t)
    return out


def _sample_of_grid(traj: Trajectory) -> np.ndarray:
    n = np.arange(traj.t.size)
    return np.minimum(n // traj.scenario.sim.inner_steps, max(traj.steps - 1, 0))


def _error(traj: Trajectory) -> np.ndarray:
    sc, v = traj.scenario, traj.x[:, :2, 3]
    if sc.compensator.error != "reference_model":
        return v - sc.cav.v_desired_mps
    k = _sample_of_grid(traj)
    ts = sc.sim.ts_s
    v_ref_k = np.empty((max(traj.steps, 1), 2))
    v_ref_k[0] = v[0]
    for j in range(1, traj.steps):
        v_ref_k[j] = v_ref_k[j - 1] + traj.u_s[j - 1] * ts
    return v - (v_ref_k[k] + traj.u_s[k] * (traj.t - k * ts)[:, None])


def laws(traj: Trajectory) -> tuple[str, ...]:
    """The laws the oracles check on this run (the ones its options leave as restated)."""
    sc = traj.scenario
    out = ["eq5"]
    if traj.steps == 0:
        return tuple(out)
    if sc.compensator.evaluation == "continuous":
        out += ["eq24", "eq25"]
    if sc.qp.input_bounds != "saturate_applied":
        out.append("eq23")
    return tuple(out)


def violations(traj: Trajectory) -> dict[str, float]:
    """Largest violation of each checked law on the run's grid (0 where it holds exactly);
    a law fails when its value is > 0 after the tolerance (:func:`assert_equations_hold`)."""
    finite = np.all(np.isfinite(traj.x.reshape(traj.t.size, -1)), axis=1)
    t_ok = finite & (np.abs(traj.rho_hat).max(axis=1) < 50.0)  # exp(rho_hat) far from the cap
    out: dict[str, float] = {}
    checked = laws(traj)

    def excess(a: np.ndarray, b: np.ndarray, rel: float, abs_: float) -> float:
        d = np.abs(a - b) - (abs_ + rel * np.abs(b))
        return float(np.max(d[t_ok], initial=-math.inf))

    out["eq5"] = excess(traj.gamma, _attack(traj), TOL, TOL)
    if traj.steps == 0:
        return out
    e = _error(traj)
    k = _sample_of_grid(traj)
    compensates = traj.controller != "baseline"   # the baseline: gamma_hat = 0, rho_hat fixed
    if "eq24" in checked:
        c = np.asarray(traj.scenario.compensator.c, float)
        floor = np.asarray(traj.scenario.compensator.boundary_layer)
        decay = np.maximum(np.exp(-c[None, :] * traj.t[:, None] ** 2), floor[None, :])
        ghat = np.where(e == 0.0, 0.0, e / (np.abs(e) + decay) * np.exp(traj.rho_hat))
        ghat = ghat if compensates else np.zeros_like(ghat)
        out["eq24"] = excess(traj.gamma_hat, ghat, TOL, TOL)
    if "eq23" in checked:
        out["eq23"] = excess(traj.u_applied, traj.u_s[k] - traj.gamma_hat, TOL, TOL)
    if "eq25" in checked:
        alpha = np.asarray(traj.scenario.compensator.alpha, float)
        dt = np.diff(traj.t)[:, None]
        a0, a1 = np.abs(e[:-1]), np.abs(e[1:])
        rate = dt * alpha[None, :]
        drift = dt * np.asarray(traj.scenario.compensator.rho_drift)
        lo = rate * np.minimum(a0, a1)
        hi = rate * np.maximum(a0, a1)
        # where e changes sign within the step, |e| passes through 0
        lo = np.where(np.sign(e[1:]) * np.sign(e[:-1]) < 0, 0.0, lo) + drift
        hi = hi + drift
        if not compensates:
            lo, hi = np.zeros_like(lo), np.zeros_like(hi)
        # |e| may peak inside the step: by about the step's change of e beyond its endpoints
        slack = EQ25_REL * (hi - lo) + rate * (np.abs(e[1:] - e[:-1]) + EQ25_ABS_MPS) + TOL
        inc = np.diff(traj.rho_hat, axis=0)
        d = np.maximum(lo - slack - inc, inc - hi - slack)
        ok = t_ok[1:] & t_ok[:-1]
        out["eq25"] = float(np.max(d[ok], initial=-math.inf))
    return out


def assert_equations_hold(traj: Trajectory) -> None:
    """Fails naming the law, the kernel and the worst excess when a recorded run breaks one."""
    bad = {law: v for law, v in violations(traj).items() if v > 0.0}
    assert not bad, (f"{traj.scenario.sim.kernel} kernel, {traj.controller}: the recorded grid "
                     f"breaks {sorted(bad)} (worst excess over tolerance: {bad})")
