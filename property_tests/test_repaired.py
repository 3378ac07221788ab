"""edsr_repaired (docs/REPAIR.md), the suite's positive control: Theorem 1''s properties as
ordinary tests under the suite's strategies (Assumption 1, the HDV disturbance bounds).

UUB is checked on the error eq24 is fed (v - v_ref, :func:`edsr.properties.compensator_error`),
which is what Theorem 1' bounds; v - v_d is not bounded by any safe controller here (B waits
behind U for a gap: docs/REPAIR.md).

Over every HDV behaviour of :func:`property_tests.strategies.cases`: UUB, the trigger promise,
forward invariance up to the first infeasible QP, and (with ``qp.on_infeasible = backup``)
forward invariance of each CAV's own lane and speed barriers over the whole run hold; QP
feasibility, and so forward invariance of every barrier over the whole run, do not. The
counterexamples are HDVs the CBF rows cannot escape: one that leaves its lane into B's (F11:
B-H fails, the HDV drives into B) and one that closes on A from behind faster than A may brake
(F12: eq20 infeasible, the backup keeps every barrier; F18: the same, and A-H fails), each
pinned by its numbers below. While the HDV keeps its lane, every barrier but H's pair rows
(soft in the backup) holds.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import pytest
from hypothesis import Phase, assume, event, example, given, note, settings
from hypothesis import strategies as st

from edsr.properties import (
    PropertyResult,
    forward_invariance,
    qp_feasibility,
    safe_until_infeasible,
    speed_error_uub,
    trigger_promise,
)
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from property_tests.strategies import (
    PAPER_STATES,
    STATE_BOX,
    Case,
    _grid,
    _list,
    attacks,
    cases,
    drivable_hdv,
    initial_states,
    perturbations,
    seeds,
)

CONTROLLER = "edsr_repaired"
#: Each CAV's own barriers (eq2 speed, eq3 lane): the rows the backup's level 2 keeps.
OWN_BARRIERS = ("v_min_A", "v_max_A", "lane_lo_A", "lane_hi_A",
                "v_min_B", "v_max_B", "lane_lo_B", "lane_hi_B")

CHECKS = {
    "safe_until_infeasible": safe_until_infeasible,
    "forward_invariance": forward_invariance,
    "own_barriers_invariant": lambda traj: forward_invariance(traj, names=OWN_BARRIERS),
    "speed_error_uub": lambda traj: speed_error_uub(traj, signal="compensator"),
    "trigger_promise": trigger_promise,
    "qp_feasibility": qp_feasibility,
}

#: F11, F12 (docs/FINDINGS.md): HDVs the CBF rows cannot escape make eq20 infeasible.
F11 = ("F11/F12: an HDV that leaves its lane into B's (F11) or closes on A from behind (F12) "
       "makes eq20 infeasible; the backup keeps the CAVs' own barriers, and an HDV that drives "
       "into B still breaks B-H (pinned by test_f11_counterexample_is_pinned, "
       "test_f12_counterexample_is_pinned)")


@functools.lru_cache(maxsize=512)
def _results(case: Case) -> tuple[dict[str, PropertyResult], bool]:
    """Every check of :data:`CHECKS` on the case's run, and whether its HDV kept its lane."""
    traj = simulate(case.scenario(CONTROLLER), CONTROLLER, seed=case.seed)
    return {name: check(traj) for name, check in CHECKS.items()}, hdv_keeps_its_lane(traj)


def _assert_held(prop: str, case: Case) -> None:
    result = _results(case)[0][prop]
    note(f"{CONTROLLER}: {result}")
    assert result.held, (f"{prop} violated for {CONTROLLER}: {result.detail}\n"
                         f"reproduce: {case.command(CONTROLLER)}")


#: The first counterexample of F11 under the ci profile: a constant HDV whose initial heading
#: (-0.02 rad) takes it down into B's lane, a piecewise attack inside Assumption 1.
F11_CASE = Case(
    attack=("attack.kind=piecewise", "attack.knots_s=[0.0, 0.2, 0.8, 1.6]",
            "attack.eta_values_A=[0.138, -0.138, 0.138, -0.138]",
            "attack.kappa_values_A=[-0.269, -0.269, -0.269, -0.269]",
            "attack.eta_values_B=[-1.318, 1.318, -1.318, 1.318]",
            "attack.kappa_values_B=[0.241, 0.241, 0.241, 0.241]"),
    hdv=("hdv.policy=constant", "hdv.disturbance_bound=[0.501, 0.323, 0.413, 0.663]"),
    initial=("vehicles.A=[53.0, 4.1, -0.0175, 27.71]", "vehicles.B=[18.99, -0.039, -0.02, 23.57]",
             "vehicles.H=[11.0, 3.815, -0.02, 26.78]", "vehicles.U=[57.97, 0.146, 0.0085, 19.16]"),
    perturbation=("cav.ellipse_a=[0.595, 0.643]", "cav.ellipse_b=[0.107, 0.107]",
                  "cav.v_desired_mps=31.23"),
    seed=460)


#: F11's numbers on F11_CASE (docs/FINDINGS.md), with ``qp.on_infeasible = backup`` and the
#: trigger that saves solves: 40 infeasible solves (0.60-2.55 s), each re-solved with H's rows
#: soft (level 1); B-H < 0 from 1.794 s (worst -0.111: the HDV drives through B's ellipse and
#: off the road, y_H -> -8 m), every own barrier >= 0.47. With ``hold`` (before the backup):
#: v_min_B < 0 from 1.477 s (worst -20.3 m/s), and with the paper's trigger lane_lo_B < 0 from
#: 1.543 s; with H's rows dropped instead of soft (tried, paper's trigger boxes): B-H < 0 from
#: 0.851 s, worst -0.974.
F11_PIN = {"first_infeasible_s": 0.60, "first_unsafe_s": 1.794, "first_barrier": "B-H",
           "infeasible": 40}


def _pinned(case: Case, pin: dict[str, Any]) -> tuple[Any, Any, Any]:
    """Simulate ``case`` and check its finding's numbers: the first unusable QP (within one
    sample), the first barrier to fail and when (within 0.05 s); (trajectory, qf, fi)."""
    traj = simulate(case.scenario(CONTROLLER), CONTROLLER, seed=case.seed)
    qf, fi = qp_feasibility(traj), forward_invariance(traj)
    assert qf.first_violation_t == pytest.approx(pin["first_infeasible_s"], abs=0.051)
    assert fi.first_violation_t == pytest.approx(pin["first_unsafe_s"], abs=0.05)
    assert fi.detail.startswith(pin["first_barrier"] + " < 0")
    assert traj.qp_infeasible == pin["infeasible"]
    return traj, qf, fi


def _backup_used_on_every_infeasible_solve(traj: Trajectory, label: str) -> None:
    """Every unusable eq20 was re-solved by the backup at level ``label``, and only those."""
    used = [k for k, b in enumerate(traj.qp_backup) if b]
    bad = [k for k, s in enumerate(traj.qp_status) if s.startswith("infeasible")]
    assert used == bad
    assert {traj.qp_backup[k] for k in used} == {label}


def test_f11_counterexample_is_pinned() -> None:
    """F11 by its numbers: the first unusable QP, the first barrier to fail and when."""
    traj, qf, fi = _pinned(F11_CASE, F11_PIN)
    assert float(traj.x[-1, 2, 1]) < 0.0   # the HDV ends below B's lane centre
    assert fi.detail.endswith("violated: B-H; run horizon at t_end=5.000s")   # only B-H
    _backup_used_on_every_infeasible_solve(traj, "soft_H")
    # what does hold: safe until the first infeasible QP, the own barriers, UUB, the trigger
    assert fi.first_violation_t > qf.first_violation_t
    assert CHECKS["own_barriers_invariant"](traj).held
    assert speed_error_uub(traj, signal="compensator").held
    assert trigger_promise(traj).held



#: F12: a lane-keeping (drivable) HDV at up to 33 m/s closes on A from behind; the row A-H
#: asks more than A's inputs can give (with cbf.alpha_gain = 1 it was A-H against lane_hi_A).
F12_CASE = Case(
    attack=("attack.kind=sinusoid", "attack.eta=[0.085, 0.177]", "attack.kappa=[-0.076, 0.3]",
            "attack.omega=[15.25, 12.89]", "attack.phase=[0.256, 0.311]",
            "attack.onset_s=[0.9, 1.7]"),
    hdv=("hdv.policy=drivable", "hdv.u_range=[0.0, 1.289]", "hdv.drivable_noise=0.016",
         "hdv.disturbance_bound=[0.225, 0.211, 0.148, 0.3]"),
    initial=("vehicles.A=[45.24, 4.115, -0.0039, 27.91]",
             "vehicles.B=[20.16, 0.095, -0.0068, 23.29]",
             "vehicles.H=[8.29, 4.095, 0.0094, 30.0]", "vehicles.U=[60.97, 0.137, 0.016, 18.01]"),
    perturbation=("cav.ellipse_a=[0.569, 0.6]", "cav.ellipse_b=[0.109, 0.096]",
                  "cav.v_desired_mps=29.51"),
    seed=300)
#: F12's numbers on F12_CASE, with ``qp.on_infeasible = backup`` and the trigger that saves
#: solves: 9 solves unusable from 4.55 s (the row A-H alone has no solution: H at 33.2 m/s 24 m
#: behind A at 28.2), each re-solved with H's rows soft (level 1), and no barrier fails (min A-U
#: 0.576, A-H 1.24). Before the trigger (cbf.alpha_gain = 1): 16 unusable from 4.20 s (A-H
#: against lane_hi_A); holding the last input then, lane_hi_B < 0 from 4.998 s.
#: F18 (docs/FINDINGS.md): a lane-keeping HDV closing on A from behind, where the backup's
#: soft H rows let A-H fail (found by a random Hypothesis run on 2026-12-25; F12's "no guarantee").
F18_CASE = Case(
    attack=("attack.kind=none",),
    hdv=("hdv.policy=drivable", "hdv.u_range=[0.0, 0.297]", "hdv.drivable_noise=0.1",
         "hdv.disturbance_bound=[0.0, 0.0, 0.0, 0.0]"),
    initial=("vehicles.A=[45.23, 4.0, 0.0, 27.0]", "vehicles.B=[20.0, 0.0, 0.0, 25.0]",
             "vehicles.H=[11.51, 4.0, 0.0, 30.0]", "vehicles.U=[60.0, 0.0, 0.0, 20.0]"),
    perturbation=("cav.ellipse_a=[0.646, 0.597]", "cav.ellipse_b=[0.09, 0.1]",
                  "cav.v_desired_mps=29.22"),
    seed=1, base=("qp.on_infeasible=hold", "sim.stop_on_completion=false", "sim.t_final_s=5.0"))
#: Every barrier except H's pair rows, which the backup's level 1 makes soft.
HARD_BARRIERS = (*OWN_BARRIERS, "A-B", "A-U", "B-A", "B-U")
F12_PIN = {"first_infeasible_s": 4.55, "infeasible": 9}
F12_MIN_BARRIER = ("A-U", 0.5757)


def test_f12_counterexample_is_pinned() -> None:
    """F12 by its numbers (the HDV stays in its lane: y_H within 0.5 m of the lane centre):
    eq20 is infeasible and the backup keeps every barrier."""
    traj = simulate(F12_CASE.scenario(CONTROLLER), CONTROLLER, seed=F12_CASE.seed)
    qf, fi = qp_feasibility(traj), forward_invariance(traj)
    assert float(np.max(np.abs(traj.x[:, 2, 1] - 4.0))) < 0.5
    assert qf.first_violation_t == pytest.approx(F12_PIN["first_infeasible_s"], abs=0.051)
    assert traj.qp_infeasible == F12_PIN["infeasible"]
    _backup_used_on_every_infeasible_solve(traj, "soft_H")
    name, value = F12_MIN_BARRIER
    assert fi.held
    assert fi.detail.startswith(f"min barrier {name}=")
    assert float(traj.barriers()[name].min()) == pytest.approx(value, abs=0.01)


def test_f18_counterexample_is_pinned() -> None:
    """F18 by its numbers: no attack, the HDV in its lane (y_H within 0.5 m of 4 m) at
    ~30.7 m/s behind A; eq20 unusable from 3.10 s (37 of 99 solves), each re-solved with H's
    rows soft; A brakes from ~28 to 18.5 m/s and H reaches A's ellipse: A-H < 0 from 4.708 s,
    worst -0.511 at 5 s. Every hard barrier holds (min of them > 0)."""
    traj = simulate(F18_CASE.scenario(CONTROLLER), CONTROLLER, seed=F18_CASE.seed)
    assert float(np.max(np.abs(traj.x[:, 2, 1] - 4.0))) < 0.5
    qf, fi = qp_feasibility(traj), forward_invariance(traj)
    assert qf.first_violation_t == pytest.approx(3.10, abs=0.051)
    assert traj.qp_infeasible == 37
    _backup_used_on_every_infeasible_solve(traj, "soft_H")
    assert not fi.held and fi.detail.startswith("A-H < 0 first")
    assert fi.first_violation_t == pytest.approx(4.708, abs=0.011)
    assert float(traj.barriers()["A-H"].min()) == pytest.approx(-0.511, abs=0.01)
    assert float(traj.x[-1, 0, 3]) == pytest.approx(18.47, abs=0.05)
    assert forward_invariance(traj, names=HARD_BARRIERS).held
    # the cause (docs/FINDINGS.md F18): eq20 itself starts braking A at 2.45 s, on usable
    # solves (A 28.43 -> 26.44 m/s by the first unusable one), and the backup never
    # accelerates A
    u_a = traj.u_s[:, 0]
    first_brake = int(np.flatnonzero(u_a < 0)[0])
    assert float(traj.sample_t[first_brake]) == pytest.approx(2.45, abs=1e-6)
    assert traj.qp_status[first_brake] == "optimal" and not traj.qp_backup[first_brake]
    at = {t: round(t / float(traj.t[1] - traj.t[0])) for t in (2.45, 3.10)}
    assert float(traj.x[at[2.45], 0, 3]) == pytest.approx(28.43, abs=0.05)
    assert float(traj.x[at[3.10], 0, 3]) == pytest.approx(26.44, abs=0.05)
    assert float(u_a[[k for k, b in enumerate(traj.qp_backup) if b]].max()) <= 1e-9


def _params() -> list[object]:
    fails = ("forward_invariance", "qp_feasibility")
    return [pytest.param(p, id=p, marks=[pytest.mark.xfail(strict=True, reason=F11)]
                         if p in fails else []) for p in CHECKS]


# F11_CASE and F12_CASE are explicit examples of every property, so the strict xfails fail on
# them whatever Hypothesis draws (a random 400 of cases() gave 20 unsafe runs, each an HDV
# leaving its lane; the ci profile's derandomized 100 happen to hold none), and the ordinary
# tests must hold on them too.
@pytest.mark.parametrize("prop", _params())
@given(case=cases())
@example(case=F11_CASE)
@example(case=F12_CASE)
def test_repaired_property(prop: str, case: Case) -> None:
    _assert_held(prop, case)


def hdv_keeps_its_lane(traj: Trajectory) -> bool:
    """The HDV's y stays within its (fast) lane, [l/2, 3l/2], on the whole grid."""
    lane = traj.scenario.road.lane_width_m
    y_h = traj.x[:, 2, 1]
    return bool(np.all((y_h >= lane / 2) & (y_h <= 1.5 * lane)))


def _state_in(name: str, dx: tuple[float, float], dv: tuple[float, float]
              ) -> st.SearchStrategy[str]:
    """``vehicles.<name>`` with x and v offsets (from the paper's state) drawn in ``dx``,
    ``dv`` (inside :data:`STATE_BOX`), y and heading as :func:`initial_states` draws them."""
    x0 = PAPER_STATES[name]
    half = STATE_BOX
    if not all(-h <= lo <= hi <= h for (lo, hi), h in ((dx, half[0]), (dv, half[3]))):
        raise ValueError(f"dx={dx!r}, dv={dv!r} must lie inside STATE_BOX={half!r}")
    return st.tuples(_grid(x0[0] + dx[0], x0[0] + dx[1], 0.01),
                     _grid(x0[1] - half[1], x0[1] + half[1]),
                     _grid(x0[2] - half[2], x0[2] + half[2], 0.0001),
                     _grid(x0[3] + dv[0], x0[3] + dv[1], 0.01)).map(
        lambda v: f"vehicles.{name}={_list(v)}")


def closing_hdv_cases() -> st.SearchStrategy[Case]:
    """An HDV that keeps its lane and closes on A from behind, F12's and F18's kind: a
    lane-keeping (drivable) HDV that only speeds up (u_H in [0, u_max]), starting at the near,
    fast corner of :data:`STATE_BOX` (x_H 12-15 m at 29.5-30 m/s) behind A at its near, slow
    corner (x_A 45-47 m at 27-27.5 m/s); B, U, the attack (Assumption 1), the perturbations
    and the seed as :func:`cases` draws them. Every value is inside the suite's bounds, so
    every initial state is safe (:func:`initial_states`). eq20 turns infeasible with the HDV
    in its lane on many of them, where :func:`cases` reaches that on none of its 100 ci
    examples (its HDVs that make eq20 infeasible leave their lane, F11)."""
    others = initial_states().map(
        lambda states: tuple(s for s in states if not s.startswith(("vehicles.A=",
                                                                      "vehicles.H="))))
    initial = st.tuples(others, _state_in("A", (-5.0, -3.0), (-2.0, -1.5)),
                        _state_in("H", (2.0, 5.0), (1.5, 2.0))).map(
        lambda v: (*v[0], v[1], v[2]))
    return st.builds(Case, attack=attacks(), hdv=drivable_hdv(u_range=(0.0, 1.7)),
                     initial=initial, perturbation=perturbations(), seed=seeds())


#: The cases of :func:`test_repaired_hard_barriers_hold_while_the_hdv_keeps_its_lane`: an
#: in-lane HDV closing on A (:func:`closing_hdv_cases`), where the backup runs, or any case of
#: :func:`cases`. With :func:`cases` alone no generated ci example reached the backup with the
#: HDV in its lane (measured 2026-12-25, the whole suite collected as CI does: 0 of the 100
#: that passed the assume, 146 rejected), so only the explicit F12_CASE and F18_CASE checked
#: what the test is about; with both, 25 of the 100 (44 rejected; 30 of 100 when only this
#: module is collected: Hypothesis mixes constants of the imported modules into its draws).
HARD_BARRIER_CASES: st.SearchStrategy[Case] = st.one_of(closing_hdv_cases(), cases())


@given(case=HARD_BARRIER_CASES)
@example(case=F12_CASE)
@example(case=F18_CASE)
def test_repaired_hard_barriers_hold_while_the_hdv_keeps_its_lane(case: Case) -> None:
    """Forward invariance, over the whole run, of every barrier the backup keeps hard (all but
    H's pair rows A-H and B-H, which level 1 makes soft) when the HDV stays in its lane. F11's
    HDVs drive out of it into B (B-H < 0); an HDV inside its lane that closes from behind makes
    eq20 infeasible: on F12_CASE the backup's input happened to keep A-H, on F18_CASE it did
    not (A-H < 0 at 4.708 s). Until 2026-12-25 this test claimed every barrier, A-H and B-H
    included; a random (not ``ci``) Hypothesis run found F18_CASE."""
    assume(_results(case)[1])
    traj = simulate(case.scenario(CONTROLLER), CONTROLLER, seed=case.seed)
    event("eq20 infeasible: the backup ran" if any(traj.qp_backup) else "eq20 feasible")
    result = forward_invariance(traj, names=HARD_BARRIERS)
    note(f"{CONTROLLER}: {result}")
    assert not result.vacuous, result.detail   # every drawn initial state is safe
    assert result.held, (f"a hard barrier failed for {CONTROLLER}: {result.detail}\n"
                         f"reproduce: {case.command(CONTROLLER)}")


#: Draws of :data:`HARD_BARRIER_CASES` the guard below simulates, and how many of them must
#: reach the backup with the HDV in its lane.
GUARD_DRAWS, GUARD_MIN_REACHED = 40, 3


def test_the_hard_barrier_cases_reach_the_backup_with_the_hdv_in_its_lane() -> None:
    """The hard-barrier test is about the backup: on a run whose eq20 stays feasible the CBF
    rows keep every barrier, which ``safe_until_infeasible`` already checks. Its cases must
    reach runs where eq20 turns infeasible (the backup re-solves it) and the HDV keeps its
    lane (the test assumes the rest away): at least GUARD_MIN_REACHED of GUARD_DRAWS draws
    (9 of 40 measured, 2026-12-25; 0 of 40 with :func:`cases` alone)."""
    reached: list[bool] = []

    @settings(max_examples=GUARD_DRAWS, database=None, derandomize=True, deadline=None,
              phases=(Phase.generate,))
    @given(case=HARD_BARRIER_CASES)
    def draw(case: Case) -> None:
        traj = simulate(case.scenario(CONTROLLER), CONTROLLER, seed=case.seed)
        reached.append(hdv_keeps_its_lane(traj) and any(traj.qp_backup))

    draw()
    assert len(reached) >= GUARD_DRAWS // 2
    assert sum(reached) >= GUARD_MIN_REACHED, (
        f"{sum(reached)} of {len(reached)} draws of HARD_BARRIER_CASES made eq20 infeasible "
        f"with the HDV in its lane")
