"""The sampled-data closed loop: controller at t_k = k Ts, plant integrated on a finer grid.

Between samples the QP input u^s, phi, the HDV's input and disturbance, and the adaptive
terms h are held; the attack gamma(t) and (by default) the compensator gamma_hat(t) vary
continuously and are evaluated at every integration stage. The run stops when B completes the
lane change (|y_B - l| <= sigma at a sample), at T_f, when the controller asks (infeasible QP
with ``on_infeasible = 'terminate'``), or when the state diverges (|v| > 1e6 m/s, rho_hat >
600, or a non-finite value).

Example
-------
>>> from edsr.scenario import load_scenario
>>> traj = simulate(load_scenario("paper", ["sim.t_final_s=0.1"]), "edsr", seed=0)
>>> traj.steps
2
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from .attacks import AttackSignal
from .barriers import lane_change_complete
from .compensator import applied_input, reference_speed
from .controllers.base import Command, Controller, Observation, SampleRecord, make_controller
from .dynamics import unicycle_rates
from .errors import InvalidScenario
from .estimator import adaptive_rates_of
from .hdv import HdvDriver, hdv_rates, hdv_rates_of
from .integrate import (
    STATE,
    Y_A,
    Y_B,
    Y_H,
    Y_RHO,
    Y_RHO_A,
    Y_RHO_B,
    Y_THETA_A,
    Y_THETA_B,
    Y_THETA_H,
    Y_THETA_U,
    Y_THETA_XBAR,
    Y_U,
    Y_V_A,
    Y_V_B,
    Y_V_H,
    Y_V_U,
    Y_V_XBAR,
    Y_XBAR,
    Y_Y_B,
)
from .numerics import N_Y, diverged_state
from .scenario import Scenario
from .trajectory import Termination, Trajectory
from .workers import too_many_workers


class _Diverged(Exception):
    pass


def _make_rhs(scenario: Scenario, controller: Controller, attack: AttackSignal) -> Any:
    """The closed-loop right-hand side, specialised to one scenario (plain floats, no numpy)."""
    lw = scenario.cav.wheelbase_m
    vd = scenario.cav.v_desired_mps
    saturate = scenario.qp.input_bounds == "saturate_applied"
    u_lo, u_hi = scenario.cav.u_min, scenario.cav.u_max
    paper_heading = scenario.estimator.heading_model == "paper"
    ref_model = scenario.compensator.error == "reference_model"
    gamma = attack.gamma
    comp = controller.compensation

    def rhs(t: float, y: list[float], held: tuple[float, ...],
            comp_held: tuple[float, float, float, float] | None) -> list[float]:
        (ua_s, phia, ub_s, phib, uh, phih, d0, d1, d2, d3, h0, h1, h2, h3, vra, vrb, t_k) = held
        if comp_held is not None:
            ga_hat, gb_hat, ra, rb = comp_held
        elif ref_model:   # eps against v_ref(t) = v_ref(t_k) + u^s (t - t_k)
            tau = t - t_k
            ga_hat, gb_hat, ra, rb = comp(t, y[Y_V_A] - reference_speed(vra, ua_s, tau),
                                          y[Y_V_B] - reference_speed(vrb, ub_s, tau),
                                          y[Y_RHO_A], y[Y_RHO_B])
        else:
            ga_hat, gb_hat, ra, rb = comp(t, y[Y_V_A] - vd, y[Y_V_B] - vd, y[Y_RHO_A], y[Y_RHO_B])
        ua = applied_input(ua_s, ga_hat, saturate, u_lo, u_hi)
        ub = applied_input(ub_s, gb_hat, saturate, u_lo, u_hi)
        ua += gamma(0, t)
        ub += gamma(1, t)
        out = [0.0] * N_Y
        out[Y_A] = unicycle_rates(y[Y_V_A], y[Y_THETA_A], ua, phia, lw)
        out[Y_B] = unicycle_rates(y[Y_V_B], y[Y_THETA_B], ub, phib, lw)
        out[Y_H] = hdv_rates_of(y[Y_V_H], y[Y_THETA_H], uh, phih, d0, d1, d2, d3, lw)
        out[Y_U] = unicycle_rates(y[Y_V_U], y[Y_THETA_U], 0.0, 0.0, lw)  # U: no input
        out[Y_XBAR] = adaptive_rates_of(y[Y_V_XBAR], y[Y_THETA_XBAR], h0, h1, h2, h3, lw,
                                        paper_heading)
        out[Y_RHO_A], out[Y_RHO_B] = ra, rb
        return out

    return rhs


def _step(rhs: Any, scheme: str, t: float, y: list[float], dt: float, held: tuple[float, ...],
          comp_held: Any) -> list[float]:
    if scheme == "euler":
        k1 = rhs(t, y, held, comp_held)
        return [a + dt * b for a, b in zip(y, k1, strict=True)]
    h2 = 0.5 * dt
    k1 = rhs(t, y, held, comp_held)
    k2 = rhs(t + h2, [a + h2 * b for a, b in zip(y, k1, strict=True)], held, comp_held)
    k3 = rhs(t + h2, [a + h2 * b for a, b in zip(y, k2, strict=True)], held, comp_held)
    k4 = rhs(t + dt, [a + dt * b for a, b in zip(y, k3, strict=True)], held, comp_held)
    return [a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4, strict=True)]


def _diverged(y: list[float]) -> bool:
    return not all(map(math.isfinite, y)) or diverged_state(y[Y_V_A], y[Y_V_B], y[Y_RHO_A],
                                                            y[Y_RHO_B])


def simulate(scenario: Scenario, controller: str | Controller = "edsr", *, seed: int = 0,
             recorder: Any = None) -> Trajectory:
    """Run the closed loop once, on the kernel that ``scenario.sim.kernel`` names.

    ``"fast"`` (default) runs :func:`edsr.fast_loop.simulate_fast` for the registered ``edsr``
    and ``baseline`` controllers and their subclasses that redefine nothing it compiles, with
    eq19's corner minimum (any other controller object, with a warning once, and
    ``cbf.robust_min = "interval"`` run on the reference kernel: :func:`kernel_for`);
    ``"reference"`` runs :func:`simulate_reference`, the readable loop. Both give the same
    outcome (``python -m benchmarks``, ``tests/test_fast_loop.py``).

    Parameters
    ----------
    scenario
        A validated scenario (:func:`edsr.scenario.load_scenario`).
    controller
        A registered controller name (``"edsr"``, ``"baseline"``) or a controller object.
    seed
        Seeds the HDV policy and disturbance streams (``numpy.random.SeedSequence(seed)``).
    recorder
        Optional object with ``write(trajectory)``, called once with the finished run. If it
        also has ``stop_requested() -> bool`` (polled every sample), True ends the run early
        with termination ``"stopped"`` (:class:`edsr.runfile.McapRecorder` on SIGTERM). If it
        has ``progress(k_done, window)``, that is called every sample with the number of
        samples integrated so far and ``window(k0, k1)``, which returns the Trajectory of
        samples k0..k1-1 (grid rows k0*M..k1*M-1, times as in the whole run): the recorder
        writes the run file as the run goes.

    Returns
    -------
    Trajectory
    """
    wall0 = time.perf_counter()
    try:
        ctrl = make_controller(controller, scenario) if isinstance(controller, str) \
            else controller
        adapt = getattr(ctrl, "adapt_scenario", None)
        if adapt is not None:   # a controller made of scenario options (edsr_repaired)
            scenario = adapt(scenario)
    except BaseException:
        # refused before the run started: nothing was recorded, so the recorder's temporary
        # file is removed (a report that went on left a 0-byte case009.mcap.XXXXXXXX.tmp)
        close = getattr(recorder, "close", None)
        if close is not None:
            close()
        raise
    stop_requested = getattr(recorder, "stop_requested", None)
    progress = getattr(recorder, "progress", None)
    if kernel_for(scenario, ctrl) == "fast":
        from .fast_loop import simulate_fast

        fast_progress = None
        if progress is not None:
            def fast_progress(k_done: int, window: Any) -> None:
                # the recorder's windows as Trajectories (built only when it asks for one)
                progress(k_done, lambda k0, k1: build_fast(scenario, ctrl, seed,
                                                           window(k0, k1), wall0, k0=k0))

        run = simulate_fast(scenario, bool(getattr(ctrl, "compensates", False)), seed=seed,
                            stop_requested=stop_requested, progress=fast_progress)
        traj = build_fast(scenario, ctrl, seed, run, wall0)
    else:
        traj = simulate_reference(scenario, ctrl, seed=seed, wall0=wall0,
                                  stop_requested=stop_requested, progress=progress)
    if recorder is not None:
        recorder.write(traj)
    return traj


class ReferenceKernelWarning(UserWarning):
    """A controller asked for the fast kernel runs on the (~300x slower) reference kernel."""


#: What the fast kernel compiles of a built-in controller: a subclass that redefines none of
#: these runs on it (a renamed EDSR, say); one that does runs on the reference kernel.
COMPILED_MEMBERS = ("__init__", "start", "on_sample", "compensation", "compensates")
_WARNED: set[type] = set()


def _fast_controllers() -> tuple[type, ...]:
    from .controllers.event_qp import BaselineController, EdsrController
    from .controllers.repaired import EdsrRepairedController

    return (BaselineController, EdsrController, EdsrRepairedController)


def compiled_form(cls: type) -> type | None:
    """The built-in controller whose compiled form runs ``cls`` exactly, or None.

    That is ``cls`` itself when it is ``EdsrController`` or ``BaselineController``, or the one
    it subclasses when it redefines none of :data:`COMPILED_MEMBERS` (only its name, say).
    """
    for base in _fast_controllers():
        if issubclass(cls, base) and all(getattr(cls, m) is getattr(base, m)
                                         for m in COMPILED_MEMBERS):
            return base
    return None


def kernel_for(scenario: Scenario, ctrl: Any) -> str:
    """``"fast"`` or ``"reference"``: the kernel :func:`simulate` runs ``ctrl`` on.

    The fast kernel when the scenario asks for it (``sim.kernel``, eq19 by corners) and the
    controller has a compiled form (:func:`compiled_form`). A controller without one, when
    the fast kernel was asked for, runs on the reference kernel with a
    :class:`ReferenceKernelWarning`, once per class and process (never silently).
    """
    if scenario.sim.kernel != "fast" or scenario.cbf.robust_min != "corners":
        return "reference"
    if compiled_form(type(ctrl)) is not None:
        return "fast"
    if type(ctrl) not in _WARNED:
        _WARNED.add(type(ctrl))
        warnings.warn(f"controller {getattr(ctrl, 'name', type(ctrl).__name__)!r} "
                      f"({type(ctrl).__qualname__}) has no compiled form: it runs on the "
                      "reference kernel (~300x slower). Subclasses of the built-in controllers "
                      f"that redefine none of {', '.join(COMPILED_MEMBERS)} run on the fast "
                      "kernel.", ReferenceKernelWarning, stacklevel=3)
    return "reference"


def simulate_reference(scenario: Scenario, ctrl: Controller, *, seed: int = 0,
                       wall0: float | None = None, stop_requested: Any = None,
                       progress: Any = None) -> Trajectory:
    """The readable reference loop: Python RK4 over closures, controller objects per sample.

    Parameters and result as :func:`simulate` (``stop_requested`` and ``progress`` are the
    recorder's hooks).
    """
    wall0 = time.perf_counter() if wall0 is None else wall0
    sim = scenario.sim
    lw = scenario.cav.wheelbase_m
    K, M, dt, ts = sim.n_samples, sim.inner_steps, sim.inner_dt_s, sim.ts_s
    attack = AttackSignal(scenario.attack)
    driver = HdvDriver(scenario.hdv, n_samples=K, ts_s=ts, seed=np.random.SeedSequence(seed))
    rhs = _make_rhs(scenario, ctrl, attack)
    veh = scenario.vehicles
    x0 = np.array([veh.A, veh.B, veh.H, veh.U], dtype=float)
    y = [*x0.ravel().tolist(), *veh.H, *scenario.compensator.rho0]
    memory = ctrl.start(scenario, x0)
    hold_comp = scenario.compensator.evaluation == "hold"
    vd = scenario.cav.v_desired_mps

    grid: list[list[float]] = []
    rec_k: list[tuple[Command, SampleRecord, np.ndarray, np.ndarray]] = []
    comp_rec: list[tuple[float, float, float, float] | None] = []
    termination, t_complete = Termination.HORIZON, None
    k = 0
    t_k = 0.0
    def window(k0: int, k1: int) -> Trajectory:
        return _assemble(scenario, ctrl, seed, grid[k0 * M:k1 * M], rec_k[k0:k1],
                         comp_rec[k0:k1], Termination.STOPPED, None, wall0, dt, M, k0=k0)

    while k < K:
        t_k = k * ts
        if progress is not None:
            progress(k, window)
        if sim.stop_on_completion and lane_change_complete(k, y[Y_Y_B],
                                                           scenario.road.lane_width_m,
                                                           sim.sigma_m):
            termination, t_complete = Termination.COMPLETED, t_k
            break
        if stop_requested is not None and stop_requested():
            termination = Termination.STOPPED
            break
        x_now = np.array(y[:16]).reshape(4, 4)
        xi_h = driver.inputs(k, x_now[2])
        d = driver.disturbance(k)
        xdot_h = np.array(hdv_rates(x_now[2], xi_h, d, lw))
        obs = Observation(t=t_k, k=k, x=x_now, xdot_h=xdot_h, xbar_h=np.array(y[Y_XBAR]),
                          rho_hat=np.array(y[Y_RHO]))
        cmd, memory, rec = ctrl.on_sample(obs, memory)
        rec_k.append((cmd, rec, xi_h, d))
        if rec.stop:
            termination = Termination.QP_INFEASIBLE
            break
        y[Y_XBAR] = [float(v) for v in cmd.xbar_h]
        vref = cmd.v_ref if cmd.v_ref is not None else np.full(2, vd)
        held = (float(cmd.u_s[0]), float(cmd.phi[0]), float(cmd.u_s[1]), float(cmd.phi[1]),
                float(xi_h[0]), float(xi_h[1]), *map(float, d), *map(float, cmd.h),
                float(vref[0]), float(vref[1]), t_k)
        ref_now = vref if scenario.compensator.error == "reference_model" else (vd, vd)
        comp_held = (ctrl.compensation(t_k, y[Y_V_A] - ref_now[0], y[Y_V_B] - ref_now[1],
                                       y[Y_RHO_A], y[Y_RHO_B])
                     if hold_comp else None)
        comp_rec.append(comp_held)
        try:
            for m in range(M):
                grid.append(y)
                y = _step(rhs, sim.integrator, t_k + m * dt, y, dt, held, comp_held)
                if _diverged(y):
                    raise _Diverged
        except (_Diverged, ValueError, OverflowError, ZeroDivisionError):
            termination = Termination.DIVERGED
            break
        k += 1
    else:
        t_k = K * ts
    if termination != Termination.DIVERGED:  # the state reached at the last sample (or T_f)
        grid.append(y)
    if not grid:  # stopped before the first step: keep the initial point
        grid.append(y)
    return _assemble(scenario, ctrl, seed, grid, rec_k, comp_rec, termination, t_complete,
                     wall0, dt, M)


def _assemble(scenario: Scenario, ctrl: Controller, seed: int, grid: list[list[float]],
              rec_k: list[tuple[Command, SampleRecord, np.ndarray, np.ndarray]],
              comp_rec: list[Any], termination: Termination, t_complete: float | None,
              wall0: float, dt: float, M: int, *, k0: int = 0) -> Trajectory:
    # k0 > 0: a window of the run from sample k0 on (grid row k0 * M on), for a recorder
    Y = np.array(grid, dtype=float).reshape(-1, N_Y)
    N = Y.shape[0]
    n = np.arange(N)
    # gamma and gamma_hat at the times the integration evaluated them: t_k + m dt
    t = (n // M + k0) * scenario.sim.ts_s + (n % M) * dt
    x = Y[:, :16].reshape(N, 4, 4)
    rho = Y[:, 20:22]
    Kr = len(rec_k)
    k_of_n = np.minimum(n // M, max(Kr - 1, 0))
    attack = AttackSignal(scenario.attack)
    gamma = attack.sample(t)
    vd = scenario.cav.v_desired_mps
    eps = x[:, :2, 3] - vd
    if scenario.compensator.error == "reference_model" and Kr:
        # what eq24 was fed: v - v_ref(t), v_ref(t) = v_ref(t_k) + u^s (t - t_k)
        vref = np.array([c.v_ref for c, *_ in rec_k]).reshape(Kr, 2)
        us = np.array([c.u_s for c, *_ in rec_k]).reshape(Kr, 2)
        tau = (t - (k_of_n + k0) * scenario.sim.ts_s)[:, None]
        eps = x[:, :2, 3] - reference_speed(vref[k_of_n], us[k_of_n], tau)
    if scenario.compensator.evaluation == "hold" and comp_rec and comp_rec[0] is not None:
        held = np.array([c[:2] for c in comp_rec]).reshape(-1, 2)
        ghat = held[np.minimum(k_of_n, len(held) - 1)]
    else:
        ghat = np.array([ctrl.compensation(float(tn), float(ea), float(eb), float(ra),
                                           float(rb))[:2]
                         for tn, (ea, eb), (ra, rb) in zip(t, eps, rho, strict=True)])
        ghat = ghat.reshape(N, 2)
    recs = [r[1] for r in rec_k]
    samples = {
        "u_s": np.array([c.u_s for c, *_ in rec_k]).reshape(Kr, 2),
        "phi": np.array([c.phi for c, *_ in rec_k]).reshape(Kr, 2),
        "h": np.array([c.h for c, *_ in rec_k]).reshape(Kr, 4),
        "xi_h": np.array([r[2] for r in rec_k]).reshape(Kr, 2),
        "disturbance": np.array([r[3] for r in rec_k]).reshape(Kr, 4),
        "delta": np.array([r.delta for r in recs]).reshape(Kr, 4),
        "triggered": np.array([r.triggered for r in recs], dtype=bool),
        "reasons": tuple(",".join(r.reasons) for r in recs),
        "qp_status": tuple(r.status for r in recs),
        "qp_backup": tuple(r.backup for r in recs),
        "solve_s": np.array([r.solve_s for r in recs], dtype=float),
        "e_pre": np.array([r.e for r in recs]).reshape(Kr, 4),
        "e_dot_pre": np.array([r.e_dot for r in recs]).reshape(Kr, 4),
        "min_margin": np.array([r.min_margin for r in recs], dtype=float),
    }
    return build(scenario, getattr(ctrl, "name", type(ctrl).__name__), seed, Y, samples,
                 gamma, ghat, termination, t_complete, wall0, k0=k0)


def build_fast(scenario: Scenario, ctrl: Controller, seed: int, run: Any,
               wall0: float, *, k0: int = 0) -> Trajectory:
    """Trajectory of a :class:`edsr.fast_loop.FastRun` (grid signals recorded compiled);
    ``k0``: the run is a window from sample k0 on."""
    from . import fast_loop as fl
    from .integrate import SIG

    sig = {name: run.sig[:, SIG.slice(name)].reshape(-1, *SIG.shape(name)) for name in SIG.names}
    return build(scenario, getattr(ctrl, "name", type(ctrl).__name__), seed, run.grid,
                 fl.sample_arrays(run), sig["gamma"], sig["gamma_hat"], run.termination,
                 run.t_complete, wall0, recorded=(sig["u_applied"], sig["e_dot"]), k0=k0)


def build(scenario: Scenario, controller: str, seed: int, Y: np.ndarray,
          samples: dict[str, Any], gamma: np.ndarray, ghat: np.ndarray, termination: Termination,
          t_complete: float | None, wall0: float, *,
          recorded: tuple[np.ndarray, np.ndarray] | None = None, k0: int = 0) -> Trajectory:
    """The :class:`Trajectory` of a grid ``Y`` (N, 22) and per-sample arrays (either kernel).

    The reference kernel leaves ``u_applied`` and ``e_dot`` to be computed here from the held
    inputs; the fast kernel records them during integration and passes the pair as
    ``recorded`` (the same model functions, compared in ``tests/test_fast_loop.py``).
    ``k0 > 0``: ``Y`` and ``samples`` are a window of the run from sample k0 (grid row
    k0 * M) on.
    """
    dt, M = scenario.sim.inner_dt_s, scenario.sim.inner_steps
    N = Y.shape[0]
    t = np.arange(k0 * M, k0 * M + N) * dt
    x = Y[:, STATE.slice("x")].reshape(N, *STATE.shape("x"))
    xbar = Y[:, STATE.slice("xbar_h")]
    rho = Y[:, STATE.slice("rho_hat")]
    u_s, h, xi_h, dist = samples["u_s"], samples["h"], samples["xi_h"], samples["disturbance"]
    Kr = u_s.shape[0]
    if recorded is not None:
        u_app, e_dot = recorded
    elif Kr:
        k_of_n = np.minimum(np.arange(N) // M, Kr - 1)
        sat, lo, hi = (scenario.qp.input_bounds == "saturate_applied", scenario.cav.u_min,
                       scenario.cav.u_max)
        u_app = np.array([applied_input(us, gh, sat, lo, hi) for us, gh in
                          zip(u_s[k_of_n].ravel().tolist(), ghat.ravel().tolist(),
                              strict=True)]).reshape(N, 2)
        e_dot = _e_dot_grid(scenario, x[:, 2], xbar, xi_h[k_of_n], dist[k_of_n], h[k_of_n])
    else:
        u_app = np.zeros((N, 2))
        e_dot = np.zeros((N, 4))
    return Trajectory(
        scenario=scenario, controller=controller, seed=seed,
        t=t, x=x, xbar_h=xbar, rho_hat=rho, gamma=gamma, gamma_hat=ghat, u_applied=u_app,
        e=x[:, 2] - xbar, e_dot=e_dot,
        sample_t=np.arange(k0, k0 + Kr) * scenario.sim.ts_s, u_s=u_s, phi=samples["phi"],
        delta=samples["delta"], h=h, xi_h=xi_h, disturbance=dist,
        triggered=samples["triggered"], reasons=samples["reasons"],
        qp_status=samples["qp_status"], qp_backup=samples["qp_backup"], solve_s=samples["solve_s"],
        e_pre=samples["e_pre"], e_dot_pre=samples["e_dot_pre"],
        min_margin=samples["min_margin"],
        termination=termination, t_complete=t_complete, t_end=float(t[-1]),
        wall_s=time.perf_counter() - wall0,
    )


def _e_dot_grid(scenario: Scenario, x_h: np.ndarray, xbar: np.ndarray, xi_h: np.ndarray,
                dist: np.ndarray, h: np.ndarray) -> np.ndarray:
    """e_dot = xdot_H - f_a(xbar_H) at every grid point, from the held inputs (reference)."""
    lw = scenario.cav.wheelbase_m
    paper = scenario.estimator.heading_model == "paper"
    out = np.empty((x_h.shape[0], 4))
    for n, (xn, xb, xi, d, hn) in enumerate(zip(x_h.tolist(), xbar.tolist(), xi_h.tolist(),
                                                 dist.tolist(), h.tolist(), strict=True)):
        xdot = hdv_rates_of(xn[3], xn[2], xi[0], xi[1], d[0], d[1], d[2], d[3], lw)
        fa = adaptive_rates_of(xb[3], xb[2], hn[0], hn[1], hn[2], hn[3], lw, paper)
        out[n] = (xdot[0] - fa[0], xdot[1] - fa[1], xdot[2] - fa[2], xdot[3] - fa[3])
    return out


def _run_one(job: tuple[Scenario, str, int, Any]) -> Any:
    scenario, controller, seed, reduce = job
    traj = simulate(scenario, controller, seed=seed)
    return traj if reduce is None else reduce(traj)


def simulate_many(pairs: Iterable[tuple[Scenario, int]], *, controller: str = "edsr",
                  workers: int = 1, reduce: Callable[[Trajectory], Any] | None = None,
                  chunksize: int | None = None, executor: Any = None) -> list[Any]:
    """Run many (scenario, seed) pairs, in this process or across ``workers`` processes.

    Each run is exactly :func:`simulate` (``simulate(scenario, controller, seed=seed)``): a
    run's result depends on its pair only, so the list is identical, entry by entry and bit by
    bit (timings ``wall_s``/``solve_s`` aside), to one-by-one runs, whatever ``workers`` is.

    Parameters
    ----------
    pairs
        (scenario, seed) pairs, in the order the results are returned.
    controller
        A registered controller name (a name, so that it can be sent to worker processes).
    workers
        1 runs in-process; more uses a ``concurrent.futures.ProcessPoolExecutor``.
    reduce
        Optional picklable function applied to each Trajectory inside the worker (for example
        :func:`edsr.trajectory.summary`), to send back less than the whole trajectory.
    chunksize
        Runs sent to a worker at a time (default: spread the pairs in ~4 chunks per worker).
    executor
        An open ``concurrent.futures.Executor`` to run on instead of a new process pool (kept
        open: a campaign reuses its warm workers, which have paid their imports and the numba
        cache load once). ``workers`` then only sets the default chunk size.

    Returns
    -------
    list
        One Trajectory (or ``reduce(trajectory)``) per pair.

    Examples
    --------
    >>> from edsr.scenario import load_scenario
    >>> sc = load_scenario("paper", ["sim.t_final_s=0.1"])
    >>> [t.steps for t in simulate_many([(sc, 0), (sc, 1)], controller="baseline")]
    [2, 2]
    """
    jobs = [(sc, controller, int(seed), reduce) for sc, seed in pairs]
    if workers < 1:
        raise InvalidScenario(f"workers must be >= 1, got workers={workers!r}")
    if executor is None and (why := too_many_workers(workers, "workers")):
        raise InvalidScenario(why, field="workers")
    chunk = chunksize or max(1, math.ceil(len(jobs) / (4 * workers)))
    if executor is not None:
        return list(executor.map(_run_one, jobs, chunksize=chunk))
    if workers == 1 or len(jobs) <= 1:
        return [_run_one(job) for job in jobs]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_run_one, jobs, chunksize=chunk))
