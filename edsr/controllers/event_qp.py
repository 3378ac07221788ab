"""The event-driven CBF-CLF QP controller (eq18-eq21) with and without compensation (eq23-25).

:class:`EdsrController` is the paper's EDSR; :class:`BaselineController` is the same
event-driven QP without attack compensation (the paper's comparison, Xiao et al. 2022).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import estimator, trigger
from ..compensator import gamma_hat, reference_speed, rho_hat_rate
from ..qp.checks import checked_solve
from ..qp.problem import get_backend
from ..robust_set import robust_rows
from ..safety_qp import AssembledQp, assemble, backup_soft_mask, eq19_row_margin, soft_problem
from ..scenario import Scenario
from ..trajectory import BACKUP_LABELS
from .base import Command, Observation, SampleRecord


@dataclass(frozen=True, slots=True, kw_only=True)
class QpMemory:
    """Controller state between samples."""

    x_event: np.ndarray      # (4, 4) states at the last event
    xbar_event: np.ndarray   # (4,) HDV estimate right after the last event
    h: np.ndarray            # (4,) adaptive terms of eq14
    xi: np.ndarray           # (4,) input in force [u_A^s, phi_A, u_B^s, phi_B]
    n_events: int = 0
    v_ref: np.ndarray | None = None   # (2,) reference model at the current sample


class EventDrivenQp:
    """Trigger (eq21), HDV estimator (eq13, eq14) and QP (eq20) at the sampling instants."""

    name = "event_qp"
    compensates = False
    #: The theorem the controller claims (what ``edsr audit`` checks a run against).
    theorem = "theorem1"

    def __init__(self, scenario: Scenario) -> None:
        self._sc = scenario
        self._backend = get_backend(scenario.qp.backend)

    def start(self, scenario: Scenario, x0: np.ndarray) -> QpMemory:
        return QpMemory(x_event=x0.copy(), xbar_event=x0[2].copy(), h=np.zeros(4),
                        xi=np.zeros(4), v_ref=x0[:2, 3].copy())

    def on_sample(self, obs: Observation,
                  memory: QpMemory) -> tuple[Command, QpMemory, SampleRecord]:
        sc = self._sc
        lw = sc.cav.wheelbase_m
        if obs.k > 0 and memory.v_ref is not None:   # v_ref' = u^s over the last sample
            memory = replace(memory, v_ref=reference_speed(
                memory.v_ref, memory.xi[[0, 2]], sc.sim.inner_steps * sc.sim.inner_dt_s))
        x_h = obs.x[2]
        e, e_dot = estimator.errors(x_h, obs.xdot_h, obs.xbar_h, memory.h, sc.estimator, lw)
        mode = sc.trigger.mode
        if obs.k == 0:
            reasons: tuple[str, ...] = ("initial",)
        elif mode == "every_sample":
            reasons = ("sample",)
        elif mode == "never":
            reasons = ()
        elif sc.trigger.lookahead:
            reasons = trigger.lookahead_reasons(e, e_dot, obs.x, memory.x_event, obs.xbar_h,
                                                memory.xbar_event, memory.xi, memory.h, sc)
        else:
            reasons = trigger.reasons(e, e_dot, obs.x[:2], memory.x_event[:2], obs.xbar_h,
                                      memory.xbar_event, sc.trigger)
        if not reasons:
            cmd = Command(u_s=memory.xi[[0, 2]], phi=memory.xi[[1, 3]], xbar_h=obs.xbar_h,
                          h=memory.h, v_ref=memory.v_ref)
            return cmd, memory, SampleRecord(triggered=False, e=e, e_dot=e_dot)
        if obs.k == 0 and sc.estimator.init == "paper":
            # Section IV: xbar_H(t0) = x_H(t0), h(t0) = 0; eq13 applies for k >= 1
            xbar, h = x_h.copy(), np.zeros(4)
        elif obs.k == 0:   # estimator.init = "match": eq13's match at t0 too
            xbar, h = estimator.reset(x_h, obs.xdot_h, obs.xbar_h, memory.h,
                                      replace(sc.estimator, h_update="match"), lw)
        else:
            xbar, h = estimator.reset(x_h, obs.xdot_h, obs.xbar_h, memory.h, sc.estimator, lw)
        x_model = obs.x.copy()
        # a state far off the road (an HDV hurled 1e298 m) makes eq19's rows inf or NaN: those
        # are the values, which the QP's checks (edsr.qp.checks) and the verdict judge, as on
        # the fast kernel, whose compiled rows give them without numpy's warnings on stderr
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            rows = robust_rows(x_model, xbar, h, sc)
            qp = assemble(rows, x_model, sc, memory.xi)
        res = checked_solve(self._backend, qp.problem)
        stop = False
        backup = ""
        solve_s = res.solve_s
        if res.status.usable:
            xi = res.z[:4].copy()
            delta = res.z[4:8].copy()
        elif sc.qp.on_infeasible == "backup":
            xi, delta, backup, backup_s = self._backup(qp, memory.xi)
            solve_s += backup_s
        else:
            delta = np.full(4, np.nan)
            fallback = sc.qp.on_infeasible
            if fallback == "brake":
                xi = np.array([sc.cav.u_min, 0.0, sc.cav.u_min, 0.0])
            else:
                xi = memory.xi.copy()
                stop = fallback == "terminate"
        margin = min((eq19_row_margin(r, xi) for r in rows), default=np.nan)
        cmd = Command(u_s=xi[[0, 2]], phi=xi[[1, 3]], xbar_h=xbar, h=h, v_ref=memory.v_ref)
        mem = replace(memory, x_event=obs.x.copy(), xbar_event=xbar.copy(), h=h, xi=xi,
                      n_events=memory.n_events + 1)
        rec = SampleRecord(triggered=True, reasons=reasons, status=res.status.value,
                           solve_s=solve_s, delta=delta, e=e, e_dot=e_dot,
                           min_margin=margin, stop=stop, backup=backup)
        return cmd, mem, rec

    def _backup(self, qp: AssembledQp,
                xi_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, str, float]:
        """``qp.on_infeasible = "backup"``: eq20 re-solved with a prioritised set of its CBF
        rows made soft (:func:`edsr.safety_qp.backup_softens`, :func:`soft_problem`), level 1
        then level 2; the last input held if neither is usable (``held_misreported`` when a
        level's verdict was contradicted by :func:`edsr.qp.checks.checked_solve`). Returns
        (xi, delta, the :data:`edsr.trajectory.BACKUP_LABELS` value, the levels' solve time in
        s, which the sample's ``solve_s`` adds to eq20's, as the fast kernel does)."""
        held = "held"
        solve_s = 0.0
        for level in (1, 2):
            res = checked_solve(self._backend, soft_problem(
                qp.problem, backup_soft_mask(qp.row_names, level)))
            solve_s += res.solve_s
            if res.status.usable:
                return res.z[:4].copy(), res.z[4:8].copy(), BACKUP_LABELS[level], solve_s
            if res.status.misreported:
                held = "held_misreported"
        return xi_prev.copy(), np.full(4, np.nan), held, solve_s

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        return 0.0, 0.0, 0.0, 0.0


class BaselineController(EventDrivenQp):
    """The paper's comparison: the event-driven CBF-CLF QP, no attack compensation."""

    name = "baseline"


class EdsrController(EventDrivenQp):
    """The paper's EDSR: the event-driven QP plus the compensator u = u^s - gamma_hat (eq23)."""

    name = "edsr"
    compensates = True

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        comp = scenario.compensator
        self._c = comp.c
        self._alpha = comp.alpha
        self._floor = comp.boundary_layer
        self._drift = comp.rho_drift

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        c, al, bl, dr = self._c, self._alpha, self._floor, self._drift
        return (gamma_hat(t, eps_a, rho_a, c[0], bl[0]), gamma_hat(t, eps_b, rho_b, c[1], bl[1]),
                rho_hat_rate(eps_a, al[0], dr[0]), rho_hat_rate(eps_b, al[1], dr[1]))
