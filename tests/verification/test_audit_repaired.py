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
        "initial_safe", "eq18_error_bounds", "qp_feasible", "assumption1", "eq2_qp_input",
        "horizon_covers_settling"]
    assert all(h.held and not h.vacuous for h in rep.hypotheses)
    assert all(c.held and not c.vacuous for c in rep.conclusions)
    assert [c.name for c in rep.conclusions] == ["forward_invariance", "uub_compensator_error"]


def test_planted_infeasible_qp_is_an_assumption_violation() -> None:
    traj = _run()
    status = list(traj.qp_status)
    status[10] = "infeasible"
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
    late = traj.t >= 5.0
    x[late, 0, 1] = 6.5   # A above the road's upper edge (lane_hi_A < 0)
    rep = audit_trajectory(dataclasses.replace(traj, x=x))
    assert rep.verdict == "theorem_counterexample"
    assert not rep.check("forward_invariance").held


def test_a_run_shorter_than_t_settle_is_not_consistent() -> None:
    """UUB would hold only vacuously: Theorem 1''s horizon hypothesis fails instead."""
    traj = simulate(load_scenario("paper_drivable", ["sim.t_final_s=1.0"]), "edsr_repaired")
    rep = audit_trajectory(traj)
    assert rep.verdict == "assumption_violated"
    assert "horizon_covers_settling" in rep.violated


def test_paper_controller_still_audited_against_theorem1() -> None:
    traj = simulate(load_scenario("paper_drivable", ["sim.t_final_s=0.5"]), "edsr")
    rep = audit_trajectory(traj)
    assert rep.theorem == "theorem1"
    assert "eq2_applied_input" in [h.name for h in rep.hypotheses]
    assert np.isfinite(rep.t_end)


def test_a_run_past_the_sampled_horizon_is_not_consistent() -> None:
    """F13: on 15 s the discretized eq24 cannot track kappa_bar = 0.5 (12.8 s bound)."""
    traj = simulate(load_scenario("paper_drivable", ["attack.kappa=0.1",
                                                     "sim.stop_on_completion=false"]),
                    "edsr_repaired")
    rep = audit_trajectory(traj)
    assert rep.check("horizon_covers_settling").first_violation_t == pytest.approx(12.79, abs=0.01)
    assert rep.verdict == "assumption_violated"


def test_f14_late_onset_counterexample_is_pinned() -> None:
    """F14: found by `edsr falsify paper_drivable --controller edsr_repaired --space eq30
    --optimizer random` (run 0, 5th simulation): inside Assumption 1, every stated hypothesis
    of Theorem 1' holds and both conclusions fail, shortly after B's attack starts at 5.96 s
    at 4.17 exp(0.488 t) ~ 75 m/s^2 while the gain exp(rho_hat_B) is ~5."""
    from pathlib import Path

    from edsr.recording import load_run

    path = Path(__file__).resolve().parents[2] / "ci/corpus/cx_edsr_repaired_063639634a0f.mcap"
    traj = load_run(str(path)).trajectory
    rep = audit_trajectory(traj)
    assert rep.theorem == "theorem1_prime"
    assert rep.verdict == "theorem_counterexample"
    assert rep.violated == ()
    uub, fi = rep.check("uub_compensator_error"), rep.check("forward_invariance")
    assert uub.first_violation_t == pytest.approx(6.126, abs=0.05)
    assert fi.first_violation_t == pytest.approx(6.26, abs=0.05)
    assert fi.detail.startswith("v_min_B < 0")
    assert traj.scenario.attack.onset_s[1] == pytest.approx(5.96, abs=0.01)
