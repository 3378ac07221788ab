"""Options and regions that no generated case and no gate case reached.

A probe (helper 44, 2026-12-24) planted a one-line bug in each of these code paths, and every
plant passed the property suite, the tests of its module and ``edsr gate``: the fast kernel
ignoring ``clf.c3``, reading the HDV's lane centre from the road, mirroring an asymmetric
``hdv.phi_range`` or ``cav.phi_min``, firing the "never" trigger when ``trigger.lookahead`` is
on, skipping backup level 1 on a backend other than goldfarb_idnani; and ``eq30_eta`` taking
|eta|; and (helper 72, 2026-12-25) the fast kernel comparing the HDV estimate's move with B's
box, which only a run whose events eq21's s_H decides can see. Each has a pinned run here:
code one kernel runs is checked by kernel parity (the reference kernel runs its own code),
code both kernels share by an independent restatement of the paper's formula or bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_kernel_parity import assert_same_run

from edsr.scenario import load_scenario
from edsr.simulator import simulate

SHORT = ("sim.t_final_s=0.6", "sim.stop_on_completion=false", "qp.on_infeasible=hold")

#: (controller, overrides) of runs whose two kernels must agree; each reaches a path of the
#: fast kernel that a generated case does not (the docstring's plants, by number).
PARITY_RUNS = {
    "clf_c3": ("edsr", ("clf.c3=5.0",)),
    "hdv_lane_centre_off_the_road_lane": ("edsr", ("hdv.policy=drivable", "hdv.lane_y_m=0.0",
                                                   "vehicles.H=[10.0, 0.0, 0.0, 28.0]")),
    "hdv_phi_range_asymmetric": ("edsr", ("hdv.policy=drivable",
                                          "hdv.phi_range=[-0.05, 0.628]",
                                          "vehicles.H=[10.0, 6.0, 0.0, 28.0]")),
    "never_with_lookahead": ("edsr", ("trigger.mode=never", "trigger.lookahead=true")),
    "every_sample_with_lookahead": ("baseline", ("trigger.mode=every_sample",
                                                 "trigger.lookahead=true")),
    "backup_on_quadprog": ("edsr_repaired", ("qp.backend=quadprog",
                                             "vehicles.H=[10.0, 1.5, 0.0, 28.0]")),
    "backup_on_quadprog_level_2": ("edsr_repaired", ("qp.backend=quadprog",
                                                     "vehicles.U=[56.0, 4.0, 0.0, 15.0]")),
    # eq21 decided by the HDV estimate's move alone (every other box out of reach): events
    # every ~4 samples. Generated cases fire at every sample (the paper's 1 cm boxes), and no
    # gate case has s_H apart from s_B where it decides: the fast kernel reading B's box for
    # H's condition passed the property suite and the gate (helper 72)
    "trigger_by_the_hdv_box_alone": ("edsr", ("trigger.s_H=[6.0, 0.6, 0.1, 2.0]",
                                              "trigger.s_A=[100.0, 100.0, 100.0, 100.0]",
                                              "trigger.s_B=[100.0, 100.0, 100.0, 100.0]",
                                              "trigger.w=[100.0, 100.0, 100.0, 100.0]",
                                              "trigger.nu=[100.0, 100.0, 100.0, 100.0]")),
}


def _short(controller: str, overrides: tuple[str, ...]) -> tuple[str, ...]:
    # edsr_repaired runs its own backup and refuses another qp.on_infeasible
    base = tuple(o for o in SHORT if controller != "edsr_repaired" or "on_infeasible" not in o)
    return base + overrides


@pytest.mark.parametrize("name", list(PARITY_RUNS))
def test_kernels_agree_where_no_generated_case_goes(name: str) -> None:
    controller, overrides = PARITY_RUNS[name]
    sc = load_scenario("paper_drivable", _short(controller, overrides))
    fast = simulate(sc, controller, seed=0)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), controller, seed=0)
    assert fast.qp_solves > 0
    assert_same_run(fast, ref)
    if name.startswith("backup_on_quadprog"):
        # the run reaches the level it is here for (soft_H: level 1, soft_pairs: level 2)
        want = "soft_pairs" if name.endswith("level_2") else "soft_H"
        assert want in {str(b) for b in fast.qp_backup}, set(map(str, fast.qp_backup))


def test_a_negative_eq30_amplitude_is_the_papers_formula() -> None:
    """gamma_i(t) = eta_i exp(kappa_i t) sin(omega_i t + phase_i) with eta < 0 (Assumption 1
    bounds |eta|, so a negative amplitude is inside it), restated here on the run's grid."""
    eta, kappa, omega, phase = (-2.0, -5.0), (0.5, 0.3), (5.0, 4.0), (0.0, math.pi / 2)
    sc = load_scenario("paper_drivable", (*SHORT, f"attack.eta=[{eta[0]}, {eta[1]}]",
                                          f"attack.kappa=[{kappa[0]}, {kappa[1]}]",
                                          f"attack.omega=[{omega[0]}, {omega[1]}]"))
    for kernel in ("fast", "reference"):
        tr = simulate(sc.with_overrides([f"sim.kernel={kernel}"]), "baseline", seed=0)
        for i in range(2):
            want = eta[i] * np.exp(kappa[i] * tr.t) * np.sin(omega[i] * tr.t + phase[i])
            np.testing.assert_allclose(tr.gamma[:, i], want, rtol=1e-12, atol=1e-12,
                                       err_msg=f"{kernel} gamma_{'AB'[i]}")


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_an_asymmetric_steering_box_bounds_the_qps_steering(kernel: str) -> None:
    """eq2's box phi_min <= phi <= phi_max with phi_min != -phi_max: every solved steering
    stays inside it (checked against the scenario's numbers, not the QP's own box)."""
    sc = load_scenario("paper_drivable", ("cav.phi_min=-0.02", "sim.t_final_s=6.0",
                                          "qp.on_infeasible=hold", f"sim.kernel={kernel}"))
    tr = simulate(sc, "baseline", seed=0)
    phi = np.asarray(tr.phi, float)
    solved = np.isfinite(phi)
    # the bound is active (B straightens after its lane change), so a box built from
    # -phi_max instead of phi_min would show (-0.058 rad on this run)
    assert phi[solved].min() < -0.0199
    assert phi[solved].min() >= -0.02 - 1e-9, phi[solved].min()
    assert phi[solved].max() <= math.pi / 4 + 1e-9
