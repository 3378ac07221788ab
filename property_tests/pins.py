"""Findings pinned by their numbers (docs/FINDINGS.md): what each counterexample does.

A strict xfail holds as long as the subject fails *somehow*; a pin says how: which property
fails, on which barrier or component (the start of the result's ``detail``), when (within a
sample) and by how much (a band around the measured margin). So a change that makes a
controller fail differently (a sign moved in the compensator, other HDV draws) fails the pin.
:data:`PINS` is the table; ``property_tests/test_pins.py`` checks every row and the
mutation harness (:mod:`property_tests.mutants`) runs it on both kernels.

Each row also pins what *does* hold on the counterexample (``held=True`` rows), e.g. F1's
"safe until the first infeasible QP".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from edsr.properties import PropertyResult

from . import examples as E
from .runs import CHECKS, trajectory
from .strategies import Case

#: One sample of the paper's scenario (Ts), s: the time tolerance of a pin.
SAMPLE_S = 0.05

@dataclass(frozen=True, slots=True, kw_only=True)
class Pin:
    """One number-pinned verdict of one check on one counterexample.

    Attributes
    ----------
    finding
        The finding's label in docs/FINDINGS.md (F1 ... F10).
    case, controller, check
        The run (a name of :data:`property_tests.examples.ALL`, a controller) and the check
        (a key of :data:`CHECKS`).
    held
        The expected verdict.
    starts
        The expected start of ``detail`` (which barrier / component failed).
    t_s
        Expected first violation time (s), within ``t_tol_s``; None when held.
    margin
        (lo, hi): the band the margin must lie in (units of the check).
    fallback
        ``qp.on_infeasible`` of the run (the examples use ``hold``).
    """

    finding: str
    case: str
    controller: str
    check: str
    held: bool
    starts: str = ""
    t_s: float | None = None
    t_tol_s: float = SAMPLE_S + 1e-3
    margin: tuple[float, float] = (-math.inf, math.inf)
    fallback: str = "hold"

    @property
    def id(self) -> str:
        fb = "" if self.fallback == "hold" else f"-{self.fallback}"
        return f"{self.finding}-{self.case}-{self.controller}-{self.check}{fb}"

    def subject(self) -> Case:
        case = E.ALL[self.case]
        if self.fallback == "hold":
            return case
        return case.with_fallback(self.fallback)

    def mismatch(self, result: PropertyResult) -> list[str]:
        """What differs from the pin (empty: it matches)."""
        out = []
        if result.held != self.held:
            out.append(f"held={result.held}, pinned {self.held}")
        if not result.detail.startswith(self.starts):
            out.append(f"detail does not start with {self.starts!r}")
        if self.t_s is None:
            if result.first_violation_t is not None:
                out.append(f"first violation at t={result.first_violation_t}, pinned none")
        elif result.first_violation_t is None or not (
                abs(result.first_violation_t - self.t_s) <= self.t_tol_s):
            out.append(f"first violation at t={result.first_violation_t}, pinned "
                       f"{self.t_s} +- {self.t_tol_s}")
        lo, hi = self.margin
        if not (lo <= result.margin <= hi):
            out.append(f"margin={result.margin:.6g} outside the pinned [{lo:.6g}, {hi:.6g}]")
        return out


def around(value: float, rel: float = 0.25) -> tuple[float, float]:
    """The band value +- rel |value| (a measured margin and its tolerance)."""
    return (value - rel * abs(value), value + rel * abs(value))


def count(n: int, rel: float = 0.15) -> tuple[float, float]:
    """qp_feasibility's margin -(unusable solves) for about n unusable solves (+- rel)."""
    return (-n * (1 + rel), -n * (1 - rel))


P = Pin
#: Every finding of docs/FINDINGS.md for edsr and baseline, by its numbers (measured on the
#: fast kernel with goldfarb_idnani; the reference kernel agrees within the tolerances).
PINS: tuple[Pin, ...] = (
    # F1: EDSR's QP infeasible at 1.90 s without attack; holding, B-U < 0 at 2.755 s
    P(finding="F1", case="MINIMAL", controller="edsr", check="qp_feasibility", held=False,
      starts="61 of 100 solves unusable", t_s=1.90, margin=count(61)),
    P(finding="F1", case="MINIMAL", controller="edsr", check="forward_invariance", held=False,
      starts="B-U < 0", t_s=2.755, margin=around(-0.7048)),
    P(finding="F1", case="MINIMAL", controller="edsr", check="safe_until_infeasible",
      held=True, starts="min barrier", margin=(0.0, math.inf)),
    # (the UUB pins' B is the run's, 2 kappa_bar/alpha + min(s_i[3], the run's drift since the
    # last event), edsr.properties.run_uub_bound; until 2026-12-25 it was 2 m/s, with w_v,
    # and these margins and times were: F1 1.976; brake 2.758 s, -0.7729; F3 2.758 s, -6.011;
    # F7 4.612 s, -1.203; F16 4.993 s, -0.01372; F8 2.95 s, 1.979)
    P(finding="F1", case="MINIMAL", controller="edsr", check="speed_error_uub", held=True,
      margin=around(1.0453, 0.02)),
    # eq19 is active at an optimal solve (min row value ~0, not > 0): the QP's own
    # constraint check of F1's run; a min taken as a max in eq19's margin lifts it
    P(finding="F1", case="MINIMAL", controller="edsr", check="qp_solutions_valid", held=True,
      starts="39 optimal solves", margin=(0.0, 1e-9)),
    P(finding="F3", case="MINIMAL", controller="baseline", check="qp_solutions_valid",
      held=True, starts="100 optimal solves", margin=(0.0, 1e-9)),
    # eq24-25 on F1's run: the adaptive gain's range (the initial speed transient adapts it)
    P(finding="F1", case="MINIMAL", controller="edsr", check="compensator_sanity", held=True,
      starts="rho_hat in [0, 3.71], max |gamma_hat|/exp(rho_hat) = 1"),
    # F1 under the other fallbacks: terminate ends the run at the first infeasible QP (safe,
    # vacuously after it); brake does not save B either, and breaks UUB (|eps_A| 2.77 m/s)
    P(finding="F1", case="MINIMAL", controller="edsr", check="qp_feasibility", held=False,
      starts="1 of 39 solves unusable", t_s=1.90, margin=(-1.0, -1.0), fallback="terminate"),
    P(finding="F1", case="MINIMAL", controller="edsr", check="forward_invariance", held=True,
      starts="min barrier B-H", margin=around(0.2577, 0.1), fallback="terminate"),
    P(finding="F1", case="MINIMAL", controller="edsr", check="forward_invariance", held=False,
      starts="B-U < 0", t_s=2.767, margin=around(-0.6244), fallback="brake"),
    P(finding="F1", case="MINIMAL", controller="edsr", check="speed_error_uub", held=False,
      starts="|eps_A| reaches", t_s=2.819, margin=around(-1.0748), fallback="brake"),
    P(finding="F1", case="MINIMAL", controller="edsr", check="safe_until_infeasible",
      held=True, starts="min barrier B-H", margin=around(0.2577, 0.1), fallback="brake"),
    # F2: the baseline under a constant admissible attack: v_A > 35 from 3.565 s, QP feasible
    P(finding="F2", case="BASELINE_UNSAFE", controller="baseline", check="forward_invariance",
      held=False, starts="v_max_A < 0", t_s=3.565, margin=around(-2.279)),
    P(finding="F2", case="BASELINE_UNSAFE", controller="baseline",
      check="safe_until_infeasible", held=False, starts="v_max_A < 0", t_s=3.565,
      margin=around(-2.279)),
    P(finding="F2", case="BASELINE_UNSAFE", controller="baseline", check="qp_feasibility",
      held=True, starts="100 solves, all usable", margin=(0.0, 0.0)),
    P(finding="F2", case="BASELINE_UNSAFE", controller="edsr", check="forward_invariance",
      held=True, starts="min barrier B-U", margin=around(0.1195)),
    # F3: the baseline's |eps_B| = 7.8 m/s > 1.27 right after t_settle = 3.47 s, no attack
    P(finding="F3", case="MINIMAL", controller="baseline", check="speed_error_uub",
      held=False, starts="|eps_B| reaches", t_s=3.471, margin=around(-6.536)),
    P(finding="F3", case="MINIMAL", controller="baseline", check="uub_while_feasible",
      held=False, starts="|eps_B| reaches", t_s=3.471, margin=around(-6.536)),
    P(finding="F3", case="MINIMAL", controller="baseline", check="forward_invariance",
      held=True, starts="min barrier A-U", margin=around(0.8801, 0.05)),
    # F4: e_dot_theta = -v/L_w = 100 x nu_theta from t0, both controllers
    P(finding="F4", case="MINIMAL", controller="edsr", check="trigger_promise", held=False,
      starts="worst e_dot_theta at t=0.000s", t_s=0.0, t_tol_s=1e-9, margin=around(-99.0, 0.05)),
    P(finding="F4", case="MINIMAL", controller="baseline", check="trigger_promise",
      held=False, starts="worst e_dot_theta at t=0.000s", t_s=0.0, t_tol_s=1e-9,
      margin=around(-99.0, 0.05)),
    P(finding="F4", case="MINIMAL", controller="edsr", check="trigger_promise_after_t0",
      held=True, starts="worst e_x", margin=(0.99, 1.0)),
    P(finding="F4", case="MINIMAL", controller="baseline", check="trigger_promise_after_t0",
      held=True, starts="worst e_x", margin=(0.99, 1.0)),
    # F4's trigger: on a disturbed HDV eq21's e_dot condition fires at 60 of 100 samples
    # (thresholds nu; read from w instead it fires at 91)
    P(finding="F4", case="BASELINE_UNSAFE", controller="edsr", check="e_dot_events",
      held=True, starts="e_dot fired at 60 of 100 samples", margin=(60.0, 60.0)),
    # F7: |eps_A| = 3.2 m/s > 1.42 at 4.54 s, after the QP turned infeasible at 1.0 s
    P(finding="F7", case="EDSR_UUB", controller="edsr", check="speed_error_uub", held=False,
      starts="|eps_A| reaches", t_s=4.544, margin=around(-1.779)),
    P(finding="F7", case="EDSR_UUB", controller="edsr", check="qp_feasibility", held=False,
      starts="80 of 100 solves unusable", t_s=1.0, margin=count(80)),
    P(finding="F7", case="EDSR_UUB", controller="edsr", check="forward_invariance",
      held=False, starts="lane_lo_B < 0", t_s=1.662, margin=around(-32.54, 0.5)),
    # F16: EDSR's UUB fails with every QP usable: |eps_A| = 2.014 > 1.14 (at 1.14 first at
    # 4.63 s), an attack on A growing from 4.2 s that eq24's gain has not caught up with by
    # the end of the run
    P(finding="F16", case="EDSR_UUB_FEASIBLE", controller="edsr", check="uub_while_feasible",
      held=False, starts="|eps_A| reaches", t_s=4.63, margin=around(-0.8774, 0.05)),
    P(finding="F16", case="EDSR_UUB_FEASIBLE", controller="edsr", check="qp_feasibility",
      held=True, starts="100 solves, all usable", margin=(0.0, 0.0)),
    # F17: EDSR leaves the safe set with every QP optimal and no attack: B-U < 0 at 4.869 s
    # (eq24's relay cancels the QP's braking; the reference kernel: 4.865 s, -0.004928); the
    # baseline on the same case stays safe
    P(finding="F17", case="EDSR_UNSAFE_FEASIBLE", controller="edsr",
      check="safe_until_infeasible", held=False, starts="B-U < 0", t_s=4.869,
      margin=around(-0.004917)),
    P(finding="F17", case="EDSR_UNSAFE_FEASIBLE", controller="edsr", check="qp_feasibility",
      held=True, starts="100 solves, all usable", margin=(0.0, 0.0)),
    P(finding="F17", case="EDSR_UNSAFE_FEASIBLE", controller="baseline",
      check="forward_invariance", held=True, starts="min barrier A-U",
      margin=around(0.6048, 0.05)),
    # F8: the baseline's QP infeasible from 4.15 s (17 solves); it stays safe to 5 s
    P(finding="F8", case="BASELINE_INFEASIBLE", controller="baseline", check="qp_feasibility",
      held=False, starts="17 of 100 solves unusable", t_s=4.15, margin=count(17)),
    P(finding="F8", case="BASELINE_INFEASIBLE", controller="baseline",
      check="forward_invariance", held=True, starts="min barrier B-H",
      margin=around(0.6812, 0.1)),
    P(finding="F8", case="BASELINE_INFEASIBLE", controller="edsr", check="qp_feasibility",
      held=True, starts="100 solves, all usable", margin=(0.0, 0.0)),
    P(finding="F8", case="BASELINE_INFEASIBLE", controller="edsr", check="uub_while_feasible",
      held=True, starts="max |eps| after 2.99s", margin=around(1.0456, 0.02)),
    # F9: the literal HDV policy: infeasible at the second sample (t = 0.05 s)
    P(finding="F9", case="LITERAL", controller="edsr", check="qp_feasibility", held=False,
      starts="1 of 2 solves unusable", t_s=0.05, t_tol_s=1e-6, margin=(-1.0, -1.0)),
    P(finding="F9", case="LITERAL", controller="baseline", check="qp_feasibility",
      held=False, starts="1 of 2 solves unusable", t_s=0.05, t_tol_s=1e-6,
      margin=(-1.0, -1.0)),
    # F10 (the default goldfarb_idnani backend; DAQP's numerical_error is in FINDINGS.md):
    # the heading-rate disturbance alone: baseline 10 infeasible solves from 2.2 s, safe
    P(finding="F10", case="DAQP_NUMERICAL", controller="baseline", check="qp_feasibility",
      held=False, starts="10 of 100 solves unusable", t_s=2.2, margin=count(10, 0.3)),
    P(finding="F10", case="DAQP_NUMERICAL", controller="baseline",
      check="forward_invariance", held=True, starts="min barrier A-U",
      margin=around(0.8801, 0.05)),
    P(finding="F10", case="DAQP_NUMERICAL", controller="edsr", check="forward_invariance",
      held=False, starts="lane_lo_B < 0", t_s=2.627, margin=around(-20.59, 0.5)),
)


def result(pin: Pin) -> PropertyResult:
    """The pinned check on the pinned run."""
    return CHECKS[pin.check](trajectory(pin.subject(), pin.controller))
