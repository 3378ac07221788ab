"""The Theorem 1 audit on hand-built runs: each verdict, each hypothesis, the proof conditions.

Runs are short simulations edited with ``dataclasses.replace``: one change per test, so the
check that must fail is the only one that does.
"""

import dataclasses

import numpy as np
import pytest
from _audit_runs import SETTLED, SHORT

from edsr.properties import check_all, realised_speed_mismatch, uub_bound
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from verification.audit import (
    AuditReport,
    Check,
    audit_trajectory,
    default_delta_bar,
)
from verification.errors import InvalidTrajectory

HYPOTHESES = ("initial_safe", "eq18_error_bounds", "eq21_events", "qp_feasible", "assumption1",
              "eq2_applied_input", "eq2_qp_input", "theorem_setting")


def _failed(report: AuditReport) -> list[str]:
    return [c.name for c in (*report.hypotheses, *report.conclusions) if not c.held]


@pytest.fixture(scope="module")
def clean() -> Trajectory:
    """0.5 s with every hypothesis held: UUB is vacuous, so the verdict is inconclusive."""
    traj = simulate(load_scenario("paper", list(SHORT)), "baseline", seed=0)
    report = audit_trajectory(traj)
    assert report.verdict == "inconclusive", _failed(report)
    return traj


def test_a_run_that_ends_before_uub_can_be_checked_is_inconclusive(clean):
    """Every hypothesis held and no conclusion failed, but UUB had nothing to check: the audit
    does not call that consistent (it did before; a vacuous pass is no evidence)."""
    report = audit_trajectory(clean)
    assert report.verdict == "inconclusive"
    assert report.violated == ()
    assert tuple(c.name for c in report.hypotheses) == HYPOTHESES
    assert {c.name for c in report.conclusions} == {"forward_invariance", "uub"}
    assert all(c.held and c.first_violation_t is None for c in report.hypotheses)
    assert report.check("uub").vacuous and report.check("uub").held
    assert "vacuously" in report.verdict.message


@pytest.mark.parametrize("controller", ["baseline", "edsr"])
def test_consistent_run_checks_every_conclusion(controller):
    """The positive control: past t_settle every hypothesis and both conclusions hold, none
    vacuously, for both controllers of Theorem 1."""
    report = audit_trajectory(simulate(load_scenario("paper", list(SETTLED)), controller,
                                       seed=0))
    assert report.verdict == "consistent", _failed(report)
    assert not any(c.vacuous for c in report.conclusions)
    assert report.check("uub").held and report.check("forward_invariance").held
    assert not any("vacuous" in n for n in report.notes)


def test_a_stopped_run_is_never_consistent():
    """A run stopped by a signal (or its salvaged prefix, ``audit --partial``) on which every
    check held was called consistent, exit 0: the prefix says nothing of the rest of the run.
    The same run, whole, is the positive control above."""
    whole = simulate(load_scenario("paper", list(SETTLED)), "baseline", seed=0)
    assert audit_trajectory(whole).verdict == "consistent"
    cut = audit_trajectory(dataclasses.replace(whole, termination="stopped"))
    assert cut.verdict == "inconclusive" and not cut.violated
    assert any("stopped" in n for n in cut.notes)


@pytest.mark.parametrize(("overrides", "verdict"), [
    # kappa_bar**2 overflowed a float power (exit 3): the envelope is capped at exp(EXP_MAX);
    # B = 2 kappa_bar / alpha + w_v = 2e160 m/s is vacuous (it was "consistent" until the
    # speed-box rule below, 2026-12-24)
    (["attack.kappa_bar=1e160"], "inconclusive"),
    # B = 2 kappa_bar / alpha + w_v is inf: "margin inf but not vacuous" (exit 3); vacuous now
    (["compensator.alpha=[1e-309, 1e-309]"], "inconclusive"),
    # B = 1e300 m/s: finite, so it "held" (consistent, exit 0) with |eps| at 5 m/s; a bound
    # at least every speed error inside eq2's box is vacuous (a probe of 2026-12-24)
    (["compensator.alpha=[1e-300, 1e-300]"], "inconclusive"),
    # exp(rho0 = 800) overflowed math.exp in the envelope gain's margin (exit 3); the repair's
    # compensator is not Theorem 1's (theorem_setting), which until 2026-12-25 called this
    # run a theorem_counterexample
    (["compensator.error=reference_model", "compensator.boundary_layer=[1.5, 1.5]",
      "compensator.rho_drift=[0.5, 0.5]", "compensator.rho0=[800.0, 800.0]"],
     "assumption_violated"),
])
def test_extreme_parameters_are_audited_not_an_internal_error(overrides, verdict):
    """Scenarios that simulate accepts (exit 0 or 1) made the audit exit 3."""
    traj = simulate(load_scenario("paper", [*SETTLED, *overrides]), "edsr", seed=0)
    assert audit_trajectory(traj).verdict == verdict


def test_a_bound_the_speed_box_implies_is_vacuous_but_can_still_fail():
    """Positive control of the speed-box rule: the paper's B = 2 m/s is checked (not vacuous,
    test_consistent_run_checks_every_conclusion); B = 1e300 holds vacuously; and a bound the
    box implies still fails a run whose speed error exceeds it (a run outside the box)."""
    from edsr.properties import speed_error_uub

    traj = simulate(load_scenario("paper", [*SETTLED, "compensator.alpha=[1e-300, 1e-300]"]),
                    "edsr", seed=0)
    res = speed_error_uub(traj)
    assert res.held and res.vacuous and "speed box" in res.detail
    tight = speed_error_uub(traj, bound_mps=(15.0, 15.0))   # = max(35 - 30, 30 - 15): vacuous
    assert tight.held and tight.vacuous
    assert not speed_error_uub(traj, bound_mps=(14.9, 14.9)).vacuous
    fast = dataclasses.replace(traj, x=traj.x.copy())
    fast.x[-1, 0, 3] = 1e6    # A at 1e6 m/s at the end: |eps| > B however large B is here
    out = speed_error_uub(fast, bound_mps=(1e5, 1e5))
    assert not out.held and not out.vacuous


def test_a_vacuous_conclusion_does_not_hide_a_failed_one(clean):
    """The order of the rules: a conclusion that fails beats one that holds vacuously."""
    unsafe = audit_trajectory(dataclasses.replace(clean, termination="diverged"))
    assert unsafe.verdict == "theorem_counterexample"


def test_proof_conditions_do_not_change_the_verdict(clean):
    """CAV B starts 5 m/s slow behind U: the CBF forces a CLF slack far above delta_bar, the
    proof's extra condition fails, and the verdict stays with the stated hypotheses."""
    report = audit_trajectory(clean)
    slack = report.check("slack_bound_B")
    assert not slack.held and slack.first_violation_t == pytest.approx(0.0)
    assert report.verdict == "inconclusive"  # what the hypotheses and conclusions say
    # the baseline has no compensator: eq25's integral fails by construction, and says why
    assert "no adaptation" in report.check("rho_hat_integral_B").detail
    assert any("Theorem 1 is about EDSR" in n for n in report.notes)


def test_infeasible_qp_is_assumption_violated(clean):
    k = 4
    assert clean.triggered[k]
    status = list(clean.qp_status)
    status[k] = "infeasible"
    report = audit_trajectory(dataclasses.replace(clean, qp_status=tuple(status)))
    assert report.verdict == "assumption_violated"
    assert report.violated == ("qp_feasible",)
    assert report.check("qp_feasible").first_violation_t == pytest.approx(clean.sample_t[k])


def test_negative_barrier_with_hypotheses_held_is_a_counterexample(clean):
    n0 = 300
    x = clean.x.copy()
    x[n0:, 1, 1] = -clean.scenario.road.lane_width_m  # B leaves the road below the lane bound
    report = audit_trajectory(dataclasses.replace(clean, x=x))
    assert report.verdict == "theorem_counterexample"
    assert report.violated == ()
    fi = report.check("forward_invariance")
    assert not fi.held and fi.first_violation_t == pytest.approx(clean.t[n0])
    assert "lane_lo_B" in fi.detail


def test_uub_failure_with_hypotheses_held_is_a_counterexample(clean):
    """Shorten the settling time (fast compensator gain, CAVs starting at v_d) so the 0.5 s run
    reaches it, put both CAVs at v_d after it, then push v_B 3 m/s above v_d: only UUB fails."""
    sc = clean.scenario
    vd = sc.cav.v_desired_mps
    veh = dataclasses.replace(sc.vehicles, A=(*sc.vehicles.A[:3], vd), B=(*sc.vehicles.B[:3], vd))
    sc2 = dataclasses.replace(sc, vehicles=veh,
                              compensator=dataclasses.replace(sc.compensator, alpha=(20.0, 20.0)))
    # the settling time with the declared mismatch allowance s_i[3] is the earliest any run
    # of sc2 gets (the run's realised allowance is smaller, so its B is, so its t_settle is
    # later): edit from there
    t_settle = uub_bound(sc2, signal="eps").t_settle_s
    assert t_settle < 0.3
    x = clean.x.copy()
    x[clean.t >= t_settle, :2, 3] = vd  # both CAVs on target once settled ...
    n0 = int(np.searchsorted(clean.t, 0.4))
    x[n0:, 1, 3] = vd + 3.0  # ... until B runs 3 m/s fast
    report = audit_trajectory(dataclasses.replace(clean, scenario=sc2, x=x))
    assert t_settle <= report.parameters.t_settle_s < 0.4
    assert report.verdict == "theorem_counterexample", _failed(report)
    uub = report.check("uub")
    assert not uub.held and uub.first_violation_t == pytest.approx(clean.t[n0])
    assert report.check("forward_invariance").held


def test_initial_state_outside_the_safe_set(clean):
    x = clean.x.copy()
    x[0, 0, 3] = clean.scenario.cav.v_max + 1.0  # A starts above its speed bound
    report = audit_trajectory(dataclasses.replace(clean, x=x))
    assert report.verdict == "assumption_violated"
    assert report.violated[0] == "initial_safe"
    assert report.check("initial_safe").first_violation_t == pytest.approx(0.0)
    assert "v_max_A" in report.check("initial_safe").detail


def test_eq18_between_samples_is_checked_on_the_grid(clean):
    n = 127  # strictly between two samples (Ts = 50 grid steps)
    assert n % clean.scenario.sim.inner_steps
    e_dot = clean.e_dot.copy()
    e_dot[n, 3] = 2.0 * clean.scenario.trigger.nu[3]
    report = audit_trajectory(dataclasses.replace(clean, e_dot=e_dot))
    assert report.violated == ("eq18_error_bounds",)
    c = report.check("eq18_error_bounds")
    assert c.first_violation_t == pytest.approx(clean.t[n])
    assert "e_dot_v" in c.detail


def test_eq18_pre_reset_values_at_samples(clean):
    """e's pre-reset value at any sample is its left limit there, the end of the interval
    between the events: above w it is a violation, event sample or not (until 2026-12-24 an
    event sample's was left out). e_dot's pre-reset value at an event sample also holds the
    jump of the HDV's new input: it counts only with strict_eq18."""
    k_event = 3
    assert clean.triggered[k_event]
    e_pre = clean.e_pre.copy()
    e_pre[k_event, 0] = 2.0 * clean.scenario.trigger.w[0]
    report = audit_trajectory(dataclasses.replace(clean, e_pre=e_pre))
    assert report.violated == ("eq18_error_bounds",)
    assert report.check("eq18_error_bounds").first_violation_t == pytest.approx(
        clean.sample_t[k_event])
    e_dot_pre = clean.e_dot_pre.copy()
    e_dot_pre[k_event, 0] = 2.0 * clean.scenario.trigger.nu[0]
    traj = dataclasses.replace(clean, e_dot_pre=e_dot_pre)
    assert audit_trajectory(traj).check("eq18_error_bounds").held
    strict = audit_trajectory(traj, strict_eq18=True)
    assert strict.violated == ("eq18_error_bounds",)
    assert strict.check("eq18_error_bounds").first_violation_t == pytest.approx(
        clean.sample_t[k_event])
    assert strict.parameters.strict_eq18


#: Attacks the plant feels only between grid points (1 ms): an eta of 2000 eta_bar on
#: [0.1005, 0.1006) s, inside one step, which RK4 meets at its midpoint; and a 500 Hz sinusoid,
#: zero at every grid point, 6000 at every midpoint.
BETWEEN_GRID_POINTS = {
    "a knot interval inside one step": [
        "attack.kind=piecewise", "attack.knots_s=[0.0, 0.1005, 0.1006]",
        "attack.eta_values_A=[0.0, 0.0, 0.0]", "attack.eta_values_B=[0.0, 10000.0, 0.0]",
        "attack.kappa_values_A=[0.0, 0.0, 0.0]", "attack.kappa_values_B=[0.0, 0.0, 0.0]"],
    "a sinusoid aliased to the grid": [
        "attack.kind=sinusoid", "attack.eta=[0.0, 6000.0]", "attack.omega=[5.0, 3141.592653589793]",
        "attack.phase=[0.0, 0.0]", "attack.kappa=[0.0, 0.0]"],
}


@pytest.mark.parametrize("case", sorted(BETWEEN_GRID_POINTS))
def test_assumption1_at_the_times_the_plant_felt_the_attack(case: str) -> None:
    """Assumption 1 was checked on the grid only, so these attacks (2000 and 1200 x eta_bar)
    held it and a run they broke was called a Theorem 1 counterexample."""
    traj = simulate(load_scenario("paper", [*SHORT, *BETWEEN_GRID_POINTS[case]]), "baseline",
                    seed=0)
    eta = traj.scenario.attack.eta_bar
    assert np.abs(traj.gamma).max() < 1e-6 * eta  # unseen on the grid
    check = audit_trajectory(traj).check("assumption1")
    assert not check.held and check.first_violation_t is not None
    assert check.first_violation_t < 0.2
    calm = [o.replace("10000.0", "5.0").replace("6000.0", "5.0")
            for o in BETWEEN_GRID_POINTS[case]]
    assert audit_trajectory(simulate(load_scenario("paper", [*SHORT, *calm]), "baseline",
                                     seed=0)).check("assumption1").held  # the control


def test_assumption1_on_the_recorded_attack(clean):
    n = 200
    gamma = clean.gamma.copy()
    gamma[n:, 1] = 2.0 * clean.scenario.attack.eta_bar  # above eta_bar exp(kappa_bar t) at t=0.2
    report = audit_trajectory(dataclasses.replace(clean, gamma=gamma))
    assert report.violated == ("assumption1",)
    c = report.check("assumption1")
    assert c.first_violation_t == pytest.approx(clean.t[n])
    assert "differs from the scenario's attack" in c.detail


def test_assumption1_on_the_attack_factors():
    """eq30's eta_B = 5 against eta_bar = 4: violated at once (eta_B(0) = 5 cos 0)."""
    sc = load_scenario("paper", ["sim.t_final_s=0.1", "attack.eta_bar=4.0"])
    traj = simulate(sc, "baseline", seed=0)
    c = audit_trajectory(traj).check("assumption1")
    assert not c.held and c.first_violation_t == pytest.approx(0.0)
    assert "max |eta| = 5" in c.detail


def test_eq2_on_the_applied_input(clean):
    n = 222
    u = clean.u_applied.copy()
    u[n, 0] = clean.scenario.cav.u_max + 0.5
    report = audit_trajectory(dataclasses.replace(clean, u_applied=u))
    assert report.violated == ("eq2_applied_input",)
    assert report.check("eq2_applied_input").first_violation_t == pytest.approx(clean.t[n])
    assert report.check("eq2_qp_input").held


def test_eq2_on_the_qp_output(clean):
    phi = clean.phi.copy()
    phi[2, 1] = clean.scenario.cav.phi_max + 0.1
    report = audit_trajectory(dataclasses.replace(clean, phi=phi))
    assert "eq2_qp_input" in report.violated
    assert report.check("eq2_qp_input").first_violation_t == pytest.approx(clean.sample_t[2])


def test_violated_is_ordered_by_first_violation_and_early_conclusions_noted(clean):
    """A barrier fails at 0.1 s, the QP at 0.4 s: the verdict is assumption_violated, and the
    report notes that the conclusion failed while every hypothesis still held."""
    x = clean.x.copy()
    x[100:, 1, 1] = -clean.scenario.road.lane_width_m
    status = list(clean.qp_status)
    status[8] = "infeasible"
    u = clean.u_applied.copy()
    u[450, 1] = clean.scenario.cav.u_min - 1.0
    report = audit_trajectory(dataclasses.replace(clean, x=x, qp_status=tuple(status),
                                                  u_applied=u))
    assert report.verdict == "assumption_violated"
    assert report.violated == ("qp_feasible", "eq2_applied_input")
    assert report.conclusion_failed_first == ("forward_invariance",)
    assert any("before the first hypothesis violation" in n for n in report.notes)


def test_diverged_run_is_cut_not_raised(clean):
    x = clean.x.copy()
    x[400:, 1, 3] = np.nan
    report = audit_trajectory(dataclasses.replace(clean, x=x, termination="diverged"))
    assert report.verdict == "theorem_counterexample"  # NaN barriers are violations
    assert not report.check("forward_invariance").held
    assert "then non-finite" in report.check("t1_dominance_B").detail


def test_matches_property_functions(clean):
    props = check_all(clean)
    report = audit_trajectory(clean)
    pairs = {"eq18_error_bounds": "trigger_promise", "qp_feasible": "qp_feasibility",
             "forward_invariance": "forward_invariance", "uub": "speed_error_uub"}
    for mine, theirs in pairs.items():
        assert report.check(mine).held == props[theirs].held
        assert report.check(mine).first_violation_t == props[theirs].first_violation_t


def test_parameters_are_stated(clean):
    p = audit_trajectory(clean).parameters
    assert p.delta_bar == default_delta_bar(clean) == (0.25, 0.25)  # c3 alpha_u / (4 p)
    assert p.upsilon_radius_mps == clean.scenario.attack.kappa_bar
    assert p.t1_s == p.t_settle_s
    # B = 2 kappa_bar/alpha + the run's drift since the last event (< s_i[3] = 1 m/s): 2 m/s
    # with the declared allowance, which a declaration could inflate (docs/AUDIT.md)
    drift = realised_speed_mismatch(clean)
    assert p.uub_mismatch_mps == drift and max(drift) < 1.0
    assert p.uub_bound_mps == (1.0 + drift[0], 1.0 + drift[1])
    assert audit_trajectory(clean).to_json()["parameters"]["uub_mismatch_mps"] == list(drift)
    custom = audit_trajectory(clean, delta_bar=(100.0, 100.0))
    assert custom.check("slack_bound_B").held
    with pytest.raises(InvalidTrajectory, match="delta_bar"):
        audit_trajectory(clean, delta_bar=(-1.0, 0.0))


def test_report_json_shape(clean):
    out = audit_trajectory(clean).to_json()
    assert {"verdict", "hypotheses", "conclusions", "proof_conditions"} <= set(out)
    for key in ("hypotheses", "conclusions", "proof_conditions"):
        for row in out[key]:
            assert {"name", "held", "first_violation_t"} <= set(row)
    assert out["verdict"] == "inconclusive"


def test_check_and_report_validate_themselves():
    with pytest.raises(ValueError, match="first_violation_t"):
        Check(name="x", held=False, first_violation_t=None, source="")
    with pytest.raises(ValueError, match="first_violation_t"):
        Check(name="x", held=True, first_violation_t=1.0, source="")
    c = Check(name="x", held=True, first_violation_t=None, source="")
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.held = False  # type: ignore[misc]


def test_the_compensator_signal_of_the_paper_controllers_gets_the_speed_box_rule_too():
    """The property registry checks UUB on the error eq24 is fed, which for edsr and baseline
    is v - v_d itself; the speed-box vacuity was applied to signal="eps" only, so B = 41 m/s
    (kappa_bar = 20) "held" 24/24 in the report while the audit called it vacuous."""
    from edsr.properties import speed_error_uub

    traj = simulate(load_scenario("paper", [*SETTLED, "attack.kappa_bar=20"]), "edsr", seed=0)
    for signal in ("eps", "compensator"):
        res = speed_error_uub(traj, signal=signal)
        assert res.held and res.vacuous, (signal, res)


def test_a_stopped_run_that_violates_a_hypothesis_is_assumption_violated(clean):
    """A prefix (stopped, or salvaged) is never consistent, but a hypothesis it breaks is
    broken: the verdict is assumption_violated, not inconclusive."""
    u = clean.u_applied.copy()
    u[222, 0] = clean.scenario.cav.u_max + 0.5
    report = audit_trajectory(dataclasses.replace(clean, u_applied=u, termination="stopped"))
    assert report.verdict == "assumption_violated"
    assert report.violated == ("eq2_applied_input",)
    assert any("stopped" in n for n in report.notes)


def test_a_conclusion_failing_with_the_first_hypothesis_is_not_noted_as_earlier(clean):
    """A barrier fails at 0.1 s and the QP is infeasible at the same sample: the conclusion
    did not fail strictly before the first hypothesis violation, so no note says it did."""
    x = clean.x.copy()
    x[100:, 1, 1] = -clean.scenario.road.lane_width_m
    status = list(clean.qp_status)
    status[2] = "infeasible"
    report = audit_trajectory(dataclasses.replace(clean, x=x, qp_status=tuple(status)))
    fi, qp = report.check("forward_invariance"), report.check("qp_feasible")
    assert fi.first_violation_t == qp.first_violation_t == pytest.approx(0.1)
    assert report.conclusion_failed_first == ()
    assert not any("before the first hypothesis violation" in n for n in report.notes)


def test_a_vacuous_conclusion_is_noted_when_the_verdict_is_not_inconclusive(clean):
    """UUB is vacuous on the 0.5 s run; when a hypothesis fails the verdict says nothing of
    that, so a note does."""
    u = clean.u_applied.copy()
    u[222, 0] = clean.scenario.cav.u_max + 0.5
    report = audit_trajectory(dataclasses.replace(clean, u_applied=u))
    assert report.verdict == "assumption_violated"
    assert any(n.startswith("uub held only vacuously") for n in report.notes), report.notes
    assert not any("vacuously" in n for n in audit_trajectory(clean).notes)


def test_a_nan_barrier_at_t0_is_not_initially_safe(clean):
    x = clean.x.copy()
    x[0, 0, 3] = np.nan  # A's speed unknown at t0: v_max_A and v_min_A are NaN
    c = audit_trajectory(dataclasses.replace(clean, x=x)).check("initial_safe")
    assert not c.held and c.first_violation_t == pytest.approx(0.0)
    assert "v_max_A=nan" in c.detail


def _one_step_attack(eta_b: float, kappa_b: float) -> list[str]:
    """A piecewise attack on B felt only inside one integration step (see BETWEEN_GRID_POINTS):
    the recorded gamma never leaves the envelope, so only the factors can fail."""
    return ["attack.kind=piecewise", "attack.knots_s=[0.0, 0.1005, 0.1006]",
            "attack.eta_values_A=[0.0, 0.0, 0.0]", f"attack.eta_values_B=[0.0, {eta_b}, 0.0]",
            "attack.kappa_values_A=[0.0, 0.0, 0.0]",
            f"attack.kappa_values_B=[0.0, {kappa_b}, 0.0]"]


@pytest.mark.parametrize(("eta_b", "kappa_b", "held"), [
    (5.05, 0.0, False),    # eta 1 % above eta_bar = 5
    (5.0, 0.505, False),   # kappa 1 % above kappa_bar = 0.5
    (5.0, 0.5, True),      # the control: at the bounds
    (0.0, 50.0, True),     # kappa is irrelevant where eta = 0
])
def test_assumption1_bounds_the_factors_to_the_tolerance(eta_b, kappa_b, held):
    traj = simulate(load_scenario("paper", [*SHORT, *_one_step_attack(eta_b, kappa_b)]),
                    "baseline", seed=0)
    c = audit_trajectory(traj).check("assumption1")
    assert c.held == held, c.detail
    if not held:
        assert c.first_violation_t == pytest.approx(0.1005, abs=1e-3)
    if eta_b == 0.0:
        assert "max |kappa| = 0 " in c.detail


def test_eq2_on_the_applied_steering(clean):
    """The applied input is eq2's box on u and on the steering phi (at the samples)."""
    phi = clean.phi.copy()
    phi[2, 1] = clean.scenario.cav.phi_max + 0.1
    c = audit_trajectory(dataclasses.replace(clean, phi=phi)).check("eq2_applied_input")
    assert not c.held and c.first_violation_t == pytest.approx(clean.sample_t[2])
    assert "steering outside" in c.detail
