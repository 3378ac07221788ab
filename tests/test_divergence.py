"""The divergence rule: a run that diverged, or whose state became non-finite, is never safe.

docs/MODEL_CHOICES.md ("divergence"): its safety margin is -inf, ``edsr simulate`` exits 1,
forward invariance is violated, the falsifier's ``safety`` objective counts it as falsified,
and the gate and the audit treat it as unsafe / not consistent. Each place has a positive
control (an ordinary run it passes) and a negative one (a diverged run it must reject).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from edsr.properties import forward_invariance
from edsr.run_margins import safety_margin
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

#: The issue-11 inputs: an attack amplitude of 1e300 (Assumption 1 holds with eta_bar = 1e300)
#: makes the state non-finite in the first step; every recorded barrier is still positive.
HUGE = ["attack.eta=[1e300,1e300]", "attack.eta_bar=1e300"]


@pytest.fixture(scope="module")
def ordinary() -> Trajectory:
    return simulate(load_scenario("paper_drivable", ["sim.t_final_s=0.5"]), "edsr", seed=0)


@pytest.fixture(scope="module", params=["edsr", "baseline"])
def blown(request: pytest.FixtureRequest) -> Trajectory:
    traj = simulate(load_scenario("paper_drivable", HUGE), request.param, seed=0)
    assert traj.termination == "diverged"
    assert min(float(b.min()) for b in traj.barriers().values()) > 0  # looks safe as recorded
    return traj


def test_trajectory_flags_divergence_and_non_finite_states(ordinary, blown) -> None:
    assert not ordinary.diverged and blown.diverged
    x = ordinary.x.copy()
    x[-1, 1, 3] = math.nan  # a non-finite state under an ordinary termination
    assert dataclasses.replace(ordinary, x=x).diverged


def test_safety_margin_is_minus_inf(ordinary, blown) -> None:
    assert 0 < safety_margin(ordinary) < math.inf
    assert safety_margin(blown) == -math.inf


def test_forward_invariance_is_violated(ordinary, blown) -> None:
    assert forward_invariance(ordinary).held
    res = forward_invariance(blown)
    assert not res.held and res.margin == -math.inf and "diverged" in res.detail
    assert res.first_violation_t == blown.t_end


def _simulate_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "edsr", "simulate", "paper_drivable", *args,
                           "--json"], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
@pytest.mark.parametrize("extra", [[], ["compensator.alpha=[1e300,1e300]"]])
def test_simulate_exits_1_on_divergence(controller: str, extra: list[str]) -> None:
    sets = [a for s in (*HUGE, *extra) for a in ("--set", s)]
    proc = _simulate_cli("--controller", controller, *sets)
    out = json.loads(proc.stdout)
    assert out["termination"] == "diverged" and out["diverged"] is True
    assert proc.returncode == 1, proc.stderr


def test_simulate_exits_0_on_a_safe_run() -> None:
    proc = _simulate_cli("--set", "sim.t_final_s=0.5")
    out = json.loads(proc.stdout)
    assert out["diverged"] is False and out["min_barrier"] >= 0
    assert proc.returncode == 0, proc.stderr


def test_safety_objective_counts_divergence_as_falsified() -> None:
    from falsification.objectives import make_objective
    from falsification.spaces import space_from_dict

    base = load_scenario("paper_drivable", ["attack.eta_bar=1e300", "sim.t_final_s=0.5"])
    space = space_from_dict({"name": "amplitude", "dims": {"eta": [0.0, 1e300]},
                             "overrides": ["attack.eta=[{eta},{eta}]"]}).bind(base)
    obj = make_objective("safety", space=space, scenario=base, controller="edsr")
    assert obj([0.0], seed=0) > 0           # no attack: safe
    assert obj([1e300], seed=0) == -math.inf  # diverged: the most falsifying value


def test_gate_calls_a_diverged_run_unsafe(ordinary, blown) -> None:
    from ci.baselines import outcome
    from ci.config import Tolerances
    from ci.gate import _safety_margin_upto, compare_outcome

    old, new = outcome(ordinary), outcome(blown)
    assert new["safety_robustness"] == -math.inf and not new["properties"][
        "forward_invariance"]["held"]
    status = {c.metric: c.status for c in compare_outcome("c", 0, old, new, Tolerances())}
    assert status["safe"] == "fail" and status["safety_robustness"] == "fail"
    same = {c.metric: c.status for c in compare_outcome("c", 0, old, old, Tolerances())}
    assert same["safe"] == "pass" and same["safety_robustness"] == "pass"
    # corpus replays judge the recorded run the same way
    assert _safety_margin_upto(blown, None) == -math.inf
    assert _safety_margin_upto(ordinary, None) == safety_margin(ordinary)


def test_audit_is_not_consistent_on_a_diverged_run(blown) -> None:
    from _audit_runs import SETTLED

    from verification.audit import audit_trajectory

    clean = simulate(load_scenario("paper", list(SETTLED)), "baseline", seed=0)
    assert audit_trajectory(clean).verdict == "consistent"
    report = audit_trajectory(dataclasses.replace(clean, termination="diverged"))
    assert report.verdict == "theorem_counterexample"
    assert not report.check("forward_invariance").held
    # diverged in its first step (one finite grid point): audited, not an input error
    first = audit_trajectory(blown)
    assert first.verdict != "consistent" and not first.check("forward_invariance").held
    assert np.all([c.vacuous for c in first.proof_conditions if c.name.startswith("t1_")])


@pytest.mark.parametrize("spec", ["always(b_B_H >= 0)", "always(abs(eps_B) <= 1000)"])
def test_stl_objective_counts_divergence_as_falsified(spec: str) -> None:
    from falsification.objectives import make_objective
    from falsification.spaces import space_from_dict

    base = load_scenario("paper_drivable", ["attack.eta_bar=1e300", "sim.t_final_s=0.5"])
    space = space_from_dict({"name": "amplitude", "dims": {"eta": [0.0, 1e300]},
                             "overrides": ["attack.eta=[{eta},{eta}]"]}).bind(base)
    obj = make_objective("", space=space, scenario=base, controller="edsr", stl=spec)
    assert obj([0.0], seed=0) > 0           # no attack: the requirement holds
    assert obj([1e300], seed=0) == -math.inf  # diverged: falsified, whatever the signals say


def test_report_never_calls_a_diverged_run_safe() -> None:
    from types import SimpleNamespace

    from report.verdict import run_verdict

    def ev(min_barrier: float, diverged: bool) -> Any:
        return SimpleNamespace(run=SimpleNamespace(summary={"min_barrier": min_barrier,
                                                            "diverged": diverged}))
    assert run_verdict(ev(1.2, False)) == "safe"
    assert run_verdict(ev(1.2, True)) == "unsafe"
    assert run_verdict(ev(-0.1, False)) == "unsafe"
