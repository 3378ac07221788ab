"""Model-level invariants on runs with the model's options, trigger boxes that skip samples
and B across the road (:mod:`property_tests.option_strategies`).

The main suite (``test_properties.py``, its HOLDS tables and ``pins.py``) checks the paper's
claims on the paper's model: its strategies never set a compensator, CBF, CLF, estimator or
trigger option (docs/MODEL_CHOICES.md), its 1 cm trigger boxes fire at every sample, and B
starts within 0.2 m of y = 0. This module leaves those alone and checks, on runs that do set
them, what must hold whatever the option, because the model says so, not the paper's theorem:

* :func:`finite_or_diverged`: every recorded signal is finite, or the run ended ``diverged``;
* :func:`events_as_eq21_says`: an event fires exactly where the trigger says: at t0, at every
  sample under ``every_sample``, never after t0 under ``never``, and under ``event`` exactly
  the reasons eq21 gives on the recorded pre-reset values (restated here from eq21, not
  :func:`edsr.trigger.eq21_bits`; under ``trigger.lookahead`` restated too, from
  docs/MODEL_CHOICES.md: :func:`lookahead_eq21`, not :mod:`edsr.trigger`'s
  ``lookahead_bits``, which both kernels call), both ways: no missed event and no spurious
  one; :func:`test_lookahead_rule_at_its_bounds` holds the reference's
  :func:`edsr.trigger.lookahead_reasons` to the restated rule at each bound exactly;
* :func:`held_between_events`: between events the QP's input, the adaptive terms h and the
  recorded status ('held', no slack, no eq19 margin) stay as the last event left them; an
  unusable solve applies its fallback (hold: the previous input, brake: u_min and phi = 0,
  terminate: the run stops there);
* :func:`applied_input_follows_eq23`: u = u^s - gamma_hat on the grid (clipped, and then in
  [u_min, u_max], under ``qp.input_bounds = saturate_applied``); gamma_hat = 0 and rho_hat
  constant without a compensator; gamma_hat constant over a sample under
  ``compensator.evaluation = hold``;
* :func:`compensator_law`: rho_hat never decreases (eq25, also with ``rho_drift``) and
  |gamma_hat| <= exp(rho_hat) (eq24) on every run that did not diverge
  (:func:`edsr.properties.compensator_sanity`);
* :func:`verdicts_match_margins`: the run's verdicts (``edsr simulate``'s summary,
  forward invariance, QP feasibility, termination) agree with its recorded barriers, statuses
  and states;
* :func:`test_kernels_agree_with_options`: both kernels give the same run within
  ``tests/test_kernel_parity.py``'s tolerances (``RTOL = ATOL = 1e-7``, runs of 0.6 s;
  :data:`LOOSE` where ``cbf.lg_sign = previous`` meets backup level 2, pinned).

Documented outcomes the checks accept and a test states: ``compensator.evaluation = hold``
can diverge (:func:`test_a_held_compensator_diverges_and_says_so`); the parity limit above
(:func:`test_previous_with_soft_pairs_is_where_parity_is_loose`). Found and fixed here:
``cbf.lg_sign = previous`` read the sign of a rounding-level input
(:data:`PREVIOUS_SIGN_OF_ZERO`, ``edsr.safety_qp.PREVIOUS_ZERO``).

Each check has a negative control (a recorded run bent the way a bug would bend it) and the
module a planted bug in an option path that only it catches (docs/FINDINGS.md, "Quality").
Budget: ``OPTION_EXAMPLES`` runs of ``HORIZON_S`` on the fast kernel (about 0.01-0.5 s each; a
drawn ``cbf.robust_min = interval`` runs on the reference kernel, a few seconds) and
``PARITY_EXAMPLES`` short runs on both kernels, under ``ci`` and ``dev``; ``deep`` draws
more. ``EDSR_TEST_KERNEL=reference`` runs the invariants on the reference kernel.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, find, given, note, settings
from hypothesis import strategies as st

from edsr.barriers import PAIRS
from edsr.properties import compensator_sanity, forward_invariance, qp_feasibility
from edsr.run_margins import safety_margin
from edsr.scenario import Scenario
from edsr.simulator import simulate
from edsr.trajectory import Termination, Trajectory, summary
from edsr.trigger import lookahead_reasons
from property_tests.mutants import OPTION_PLANTS, Mutant, copy_tree, run_properties
from property_tests.option_strategies import HORIZON_S, option_cases
from property_tests.strategies import BASE, Case

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev")
DEEP = PROFILE == "deep"
OPTION_EXAMPLES = 400 if DEEP else 40
PARITY_EXAMPLES, PARITY_HORIZON_S = (150, 1.0) if DEEP else (12, 0.6)
#: tests/test_kernel_parity.py's tolerance (see there why 1e-7).
RTOL = ATOL = 1e-7
#: A trigger quantity within this relative distance of its threshold may fire either way:
#: the pre-reset estimate is recovered as x_H - e_pre, which can differ from the kernel's
#: value by an ulp.
EDGE = 1e-9
CONTROLLERS = ("edsr", "baseline", "edsr_repaired")
USABLE = ("optimal", "optimal_inaccurate")

_SETTINGS = settings(max_examples=OPTION_EXAMPLES, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

#: Wide boxes only the HDV estimate's and B's moves reach, B at y = 2 m: events skip samples
#: (a shrink target and an explicit example).
SKIPPING = Case(base=(*BASE, f"sim.t_final_s={HORIZON_S!r}", "trigger.s_A=[3.0, 0.3, 0.05, 1.0]",
                      "trigger.s_B=[3.0, 0.3, 0.05, 1.0]", "trigger.s_H=[3.0, 0.3, 0.05, 1.0]",
                      "trigger.w=[1.0, 1.0, 0.5, 2.0]", "trigger.nu=[1.5, 3.0, 16.8, 4.8]"),
                initial=("vehicles.B=[20.0, 2.0, 0.0, 25.0]",))


#: :data:`SKIPPING` under ``trigger.lookahead`` (U's box as wide as the others along the
#: road): the rule of :func:`lookahead_eq21` on a run that skips samples (an explicit example,
#: so every profile checks it; ``edsr_repaired`` brings its own lookahead boxes).
SKIPPING_LOOKAHEAD = dataclasses.replace(
    SKIPPING, base=(*SKIPPING.base, "trigger.lookahead=true", "trigger.s_U=[2.1, 0.3, 0.05, 1.0]"))


# --------------------------------------------------------------------------- checks


def _rows_of(traj: Trajectory) -> np.ndarray:
    """The sample each grid row belongs to (the last one for the final point)."""
    m = traj.scenario.sim.inner_steps
    return np.minimum(np.arange(traj.t.size) // m, max(traj.steps - 1, 0))


def finite_or_diverged(traj: Trajectory) -> list[str]:
    if traj.termination == Termination.DIVERGED:
        return [] if traj.diverged else ["termination diverged but Trajectory.diverged False"]
    bad = [name for name in ("x", "xbar_h", "rho_hat", "gamma", "gamma_hat", "u_applied", "e",
                             "e_dot", "u_s", "phi", "h")
           if not np.isfinite(getattr(traj, name)).all()]
    return [f"{name} not finite in a run that ended {traj.termination.value}" for name in bad]


def _eq21(e: float, e_dot: float, moved: tuple[float, float, float], bounds: tuple[float, ...],
          scale: float) -> set[str]:
    """eq21 for one component, every threshold times ``scale`` (restated from eq21:
    |e_j| >= w_j, |e_dot_j| >= nu_j, |x_i - x_i(t_k)| >= s_i, |xbar_H - xbar_H(t_k)| >= s_H)."""
    names = ("e", "e_dot", "state_A", "state_B", "estimate_H")
    values = (e, e_dot, *moved)
    return {n for n, v, b in zip(names, values, bounds, strict=True) if abs(v) >= b * scale}


def lookahead_eq21(e: np.ndarray, e_dot: np.ndarray, x: np.ndarray, x_event: np.ndarray,
                   xbar: np.ndarray, xbar_event: np.ndarray, xi: np.ndarray, h: np.ndarray,
                   *, ts: float, wheelbase: float, paper_heading: bool,
                   bounds: dict[str, np.ndarray]) -> set[str]:
    """``trigger.lookahead``'s rule, restated here (an oracle; written from
    docs/MODEL_CHOICES.md, "eq21 between two checks", and the paper's eq1, eq14, eq21, not
    from :mod:`edsr.trigger`): each of eq21's conditions, and U's move against s_U, fires when
    its quantity extrapolated one sample ahead to first order reaches its bound,
    |q| + Ts |q'| >= bound, component by component. The rates q' are the QP's model at the
    sample: eq1 with v' = u^s under the input in force ``xi`` = (u_A, phi_A, u_B, phi_B) for A
    and B, eq1 without input (constant velocity) for U, eq14's f_a(xbar) with the adaptive
    terms ``h`` for the HDV estimate; e's rate is e_dot, and e_dot's is J e_dot with J the
    Jacobian of eq1's drift position rows (v cos theta, v sin theta) at the HDV's true state
    (heading and speed rows: none). ``x`` is (4, 4) [A, B, H, U] now, ``x_event`` at the last
    event; ``bounds`` maps w, nu, s_A, s_B, s_H, s_U to 4-vectors."""
    def eq1(state: np.ndarray, u: float, phi: float) -> np.ndarray:
        th, v = state[2], state[3]
        return np.array([v * math.cos(th) - v * math.sin(th) * phi,
                         v * math.sin(th) + v * math.cos(th) * phi,
                         v / wheelbase * phi, u])

    th_bar, v_bar = xbar[2], xbar[3]
    f_a = np.array([v_bar * math.cos(th_bar), v_bar * math.sin(th_bar),
                    v_bar / wheelbase if paper_heading else 0.0, 0.0]) + h
    th_h, v_h = x[2, 2], x[2, 3]
    e_dot_rate = np.array([math.cos(th_h) * e_dot[3] - v_h * math.sin(th_h) * e_dot[2],
                           math.sin(th_h) * e_dot[3] + v_h * math.cos(th_h) * e_dot[2],
                           0.0, 0.0])
    watched = {  # reason: (quantity, its rate, its bound)
        "e": (e, e_dot, bounds["w"]),
        "e_dot": (e_dot, e_dot_rate, bounds["nu"]),
        "state_A": (x[0] - x_event[0], eq1(x[0], xi[0], xi[1]), bounds["s_A"]),
        "state_B": (x[1] - x_event[1], eq1(x[1], xi[2], xi[3]), bounds["s_B"]),
        "estimate_H": (xbar - xbar_event, f_a, bounds["s_H"]),
        "state_U": (x[3] - x_event[3], eq1(x[3], 0.0, 0.0), bounds["s_U"]),
    }
    return {name for name, (q, rate, bound) in watched.items()
            if np.any(np.abs(q) + ts * np.abs(rate) >= bound)}


def _expected(traj: Trajectory, k: int, event_row: int, event_k: int,
              scale: float) -> set[str]:
    """The reasons the trigger should give at sample k >= 1 (``event`` mode), thresholds
    scaled by ``scale``; the last event was sample ``event_k`` (grid row ``event_row``)."""
    sc = traj.scenario
    tr = sc.trigger
    n = k * sc.sim.inner_steps
    xbar_pre = traj.x[n, 2] - traj.e_pre[k]      # the estimate before this sample's reset
    if tr.lookahead:
        xi = np.array([traj.u_s[k - 1, 0], traj.phi[k - 1, 0], traj.u_s[k - 1, 1],
                       traj.phi[k - 1, 1]])
        bounds = {name: np.asarray(getattr(tr, name)) * scale
                  for name in ("w", "nu", "s_A", "s_B", "s_H", "s_U")}
        return lookahead_eq21(traj.e_pre[k], traj.e_dot_pre[k], traj.x[n], traj.x[event_row],
                              xbar_pre, traj.xbar_h[event_row], xi, traj.h[k - 1],
                              ts=sc.sim.ts_s, wheelbase=sc.cav.wheelbase_m,
                              paper_heading=sc.estimator.heading_model == "paper",
                              bounds=bounds)
    out: set[str] = set()
    for q in range(4):
        moved = (float(traj.x[n, 0, q] - traj.x[event_row, 0, q]),
                 float(traj.x[n, 1, q] - traj.x[event_row, 1, q]),
                 float(xbar_pre[q] - traj.xbar_h[event_row, q]))
        bounds4 = (tr.w[q], tr.nu[q], tr.s_A[q], tr.s_B[q], tr.s_H[q])
        out |= _eq21(float(traj.e_pre[k, q]), float(traj.e_dot_pre[k, q]), moved, bounds4,
                     scale)
    del event_k
    return out


def events_as_eq21_says(traj: Trajectory) -> list[str]:
    sc = traj.scenario
    mode, m = sc.trigger.mode, sc.sim.inner_steps
    out: list[str] = []
    if traj.steps and (not traj.triggered[0] or traj.reasons[0] != "initial"):
        out.append(f"t0: triggered={bool(traj.triggered[0])}, reasons={traj.reasons[0]!r}")
    event_row, event_k = 0, 0
    for k in range(1, traj.steps):
        got = set(filter(None, traj.reasons[k].split(",")))
        if bool(traj.triggered[k]) != bool(got):
            out.append(f"k={k}: triggered={bool(traj.triggered[k])} with reasons {got}")
        if mode == "every_sample":
            want_lo = want_hi = {"sample"}
        elif mode == "never":
            want_lo = want_hi = set()
        else:
            want_lo = _expected(traj, k, event_row, event_k, 1.0 + EDGE)   # surely fire
            want_hi = _expected(traj, k, event_row, event_k, 1.0 - EDGE)   # may fire
        if not want_lo <= got <= want_hi:
            out.append(f"k={k} (t={traj.sample_t[k]:.3f}s, {mode}): reasons {sorted(got)}, "
                       f"eq21 says {sorted(want_lo)} (up to {sorted(want_hi)})")
        if traj.triggered[k]:
            event_row, event_k = k * m, k
        if len(out) > 5:
            break
    return out


def held_between_events(traj: Trajectory) -> list[str]:
    sc = traj.scenario
    fallback = sc.qp.on_infeasible
    out: list[str] = []
    prev_xi = (np.zeros(2), np.zeros(2))
    for k in range(traj.steps):
        xi = (traj.u_s[k], traj.phi[k])
        status = traj.qp_status[k]
        if not traj.triggered[k]:
            same = (np.array_equal(xi[0], prev_xi[0]) and np.array_equal(xi[1], prev_xi[1])
                    and np.array_equal(traj.h[k], traj.h[k - 1]))
            if not same:
                out.append(f"k={k}: no event, but the input or h changed")
            if status != "held" or not np.isnan(traj.min_margin[k]) or \
                    not np.isnan(traj.delta[k]).all():
                out.append(f"k={k}: no event, but status {status!r}, margin "
                           f"{traj.min_margin[k]}, delta {traj.delta[k]}")
        elif status not in USABLE and not traj.qp_backup[k]:
            if fallback == "brake":
                want = (np.full(2, sc.cav.u_min), np.zeros(2))
            else:
                want = prev_xi
            if not (np.array_equal(xi[0], want[0]) and np.array_equal(xi[1], want[1])):
                out.append(f"k={k}: {status} under {fallback}: input {xi}, want {want}")
            if fallback == "terminate" and (
                    k != traj.steps - 1 or traj.termination != Termination.QP_INFEASIBLE):
                out.append(f"k={k}: {status} under terminate, but the run went on to "
                           f"{traj.steps} samples ({traj.termination.value})")
        elif traj.qp_backup[k] in ("held", "held_misreported") and not (
                np.array_equal(xi[0], prev_xi[0]) and np.array_equal(xi[1], prev_xi[1])):
            out.append(f"k={k}: backup 'held' but the input changed")
        prev_xi = xi
    return out[:6]


def applied_input_follows_eq23(traj: Trajectory) -> list[str]:
    sc = traj.scenario
    if not traj.steps:
        return []
    ks = _rows_of(traj)
    with np.errstate(all="ignore"):
        u = traj.u_s[ks] - traj.gamma_hat
        sat = sc.qp.input_bounds == "saturate_applied"
        if sat:
            u = np.clip(u, sc.cav.u_min, sc.cav.u_max)
    out = []
    if not np.allclose(traj.u_applied, u, rtol=1e-12, atol=1e-9, equal_nan=True):
        n = int(np.argmax(np.abs(np.nan_to_num(traj.u_applied - u))))
        out.append(f"u_applied != eq23 near t={traj.t[n // 2]:.3f}s")
    if sat and not ((traj.u_applied >= sc.cav.u_min) & (traj.u_applied <= sc.cav.u_max)).all():
        out.append(f"saturate_applied: u_applied in [{traj.u_applied.min():.3g}, "
                   f"{traj.u_applied.max():.3g}], outside [{sc.cav.u_min}, {sc.cav.u_max}]")
    if traj.controller == "baseline":
        if np.any(traj.gamma_hat != 0) or np.any(traj.rho_hat != traj.rho_hat[0]):
            out.append("baseline: gamma_hat != 0 or rho_hat moved")
    elif sc.compensator.evaluation == "hold":
        m = sc.sim.inner_steps
        full = (traj.t.size - 1) // m
        if full:
            g = traj.gamma_hat[:full * m].reshape(full, m, 2)
            if not np.array_equal(g, np.broadcast_to(g[:, :1], g.shape)):
                out.append("evaluation=hold: gamma_hat moves inside a sample")
    return out


def compensator_law(traj: Trajectory) -> list[str]:
    if traj.diverged:
        return []
    r = compensator_sanity(traj)
    return [] if r.held else [r.detail]


def verdicts_match_margins(traj: Trajectory) -> list[str]:
    sc = traj.scenario
    out = []
    s = summary(traj)
    bars = traj.barriers()
    with np.errstate(all="ignore"):
        lowest = float(np.min([v.min() for v in bars.values()]))
    if s["diverged"] != traj.diverged:
        out.append("summary's diverged")
    if s["qp_solves"] != int(np.count_nonzero(traj.triggered)):
        out.append("summary's qp_solves")
    if s["qp_infeasible"] != sum(st_.startswith("infeasible") for st_ in traj.qp_status):
        out.append("summary's qp_infeasible")
    if not (s["min_barrier"] == lowest or (math.isnan(s["min_barrier"]) and math.isnan(lowest))):
        out.append(f"summary's min_barrier {s['min_barrier']} != {lowest}")
    for p in (f"{i}-{j}" for i, j in PAIRS):
        if (p in s["unsafe_intervals"]) == bool((bars[p] >= 0).all()):
            out.append(f"unsafe_intervals of {p}")
    margin = safety_margin(traj)
    if traj.diverged or math.isnan(lowest):
        if margin != -math.inf:
            out.append(f"diverged or NaN barrier but safety margin {margin}")
    elif margin != lowest:
        out.append(f"safety margin {margin} != min barrier {lowest}")
    fi = forward_invariance(traj)
    if not fi.vacuous and fi.held != (margin >= 0):
        out.append(f"forward_invariance held={fi.held} with safety margin {margin}")
    usable = all(st_ in USABLE for k, st_ in enumerate(traj.qp_status) if traj.triggered[k])
    if qp_feasibility(traj).held != usable:
        out.append("qp_feasibility")
    # termination
    term, ly, sig = traj.termination, sc.road.lane_width_m, sc.sim.sigma_m
    m = sc.sim.inner_steps
    y_b = [float(traj.x[k * m, 1, 1]) for k in range(traj.steps)]
    early = [k for k in range(1, traj.steps) if abs(y_b[k] - ly) <= sig]
    if term == Termination.COMPLETED:
        tc = traj.t_complete
        if not sc.sim.stop_on_completion or tc is None or tc <= 0:
            out.append(f"completed at {tc} with stop_on_completion={sc.sim.stop_on_completion}")
        elif abs(float(traj.x[-1, 1, 1]) - ly) > sig:
            out.append(f"completed with |y_B - l| = {abs(traj.x[-1, 1, 1] - ly):.3g} > {sig}")
    elif sc.sim.stop_on_completion and early:
        out.append(f"B within sigma of the lane at sample {early[0]}, the run went on "
                   f"({term.value})")
    if term == Termination.QP_INFEASIBLE and (
            sc.qp.on_infeasible != "terminate" or traj.qp_status[-1] in USABLE):
        out.append(f"qp_infeasible under {sc.qp.on_infeasible}, last status "
                   f"{traj.qp_status[-1]}")
    if term == Termination.HORIZON and traj.steps != sc.sim.n_samples:
        out.append(f"horizon after {traj.steps} of {sc.sim.n_samples} samples")
    return out


CHECKS = {f.__name__: f for f in (finite_or_diverged, events_as_eq21_says, held_between_events,
                                  applied_input_follows_eq23, compensator_law,
                                  verdicts_match_margins)}


def violations(traj: Trajectory) -> dict[str, list[str]]:
    """Every check's complaints about ``traj`` (only those with any)."""
    return {name: bad for name, check in CHECKS.items() if (bad := check(traj))}


# --------------------------------------------------------------------------- generated runs


def _case_and_controller() -> st.SearchStrategy[tuple[Case, str]]:
    return st.tuples(option_cases(), st.sampled_from(CONTROLLERS))


@_SETTINGS
@given(cc=_case_and_controller())
@example(cc=(SKIPPING, "edsr"))
@example(cc=(SKIPPING, "baseline"))
@example(cc=(SKIPPING_LOOKAHEAD, "edsr"))
@example(cc=(SKIPPING_LOOKAHEAD, "edsr_repaired"))
def test_invariants_hold_whatever_the_option(cc: tuple[Case, str]) -> None:
    case, controller = cc
    traj = simulate(case.scenario(controller), controller, seed=case.seed)
    skipped = traj.steps - traj.qp_solves
    note(f"{controller}: {traj.termination.value}, {skipped} of {traj.steps} samples without "
         f"an event")
    bad = violations(traj)
    assert not bad, f"{bad}\nreproduce: {case.command(controller)}"


def _parity_cases() -> st.SearchStrategy[tuple[Case, str]]:
    # robust_min = interval runs on the reference kernel whichever is asked: nothing to compare
    return st.tuples(option_cases(horizon_s=PARITY_HORIZON_S, interval=False),
                     st.sampled_from(CONTROLLERS))


GRID = ("x", "xbar_h", "rho_hat", "gamma", "gamma_hat", "u_applied", "e", "e_dot")
SAMPLES = ("u_s", "phi", "delta", "h", "xi_h", "disturbance", "e_pre", "e_dot_pre",
           "min_margin")
DISCRETE = ("termination", "t_complete", "t_end", "reasons", "qp_status", "qp_backup")


#: Tolerance where a run uses backup level 2 (``soft_pairs``), first seen with
#: ``cbf.lg_sign = previous``; a random (not ``ci``) run on 2026-12-25 found it with the default
#: ``lg_sign`` too (edsr, backup level 2 from k = 0, wide eq21 boxes, ``cbf.alpha_gain = 2``: the
#: kernels' x apart by 2.9e-7 at 0.52 s, same statuses, levels and events). That QP
#: (one vertex row per constraint, every pair row soft on one slack at 1e4 t^2, phi at
#: steer_weight 1e-4) fixes phi_A to ~1e-6 only; the kernels' solutions of it, from states
#: 1.8e-14 apart, differ by 8.2e-7 rad (:data:`PREVIOUS_SOFT_PAIRS`, pinned below). A
#: documented limit of the parity claim, not a model bug: suspected conditioning (~1e8), the
#: root cause is not established.
LOOSE = 1e-3


def kernel_differences(fast: Trajectory, ref: Trajectory) -> list[str]:
    out = [name for name in DISCRETE if getattr(fast, name) != getattr(ref, name)]
    if not np.array_equal(fast.triggered, ref.triggered):
        out.append("triggered")
    tol = LOOSE if "soft_pairs" in fast.qp_backup else RTOL
    for name in GRID + SAMPLES:
        a, b = getattr(fast, name), getattr(ref, name)
        if a.shape != b.shape or not np.allclose(a, b, rtol=tol, atol=tol, equal_nan=True):
            out.append(name)
    return out


#: cbf.lg_sign = previous: the fast kernel's phi_B of -1.7e-18 rad at 0.25 s (the reference's
#: 0.0) picked the other vertex, and the runs parted by 1e-4 rad at 0.3 s (found here; fixed
#: in edsr.safety_qp.previous_picks, which reads |xi| <= PREVIOUS_ZERO as 0).
PREVIOUS_SIGN_OF_ZERO = Case(
    base=(*BASE, f"sim.t_final_s={PARITY_HORIZON_S!r}", "cbf.lg_sign=previous", "clf.c3=0.2",
          "clf.channels=both"),
    initial=("vehicles.B=[20.0, 0.59, 0.0, 25.0]",),
    perturbation=("cav.ellipse_b=[0.1, 0.11]",))


@settings(_SETTINGS, max_examples=PARITY_EXAMPLES)
@given(cc=_parity_cases())
@example(cc=(PREVIOUS_SIGN_OF_ZERO, "edsr"))
def test_kernels_agree_with_options(cc: tuple[Case, str]) -> None:
    case, controller = cc
    sc = case.scenario(controller)
    fast = simulate(sc.with_overrides(["sim.kernel=fast"]), controller, seed=case.seed)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), controller, seed=case.seed)
    diff = kernel_differences(fast, ref)
    assert not diff, f"kernels differ in {diff}\nreproduce: {case.command(controller)}"


#: The generated case (ci) where the kernels part by more than RTOL: lg_sign = previous and
#: backup level 2 at every sample (baseline, under attack, saturate_applied, euler).
PREVIOUS_SOFT_PAIRS = Case(
    attack=("attack.kind=sinusoid", "attack.eta=[1.444, 0.693]", "attack.kappa=[0.422, -0.067]",
            "attack.omega=[10.3, 2.0]", "attack.phase=[0.168, 0.2]",
            "attack.onset_s=[0.5, 0.0]"),
    hdv=("hdv.policy=scripted", "hdv.script_knots_s=[0.0, 0.15, 0.25]",
         "hdv.script_u=[1.331, 0.246, 0.447]", "hdv.script_phi=[-0.0018, -0.0022, -0.006]",
         "hdv.disturbance_bound=[0.638, 0.499, 0.113, 0.599]"),
    initial=("vehicles.A=[51.75, 3.897, -0.01, 29.42]",
             "vehicles.B=[20.79, 0.61, -0.0085, 25.18]",
             "vehicles.H=[5.31, 4.122, 0.0182, 29.99]",
             "vehicles.U=[55.41, 0.141, -0.0088, 19.29]"),
    perturbation=("cav.ellipse_a=[0.607, 0.584]", "cav.ellipse_b=[0.105, 0.11]",
                  "cav.v_desired_mps=29.26"),
    seed=4193,
    base=(*BASE, "sim.t_final_s=0.6", "compensator.c=[3.0, 0.1]",
          "compensator.alpha=[0.59, 1.84]", "cbf.alpha_gain=8.0", "cbf.lg_sign=previous",
          'cbf.enabled=["lane", "ellipse"]', "trigger.lookahead=true",
          "trigger.s_A=[8.3, 1.07, 0.295, 0.7]", "trigger.s_B=[8.1, 1.0, 0.185, 0.4]",
          "trigger.s_H=[9.6, 0.65, 0.135, 0.7]", "trigger.s_U=[3.5, 0.1, 0.07, 2.0]",
          "trigger.w=[0.5, 0.4, 0.4, 2.7]", "trigger.nu=[2.7, 2.9, 6.1, 2.0]",
          "qp.input_bounds=saturate_applied", "sim.integrator=euler"),
    fallback=("qp.on_infeasible=backup",))


#: A neighbour of :data:`PREVIOUS_SOFT_PAIRS` that ``_parity_cases()`` can draw (helper 94,
#: 2026-12-25: B's attack omega 1.6 and phase 0.16, eq19 robust over R(t_k)'s corners): backup
#: level 2 fixes phi_A to ~1e-6 only, the fast kernel's +2.5e-6 rad and the reference's
#: -6.8e-7 were read by lg_sign = previous as opposite signs (PREVIOUS_ZERO was 1e-9), the
#: kernels took different vertex rows, and u^s parted by 0.043. PREVIOUS_ZERO is 1e-5 since.
PREVIOUS_SOFT_PAIRS_SIGN = dataclasses.replace(
    PREVIOUS_SOFT_PAIRS,
    attack=("attack.kind=sinusoid", "attack.eta=[1.444, 0.693]", "attack.kappa=[0.422, -0.067]",
            "attack.omega=[10.3, 1.6]", "attack.phase=[0.168, 0.16]",
            "attack.onset_s=[0.5, 0.0]"),
    base=(*PREVIOUS_SOFT_PAIRS.base, "cbf.robust=true", "cbf.robust_min=corners"))


def test_previous_reads_the_soft_qps_precision_as_zero() -> None:
    """On :data:`PREVIOUS_SOFT_PAIRS_SIGN` the kernels agree within LOOSE."""
    sc = PREVIOUS_SOFT_PAIRS_SIGN.scenario("baseline")
    fast = simulate(sc, "baseline", seed=PREVIOUS_SOFT_PAIRS_SIGN.seed)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "baseline",
                   seed=PREVIOUS_SOFT_PAIRS_SIGN.seed)
    assert set(fast.qp_backup) == {"soft_pairs"}
    assert kernel_differences(fast, ref) == []


def test_previous_with_soft_pairs_is_where_parity_is_loose() -> None:
    """Pins :data:`LOOSE`'s case by its numbers: same discrete run, same state at 0.4 s (to
    1e-13), backup level 2's phi_A 8.2e-7 rad apart there, u^s 7.9e-6 apart by 0.6 s (6.2e-5
    while PREVIOUS_ZERO was 1e-9: a later sign read differently); with
    ``cbf.lg_sign = exact`` the same case agrees within RTOL."""
    sc = PREVIOUS_SOFT_PAIRS.scenario("baseline")
    fast = simulate(sc, "baseline", seed=PREVIOUS_SOFT_PAIRS.seed)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "baseline",
                   seed=PREVIOUS_SOFT_PAIRS.seed)
    assert kernel_differences(fast, ref) == []
    assert set(fast.qp_backup) == {"soft_pairs"}
    n = 8 * sc.sim.inner_steps
    assert np.abs(fast.x[n] - ref.x[n]).max() < 1e-13
    dphi = np.abs(fast.phi - ref.phi).max(axis=1)
    assert dphi[:8].max() < 1e-9 and 5e-7 < dphi[8] < 1e-6
    assert 1e-6 < np.abs(fast.u_s - ref.u_s).max() < 1e-3
    exact = sc.with_overrides(["cbf.lg_sign=exact"])
    fe = simulate(exact, "baseline", seed=PREVIOUS_SOFT_PAIRS.seed)
    re_ = simulate(exact.with_overrides(["sim.kernel=reference"]), "baseline",
                   seed=PREVIOUS_SOFT_PAIRS.seed)
    assert kernel_differences(fe, re_) == []


def test_the_strategy_reaches_samples_without_an_event() -> None:
    """The point of the module: generated cases (not only the explicit one) skip samples."""
    def skips(case: Case) -> bool:
        traj = simulate(case.scenario("edsr"), "edsr", seed=case.seed)
        return traj.qp_solves < traj.steps

    find(option_cases(), skips, settings=settings(max_examples=60, database=None,
                                                  phases=(Phase.generate,)))


# --------------------------------------------------------------------------- controls


@pytest.fixture(scope="module")
def skipping_run() -> Trajectory:
    return simulate(SKIPPING.scenario("edsr"), "edsr", seed=SKIPPING.seed)


def test_the_skipping_run_skips_and_passes(skipping_run: Trajectory) -> None:
    """Positive control: the explicit run skips samples, B starts at 2 m, nothing fails."""
    assert 0 < skipping_run.qp_solves < skipping_run.steps
    assert skipping_run.x[0, 1, 1] == 2.0
    assert violations(skipping_run) == {}


def _no_event(traj: Trajectory) -> int:
    return int(np.flatnonzero(~traj.triggered)[0])


def _bent(traj: Trajectory, how: str) -> Trajectory:
    k = _no_event(traj)
    r = dataclasses.replace
    if how in ("spurious_event", "missed_event"):
        # an event added at the first sample without one, or the first event after t0 dropped
        on = how == "spurious_event"
        j = k if on else int(np.flatnonzero(traj.triggered[1:])[0]) + 1
        trig = traj.triggered.copy()
        trig[j] = on
        reasons = list(traj.reasons)
        reasons[j] = "state_A" if on else ""
        return r(traj, triggered=trig, reasons=tuple(reasons))
    if how == "input_moves_between_events":
        u = traj.u_s.copy()
        u[k, 1] += 1e-3
        return r(traj, u_s=u)
    if how == "applied_input_off_eq23":
        u = traj.u_applied.copy()
        u[len(u) // 2, 0] += 1e-3
        return r(traj, u_applied=u)
    if how == "rho_hat_decreases":
        rho = traj.rho_hat.copy()
        rho[len(rho) // 2:, 1] -= 1e-3
        return r(traj, rho_hat=rho)
    if how == "non_finite_not_diverged":
        x = traj.x.copy()
        x[-1, 0, 0] = math.nan
        return r(traj, x=x)
    if how == "completed_at_the_horizon":
        return r(traj, termination=Termination.COMPLETED, t_complete=traj.t_end)
    raise ValueError(how)


BENDS = {"spurious_event": "events_as_eq21_says", "missed_event": "events_as_eq21_says",
         "input_moves_between_events": "held_between_events",
         "applied_input_off_eq23": "applied_input_follows_eq23",
         "rho_hat_decreases": "compensator_law",
         "non_finite_not_diverged": "finite_or_diverged",
         "completed_at_the_horizon": "verdicts_match_margins"}


@pytest.mark.parametrize("how", list(BENDS))
def test_each_check_catches_its_bent_run(skipping_run: Trajectory, how: str) -> None:
    """Negative controls: the skipping run bent as a bug would bend it fails its check."""
    assert BENDS[how] in violations(_bent(skipping_run, how))


def test_a_held_compensator_diverges_and_says_so() -> None:
    """A documented outcome, not a bug: ``compensator.evaluation = hold`` is eq24 held over
    Ts = 50 ms, a forward-Euler step of the relay that goes unstable (docs/REPAIR.md, H6).
    With alpha = (0.79, 1.28) (a generated case's) EDSR diverges at 1.7 s on the paper's
    scenario (constant HDV, no attack); the run says so, and every check here accepts it."""
    sc = Case(base=(*BASE, "sim.t_final_s=3.0", "compensator.evaluation=hold",
                    "compensator.alpha=[0.79, 1.28]")).scenario("edsr")
    traj = simulate(sc, "edsr", seed=0)
    assert traj.termination == Termination.DIVERGED and traj.diverged
    assert 1.5 < traj.t_end < 2.0
    assert safety_margin(traj) == -math.inf and not forward_invariance(traj).held
    assert violations(traj) == {}


def test_saturation_bound_is_checked() -> None:
    """Negative control of the box under ``saturate_applied``: an applied input past u_max."""
    sc = SKIPPING.scenario("edsr").with_overrides(["qp.input_bounds=saturate_applied"])
    traj = simulate(sc, "edsr", seed=0)
    assert "applied_input_follows_eq23" not in violations(traj)
    u = traj.u_applied.copy()
    u[3, 1] = sc.cav.u_max + 1.0
    bad = applied_input_follows_eq23(dataclasses.replace(traj, u_applied=u))
    assert any("saturate_applied" in b for b in bad)


def test_a_kernel_difference_is_noticed(skipping_run: Trajectory) -> None:
    """Negative control of the parity comparison: 1e-6 on one sample's steering."""
    assert kernel_differences(skipping_run, skipping_run) == []
    phi = skipping_run.phi.copy()
    phi[2, 0] += 1e-6
    assert kernel_differences(dataclasses.replace(skipping_run, phi=phi), skipping_run) == [
        "phi"]


#: The lookahead trigger at its bounds (:func:`test_lookahead_rule_at_its_bounds`): every box
#: distinct, so a condition read against another's bound is noticed; Ts = 0.05 s and the
#: speeds below make every sum exact in binary floating point.
LOOKAHEAD_TRIGGER = ("trigger.lookahead=true", "trigger.w=[0.25, 0.125, 0.0625, 0.5]",
                     "trigger.nu=[1.5, 0.75, 0.375, 2.5]",
                     "trigger.s_A=[4.5, 0.625, 0.3125, 3.5]",
                     "trigger.s_B=[5.5, 0.875, 0.4375, 4.5]",
                     "trigger.s_H=[6.5, 1.125, 0.5625, 5.5]",
                     "trigger.s_U=[2.5, 0.375, 0.1875, 1.5]")
#: (reason, the index of its quantity: 0 e, 1 e_dot, 2 A, 3 B, 4 the HDV estimate, 5 U)
LOOKAHEAD_QUANTITIES = (("e", 0), ("e_dot", 1), ("state_A", 2), ("state_B", 3),
                        ("estimate_H", 4), ("state_U", 5))


LookaheadInputs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                        np.ndarray, np.ndarray, np.ndarray]


def _lookahead_inputs(which: int, q: int, value: float, speed: float) -> LookaheadInputs:
    """Everything at rest and at the last event's state but quantity ``which``'s component q
    at ``value``; with ``speed`` > 0 (q = 0 only) the vehicle of a state quantity drives along
    the road at ``speed`` (its estimate: vbar), so that its rate is ``speed`` in x."""
    e, e_dot = np.zeros(4), np.zeros(4)
    x, x_event = np.zeros((4, 4)), np.zeros((4, 4))
    xbar, xbar_event = np.zeros(4), np.zeros(4)
    if which == 0:
        e[q] = value
    elif which == 1:
        e_dot[q] = value
    elif which == 4:
        xbar[q] = value
        xbar[3] += speed
        xbar_event[3] = xbar[3] if q != 3 else 0.0
    else:
        row = {2: 0, 3: 1, 5: 3}[which]
        x[row, q] = value
        x[row, 3] += speed
        x_event[row, 3] = x[row, 3] if q != 3 else 0.0
    return e, e_dot, x, x_event, xbar, xbar_event, np.zeros(4), np.zeros(4)


def _both_rules(args: LookaheadInputs, sc: Scenario) -> tuple[set[str], set[str]]:
    tr = sc.trigger
    bounds = {n: np.asarray(getattr(tr, n)) for n in ("w", "nu", "s_A", "s_B", "s_H", "s_U")}
    oracle = lookahead_eq21(*args, ts=sc.sim.ts_s, wheelbase=sc.cav.wheelbase_m,
                            paper_heading=sc.estimator.heading_model == "paper", bounds=bounds)
    return oracle, set(lookahead_reasons(*args, sc))


@pytest.mark.parametrize("reason,which", LOOKAHEAD_QUANTITIES)
def test_lookahead_rule_at_its_bounds(reason: str, which: int) -> None:
    """:func:`edsr.trigger.lookahead_reasons` against the restated rule (both kernels call the
    same :func:`edsr.trigger.lookahead_bits`, so parity cannot see a bug there) on hand-built
    states: each quantity, in each component, exactly at its bound fires its reason alone
    (eq21's >=) and a hair below fires nothing; and, moving along the road, a quantity one
    sample's motion short of its bound fires (|q| + Ts |q'| = bound) where one 5 % of a
    sample's motion shorter does not."""
    sc = Case(base=(*BASE, *LOOKAHEAD_TRIGGER)).scenario("edsr")
    ts = sc.sim.ts_s
    bound = np.asarray(getattr(sc.trigger, ("w", "nu", "s_A", "s_B", "s_H", "s_U")[which]))
    for q in range(4):
        for value, want in ((bound[q], {reason}), (-bound[q], {reason}),
                            (float(np.nextafter(bound[q], 0.0)), set())):
            got = _both_rules(_lookahead_inputs(which, q, value, 0.0), sc)
            assert got == (want, want), (q, value, got)
    if which in (0, 1):
        return   # e's rate is e_dot (its own test), e_dot's drift J e_dot is 0 at rest
    speed = 20.0                          # m/s: Ts * speed = 1 m exactly
    for moved, want in ((bound[0] - ts * speed, {reason}), (bound[0] - 1.05 * ts * speed, set())):
        got = _both_rules(_lookahead_inputs(which, 0, moved, speed), sc)
        assert got == (want, want), (moved, got)


# --------------------------------------------------------------------------- planted bugs

THIS_MODULE = "property_tests/test_options.py"


def run_this_module(mutant: Mutant | None) -> tuple[bool, str]:
    """This module under ``ci`` in a copy of the tree with ``mutant`` planted: (caught,
    first failing test)."""
    with tempfile.TemporaryDirectory(prefix="edsr-options-") as tmp:
        tree = copy_tree(Path(tmp))
        if mutant is not None:
            mutant.apply(tree)
        return run_properties(tree, "fast", Path(tmp) / "numba", suite=(THIS_MODULE,))


@pytest.mark.mutation
@pytest.mark.parametrize("mutant", [pytest.param(None, id="control"),
                                    *(pytest.param(m, id=m.name) for m in OPTION_PLANTS)])
def test_option_plants_are_caught(mutant: Mutant | None) -> None:
    """Each plant fails this module; the unmutated copy passes it (the positive control)."""
    caught, first = run_this_module(mutant)
    assert caught == (mutant is not None), first
