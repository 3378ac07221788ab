"""edsr_repaired: made only of scenario options, on both kernels, and the paper's EDSR unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.controllers.repaired import REPAIR
from edsr.scenario import load_scenario
from edsr.simulator import simulate

SHORT = ["sim.t_final_s=1.0", "attack.kappa=0.2"]


def test_repaired_is_edsr_on_the_repair_options() -> None:
    sc = load_scenario("paper_drivable", SHORT)
    a = simulate(sc, "edsr_repaired", seed=3)
    b = simulate(sc.with_overrides(REPAIR), "edsr", seed=3)
    assert a.controller == "edsr_repaired"
    assert np.array_equal(a.x, b.x) and np.array_equal(a.gamma_hat, b.gamma_hat)


def test_repaired_scenario_is_recorded_and_idempotent() -> None:
    sc = load_scenario("paper_drivable", SHORT)
    traj = simulate(sc, "edsr_repaired", seed=0)
    assert traj.scenario.compensator.error == "reference_model"
    assert traj.scenario.with_overrides(REPAIR) == traj.scenario


@pytest.mark.parametrize("over", [(), ("compensator.evaluation=hold",)])
def test_repaired_kernels_agree(over: tuple[str, ...]) -> None:
    sc = load_scenario("paper_drivable", [*SHORT, "sim.t_final_s=0.5", *over])
    fast = simulate(sc, "edsr_repaired", seed=1)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr_repaired", seed=1)
    assert fast.steps == ref.steps
    assert np.array_equal(fast.triggered, ref.triggered)
    assert np.max(np.abs(fast.x - ref.x)) < 1e-8
    assert np.max(np.abs(fast.gamma_hat - ref.gamma_hat)) < 1e-6


def test_reference_model_cancels_the_attack_not_the_braking() -> None:
    """F1's mechanism, reversed: with v_ref the applied input follows u^s - gamma, so
    gamma_hat tracks gamma (the compensator cancels the attack). With eq24's boundary layer it
    tracks through a first-order lag of bandwidth exp(rho_hat)/eps_bl (~7-11 rad/s at 1-2 s,
    against the attack's 5 rad/s): the residual gamma - gamma_hat = e_c' is under half of
    |gamma| (pinned by its numbers: medians 0.77 and 2.11 m/s^2 against 1.60 and 5.31; the
    relay without the layer left < 0.5 m/s^2 by chattering), while e_c stays within B."""
    sc = load_scenario("paper_drivable", ["sim.t_final_s=2.0", "attack.kappa=0.2"])
    traj = simulate(sc, "edsr_repaired", seed=0)
    late = traj.t > 1.0
    err = np.median(np.abs(traj.gamma_hat[late] - traj.gamma[late]), axis=0)
    size = np.median(np.abs(traj.gamma[late]), axis=0)
    assert np.all(err < 0.5 * size)
    assert err == pytest.approx([0.77, 2.11], abs=0.05)
