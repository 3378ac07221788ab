"""Sampled-data analysis of the speed loop: what Ts = 0.05 does to Theorem 1's continuous proof.

The speed loop of one CAV is eps' = u_s - gamma_hat + gamma (eq5, eq22, eq23). Three pieces:

1. **Linear part** (python-control): with the speed CLF active and no CBF active, the QP (eq20
   with only eq16) gives u_s = -2 p c3 eps^3 / (alpha_u + 4 p eps^2), about -(c3/2) eps for
   |eps| >> 1/(2 sqrt p) and with vanishing linear gain at eps = 0. For the gain k = c3/2 the
   plant eps' = u is discretized with zero-order hold at Ts (``control.c2d``), closed with
   u = -k eps(t_k), and its discrete Lyapunov equation solved (``control.dlyap``): stable iff
   0 < k Ts < 2.
2. **Holding the compensator**: near eps = 0 gamma_hat = eps z / (|eps| + s) is a gain z / s
   with s = exp(-c t^2) -> 0, and for |eps| >> s a relay of amplitude z = exp(rho_hat). An
   update of step h (Ts when gamma_hat is held, the inner step when it is evaluated
   continuously) over-corrects once h z / s > 2 (RK4: 2.785): from then on eps chatters with the
   period-2 amplitude a = h z / (2 - k h), rho_hat grows at alpha a, so
   dz/dt = alpha h z^2 / (2 - k h): a Riccati (finite-escape) blow-up at
   t_esc = t_c + (2 - k h) / (alpha h z(t_c)).
3. **Predictions** (:func:`predictions`) of a reduced scalar model that mirrors
   :mod:`edsr.simulator` (u_s held over Ts and saturated, gamma_hat and rho_hat' held or RK4 on
   the inner grid), returned as data so they can be compared with the full simulator
   (:func:`compare_with_simulator`, which needs :mod:`edsr.simulator`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from edsr.compensator import gamma_hat
from edsr.scenario import Scenario, load_scenario
from edsr.trajectory import Termination

#: RK4's real-axis stability limit |lambda h| < 2.785 (Euler: 2).
RK4_LIMIT = 2.785


@dataclass(frozen=True, slots=True, kw_only=True)
class LinearPart:
    """The sampled linear speed loop eps_{k+1} = a_d eps_k (gain k, period ts_s)."""

    gain: float
    ts_s: float
    a_d: float
    b_d: float
    spectral_radius: float
    lyapunov_p: float
    lyapunov_p_continuous: float
    ts_critical_s: float

    @property
    def stable(self) -> bool:
        """Schur stability of the sampled loop."""
        return self.spectral_radius < 1


def linear_speed_loop(*, c3: float = 1.0, ts_s: float = 0.05) -> LinearPart:
    """ZOH discretization and Lyapunov equations of eps' = u, u = -(c3/2) eps(t_k).

    Examples
    --------
    >>> lp = linear_speed_loop(c3=1.0, ts_s=0.05)
    >>> round(lp.a_d, 4), lp.stable, lp.ts_critical_s
    (0.975, True, 4.0)
    """
    import control

    k = c3 / 2
    plant = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    disc = control.c2d(plant, ts_s, method="zoh")
    a_cl = np.asarray(disc.A) - np.asarray(disc.B) * k
    p_d = np.asarray(control.dlyap(a_cl, np.eye(1)))
    p_c = np.asarray(control.lyap(np.array([[-k]]), np.eye(1)))
    return LinearPart(gain=k, ts_s=ts_s, a_d=float(a_cl[0, 0]), b_d=float(disc.B[0, 0]),
                      spectral_radius=float(np.abs(np.linalg.eigvals(a_cl)).max()),
                      lyapunov_p=float(p_d[0, 0]), lyapunov_p_continuous=float(p_c[0, 0]),
                      ts_critical_s=2 / k)


def clf_qp_input(eps: float, *, c3: float = 1.0, p: float = 1.0, alpha_u: float = 1.0) -> float:
    """u_s of the speed-only QP: argmin alpha_u u^2 + p delta^2 s.t. 2 eps u + c3 eps^2 <= delta."""
    return -2 * p * c3 * eps**3 / (alpha_u + 4 * p * eps**2)


def chatter_onset_s(*, step_s: float, c: float = 1.0, z: float = 1.0,
                    limit: float = 2.0) -> float:
    """First t with step * z / exp(-c t^2) >= limit (over-correction near eps = 0)."""
    ratio = limit / (step_s * z)
    return 0.0 if ratio <= 1 else math.sqrt(math.log(ratio) / c)


def escape_time_s(*, t_chatter_s: float, z_chatter: float, step_s: float, alpha: float = 1.0,
                  gain: float = 0.5) -> float:
    """Riccati blow-up time of z' = alpha h z^2 / (2 - k h) started at (t_c, z_c)."""
    return t_chatter_s + (2 - gain * step_s) / (alpha * step_s * z_chatter)


def attack_limited_horizon_s(*, step_s: float, eta: float, kappa: float,
                             bound: float) -> float:
    """Last time the discrete chatter floor h |gamma| / 2 = h eta exp(kappa t) / 2 stays
    below ``bound``: ln(2 bound / (h eta)) / kappa (inf without a growing attack).

    The compensator must reach z >= |gamma|; each update of step h then moves eps by about
    h z, so no sampled implementation can keep |eps| below h |gamma(t)| / 2.
    """
    if eta == 0 or kappa <= 0:  # a negative eta is the same attack, phase-shifted by pi
        return math.inf
    return max(0.0, math.log(2 * bound / (step_s * abs(eta))) / kappa)


@dataclass(frozen=True, slots=True, kw_only=True)
class Prediction:
    """What the reduced speed-loop model predicts for one setting (one CAV).

    ``survives`` means: no escape before the horizon and |eps| <= ``bound`` on
    [t_settle, horizon], i.e. the continuous-time UUB conclusion is visible in the sampled loop.
    """

    cav: str
    ts_s: float
    inner_dt_s: float
    evaluation: str
    horizon_s: float
    eta: float
    kappa: float
    bound: float
    t_settle_s: float
    t_chatter_s: float | None
    t_escape_s: float | None
    t_escape_formula_s: float | None
    t_attack_limit_s: float
    max_abs_eps_tail: float
    final_rho_hat: float
    survives: bool


def _gamma(t: float, eta: float, kappa: float, omega: float, phase: float,
           onset: float = 0.0) -> float:
    if t < onset:
        return 0.0
    return eta * math.exp(kappa * t) * math.sin(omega * t + phase)


def reduced_run(*, eps0: float, ts_s: float, inner_dt_s: float, evaluation: str,
                horizon_s: float, eta: float, kappa: float, omega: float = 5.0,
                phase: float = 0.0, onset_s: float = 0.0, c: float = 1.0, alpha: float = 1.0,
                rho0: float = 0.0, c3: float = 1.0, p: float = 1.0, alpha_u: float = 1.0,
                u_bounds: tuple[float, float] = (-7.0, 3.3)
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float | None]:
    """Scalar speed loop: (t, eps, rho_hat) at the samples and the escape time (None if none)."""
    n = max(1, round(ts_s / inner_dt_s))
    dt = ts_s / n
    eps, rho, t = eps0, rho0, 0.0
    ts, es, rs = [0.0], [eps0], [rho0]
    t_esc = None
    k_samples = math.ceil(horizon_s / ts_s - 1e-9)

    def f(tt: float, e: float, r: float, us: float) -> tuple[float, float]:
        gh = gamma_hat(tt, e, r, c, 0.0)   # eq24, its limit 0 at e = 0 included
        return us - gh + _gamma(tt, eta, kappa, omega, phase, onset_s), alpha * abs(e)

    try:
        for kk in range(k_samples):
            t_k = kk * ts_s
            us = min(max(clf_qp_input(eps, c3=c3, p=p, alpha_u=alpha_u), u_bounds[0]),
                     u_bounds[1])
            held = gamma_hat(t_k, eps, rho, c, 0.0)
            rate = alpha * abs(eps)
            for m in range(n):
                t = t_k + m * dt
                if evaluation == "hold":
                    # piecewise-constant except the attack, integrated by the midpoint rule
                    eps += dt * (us - held + _gamma(t + dt / 2, eta, kappa, omega, phase,
                                                    onset_s))
                    rho += dt * rate
                else:
                    k1 = f(t, eps, rho, us)
                    k2 = f(t + dt / 2, eps + dt / 2 * k1[0], rho + dt / 2 * k1[1], us)
                    k3 = f(t + dt / 2, eps + dt / 2 * k2[0], rho + dt / 2 * k2[1], us)
                    k4 = f(t + dt, eps + dt * k3[0], rho + dt * k3[1], us)
                    eps += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                    rho += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
                if not (abs(eps) < 1e6 and rho < 600):
                    raise OverflowError
            ts.append(t_k + ts_s)
            es.append(eps)
            rs.append(rho)
    except (OverflowError, ValueError, ZeroDivisionError):
        t_esc = t + dt
    return np.array(ts), np.array(es), np.array(rs), t_esc


def _chatter_time(t: np.ndarray, eps: np.ndarray) -> float | None:
    """First sample after which the sign of eps alternates at 5 consecutive samples."""
    sgn = np.sign(eps)
    alt = (sgn[1:] * sgn[:-1]) < 0
    run = 0
    for i, a in enumerate(alt):
        run = run + 1 if a else 0
        if run >= 5:
            return float(t[i - 4])
    return None


def predict(scenario: Scenario, *, cav: int = 1, bound: float = 1.0,
            t_settle_s: float = 5.0) -> Prediction:
    """The reduced model's prediction for CAV ``cav`` (0 = A, 1 = B) of ``scenario``.

    Raises
    ------
    ValueError
        The scenario has what the reduced model does not: a piecewise attack, or a compensator
        other than the paper's (``compensator.error``, ``boundary_layer``, ``rho_drift``).
        Until 2026-12-24 a piecewise attack was read as no attack (``survives`` where the
        simulator diverged), and rho0, the onset and qp.alpha_u were ignored.
    """
    sim, att, comp = scenario.sim, scenario.attack, scenario.compensator
    unsupported = [f"attack.kind={att.kind!r}"] if att.kind not in ("none", "sinusoid") else []
    unsupported += [f"compensator.{name}={value!r}" for name, value, paper in (
        ("error", comp.error, "v_d"), ("boundary_layer", comp.boundary_layer[cav], 0.0),
        ("rho_drift", comp.rho_drift[cav], 0.0)) if value != paper]
    if unsupported:
        raise ValueError(f"the reduced speed-loop model has no {', '.join(unsupported)}: it "
                         "models eq30's sinusoid (or no attack) and the paper's compensator; "
                         "simulate the scenario instead")
    eps0 = scenario.vehicles.A[3] if cav == 0 else scenario.vehicles.B[3]
    eps0 -= scenario.cav.v_desired_mps
    eta = att.eta[cav] if att.kind == "sinusoid" else 0.0
    t, eps, rho, t_esc = reduced_run(
        eps0=eps0, ts_s=sim.ts_s, inner_dt_s=sim.inner_dt_s, evaluation=comp.evaluation,
        horizon_s=sim.t_final_s, eta=eta, kappa=att.kappa[cav], omega=att.omega[cav],
        phase=att.phase[cav], onset_s=att.onset_s[cav], c=comp.c[cav], alpha=comp.alpha[cav],
        rho0=comp.rho0[cav], c3=scenario.clf.c3, p=scenario.qp.p[1 - cav],
        alpha_u=scenario.qp.alpha_u[cav], u_bounds=(scenario.cav.u_min, scenario.cav.u_max))
    step = sim.ts_s if comp.evaluation == "hold" else sim.inner_dt_s
    t_c = _chatter_time(t, eps) if comp.evaluation == "hold" else None
    formula = None
    if t_c is not None:
        z_c = math.exp(float(np.interp(t_c, t, rho)))
        formula = escape_time_s(t_chatter_s=t_c, z_chatter=z_c, step_s=step,
                                alpha=comp.alpha[cav], gain=scenario.clf.c3 / 2)
    tail = eps[t >= t_settle_s]
    max_tail = float(np.abs(tail).max()) if tail.size else math.inf
    if t_esc is not None:
        max_tail = math.inf
    return Prediction(cav="AB"[cav], ts_s=sim.ts_s, inner_dt_s=sim.inner_dt_s,
                      evaluation=comp.evaluation, horizon_s=sim.t_final_s, eta=eta,
                      kappa=att.kappa[cav], bound=bound, t_settle_s=t_settle_s,
                      t_chatter_s=t_c, t_escape_s=t_esc, t_escape_formula_s=formula,
                      t_attack_limit_s=attack_limited_horizon_s(step_s=step, eta=eta,
                                                                kappa=att.kappa[cav],
                                                                bound=bound),
                      max_abs_eps_tail=max_tail, final_rho_hat=float(rho[-1]),
                      survives=t_esc is None and max_tail <= bound)


#: The default grid of settings: (Ts, evaluation, horizon, eta_B, kappa).
DEFAULT_GRID: tuple[tuple[float, str, float, float, float], ...] = tuple(
    (ts, ev, hz, eta, kap)
    for ts in (0.01, 0.05, 0.1)
    for ev in ("hold", "continuous")
    for hz in (15.0, 30.0)
    for eta, kap in ((0.0, 0.0), (5.0, 0.1), (5.0, 0.5)))


def scenario_for(ts_s: float, evaluation: str, horizon_s: float, eta: float, kappa: float,
                 base: Scenario | None = None) -> Scenario:
    """The paper scenario with one grid point's settings.

    Completion does not stop the run, and an infeasible QP holds the last input
    (``qp.on_infeasible = "hold"``) so that the speed loop can be observed to the horizon.
    """
    sc = base if base is not None else load_scenario("paper")
    inner = min(sc.sim.inner_dt_s, ts_s)
    return sc.with_overrides([
        f"sim.ts_s={ts_s}", f"sim.inner_dt_s={inner}", f"sim.t_final_s={horizon_s}",
        "sim.stop_on_completion=false", f"compensator.evaluation=\"{evaluation}\"",
        "qp.on_infeasible=\"hold\"",
        f"attack.eta=[{min(eta, 2.0)}, {eta}]", f"attack.kappa={kappa}",
    ])


def predictions(grid: Iterable[tuple[float, str, float, float, float]] = DEFAULT_GRID, *,
                bound: float = 1.0, t_settle_s: float = 5.0) -> tuple[Prediction, ...]:
    """Reduced-model predictions for CAV B over ``grid`` (see :data:`DEFAULT_GRID`)."""
    return tuple(predict(scenario_for(*g), cav=1, bound=bound, t_settle_s=t_settle_s)
                 for g in grid)


def simulator_available() -> bool:
    """True when :func:`edsr.simulator.simulate` can be imported."""
    try:
        from edsr.simulator import simulate  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True, slots=True, kw_only=True)
class Comparison:
    """A prediction next to the full simulator's run of the same setting."""

    prediction: Prediction
    sim_termination: Termination
    sim_t_end_s: float
    sim_max_abs_eps_tail: float
    sim_survives: bool

    @property
    def comparable(self) -> bool:
        """The simulator ran to the horizon or diverged (not cut by the QP or a stop)."""
        return self.sim_termination in (Termination.HORIZON, Termination.COMPLETED,
                                        Termination.DIVERGED)

    @property
    def agrees(self) -> bool:
        """Comparable, and the same verdict (survives or not) in both."""
        return self.comparable and self.prediction.survives == self.sim_survives


def compare_with_simulator(setting: tuple[float, str, float, float, float], *,
                           controller: str = "edsr", seed: int = 0, bound: float = 1.0,
                           t_settle_s: float = 5.0) -> Comparison:
    """Run ``edsr.simulator.simulate`` on one grid setting and compare with :func:`predict`."""
    from edsr.simulator import simulate

    sc = scenario_for(*setting)
    pred = predict(sc, cav=1, bound=bound, t_settle_s=t_settle_s)
    traj = simulate(sc, controller, seed=seed)
    eps = np.asarray(traj.eps)[:, 1]
    t = np.asarray(traj.t)
    tail = eps[t >= t_settle_s]
    diverged = traj.termination == Termination.DIVERGED or not np.all(np.isfinite(eps))
    max_tail = math.inf if diverged else (float(np.abs(tail).max()) if tail.size else math.inf)
    survives = (not diverged) and traj.termination in (Termination.HORIZON,
                                                       Termination.COMPLETED) and \
        max_tail <= bound
    return Comparison(prediction=pred, sim_termination=traj.termination,
                      sim_t_end_s=float(traj.t_end), sim_max_abs_eps_tail=max_tail,
                      sim_survives=survives)
