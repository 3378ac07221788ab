"""Negative controls of the checks themselves: each test fails when one line of a check is
planted wrong (a probe of 2026-12-24, helper 38, planted 36 one-line bugs in the checks; these
21 passed every test and the gate: the gate only sees a plant that moves a stored number, and
code that only judges relies on tests like these).

Each test names the plant it guards against. Most edit one value of a short run with
``dataclasses.replace``: the check must read that value the way its docstring says.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math

import numpy as np
import pytest

from edsr import properties as P
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory


@functools.lru_cache(maxsize=16)
def _run(t: float = 1.0, sets: tuple[str, ...] = (), ctrl: str = "edsr",
         scenario: str = "safe") -> Trajectory:
    return simulate(load_scenario(scenario, [f"sim.t_final_s={t}", *sets]), ctrl, seed=0)


@functools.lru_cache(maxsize=1)
def _nan_at_t0() -> Trajectory:
    """A at 1e-200 m/s beside H at t0: A-H is NaN, and the run does not diverge."""
    return simulate(load_scenario("paper", ["vehicles.A=[10.0, 4.0, 0.0, 1e-200]",
                                            "cav.v_min=1e-300"]), "edsr", seed=0)


# -- edsr.properties ---------------------------------------------------------------------------
def test_a_nan_barrier_mid_run_breaks_forward_invariance() -> None:
    """Plant: ``~(bars[k] >= -tol)`` written ``bars[k] < -tol`` (the NaN guard dropped)."""
    tr = _run(0.2, ("cav.v_min=1e-300",))
    x = tr.x.copy()
    x[7, 0, 3], x[7, 0, 0] = 1e-200, x[7, 1, 0]   # A stopped at B's x: b_AB is NaN there
    tr = dataclasses.replace(tr, x=x)
    assert math.isnan(tr.barriers()["A-B"][7]) and not tr.diverged
    res = P.forward_invariance(tr)
    assert not res.held and res.first_violation_t == pytest.approx(float(tr.t[7]))


def test_uub_counts_the_grid_point_at_t_settle() -> None:
    """Plant: the mask ``t >= t_settle`` written ``t > t_settle``."""
    tr = _run(1.0)
    k = 20 + int(np.argmax(np.abs(tr.eps[20:]).max(axis=1)))
    e = float(np.abs(tr.eps[k:]).max())
    res = P.speed_error_uub(tr, bound_mps=(e - 1e-6, e - 1e-6), t_settle_s=float(tr.t[k]))
    assert not res.held and res.first_violation_t == pytest.approx(float(tr.t[k]))


def test_uub_is_vacuous_only_when_every_cav_s_bound_is_past_the_speed_box() -> None:
    """Plant: ``all(b >= box ...)`` written ``any(...)``: B's B = 1001 m/s threw away A's 2."""
    tr = _run(1.0, ("compensator.alpha=[1.0, 0.001]",))
    assert (P.uub_bound(tr.scenario, signal="eps").bound_mps[0] < 15
            < P.uub_bound(tr.scenario, signal="eps").bound_mps[1])
    res = P.speed_error_uub(tr, t_settle_s=0.5)
    assert not res.vacuous and math.isfinite(res.margin)


def test_trigger_fires_judges_the_first_sample_after_t0() -> None:
    """Plant: samples judged from k >= 2 (``or k <= 1``) instead of k >= 1."""
    tr = _run(0.3, ("trigger.mode=never",), scenario="paper")
    res = P.trigger_fires(tr)
    assert not res.held and res.first_violation_t == pytest.approx(float(tr.sample_t[1]))


def test_compensator_sanity_bounds_a_negative_gamma_hat() -> None:
    """Plant: ``np.abs(gamma_hat) - cap`` written ``gamma_hat - cap``."""
    tr = _run(0.5)
    g = tr.gamma_hat.copy()
    g[10, 0] = -2.0 * math.exp(tr.rho_hat[10, 0])
    assert not P.compensator_sanity(dataclasses.replace(tr, gamma_hat=g)).held


def _optimal(tr: Trajectory, i: int = 1) -> int:
    return [k for k, s in enumerate(tr.qp_status) if s == "optimal"][i]


def test_a_solution_steering_past_phi_max_for_one_cav_is_invalid() -> None:
    """Plant: the steering box's margin taken as the max over the CAVs, not the min."""
    tr = _run(0.5)
    ph = tr.phi.copy()
    ph[_optimal(tr), 1] = tr.scenario.cav.phi_max + 0.1
    res = P.qp_solutions_valid(dataclasses.replace(tr, phi=ph))
    assert not res.held and res.margin == pytest.approx(-0.1)


def test_an_optimal_inaccurate_solution_is_checked_too() -> None:
    """Plant: only ``optimal`` solves checked, though the controller applies
    ``optimal_inaccurate`` ones as well (Clarabel's AlmostSolved; until 2026-12-25 such a
    solution steering past phi_max held qp_solutions_valid)."""
    tr = _run(0.5)
    k = _optimal(tr)
    st = list(tr.qp_status)
    st[k] = "optimal_inaccurate"
    ph = tr.phi.copy()
    ph[k, 1] = tr.scenario.cav.phi_max + 0.1
    res = P.qp_solutions_valid(dataclasses.replace(tr, phi=ph, qp_status=tuple(st)))
    assert not res.held and res.margin == pytest.approx(-0.1)


def test_an_optimal_inaccurate_solve_is_feasible() -> None:
    """Plant: only ``optimal`` counted usable (Theorem 1's hypothesis accepts inaccurate)."""
    tr = _run(0.5)
    st = list(tr.qp_status)
    st[_optimal(tr)] = "optimal_inaccurate"
    assert P.qp_feasibility(dataclasses.replace(tr, qp_status=tuple(st))).held


def test_truncated_keeps_the_grid_point_at_its_end_time() -> None:
    """Plant: the cut at ``side="left"`` (the point at t, where a violation may be, dropped)."""
    tr = _run(0.5)
    t = float(tr.t[40])
    assert P.truncated(tr, t).t[-1] == t
    x = tr.x.copy()
    x[40, 0, 3] = tr.scenario.cav.v_max + 1.0
    assert not P.forward_invariance(P.truncated(dataclasses.replace(tr, x=x), t)).held


# -- edsr.barriers -------------------------------------------------------------------------------
def test_a_crossing_that_ends_inside_the_ellipse_keeps_its_grid_values() -> None:
    """Plant: ``& (b[1:] >= 0)`` dropped from ``inside``: a step whose end the grid sees inside
    the ellipse was overwritten by the crossing's deeper minimum."""
    from edsr.barriers import all_barriers, with_crossings

    sc = load_scenario("paper")
    x = np.zeros((2, 4, 4))
    x[:, :, 3] = 10.0
    x[:, 1, 0], x[:, 3, 0] = 500.0, 900.0
    x[0, 2, 0], x[1, 2, 0] = 7.0, -5.0   # H passes through A's 6 m ellipse, ends inside it
    grid = all_barriers(x, sc)["A-H"]
    assert grid[1] < 0
    assert with_crossings(all_barriers(x, sc), x, sc)["A-H"][1] == grid[1]


# -- verification.audit --------------------------------------------------------------------------
def test_the_audit_s_initial_safe_fails_on_a_nan_barrier() -> None:
    """Plant: ``if not v >= 0`` written ``if v < 0``."""
    from verification.audit import audit_trajectory

    rep = audit_trajectory(_nan_at_t0())
    assert not rep.check("initial_safe").held and "initial_safe" in rep.violated


def test_assumption1_checks_kappa_against_kappa_bar() -> None:
    """Plant: ``> spec.kappa_bar`` written ``> spec.eta_bar`` (kappa 0.6 > 0.5 passed)."""
    from verification.audit import assumption1

    res = assumption1(_run(1.0, ("attack.kappa=[0.6, 0.5]",), scenario="paper"))
    assert not res.held


def test_eq2_applied_input_checks_the_steering_alone() -> None:
    """Plant: the steering term dropped from the first violation's time."""
    from verification.audit import eq2_applied_input

    tr = _run(0.5)
    cav = tr.scenario.cav
    ph = tr.phi.copy()
    ph[5, 0] = cav.phi_max + 0.05
    u = np.clip(tr.u_applied, cav.u_min, cav.u_max)
    res = eq2_applied_input(dataclasses.replace(tr, phi=ph, u_applied=u))
    assert not res.held and res.first_violation_t == pytest.approx(float(tr.sample_t[5]))


def test_eq2_qp_input_tolerance_is_input_tol() -> None:
    """Plant: the tolerance made 10 x INPUT_TOL (u_max + 5e-7 passed)."""
    from verification.audit import INPUT_TOL, eq2_qp_input

    tr = _run(0.5)
    u = tr.u_s.copy()
    u[5, 0] = tr.scenario.cav.u_max + 5 * INPUT_TOL
    assert not eq2_qp_input(dataclasses.replace(tr, u_s=u)).held


def test_a_horizon_that_ends_at_t_settle_covers_it() -> None:
    """Plant: ``t_settle_s <= t_end`` written ``<`` (the boundary tie)."""
    from verification.audit import audit_parameters, horizon_covers_settling

    tr = _run(1.0, (), "edsr_repaired")
    prm = dataclasses.replace(audit_parameters(tr), t_settle_s=float(tr.t_end))
    assert horizon_covers_settling(tr, prm).held


def test_a_non_finite_state_is_outside_the_robust_box() -> None:
    """Plant: ``~(worst <= 1.0)`` written ``worst > 1.0`` (NaN states passed)."""
    from verification.audit import states_in_robust_box

    tr = _run(0.5, (), "edsr_repaired")
    x = tr.x.copy()
    x[30:, 0, 0] = np.nan
    res = states_in_robust_box(dataclasses.replace(tr, x=x))
    assert not res.held and res.first_violation_t == pytest.approx(float(tr.t[30]))


# -- falsification.objectives --------------------------------------------------------------------
def test_a_numpy_bool_is_no_robustness() -> None:
    """Plant: ``np.bool_`` dropped from the refused types (np.True_ read as 1.0)."""
    from falsification.objectives import as_robustness

    for b in (np.True_, np.False_, True):
        with pytest.raises(TypeError):
            as_robustness(b)


def test_worst_keeps_a_nan_part() -> None:
    """Plant: ``min(parts, key=...)`` written ``min(parts)`` (Python's min drops a later NaN)."""
    from falsification.objectives import worst

    assert math.isnan(worst([0.5, math.nan])) and math.isnan(worst([math.nan, 0.5]))
    assert worst([0.5, -math.inf]) == -math.inf


# -- ci.gate, ci.baselines -----------------------------------------------------------------------
def test_a_baseline_on_the_safety_boundary_that_becomes_unsafe_fails() -> None:
    """Plant: ``r0 >= 0, r1 >= 0`` written ``> 0``: a baseline at exactly 0 (a vehicle at v_min)
    "still unsafe, as in the baseline" when it went to -5e-5."""
    from ci.baselines import outcome, stored
    from ci.config import Tolerances
    from ci.gate import compare_outcome

    new = outcome(_run(0.3))
    old = stored(new)
    old["safety_robustness"] = 0.0
    new["safety_robustness"] = -5e-5
    rows = {c.metric: c for c in compare_outcome("c", 0, old, new, Tolerances())}
    assert rows["safe"].status == "fail"


def test_the_corpus_margin_of_a_nan_barrier_run_is_minus_infinity() -> None:
    """Plant: the NaN -> -inf guard of the corpus replays' margin dropped (1e-200, safe)."""
    from ci.gate import _safety_margin_upto

    tr = _nan_at_t0()
    assert not tr.diverged and _safety_margin_upto(tr, None) == -math.inf


@pytest.mark.parametrize("edit", [
    lambda r: r.update(qp_infeasible=True),                          # a bool is no count
    lambda r: next(iter(r["properties"].values())).update(margin="0.5"),  # nor a str a margin
])
def test_a_malformed_baseline_record_is_named(edit) -> None:  # type: ignore[no-untyped-def]
    """Plants: ``or isinstance(rec[k], bool)`` and ``and _is_number(margin)`` dropped."""
    from ci.baselines import _malformed, read_baselines
    from ci.config import load_config

    cases = read_baselines(load_config().baselines)
    rec = copy.deepcopy(next(iter(next(iter(cases.values()))["seeds"].values())))
    assert _malformed(rec) is None
    edit(rec)
    assert _malformed(rec) is not None


# -- a second sweep (helper 41): trajectory, replay, the reader, STL, the report, sampled, JUnit --
@functools.lru_cache(maxsize=4)
def _short(ctrl: str = "edsr") -> Trajectory:
    return simulate(load_scenario("paper", ["sim.t_final_s=0.2"]), ctrl, seed=0)


@pytest.mark.parametrize("field, idx", [("rho_hat", (-1, 1)), ("xbar_h", (-1, 3))])
def test_a_non_finite_estimator_or_gain_is_divergence(field: str, idx: tuple) -> None:  # type: ignore[type-arg]
    """Plants: ``isfinite(rho_hat)`` / ``isfinite(xbar_h)`` dropped from ``diverged``."""
    from edsr.run_margins import safety_margin

    tr = _short()
    a = getattr(tr, field).copy()
    a[idx] = math.inf if field == "rho_hat" else math.nan
    bad = dataclasses.replace(tr, **{field: a})
    assert bad.diverged and safety_margin(bad) == -math.inf


def test_unsafe_intervals_count_nan_and_reach_the_last_point() -> None:
    """Plants: ``~(b >= 0)`` written ``b < 0``; the open interval's end one point short."""
    from edsr.trajectory import unsafe_intervals

    t = np.array([0.0, 1.0, 2.0])
    assert [list(map(float, iv)) for iv in unsafe_intervals(t, np.array([1.0, np.nan, 1.0]))] \
        == [[1.0, 1.0]]
    assert [list(map(float, iv)) for iv in unsafe_intervals(t, np.array([1.0, -1.0, -1.0]))] \
        == [[1.0, 2.0]]


def test_the_summary_gives_each_cav_its_own_rho_hat_max() -> None:
    """Plant: B's rho_hat maximum read from A's column."""
    from edsr.trajectory import summary

    tr = _short()
    assert summary(tr)["rho_hat_max"] == pytest.approx(tr.rho_hat.max(axis=0).tolist())
    assert summary(tr)["rho_hat_max"][0] != summary(tr)["rho_hat_max"][1]


def test_compare_runs_sees_nan_t_complete_rho_hat_and_the_first_difference() -> None:
    """Plants in edsr.replay.compare_runs: the NaN -> inf state difference, ``t_complete`` in
    the same-end test, rho_hat at a stopped run's last point, the first difference's time, and
    the end's test under a tolerance."""
    from edsr.replay import compare_runs
    from edsr.trajectory import Termination

    tr = _short("baseline")
    x = tr.x.copy()
    x[-1, 1, 3] = np.nan
    c = compare_runs(tr, dataclasses.replace(tr, x=x), prefix=False, tolerance=1e-6)
    assert not c["reproduced"] and c["max_abs_state_diff"] == math.inf
    c = compare_runs(tr, dataclasses.replace(tr, t_complete=0.15), prefix=False,
                     tolerance=None)
    assert not c["reproduced"] and c["mismatched"] == ["termination"]
    rh = _short().rho_hat.copy()
    rh[-1, 0] += 1.0
    c = compare_runs(_short(), dataclasses.replace(_short(), rho_hat=rh), prefix=True,
                     open_end=True, tolerance=1e-6)
    assert not c["reproduced"] and c["max_abs_state_diff"] == pytest.approx(1.0)
    x = tr.x.copy()
    x[10, 0, 0] += 1e-3
    x[40, 0, 0] += 1e-3
    c = compare_runs(tr, dataclasses.replace(tr, x=x), prefix=False, tolerance=None)
    assert c["first_diff_t"] == pytest.approx(float(tr.t[10]))
    c = compare_runs(tr, dataclasses.replace(tr, termination=Termination.HORIZON),
                     prefix=False, tolerance=1e-6)
    assert not c["reproduced"] and "termination" in c["mismatched"]


def test_derived_messages_are_compared_in_order_and_by_count(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Plant: the derived messages compared as sets (a duplicated or reordered one passed)."""
    from edsr.recording import McapRecorder
    from edsr.replay import derived_mismatches
    from edsr.runfile import load_run

    path = tmp_path / "r.mcap"
    simulate(load_scenario("paper"), "edsr", seed=0, recorder=McapRecorder(path))
    rf = load_run(path)
    assert derived_mismatches(rf) == []
    assert derived_mismatches(dataclasses.replace(rf, derived=rf.derived + rf.derived[-1:]))
    assert derived_mismatches(dataclasses.replace(rf, derived=rf.derived[::-1]))


@pytest.mark.parametrize("topic, key", [("/outcome", "qp_infeasible"), ("/outcome", "samples"),
                                        ("/replay/record", "n0")])
def test_a_resealed_file_whose_records_disagree_is_refused(tmp_path, topic: str,  # type: ignore[no-untyped-def]
                                                           key: str) -> None:
    """Plants in the reader: /outcome's qp_infeasible or samples count, or a record's n0,
    no longer checked (a file rewritten with valid CRCs and checksum was then accepted)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent / "recording"))
    from _recording_support import record, rewrite

    from edsr.errors import RunFileError
    from edsr.runfile import load_run

    src, bad = tmp_path / "r.mcap", tmp_path / "bad.mcap"
    record(src, "drivable_hold")

    def edit(t: str, body: dict) -> dict:  # type: ignore[type-arg]
        if t == topic and (topic == "/outcome" or body["k"] == 2):
            body[key] += 1
        return body

    rewrite(src, bad, edit=edit)
    load_run(src)
    with pytest.raises(RunFileError):
        load_run(bad)


def test_timed_until_counts_its_right_side_at_the_window_start() -> None:
    """Plant: ``if d >= lo`` written ``d > lo`` (until[0:b] ignored b holding at once)."""
    from falsification.stl import _timed_until, parse_stl

    assert _timed_until(np.array([-1.0, -1.0]), np.array([1.0, -1.0]), 0, 1).tolist() \
        == [1.0, -1.0]
    assert parse_stl("(v_B > 100) until[0:0.05] (y_B > -100)").robustness(_short()) == 100.0


def test_the_report_reads_zero_as_safe_and_nan_as_the_worst_barrier() -> None:
    """Plants in report.verdict: ``min_barrier >= 0`` written ``> 0``; a NaN barrier keyed
    +inf (never the worst); ``not m >= 0`` written ``m < 0`` in the sentence (NaN: diverges)."""
    from types import SimpleNamespace as NS

    from report.verdict import _worst_barrier, run_verdict, sentence
    from verification.audit import AuditVerdict

    assert run_verdict(NS(run=NS(summary={"min_barrier": 0.0, "diverged": False}))) == "safe"
    name, value = _worst_barrier({"min_barrier_by_pair": {"A-B": 1.0, "A-H": math.nan},
                                  "min_barrier_other": {"lane_lo_A": 0.5}})
    assert name == "b_A-H" and math.isnan(value)
    summ = {"min_barrier": math.nan, "diverged": False, "termination": "horizon", "t_end": 2.0,
            "min_barrier_by_pair": {"A-B": 1.0, "A-H": math.nan}, "min_barrier_other": {}}
    ev = NS(run=NS(summary=summ), properties=(NS(name="forward_invariance", violated=0,
                                                 cases=3),),
            controller="edsr", scenario=NS(name="paper"), seed=0,
            campaign=NS(result=NS(falsified_runs=0, runs=1, budget=4, sims_total=4,
                                  failed_sims=0, first_error=None)),
            claims=(), claims_expected={},
            audit=NS(verdict=AuditVerdict.CONSISTENT, violated=()))
    assert "leaves the safe set (b_A-H = nan)" in sentence(ev)


def test_the_sampled_data_analysis_boundaries() -> None:
    """Plants in verification.sampled: spectral radius 1 stable (``<= 1``), an escape's tail
    not infinite, a chatter run of 4 counted, ``survives`` at the bound itself, and
    ``agrees`` without ``comparable``."""
    from edsr.trajectory import Termination
    from verification.sampled import (
        DEFAULT_GRID,
        Comparison,
        LinearPart,
        _chatter_time,
        predict,
        scenario_for,
    )

    lp = LinearPart(gain=0.5, ts_s=4.0, a_d=-1.0, b_d=4.0, spectral_radius=1.0,
                    lyapunov_p=math.inf, lyapunov_p_continuous=1.0, ts_critical_s=4.0)
    assert not lp.stable
    escaping = [p for p in (predict(scenario_for(*g), cav=1, t_settle_s=1.0)
                            for g in DEFAULT_GRID) if p.t_escape_s is not None]
    assert escaping and all(p.max_abs_eps_tail == math.inf for p in escaping)
    assert _chatter_time(np.arange(7.0), np.array([1.0, 1, -1, 1, -1, 1, 1])) is None
    sc = scenario_for(0.05, "continuous", 15.0, 0.0, 0.0)
    p = predict(sc, cav=1)
    assert p.survives and predict(sc, cav=1, bound=p.max_abs_eps_tail).survives
    c = Comparison(prediction=dataclasses.replace(p, survives=False),
                   sim_termination=Termination.QP_INFEASIBLE, sim_t_end_s=0.05,
                   sim_max_abs_eps_tail=math.inf, sim_survives=False)
    assert not c.comparable and not c.agrees


def test_a_junit_suite_counts_only_failed_checks_as_failures() -> None:
    """Plant: a suite's ``failures`` counted every check that is not a pass (improved too)."""
    import re

    from ci.gate import Check, GateReport
    from ci.junit import to_xml

    rep = GateReport(checks=(Check(name="c[seed=0].t_complete", status="improved", old=2.0,
                                   new=1.5, case="c", seed=0, metric="t_complete",
                                   detail="faster"),),
                     wall_s=1.0, config="gate.toml", baselines="b.json")
    assert re.findall(rb'<testsuite [^>]*failures="(\d+)"', to_xml(rep)) == [b"0"]


# -- a probe of the audit's checks (helper 48, session 28): 7 one-line plants that passed ----
#: eq18's bounds wide enough that the run keeps them (the paper's fire at every sample, F4)
_WIDE_EQ18 = ("trigger.w=[1000.0, 1000.0, 1000.0, 1000.0]",
              "trigger.nu=[1000.0, 1000.0, 1000.0, 1000.0]", "qp.on_infeasible=hold")

def test_a_nan_e_breaks_the_trigger_promise() -> None:
    """Plant: a non-finite ratio read as 1.0 (a NaN e, or e != 0 under a zero bound, passed)."""
    tr = _run(0.5, _WIDE_EQ18)
    assert P.trigger_promise(tr).held   # positive control
    e = tr.e.copy()
    e[40, 1] = math.nan
    res = P.trigger_promise(dataclasses.replace(tr, e=e))
    assert not res.held and res.first_violation_t == pytest.approx(float(tr.t[40]))


def test_e_dot_20_percent_over_nu_breaks_the_trigger_promise() -> None:
    """Plant: eq18's nu widened by half (``* (1.5 + rtol)``)."""
    tr = _run(0.5, _WIDE_EQ18)
    assert P.trigger_promise(tr).held   # positive control
    e_dot = tr.e_dot.copy()
    nu_v = tr.scenario.trigger.nu[3]
    e_dot[40, 3] = 1.2 * nu_v
    res = P.trigger_promise(dataclasses.replace(tr, e_dot=e_dot))
    assert not res.held and res.margin == pytest.approx(-0.2)


def test_a_nan_speed_error_after_t_settle_breaks_uub() -> None:
    """Plant: a non-finite |eps| read as 0 (a NaN speed passed UUB)."""
    tr = _run(0.5)
    kw = {"t_settle_s": 0.0, "bound_mps": (14.0, 14.0), "signal": "eps"}
    assert P.speed_error_uub(tr, **kw).held   # positive control
    x = tr.x.copy()
    x[40, 1, 3] = math.nan
    res = P.speed_error_uub(dataclasses.replace(tr, x=x), **kw)
    assert not res.held and res.first_violation_t is not None


def test_uub_holds_each_cav_to_its_own_bound() -> None:
    """Plant: ``eps - max(bound)``: B's B = 11 m/s (alpha_B = 0.1) let A's error of 3 m/s pass
    A's B = 2 m/s."""
    tr = _run(0.5, ("compensator.alpha=[1.0, 0.1]",))
    bound = P.uub_bound(tr.scenario, signal="eps").bound_mps
    assert bound[0] == pytest.approx(2.0) and bound[1] == pytest.approx(11.0)
    x = tr.x.copy()
    x[30:, 0, 3] = tr.scenario.cav.v_desired_mps + 3.0
    res = P.speed_error_uub(dataclasses.replace(tr, x=x), t_settle_s=0.0, signal="eps")
    assert not res.held and res.margin == pytest.approx(-1.0)


def test_trigger_fires_reads_bs_box_for_b() -> None:
    """Plant: B's move compared with A's box s_A (eq21 per CAV): with the trigger never
    firing, B's 0.5 m box is left at the first sample; A's box and every other bound are 1e6."""
    big = "[1e6, 1e6, 1e6, 1e6]"
    tr = _run(0.3, ("trigger.mode=never", f"trigger.s_A={big}", f"trigger.s_H={big}",
                    f"trigger.w={big}", f"trigger.nu={big}",
                    "trigger.s_B=[0.5, 1e6, 1e6, 1e6]", "qp.on_infeasible=hold"))
    res = P.trigger_fires(tr)
    assert not res.held and res.first_violation_t == pytest.approx(0.05)
    assert "x_B" in res.detail


def test_assumption1_reads_each_stage_of_a_piecewise_attack() -> None:
    """Plant: eta's slack widened to 1.5 eta_bar. eta_A = 6 > eta_bar = 5 on [1, 2) s with
    kappa 0 stays under the gamma envelope 5 exp(0.5 t) there, so only the stage check can
    see it."""
    from verification.audit import assumption1

    tr = _run(2.0, ("attack.kind=piecewise", "attack.knots_s=[0.0, 1.0]",
                    "attack.eta_values_A=[0.0, 6.0]", "attack.eta_values_B=[0.0, 0.0]",
                    "attack.kappa_values_A=[0.0, 0.0]", "attack.kappa_values_B=[0.0, 0.0]",
                    "qp.on_infeasible=hold"))
    res = assumption1(tr)
    assert not res.held and res.first_violation_t == pytest.approx(1.0, abs=1e-3)
    assert "|gamma_" not in res.detail   # the envelope alone did not catch it


@pytest.mark.parametrize("field", ["u_s", "u_applied"])
def test_an_input_1e_3_past_eq2_breaks_the_input_box(field: str) -> None:
    """Plant: ``INPUT_TOL`` 1e-2 (a tolerance for solver round-off, 1e-7, became a margin)."""
    from verification.audit import eq2_applied_input, eq2_qp_input

    tr = _run(0.5, ("qp.input_bounds=saturate_applied",))
    arr = np.array(getattr(tr, field), dtype=float)
    arr[3, 1] = tr.scenario.cav.u_max + 1e-3
    check = eq2_qp_input if field == "u_s" else eq2_applied_input
    assert check(tr).held   # positive control: the run itself stays in the box
    assert not check(dataclasses.replace(tr, **{field: arr})).held
