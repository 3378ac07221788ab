"""The audit checks an edsr_repaired run against Theorem 1' (docs/REPAIR.md): positive control
(a consistent run) and planted violations of a hypothesis and of each conclusion."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from verification.audit import audit_trajectory, theorem_of


@functools.cache
def _run() -> Trajectory:
    return simulate(load_scenario("paper_drivable", ["attack.kappa=0.2"]), "edsr_repaired",
                    seed=0)


def test_controllers_declare_their_theorem() -> None:
    assert theorem_of("edsr_repaired") == "theorem1_prime"
    assert theorem_of("edsr") == theorem_of("baseline") == "theorem1"
    assert theorem_of("not_registered") == "theorem1"


def test_repaired_run_is_consistent_with_every_hypothesis_held() -> None:
    rep = audit_trajectory(_run())
    assert rep.theorem == "theorem1_prime"
    assert rep.verdict == "consistent"
    assert [h.name for h in rep.hypotheses] == [
        "initial_safe", "eq18_error_bounds", "eq21_events", "qp_feasible", "assumption1",
        "eq2_qp_input", "envelope_gain", "horizon_covers_settling", "theorem_setting"]
    assert all(h.held and not h.vacuous for h in rep.hypotheses)
    assert all(c.held and not c.vacuous for c in rep.conclusions)
    assert [c.name for c in rep.conclusions] == ["forward_invariance", "uub_compensator_error"]


def test_planted_infeasible_qp_is_an_assumption_violation() -> None:
    traj = _run()
    status = list(traj.qp_status)
    k = int(np.flatnonzero(traj.triggered[10:])[0]) + 10   # a sample that solved (not held)
    status[k] = "infeasible"
    rep = audit_trajectory(dataclasses.replace(traj, qp_status=tuple(status)))
    assert rep.verdict == "assumption_violated"
    assert rep.violated == ("qp_feasible",)


def test_planted_speed_jump_is_a_counterexample() -> None:
    """B's speed 3 m/s off from t = 4 s: e_c leaves the UUB bound (1.5 m/s); every
    hypothesis still holds, so Theorem 1' is contradicted."""
    traj = _run()
    x = traj.x.copy()
    x[traj.t >= 4.0, 1, 3] += 3.0
    rep = audit_trajectory(dataclasses.replace(traj, x=x))
    assert rep.verdict == "theorem_counterexample"
    assert not rep.check("uub_compensator_error").held
    assert rep.check("forward_invariance").held


def test_planted_barrier_violation_is_a_counterexample() -> None:
    traj = _run()
    x = traj.x.copy()
    # from an event on (so that eq21, which compares with the state at the last event, has
    # nothing to fire on: the planted bug is in the conclusion, not in the trigger)
    k_event = int(np.flatnonzero(traj.triggered & (traj.sample_t >= 5.0))[0])
    late = np.arange(traj.t.size) >= k_event * traj.scenario.sim.inner_steps
    x[late, 0, 1] = 6.5   # A above the road's upper edge (lane_hi_A < 0)
    rep = audit_trajectory(dataclasses.replace(traj, x=x))
    assert rep.verdict == "theorem_counterexample"
    assert not rep.check("forward_invariance").held


def test_envelope_gain_settles_at_t0_so_a_short_run_is_audited_in_full() -> None:
    """With the envelope gain and eq24's boundary layer t_settle = 0 (|e_c| <= eps_bl/m from
    e_c(t0) = 0): a 1 s run is checked on all of it, UUB included (not vacuously)."""
    traj = simulate(load_scenario("paper_drivable", ["sim.t_final_s=1.0"]), "edsr_repaired")
    rep = audit_trajectory(traj)
    assert rep.parameters.t_settle_s == 0.0
    assert rep.parameters.uub_bound_mps == pytest.approx((1.5, 1.5), abs=1e-12)
    assert rep.verdict == "consistent"
    assert not rep.check("uub_compensator_error").vacuous


def test_a_run_shorter_than_t_settle_is_not_consistent() -> None:
    """Without the envelope gain (the previous repair: eq25 alone, alpha = 2, no boundary
    layer) t_settle = 2.37 s (2.34 s with the declared mismatch allowance; this run's is
    smaller, so B is and t_settle is later): UUB would hold only vacuously on a 1 s run, so
    Theorem 1''s horizon hypothesis fails instead."""
    traj = simulate(load_scenario("paper_drivable", ["sim.t_final_s=1.0"]), "edsr_repaired")
    comp = dataclasses.replace(traj.scenario.compensator, rho_drift=(0.0, 0.0),
                               boundary_layer=(0.0, 0.0), alpha=(2.0, 2.0),
                               rho0=(1.6094379124341003, 1.6094379124341003))
    old = dataclasses.replace(traj, scenario=traj.scenario.replace(compensator=comp))
    rep = audit_trajectory(old)
    assert rep.parameters.t_settle_s == pytest.approx(2.37, abs=0.01)
    assert rep.verdict == "assumption_violated"
    assert "horizon_covers_settling" in rep.violated


def test_paper_controller_still_audited_against_theorem1() -> None:
    traj = simulate(load_scenario("paper_drivable", ["sim.t_final_s=0.5"]), "edsr")
    rep = audit_trajectory(traj)
    assert rep.theorem == "theorem1"
    assert "eq2_applied_input" in [h.name for h in rep.hypotheses]
    assert np.isfinite(rep.t_end)


def test_a_run_past_the_sampled_horizon_is_not_consistent() -> None:
    """H6 with the envelope gain: RK4 on eq24's layer is stable while h exp(rho_hat)/eps_bl
    <= 2.5, i.e. up to (ln(2.5 eps_bl/h) - rho0)/(kappa_bar + alpha B) = 11.51 s. Past it (15 s,
    no stop at completion, kappa = 0.1) the layer chatters (the ratio reaches 2.78 near 12.3 s)
    but its slope falls as |e_c| grows, so the chatter stays bounded: e_c leaves its bound
    1.5 m/s at 14.6 s, nothing diverges and the run stays safe (F13 re-pinned)."""
    traj = simulate(load_scenario("paper_drivable", ["attack.kappa=0.1",
                                                     "sim.stop_on_completion=false"]),
                    "edsr_repaired")
    rep = audit_trajectory(traj)
    assert rep.check("horizon_covers_settling").first_violation_t == pytest.approx(11.51, abs=0.01)
    assert rep.verdict == "assumption_violated"
    assert traj.termination == "horizon"
    assert rep.check("forward_invariance").held
    assert rep.check("uub_compensator_error").first_violation_t == pytest.approx(14.63, abs=0.05)


def test_f14_late_onset_point_is_now_safe() -> None:
    """F14's counterexample (found by `edsr falsify paper_drivable --controller edsr_repaired
    --space eq30 --optimizer random` against the repair without the envelope gain: B's attack
    4.17 exp(0.488 t) sin(.) from 5.96 s, ~75 m/s^2 while exp(rho_hat_B) was ~5, v_min_B < 0 at
    6.26 s). With the envelope gain, exp(rho_hat_B) = 10 exp(0.5 t) ~ 197 at the onset: the run
    completes, safe and consistent (also the gate case paper_drivable_f14-edsr_repaired)."""
    sc = load_scenario("paper_drivable", F14_POINT)
    traj = simulate(sc, "edsr_repaired", seed=F14_SEED)
    rep = audit_trajectory(traj)
    assert rep.verdict == "consistent"
    assert traj.termination == "completed"
    assert min(float(np.nanmin(b)) for b in traj.barriers().values()) == pytest.approx(
        0.798, abs=0.01)
    # with the trigger that saves solves (cbf.alpha_gain = 5) B completes at 5.85 s, before
    # B's onset: run on to 8 s so that the attack arrives, and the gain is there to meet it
    on = simulate(sc.with_overrides(["sim.stop_on_completion=false", "sim.t_final_s=8.0"]),
                  "edsr_repaired", seed=F14_SEED)
    assert audit_trajectory(on).verdict == "consistent"
    assert on.termination == "horizon"
    onset = int(np.searchsorted(on.t, 5.96))
    assert float(np.exp(on.rho_hat[onset, 1])) == pytest.approx(10 * np.exp(0.5 * 5.96),
                                                                rel=0.02)
    assert min(float(np.nanmin(b)) for b in on.barriers().values()) == pytest.approx(
        0.798, abs=0.01)


#: F14's counterexample point (eq30 inside Assumption 1; docs/FINDINGS.md F14).
F14_POINT = ("attack.kind=sinusoid",
             "attack.eta=[4.6246072590694505, 4.172490187423912]",
             "attack.kappa=[0.3222227986932466, 0.48785601659710187]",
             "attack.omega=[7.884632491241534, 5.79535120458079]",
             "attack.phase=[1.2707364313524443, 5.916120824139093]",
             "attack.onset_s=[0.11219310381583414, 5.958151789142968]")
F14_SEED = 3581274545


@pytest.mark.parametrize("declared", ["attack.kappa_bar=0.55", "attack.eta_bar=10.0"])
def test_a_declared_attack_class_beyond_the_envelope_is_an_assumption_violation(
        declared: str) -> None:
    """Theorem 1' needs rho_drift >= kappa_bar and exp(rho0) = (1 + m) eta_bar, m > 0; the
    repair forces rho_drift = 0.5 and rho0 = ln 10. Declaring kappa_bar = 0.55 (or eta_bar =
    10) broke that premise, and the audit judged the same run by Theorem 1's formulas instead
    (B = 111 m/s): ``consistent`` where the declared class 0.5 gave assumption_violated (a
    probe by helper 48). The premise is a hypothesis row now."""
    over = ["attack.kappa=0.1", "sim.stop_on_completion=false"]
    rep = audit_trajectory(simulate(load_scenario("paper_drivable", [*over, declared]),
                                    "edsr_repaired"))
    assert rep.verdict == "assumption_violated"
    assert "envelope_gain" in rep.violated
    ok = audit_trajectory(_run())
    assert ok.check("envelope_gain").held and ok.verdict == "consistent"   # positive control


def test_theorem1s_uub_of_eps_is_not_given_the_envelope_bound_of_e_c() -> None:
    """EDSR run with the repair's compensator options (reference model, envelope gain): the
    envelope branch (B = eps_bl/m from t0, t_settle = 0) bounds e_c = v - v_ref, which starts at
    0; it was applied to eps = v - v_d, which starts at -5 m/s, and the audit reported a
    theorem counterexample "first excess at t=0.000s" on a safe run whose eps converged
    (-5 -> -0.8 m/s in 4 s; a probe by helper 48)."""
    from edsr.properties import uub_bound

    sc = load_scenario("paper", [
        "hdv.policy=constant", "hdv.disturbance_hold=zero", "estimator.heading_model=zero",
        "qp.backend=clarabel", "sim.t_final_s=4.0", "sim.stop_on_completion=false",
        "vehicles.A=[50.0,4.0,0.0,30.0]", "vehicles.H=[-40.0,4.0,0.0,30.0]",
        "vehicles.U=[200.0,0.0,0.0,30.0]", "attack.kind=none",
        "compensator.error=reference_model", "compensator.rho0=[2.31,2.31]",
        "compensator.rho_drift=[0.5,0.5]", "compensator.boundary_layer=[1.5,1.5]"])
    assert uub_bound(sc, signal="compensator").t_settle_s == 0.0   # e_c's, proved
    assert uub_bound(sc, signal="eps").t_settle_s > 0.0            # eps's: Theorem 1's
    rep = audit_trajectory(simulate(sc, "edsr"))
    assert rep.theorem == "theorem1" and rep.check("forward_invariance").held
    assert rep.verdict != "theorem_counterexample", rep.check("uub").detail
    # the row this test is about; the verdict is an assumption violation since 2026-12-25,
    # the repair's compensator being outside Theorem 1's controller (theorem_setting)
    assert rep.check("uub").held and not rep.check("uub").vacuous, rep.check("uub").detail
    assert rep.violated == ("theorem_setting",)


def test_the_uub_detail_names_the_signal_it_bounds() -> None:
    """Theorem 1''s UUB row is of e_c = v - v_ref: its detail said "max |eps| after 0.00s =
    [0.258, 0.68]", e_c's numbers under eps's name (|eps| reaches 11 m/s on this run; a probe
    of `edsr audit`). The signal's own name, held or failed; Theorem 1's row keeps |eps|."""
    from edsr.properties import compensator_error

    traj = _run()
    held = audit_trajectory(traj).check("uub_compensator_error")
    ec = np.abs(compensator_error(traj)).max(axis=0).round(3).tolist()
    assert held.held and held.detail.startswith(f"max |e_c| after 0.00s = {ec} <= ")
    assert "|eps" not in held.detail
    x = traj.x.copy()
    x[traj.t >= 4.0, 1, 3] += 3.0
    failed = audit_trajectory(dataclasses.replace(traj, x=x)).check("uub_compensator_error")
    assert not failed.held and failed.detail.startswith("|e_c_B| reaches ")
    from _audit_runs import SETTLED

    paper = audit_trajectory(simulate(load_scenario("paper", list(SETTLED)), "edsr"))
    assert paper.check("uub").detail.startswith("max |eps| after ")
    # the compensator signal of a run whose compensator is fed eps is eps (the property
    # suite's pins read "|eps_A| reaches" there; the first version of this fix said e_c)
    from edsr.properties import speed_error_uub

    plain = simulate(load_scenario("paper", list(SETTLED)), "edsr")
    assert speed_error_uub(plain, signal="compensator").detail.startswith("max |eps| after ")


def test_a_held_compensator_is_outside_h6_not_a_counterexample() -> None:
    """H6 (claims repaired_rk4_layer_*) is about eq24 integrated by RK4 at h = sim.inner_dt_s.
    ``compensator.evaluation = hold`` (which edsr_repaired accepts) holds gamma_hat and rho_hat'
    over each sample: a forward-Euler step of Ts = 0.05 s on the layer's slope
    exp(rho_hat)/eps_bl, past its stability bound 2 from exp(rho_hat) = 60 (t = 3.6 s). On the
    acceptance run e_c leaves B = 1.5 m/s at 4.94 s (4.22 m/s), and the audit called it a
    ``theorem_counterexample`` with every hypothesis held (a probe by helper 75): the run is
    outside H6, so it is an assumption violation (the same run evaluated continuously is
    consistent: test_repaired_run_is_consistent_with_every_hypothesis_held)."""
    traj = simulate(load_scenario("paper_drivable", ["attack.kappa=0.2",
                                                     "compensator.evaluation=hold"]),
                    "edsr_repaired", seed=0)
    assert not audit_trajectory(traj).check("uub_compensator_error").held   # what it does
    rep = audit_trajectory(traj)
    assert rep.verdict == "assumption_violated"
    assert "horizon_covers_settling" in rep.violated
    assert rep.check("horizon_covers_settling").first_violation_t == pytest.approx(0.0)
    assert "evaluation" in rep.check("horizon_covers_settling").detail


def test_a_clipped_compensation_is_outside_theorem1_prime_not_a_counterexample() -> None:
    """Theorem 1''s argument for C2 is e_c' = gamma - gamma_hat (claim
    repaired_reference_error_dynamics), which needs the plant to receive eq23's
    u = u^s - gamma_hat whole. ``qp.input_bounds = saturate_applied`` (which edsr_repaired
    accepts) clips it to eq2's box, so the compensation is cut where the attack is large: on
    the acceptance run e_c_B reaches 6.04 m/s (B = 1.5) with every hypothesis held, and the
    audit called it a ``theorem_counterexample`` (a probe by helper 75). The premise is now part
    of ``envelope_gain``: an assumption violation."""
    traj = simulate(load_scenario("paper_drivable", ["attack.kappa=0.2",
                                                     "qp.input_bounds=saturate_applied"]),
                    "edsr_repaired", seed=0)
    rep = audit_trajectory(traj)
    assert not rep.check("uub_compensator_error").held   # what the clipping does
    assert rep.verdict == "assumption_violated"
    assert rep.violated == ("envelope_gain",)
    assert "saturate_applied" in rep.check("envelope_gain").detail
    assert audit_trajectory(_run()).check("envelope_gain").held   # positive control


@pytest.mark.parametrize("field,value", [("rho_drift", (0.5, 0.4)), ("rho_drift", (0.4, 0.5)),
                                         ("rho0", (2.302585092994046, 1.3862943611198906)),
                                         ("rho0", (1.3862943611198906, 2.302585092994046)),
                                         ("boundary_layer", (1.5, 0.0))])
def test_the_envelope_premise_is_each_cavs(field: str, value: tuple[float, float]) -> None:
    """envelope_gain needs rho_drift_i >= kappa_bar, exp(rho0_i) = (1 + m_i) eta_bar with
    m_i > 0 and a boundary layer for *each* CAV. The repair sets both CAVs alike, so a plant
    reading max() for min() (either CAV's drift, or either's margin, enough) passed every
    test and the gate (a probe by helper 75); here one CAV breaks it (rho0 = ln 4: m = -0.2)."""
    from edsr.properties import envelope_margin

    traj = _run()
    comp = dataclasses.replace(traj.scenario.compensator, **{field: value})
    sc = traj.scenario.replace(compensator=comp)
    assert envelope_margin(sc) is None
    rep = audit_trajectory(dataclasses.replace(traj, scenario=sc))
    assert not rep.check("envelope_gain").held and "envelope_gain" in rep.violated


def test_the_sampled_horizon_is_the_shorter_cavs() -> None:
    """H6's T_h = min_i (ln(2.5 eps_bl_i / h) - rho0_i) / (rho_drift_i + alpha_i B_i): with A's
    layer at 1.0 m/s (B_A = 1.0) A's horizon is 10.83 s against B's 11.51 s. The repair sets
    both CAVs alike, so a plant taking the max passed every test and the gate (a probe by
    helper 75). The numbers are computed here from the formula, not by the audit."""
    import math

    from verification.audit import audit_parameters, sampled_horizon_s

    traj = _run()
    comp = dataclasses.replace(traj.scenario.compensator, boundary_layer=(1.0, 1.5))
    t = dataclasses.replace(traj, scenario=traj.scenario.replace(compensator=comp))
    h, rho0 = 1e-3, math.log(10.0)
    expected = {"A": (math.log(2.5 * 1.0 / h) - rho0) / (0.5 + 0.01 * 1.0),
                "B": (math.log(2.5 * 1.5 / h) - rho0) / (0.5 + 0.01 * 1.5)}
    assert expected["A"] == pytest.approx(10.83, abs=0.01)
    assert sampled_horizon_s(t, audit_parameters(t)) == pytest.approx(expected["A"], rel=1e-9)


def test_the_rebuilt_e_c_is_what_the_compensator_was_fed() -> None:
    """The audit rebuilds e_c = v - v_ref from the recorded u^s (edsr.properties.
    compensator_error); the compensator's own input is in the recorded gamma_hat = z e_c /
    (|e_c| + max(exp(-c t^2), eps_bl)), which inverts to |e_c| = L |gamma_hat| / (z - |gamma_hat|).
    An off-by-one in the rebuild's v_ref (the first sample's u^s applied from t0) passed every
    unit and property test (the gate's margins caught it; a probe by helper 75)."""
    from edsr.properties import compensator_error

    traj = _run()
    comp = traj.scenario.compensator
    z, gh = np.exp(traj.rho_hat), traj.gamma_hat
    layer = np.maximum(np.exp(-np.outer(traj.t ** 2, comp.c)), comp.boundary_layer)
    fed = np.sign(gh) * layer * np.abs(gh) / (z - np.abs(gh))
    assert np.max(np.abs(fed)) > 0.2   # e_c is not trivially 0 on this run
    assert np.max(np.abs(compensator_error(traj) - fed)) < 1e-9
