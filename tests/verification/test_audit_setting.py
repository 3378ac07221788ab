"""The audit's ``theorem_setting`` hypothesis: the run's controller is the theorem's (eq15-eq25).

Theorem 1 (and Theorem 1') is about one controller: eq20's QP with eq16's CLF rows and eq19's
robust CBF rows for every constraint of eq2-eq4, triggered by eq21, compensated by eq23-eq25.
A scenario option that replaces part of it (docs/MODEL_CHOICES.md: a departure, not an
interpretation where the paper is silent) puts the run outside the theorem, and a failed barrier
there is no counterexample. Until 2026-12-25 every other hypothesis held on such runs and the
audit said ``theorem_counterexample`` (a probe by helper 77): the watched verdicts first, then the
positive controls (defaults and each documented interpretation hold the row) and the negative
controls (each option outside the setting fails it, its detail naming the option).
"""

from __future__ import annotations

import dataclasses
import functools

import pytest
from _audit_runs import IDEAL, SHORT

from edsr.controllers.repaired import REPAIR
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from verification.audit import THEOREMS, audit_trajectory, theorem_setting

DROPPED_ELLIPSES = 'cbf.enabled=["speed", "lane"]'


@functools.cache
def _short() -> Trajectory:
    """0.5 s of the idealised run, every hypothesis held (tests/_audit_runs.py)."""
    return simulate(load_scenario("paper", list(SHORT)), "baseline", seed=0)


def _setting(overrides: tuple[str, ...], theorem: str):
    traj = _short()
    sc = traj.scenario.with_overrides(list(overrides))
    return theorem_setting(dataclasses.replace(traj, scenario=sc), theorem=theorem)


# --------------------------------------------------------------------------- the wrong verdicts


def test_a_dropped_cbf_family_is_outside_theorem1_not_a_counterexample() -> None:
    """The baseline without eq4's ellipse rows (``cbf.enabled`` without ``ellipse``, the quality
    tests' broken controller): B changes lane into H and b_BH < 0 from 0.899 s, with every
    other hypothesis held; the audit said theorem_counterexample. The theorem's QP carries
    eq19's rows for every constraint of eq2-eq4."""
    traj = simulate(load_scenario("paper", [*IDEAL, "sim.t_final_s=4.0", DROPPED_ELLIPSES]),
                    "baseline", seed=0)
    rep = audit_trajectory(traj)
    fi = rep.check("forward_invariance")
    assert not fi.held and fi.first_violation_t == pytest.approx(0.899)   # what the run does
    assert rep.verdict == "assumption_violated"
    assert rep.violated == ("theorem_setting",)
    row = rep.check("theorem_setting")
    assert row.first_violation_t == pytest.approx(float(traj.t[0]))
    assert "cbf.enabled" in row.detail and "ellipse" in row.detail


def test_a_dropped_cbf_family_is_outside_theorem1_prime_not_a_counterexample() -> None:
    """The same on edsr_repaired's acceptance run (paper_drivable, kappa 0.2): without the
    ellipse rows forward invariance fails at 0.833 s with every hypothesis of Theorem 1' held,
    and the audit said theorem_counterexample."""
    traj = simulate(load_scenario("paper_drivable", ["attack.kappa=0.2", DROPPED_ELLIPSES]),
                    "edsr_repaired", seed=0)
    rep = audit_trajectory(traj)
    assert rep.theorem == "theorem1_prime"
    fi = rep.check("forward_invariance")
    assert not fi.held and fi.first_violation_t == pytest.approx(0.833)
    assert rep.verdict == "assumption_violated"
    assert rep.violated == ("theorem_setting",)


# --------------------------------------------------------------------------- positive controls


def test_the_default_runs_hold_the_setting() -> None:
    """Both theorems' own runs: the idealised baseline run and edsr_repaired's scenario."""
    rep = audit_trajectory(_short())
    row = rep.check("theorem_setting")
    assert row.held and not row.vacuous and rep.violated == ()
    assert "eq15" in row.source and "eq25" in row.source
    assert _setting(REPAIR, "theorem1_prime").held


#: Interpretations where the paper is silent or ambiguous (docs/MODEL_CHOICES.md) and
#: parameters it leaves symbolic: inside both theorems' setting. trigger.mode=never and
#: qp.on_infeasible are judged by eq21_events and qp_feasible on the run, not here.
INSIDE = (
    ("cbf.robust_min=interval",), ("cbf.lg_sign=previous",), ("cbf.alpha_gain=5.0",),
    ("clf.channels=both",), ("clf.c3=2.0",), ("qp.steer_weight=0.0", "qp.backend=cvxpy"),
    ("qp.p=[2.0, 2.0, 50.0, 1.0]",), ("qp.on_infeasible=hold",), ("qp.on_infeasible=backup",),
    ("qp.input_bounds=saturate_applied",), ("estimator.heading_model=zero",),
    ("estimator.h_update=increment",), ("estimator.init=match",),
    ("trigger.mode=every_sample",), ("trigger.mode=never",), ("trigger.lookahead=true",),
    ("trigger.s_A=[3.0, 0.3, 0.05, 1.0]",), ("hdv.policy=drivable",), ("sim.kernel=reference",),
    ("sim.inner_dt_s=0.0005",), ("sim.stop_on_completion=false",),
    ("compensator.rho0=[1.0, 1.0]",), ("compensator.c=[2.0, 2.0]",),
    ("compensator.alpha=[0.5, 0.5]",),
)


@pytest.mark.parametrize("theorem", THEOREMS)
@pytest.mark.parametrize("overrides", INSIDE, ids=lambda o: " ".join(o))
def test_a_documented_interpretation_is_inside_the_setting(overrides, theorem) -> None:
    row = _setting(overrides, theorem)
    assert row.held and row.first_violation_t is None, row.detail


# --------------------------------------------------------------------------- negative controls


#: Options that replace part of eq15-eq25 under both theorems, and a word the detail must name.
OUTSIDE_BOTH = (
    (("cbf.robust=false",), "cbf.robust"),
    ((DROPPED_ELLIPSES,), "ellipse"),
    (('cbf.enabled=["speed"]',), "lane"),
    (('cbf.enabled=["lane", "ellipse"]',), "speed"),
    (("sim.integrator=euler",), "sim.integrator"),
)
#: eq22-eq25 as printed are Theorem 1's compensator; Theorem 1' requires the repair's instead
#: (judged there by envelope_gain and horizon_covers_settling).
OUTSIDE_THEOREM1 = (
    (("compensator.error=reference_model",), "compensator.error"),
    (("compensator.boundary_layer=[0.0, 1.5]",), "compensator.boundary_layer"),
    (("compensator.rho_drift=[0.5, 0.0]",), "compensator.rho_drift"),
    (("compensator.evaluation=hold",), "compensator.evaluation"),
)


@pytest.mark.parametrize("theorem", THEOREMS)
@pytest.mark.parametrize(("overrides", "named"), OUTSIDE_BOTH, ids=lambda o: str(o))
def test_a_departure_from_the_theorems_controller_fails_the_setting(overrides, named,
                                                                     theorem) -> None:
    row = _setting(overrides, theorem)
    assert not row.held and row.first_violation_t == pytest.approx(float(_short().t[0]))
    assert named in row.detail, row.detail


@pytest.mark.parametrize(("overrides", "named"), OUTSIDE_THEOREM1, ids=lambda o: str(o))
def test_a_compensator_other_than_eq24_eq25_is_outside_theorem1(overrides, named) -> None:
    row = _setting(overrides, "theorem1")
    assert not row.held and named in row.detail, row.detail
    # Theorem 1' is about the repair's compensator: its own premises judge these options
    assert _setting(overrides, "theorem1_prime").held


def test_the_detail_names_every_departure_with_its_value() -> None:
    row = _setting(("cbf.robust=false", "sim.integrator=euler",
                    "compensator.error=reference_model"), "theorem1")
    assert "cbf.robust = False" in row.detail
    assert "sim.integrator = 'euler'" in row.detail
    assert "compensator.error = 'reference_model'" in row.detail
