"""Parity as a property: the fast and the reference kernel agree on every generated run,
and both satisfy the equations' oracles (``tests/_equation_oracles.py``).

Runs are drawn from :func:`property_tests.strategies.cases` (attack, HDV behaviour, initial
states, parameter perturbations, seed), on top of one of the kernel-relevant options (the
hand-picked option list of ``tests/test_fast_loop.py``, drawn instead of enumerated), for both
controllers. Every grid signal and every sample signal of the two trajectories is compared,
and the discrete outcome (termination, trigger reasons, QP statuses) must be equal.

Agreement alone cannot fail on a bug in a function both kernels share (each equation is
written once), so each of the two runs is also checked against independent numpy restatements
of eq5, eq23, eq24 and eq25 on its grid (:func:`_equation_oracles.assert_equations_hold`):
a sign flipped in ``edsr.compensator.gamma_hat_of`` fails both kernels' runs
(``test_a_planted_shared_equation_bug_is_caught``).

Tolerance: ``RTOL = ATOL = 1e-7``. Both kernels call the same model functions (each equation
once, docs/MODEL_CHOICES.md), so given the same inputs the plant steps are bit-identical
(``tests/test_fast_integrate.py``); what differs is eq19's robust rows (corner enumeration
against the x/y split, which sums in another order and is widened by ``ROUND_MARGIN`` =
1e-14 relative, ``edsr.eq19_bounds``) and therefore the QP's input by ~1e-13 relative,
which the closed loop then carries. Measured (printed by ``-s``): 5.6e-12 at most over the ci
cases (0.6 s, on delta), 3.2e-10 over the deep ones (1.5 s, on gamma_hat); 1e-7 leaves two
orders of margin and is far below anything a verdict depends on. Longer runs of EDSR are not
comparable to a fixed tolerance (``DEEP_HORIZON_S``).

Budget: the reference kernel costs ~0.3 s per simulated second, so the ``ci`` profile (and
the default) runs ``CI_EXAMPLES`` cases of ``CI_HORIZON_S``; ``HYPOTHESIS_PROFILE=deep`` runs
``DEEP_EXAMPLES`` cases of ``DEEP_HORIZON_S`` (see there why not longer).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from _equation_oracles import assert_equations_hold, violations
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from property_tests.strategies import Case, cases

CI_EXAMPLES, CI_HORIZON_S = 20, 0.6
#: Not longer: from ~2 s on (c = 1) exp(-c t^2) is so small that eq24 is a switching law
#: sign(eps) exp(rho_hat), and the kernels' ~1e-13 differences flip its chatter; there they
#: agree to the chatter amplitude (~dt exp(rho_hat), 1.9e-2 m/s on v_B at 2.55 s in the
#: paper's scenario, found by this test at 3 s), not to a fixed tolerance.
DEEP_EXAMPLES, DEEP_HORIZON_S = 200, 1.5
RTOL = ATOL = 1e-7

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev")
DEEP = PROFILE == "deep"
EXAMPLES = DEEP_EXAMPLES if DEEP else CI_EXAMPLES
HORIZON_S = DEEP_HORIZON_S if DEEP else CI_HORIZON_S
BASE = ("qp.on_infeasible=hold", "sim.stop_on_completion=false", f"sim.t_final_s={HORIZON_S}")

#: The options that change a kernel's code path (one drawn per case, "" = defaults).
OPTIONS = ("", "qp.input_bounds=saturate_applied", "trigger.mode=every_sample",
           "trigger.mode=never", "cbf.lg_sign=previous", "clf.channels=both",
           "compensator.evaluation=hold", "qp.on_infeasible=brake", "qp.on_infeasible=terminate",
           "estimator.h_update=increment", "estimator.heading_model=zero", "sim.integrator=euler",
           "sim.stop_on_completion=true",
           # edsr_repaired's options (docs/REPAIR.md), one at a time on edsr and baseline
           "compensator.error=reference_model", "estimator.init=match", "trigger.lookahead=true",
           # the trigger that saves solves: eq18's bounds sized to the disturbance, alpha = 5
           "trigger.nu=[1.5, 3.0, 16.8, 4.8]", "cbf.alpha_gain=5.0")

GRID = ("t", "x", "xbar_h", "rho_hat", "gamma", "gamma_hat", "u_applied", "e", "e_dot")
SAMPLES = ("u_s", "phi", "delta", "h", "xi_h", "disturbance", "e_pre", "e_dot_pre",
           "min_margin")
DISCRETE = ("termination", "t_complete", "t_end", "reasons", "qp_status", "qp_backup")

#: Largest |fast - reference| seen per signal in this session (printed at the end with -s).
LARGEST: dict[str, float] = {}
COUNT = [0]


def parity_cases() -> st.SearchStrategy[tuple[Case, str]]:
    """(case, controller): a generated run with one kernel option on top of the short base."""
    return st.tuples(st.sampled_from(OPTIONS),
                     st.sampled_from(("edsr", "baseline", "edsr_repaired"))).flatmap(
        lambda oc: cases(base=BASE + ((oc[0],) if oc[0] else ()), t_max_s=HORIZON_S).map(
            lambda case: (case, oc[1])))


def differences(fast: Trajectory, ref: Trajectory) -> dict[str, float]:
    """max |fast - reference| per numeric signal (NaN where both are NaN counts as 0)."""
    out = {}
    for name in GRID + SAMPLES:
        a, b = np.asarray(getattr(fast, name), float), np.asarray(getattr(ref, name), float)
        assert a.shape == b.shape, (name, a.shape, b.shape)
        both_nan = np.isnan(a) & np.isnan(b)
        d = np.where(both_nan, 0.0, np.abs(a - b))
        out[name] = float(d.max(initial=0.0))
    return out


def assert_same_run(fast: Trajectory, ref: Trajectory) -> dict[str, float]:
    for name in DISCRETE:
        assert getattr(fast, name) == getattr(ref, name), name
    np.testing.assert_array_equal(fast.triggered, ref.triggered)
    for name in GRID + SAMPLES:
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=RTOL,
                                   atol=ATOL, equal_nan=True, err_msg=name)
    return differences(fast, ref)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=not DEEP, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(parity_cases())
def test_kernels_agree_on_generated_runs(case_controller: tuple[Case, str]) -> None:
    case, controller = case_controller
    sc = case.scenario(controller)
    fast = simulate(sc, controller, seed=case.seed)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), controller, seed=case.seed)
    diffs = assert_same_run(fast, ref)
    assert_equations_hold(fast)
    assert_equations_hold(ref)
    COUNT[0] += 1
    for k, v in diffs.items():
        LARGEST[k] = max(LARGEST.get(k, 0.0), v)


#: ``qp.on_infeasible = backup`` on runs that reach each of its levels (edsr, paper scenario,
#: 1 s): level 1 (eq20 infeasible at 0.05 s), level 2 (U just ahead of A in its lane: A-U and
#: the own rows contradict, so H's rows soft are not enough), and none usable (B's heading
#: -1.2 rad, outside the certified |theta| <= 0.4: its own lane rows contradict), with the
#: label each level records.
BACKUP_RUNS = (
    ((), "soft_H"),
    (("vehicles.U=[56.0, 4.0, 0.0, 15.0]",), "soft_pairs"),
    (("vehicles.B=[20.0, 0.0, -1.2, 25.0]",), "held"),
)


@pytest.mark.parametrize(("extra", "label"), BACKUP_RUNS, ids=[lb for _, lb in BACKUP_RUNS])
def test_kernels_agree_on_every_backup_level(extra: tuple[str, ...], label: str) -> None:
    """Both kernels take the same backup level at the same samples, with the same inputs."""
    sc = load_scenario("paper", ["qp.on_infeasible=backup", "sim.t_final_s=1.0",
                                 "sim.stop_on_completion=false", *extra])
    fast = simulate(sc, "edsr", seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr", seed=0)
    assert_same_run(fast, ref)
    used = {b for b in fast.qp_backup if b}
    assert used == {label}
    assert [bool(b) for b in fast.qp_backup] == [s.startswith("infeasible")
                                                 for s in fast.qp_status]


#: A run whose backup holds an input that is not zero (BACKUP_RUNS' ``held`` run holds from
#: t0, where the last input is xi = 0, so an input "held" as zeros looked the same there):
#: baseline, paper scenario, 1 s, B at 17 m/s decelerated by the attack (eta_B = 10,
#: -cos 5t) with the repair's v-box s_v = 1 m/s and alpha = 5, so that at 0.25 s
#: v_B = 15.33 m/s < v_lo = 15.34 m/s (docs/REPAIR.md): B's own speed rows contradict, level
#: 2 is infeasible and the input of 0.20 s (u_B = u_max, phi_B = 0.18 rad) is held; eq20 is
#: solved before and after it, and soft_H runs at other samples.
HELD_AFTER_A_SOLVE = ("qp.on_infeasible=backup", "sim.t_final_s=1.0",
                      "sim.stop_on_completion=false", "vehicles.B=[20.0, 0.0, 0.0, 17.0]",
                      "attack.eta=[2.0, 10.0]", "attack.phase=[0.0, -1.5707963267948966]",
                      "cbf.alpha_gain=5.0", "trigger.s_B=[3.0, 0.3, 0.05, 1.0]")


@pytest.mark.parametrize("backend", ["goldfarb_idnani", "quadprog"])
def test_the_backup_holds_the_last_input_on_both_kernels(backend: str) -> None:
    """Both kernels (the fast one solving in its compiled loop for goldfarb_idnani, through
    the backend from Python for quadprog) hold the input in force when no backup level is
    usable, label that sample ``held`` and agree on the whole run. Negative controls, each
    failing this test: the held input replaced by zeros on the reference kernel or on the fast
    kernel's Python path, or that path labelling a held sample with the last level it tried
    (each passed ``-k backup`` and ``edsr gate``); zeros in the fast kernel's ``_advance``
    (only the gate caught it)."""
    sc = load_scenario("paper", [*HELD_AFTER_A_SOLVE, f"qp.backend={backend}"])
    fast = simulate(sc, "baseline", seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "baseline", seed=0)
    assert_same_run(fast, ref)
    for traj in (fast, ref):
        assert set(traj.qp_backup) == {"", "soft_H", "held"}, traj.qp_backup
        assert [bool(b) for b in traj.qp_backup] == [s.startswith("infeasible")
                                                     for s in traj.qp_status]
        held = [k for k, b in enumerate(traj.qp_backup) if b == "held"]
        assert held == [5], held
        for k in held:
            assert traj.triggered[k] and traj.qp_status[k - 1] == "optimal"
            applied = np.r_[traj.u_s[k], traj.phi[k]]
            previous = np.r_[traj.u_s[k - 1], traj.phi[k - 1]]
            np.testing.assert_array_equal(applied, previous)
            assert np.abs(previous).max() > 1.0   # not the zeros of t0
            assert np.isnan(traj.delta[k]).all()


def test_report_parity_figures() -> None:
    """Prints the generated-case count and the largest difference per signal (``-s``)."""
    if not COUNT[0]:
        pytest.skip("run together with test_kernels_agree_on_generated_runs")
    worst = max(LARGEST, key=lambda k: LARGEST[k])
    print(f"\nparity: {COUNT[0]} generated cases ({PROFILE} profile, {HORIZON_S} s runs); "
          f"largest difference {LARGEST[worst]:.3g} on {worst}; per signal: "
          + ", ".join(f"{k}={v:.2g}" for k, v in sorted(LARGEST.items())))


def test_a_planted_kernel_difference_is_caught() -> None:
    """Negative control: the comparison rejects a trajectory perturbed by 1e-6 in one signal."""
    import dataclasses

    sc = Case(base=BASE).scenario()
    fast = simulate(sc, "edsr", seed=0)
    assert_same_run(fast, fast)
    bent = fast.gamma_hat.copy()
    bent[len(bent) // 2, 0] += 1e-6
    with pytest.raises(AssertionError, match="gamma_hat"):
        assert_same_run(dataclasses.replace(fast, gamma_hat=bent), fast)


def test_the_oracles_hold_on_every_controller_and_kernel() -> None:
    """Positive control: an unbroken 1 s run of each controller on each kernel meets every
    oracle (eq5, eq23, eq24, eq25 all checked)."""
    for controller in ("edsr", "baseline", "edsr_repaired"):
        for kernel in ("fast", "reference"):
            sc = Case(base=(*BASE, "sim.t_final_s=1.0",
                            f"sim.kernel={kernel}")).scenario(controller)
            traj = simulate(sc, controller, seed=0)
            assert set(violations(traj)) == {"eq5", "eq23", "eq24", "eq25"}
            assert_equations_hold(traj)


@pytest.mark.parametrize("law", ["eq24", "eq23", "eq25"])
def test_a_planted_shared_equation_bug_is_caught(law: str) -> None:
    """Negative control: a trajectory whose recorded grid follows a law with its sign flipped
    (what a sign flipped in the one shared implementation records on both kernels) fails."""
    import dataclasses

    traj = simulate(Case(base=BASE).scenario(), "edsr", seed=0)
    assert_equations_hold(traj)
    if law == "eq24":
        bent = dataclasses.replace(traj, gamma_hat=-traj.gamma_hat)
    elif law == "eq23":
        bent = dataclasses.replace(traj, u_applied=traj.u_applied + 2 * traj.gamma_hat)
    else:
        rho = traj.rho_hat[0] - (traj.rho_hat - traj.rho_hat[0])
        bent = dataclasses.replace(traj, rho_hat=rho)
    with pytest.raises(AssertionError, match=law):
        assert_equations_hold(bent)


#: Options whose glue code meets only when both are set: the generated cases above draw one
#: kernel option per run, so code that runs only under two of them at once is never
#: compared there. Each pair with the planted one-line bug it catches, which passed the
#: generated cases and ``edsr gate`` (helper 106, 2026-12-25).
OPTION_PAIRS = (
    # gamma_hat held over Ts from eps against the reference model (simulator.simulate_reference,
    # ``ref_now``; planted: eps against v_d instead, on the reference kernel only)
    ("compensator.evaluation=hold", "compensator.error=reference_model"),
)


@pytest.mark.parametrize("pair", OPTION_PAIRS, ids=["+".join(p) for p in OPTION_PAIRS])
def test_kernels_agree_on_option_pairs(pair: tuple[str, ...]) -> None:
    """Both kernels give the same 1 s run of EDSR (every signal, every label) with two
    kernel options at once (drivable HDV, last input held through infeasible QPs)."""
    sc = load_scenario("paper_drivable", ["qp.on_infeasible=hold", "sim.t_final_s=1.0",
                                          *pair])
    fast = simulate(sc, "edsr", seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr", seed=0)
    assert_same_run(fast, ref)


def test_kernels_agree_on_a_whole_lookahead_run() -> None:
    """The trigger's lookahead (``trigger.lookahead``, edsr_repaired's), written once per
    kernel (``trigger.lookahead_reasons``, ``fast_loop._lookahead_mask``), on a whole run
    (6.2 s, completed): the gate's ``saturate_applied-edsr_repaired`` case. Its predicted
    rates under the input in force first decide an event at 4.7 s (sample 94), beyond the
    generated cases' 0.6 s and unlike the gate's reference twins: A's rate taken from B's
    input on either kernel (planted, helper 106) passed them all, and the gate missed it in
    the reference kernel's copy."""
    sc = load_scenario("paper_drivable", ["qp.input_bounds=saturate_applied"])
    fast = simulate(sc, "edsr_repaired", seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr_repaired", seed=0)
    assert fast.termination == "completed"
    assert_same_run(fast, ref)


def test_kernels_brake_alike_on_an_infeasible_qp() -> None:
    """``qp.on_infeasible = brake`` on a run that reaches it (drivable HDV, EDSR, first
    infeasible eq20 at 1.75 s, past the generated cases' 0.6 s): both kernels apply
    u^s = u_min, phi = 0 to both CAVs there and agree on the whole run. Negative control:
    B's steering kept instead of zeroed on the reference kernel (planted, helper 106) passed
    the generated cases and ``edsr gate`` (whose brake cases run the fast kernel only)."""
    sc = load_scenario("paper_drivable", ["qp.on_infeasible=brake", "sim.t_final_s=2.0",
                                          "sim.stop_on_completion=false"])
    fast = simulate(sc, "edsr", seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr", seed=0)
    assert_same_run(fast, ref)
    for traj in (fast, ref):
        braked = [k for k, s in enumerate(traj.qp_status) if s.startswith("infeasible")]
        assert braked, traj.qp_status
        for k in braked:
            np.testing.assert_array_equal(traj.u_s[k], [sc.cav.u_min] * 2)
            np.testing.assert_array_equal(traj.phi[k], [0.0, 0.0])


def test_kernels_agree_on_a_diverged_run() -> None:
    """A run that diverges in its first step (attack amplitude 1e300, issue 11) ends alike on
    both kernels: ``diverged``, the grid stopping at the last finite point (t_end 0), every
    signal equal. Negative control: the reference kernel appending the diverged state to its
    grid anyway (``simulate_reference``'s end-point test dropped; planted, helper 106) passed
    the generated cases, whose short runs never diverge, and ``edsr gate``."""
    sc = load_scenario("paper_drivable", ["qp.on_infeasible=hold", "sim.t_final_s=1.0",
                                          "attack.eta=[1e300, 1e300]"])
    fast = simulate(sc, "edsr", seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr", seed=0)
    for traj in (fast, ref):
        assert traj.diverged and traj.termination == "diverged"
        assert np.isfinite(traj.x).all()
    assert_same_run(fast, ref)
