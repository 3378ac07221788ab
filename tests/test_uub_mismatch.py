"""The UUB bound's mismatch allowance is the run's, not a free declaration.

B_i = 2 kappa_bar/alpha_i + allowance_i (:func:`edsr.properties.uub_bound`). Until
2026-12-25 the allowance was the declared trigger tolerance ``trigger.w[3]``, which is not
an input of the paper's runs (every sample is an event under the 1 cm position boxes): a
baseline run that was a ``theorem_counterexample`` at w_v = 1 became ``consistent`` at
w_v = 7.5 with a bit-identical trajectory. The allowance is now the speed drift of CAV i
since the last event that the run actually had, capped by the tolerance eq21 declares for
it, ``s_i[3]`` (:func:`edsr.properties.realised_speed_mismatch`).

Controls: (1) inflation, both declarations (w_v, which no longer enters, and s_i[3], which
caps the allowance), bit-identical runs, same bound and verdicts; (2) a positive control in
which s_i[3] decides the events (huge position boxes), so the declaration does matter and
the realised drift reaches it; (3) the planted bug "declared instead of realised" is caught
by (1) (docs/AUDIT.md, "The UUB bound's mismatch allowance").
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from _audit_runs import IDEAL

from edsr.properties import (
    PROPERTIES,
    realised_speed_mismatch,
    run_uub_bound,
    speed_error_uub,
    uub_bound,
)
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from verification.audit import audit_trajectory

#: Every hypothesis of Theorem 1 holds; B starts 5 m/s slow, so the baseline's |eps_B| is
#: above B after t_settle: ``theorem_counterexample`` at the paper's declarations.
RUN = (*IDEAL, "sim.t_final_s=4.0", "sim.stop_on_completion=false")
#: Inflated declarations: w_v (no longer an input of the bound) and s_i[3] (the cap).
W_V = "trigger.w=[0.2, 0.1, 0.1, 7.5]"
S_V = ("trigger.s_A=[0.01, 0.005, 0.01, 3.0]", "trigger.s_B=[0.01, 0.005, 0.01, 3.0]")


def _run(*extra: str, controller: str = "baseline") -> Trajectory:
    return simulate(load_scenario("paper", [*RUN, *extra]), controller, seed=0)


@pytest.fixture(scope="module")
def paper() -> Trajectory:
    return _run()


def test_a_larger_declared_w_v_on_a_bit_identical_run_changes_nothing(paper: Trajectory) -> None:
    """The defect of 2026-12-25 (helper 75): w_v = 7.5 instead of 1 gave the same run and
    turned ``theorem_counterexample`` into ``consistent`` (B from 2 to 8.5 m/s)."""
    big = _run(W_V)
    assert np.array_equal(paper.x, big.x) and np.array_equal(paper.triggered, big.triggered)
    assert run_uub_bound(big, signal="eps") == run_uub_bound(paper, signal="eps")
    small_r, big_r = speed_error_uub(paper), speed_error_uub(big)
    assert not small_r.held
    assert (big_r.held, big_r.margin, big_r.first_violation_t) == (
        small_r.held, small_r.margin, small_r.first_violation_t)
    assert PROPERTIES["speed_error_uub"](big).margin == PROPERTIES["speed_error_uub"](paper).margin
    a_small, a_big = audit_trajectory(paper), audit_trajectory(big)
    assert a_small.verdict == a_big.verdict == "theorem_counterexample"
    assert a_small.parameters == a_big.parameters


def test_a_larger_declared_s_v_buys_no_more_than_the_run_drifted(paper: Trajectory) -> None:
    """s_i[3] is an input of the run (eq19's box R(t_k) is x_i(t_k) +- s_i, so the run
    changes; 7.5 m/s makes the QP infeasible at 2.2 s), but the allowance it caps is the
    run's own drift: 3 m/s declared, about a sample's change used, and the verdict stays
    ``theorem_counterexample``."""
    big = _run(*S_V)
    ub = run_uub_bound(big, signal="eps")
    assert ub.mismatch_mps == realised_speed_mismatch(big)
    assert max(ub.mismatch_mps) < 1.0
    assert uub_bound(big.scenario, signal="eps").mismatch_mps == (3.0, 3.0)  # what it declared
    assert not speed_error_uub(big).held
    assert audit_trajectory(big).verdict == "theorem_counterexample"


def test_a_lower_declared_s_v_never_moves_the_window() -> None:
    """With eq19 at the point (s_i not its box) the 1 cm position boxes decide every event, so
    s_v = 0.01 or 1 gives a bit-identical run (B drifts 0.08 m/s). The lower declaration caps
    the allowance lower (stricter) but must not delay t_settle: computed from the capped B it
    moved from 3.82 to 3.98 s on this run, and a later window can leave out an excess."""
    one, low = (_run("cbf.robust=false", f"trigger.s_A=[0.01, 0.005, 0.01, {v}]",
                     f"trigger.s_B=[0.01, 0.005, 0.01, {v}]") for v in (1.0, 0.01))
    assert np.array_equal(one.x, low.x)
    ub1, ub_low = run_uub_bound(one, signal="eps"), run_uub_bound(low, signal="eps")
    assert ub_low.t_settle_s == ub1.t_settle_s
    assert ub_low.mismatch_mps == (0.01, 0.01)
    assert ub1.mismatch_mps == realised_speed_mismatch(one) and min(ub1.mismatch_mps) > 0.01
    assert all(a < b for a, b in zip(ub_low.bound_mps, ub1.bound_mps, strict=True))
    assert speed_error_uub(low).margin < speed_error_uub(one).margin


def test_the_allowance_is_the_realised_drift_below_the_declaration(paper: Trajectory) -> None:
    """The paper's run: every sample an event, so B's drift is one sample's (~0.27 m/s at
    u_max), below the declared s_B[3] = 1 m/s, and that is the allowance."""
    drift = realised_speed_mismatch(paper)
    assert 0.0 < drift[0] < drift[1] < 1.0
    ub = run_uub_bound(paper, signal="eps")
    assert ub.mismatch_mps == drift
    necessary = uub_bound(paper.scenario, signal="eps").necessary_mps
    assert ub.bound_mps == pytest.approx([2 * n + d for n, d in zip(necessary, drift,
                                                                      strict=True)], abs=0)
    # the parameter-only bound keeps the declaration (report pages, callers without a run)
    assert uub_bound(paper.scenario, signal="eps").mismatch_mps == (1.0, 1.0)
    assert uub_bound(paper.scenario, signal="eps").bound_mps == (2.0, 2.0)


def test_every_verdict_path_judges_by_the_runs_bound(paper: Trajectory) -> None:
    """speed_error_uub, the registry's property (gate, report) and the audit's parameters all
    use run_uub_bound, not the parameter-only uub_bound (which says 2 m/s here)."""
    ub = run_uub_bound(paper, signal="eps")
    assert ub.bound_mps != uub_bound(paper.scenario, signal="eps").bound_mps
    eps = np.abs(paper.eps[paper.t >= ub.t_settle_s])
    want = float(np.min(np.asarray(ub.bound_mps) - eps.max(axis=0)))
    for res in (speed_error_uub(paper), PROPERTIES["speed_error_uub"](paper)):
        assert res.margin == want
        assert f"B={ub.bound_mps[1]:.3g}" in res.detail and "mismatch allowance" in res.detail
    p = audit_trajectory(paper).parameters
    assert (p.uub_bound_mps, p.uub_mismatch_mps, p.t_settle_s) == (
        ub.bound_mps, ub.mismatch_mps, ub.t_settle_s)


def test_the_drift_is_measured_from_the_last_event() -> None:
    """The rule by brute force over the grid: the drift restarts at each event and the value
    at an event sample counts against the previous event (the interval it closes)."""
    tr = _run()
    m = tr.scenario.sim.inner_steps
    v = tr.x[:, :2, 3]
    ev = np.flatnonzero(tr.triggered)
    # for each grid row the last event sample strictly before it (row 0: itself)
    want = np.zeros(2)
    for n in range(v.shape[0]):
        before = [k for k in ev if k * m < n]
        ref = v[before[-1] * m] if before else v[0]
        want = np.maximum(want, np.abs(v[n] - ref))
    assert realised_speed_mismatch(tr) == tuple(float(w) for w in want)
    # a run with a single event (trigger.mode = never) drifts from v(t0)
    once = _run("trigger.mode=never")
    assert np.count_nonzero(once.triggered) == 1
    v1 = once.x[:, :2, 3]
    assert realised_speed_mismatch(once) == tuple(float(d) for d in np.abs(v1 - v1[0]).max(0))


#: Position, heading and HDV boxes so large that only the CAVs' speed condition of eq21 fires;
#: eq19 at the point (s_i is also eq19's box R(t_k), which a 1e6 m box makes infeasible). Not
#: Theorem 1's setting (the audit says so); this control is about the allowance only.
SPEED_ONLY = ("cbf.robust=false", "trigger.w=[1e6, 1e6, 1e6, 1e6]",
              "trigger.nu=[1e6, 1e6, 1e6, 1e6]", "trigger.s_H=[1e6, 1e6, 1e6, 1e6]",
              "trigger.s_U=[1e6, 1e6, 1e6, 1e6]")


def _speed_only(s_v: float) -> Trajectory:
    return _run(*SPEED_ONLY, f"trigger.s_A=[1e6, 1e6, 1e6, {s_v}]",
                f"trigger.s_B=[1e6, 1e6, 1e6, {s_v}]", controller="edsr")


@pytest.mark.parametrize("s_v", [0.3, 0.6])
def test_positive_control_where_the_speed_tolerance_decides_events(s_v: float) -> None:
    tr = _speed_only(s_v)
    assert tr.t_end == 4.0
    later = [r for r in tr.reasons[1:] if r]
    assert later and all(set(r.split(",")) <= {"state_A", "state_B"} for r in later)
    assert any("state_B" in r for r in later)
    # eq21's promise at the samples: without an event, each CAV's drift is below s_v
    m, v = tr.scenario.sim.inner_steps, tr.x[:, :2, 3]
    last = 0
    for k in range(1, tr.steps):
        if tr.triggered[k]:
            last = k
        else:
            assert (np.abs(v[k * m] - v[last * m]) < s_v).all(), k
    drift = realised_speed_mismatch(tr)
    assert drift[1] >= s_v          # B's drift reached the tolerance: that fired its events
    ub = run_uub_bound(tr, signal="eps")
    assert ub.mismatch_mps[1] == s_v          # capped by the declaration: realised <= declared
    assert all(a <= s_v for a in ub.mismatch_mps)
    assert ub.mismatch_mps == tuple(min(s_v, d) for d in drift)


def test_positive_control_the_declaration_is_an_input_of_such_a_run() -> None:
    lo, hi = _speed_only(0.3), _speed_only(0.6)
    assert not np.array_equal(lo.x, hi.x)
    assert np.count_nonzero(lo.triggered) > np.count_nonzero(hi.triggered)
    assert (run_uub_bound(lo, signal="eps").bound_mps[1]
            < run_uub_bound(hi, signal="eps").bound_mps[1])


def test_the_realised_allowance_is_the_same_on_both_kernels() -> None:
    fast = _run("sim.t_final_s=1.0")
    ref = _run("sim.t_final_s=1.0", "sim.kernel=reference")
    assert realised_speed_mismatch(fast) == pytest.approx(realised_speed_mismatch(ref),
                                                          rel=1e-9, abs=1e-12)
    assert np.array_equal(fast.triggered, ref.triggered)


def test_a_run_that_blew_up_gets_the_declared_allowance() -> None:
    import dataclasses
    tr = _run("sim.t_final_s=0.5")
    x = tr.x.copy()
    x[-1, 1, 3] = math.nan
    bad = dataclasses.replace(tr, x=x)
    assert realised_speed_mismatch(bad)[1] == math.inf
    assert run_uub_bound(bad, signal="eps").mismatch_mps == (
        realised_speed_mismatch(tr)[0], 1.0)


@pytest.mark.parametrize("bad", [(-0.1, 0.2), (math.nan, 0.2)])
def test_a_realised_mismatch_must_be_a_nonnegative_number(paper: Trajectory,
                                                          bad: tuple[float, float]) -> None:
    with pytest.raises(ValueError, match="realised_mismatch"):
        uub_bound(paper.scenario, signal="eps", realised_mismatch=bad)


@pytest.mark.parametrize("eta_bar", ["1e-20", "5e-324"])
def test_a_proved_bound_below_rounding_is_not_a_counterexample(eta_bar: str) -> None:
    """With eta_bar = 1e-20 (accepted) and no attack, the repair's envelope margin is
    m = exp(rho0)/eta_bar - 1 ~ 1e21 (inf at 5e-324), so the proved bound B = 1.5/m is 1.5e-21
    (0): below the rounding of e_c = v - v_ref, a difference of two ~30 m/s speeds, which
    reached 9.9e-14 m/s in 0.3 s. The audit called this run, whose e_c is 0 in exact
    arithmetic, a ``theorem_counterexample`` (a probe by helper 101, 2026-12-25). B is now
    at least the resolution of the speeds the run integrates (:func:`uub_bound`)."""
    tr = simulate(load_scenario("paper", ["sim.t_final_s=0.3", "attack.kind=none",
                                          f"attack.eta_bar={eta_bar}", "hdv.policy=drivable"]),
                  "edsr_repaired", seed=0)
    res = speed_error_uub(tr, signal="compensator")
    assert res.held and res.margin >= 0, res
    assert 0 < min(run_uub_bound(tr, signal="compensator").bound_mps) < 1e-9
    assert audit_trajectory(tr).verdict != "theorem_counterexample"


def test_a_speed_error_above_the_rounding_floor_still_fails() -> None:
    """The floor is the rounding of the run's speeds (~1e-11 m/s here), not a tolerance: an
    error of 1e-6 m/s against the proved B ~ 1.5e-21 is still a violation."""
    tr = simulate(load_scenario("paper", ["sim.t_final_s=0.3", "attack.kind=none",
                                          "attack.eta_bar=1e-20", "hdv.policy=drivable"]),
                  "edsr_repaired", seed=0)
    x = tr.x.copy()
    x[100:, 1, 3] += 1e-6
    res = speed_error_uub(dataclasses.replace(tr, x=x), signal="compensator")
    assert not res.held and res.margin < 0, res


def test_a_declared_speed_limit_does_not_raise_the_rounding_floor() -> None:
    """The floor is the rounding of the speeds the run integrates, not of a limit it declares.
    Until 2026-12-25 (helper 104) it scaled with ``cav.v_max``: with eq2's speed rows off (so
    v_max is no input of the run, which stays bit-identical) ``cav.v_max=1e13`` raised the
    floor to 8.9 m/s and the baseline's |eps_B| = 7.8 m/s, a violation of B = 1.27 m/s at
    v_max = 35, held."""
    off = ('cbf.enabled=["lane", "ellipse"]',)
    low, high = _run(*off), _run(*off, "cav.v_max=1e13")
    assert np.array_equal(low.x, high.x)
    assert run_uub_bound(high, signal="eps") == run_uub_bound(low, signal="eps")
    res = speed_error_uub(high)
    assert not res.held and res.margin == speed_error_uub(low).margin < -6, res
    uub = [c for c in audit_trajectory(high).conclusions if c.name == "uub"]
    assert len(uub) == 1 and not uub[0].held and not uub[0].vacuous
