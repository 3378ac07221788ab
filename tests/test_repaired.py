"""edsr_repaired: made only of scenario options, on both kernels, and the paper's EDSR unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.controllers.repaired import REPAIR
from edsr.properties import trigger_promise
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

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
    sc = load_scenario("paper_drivable", [*SHORT, *over])   # 1 s: the first skips come after 0.45 s
    fast = simulate(sc, "edsr_repaired", seed=1)
    ref = simulate(sc.with_overrides(["sim.kernel=reference"]), "edsr_repaired", seed=1)
    assert fast.steps == ref.steps
    assert np.array_equal(fast.triggered, ref.triggered)
    assert not fast.triggered.all()   # the trigger skips samples: both kernels skip the same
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


def _held_sample_excess(traj: Trajectory) -> float:
    """Largest ratio |quantity| / bound over eq21's quantities at the samples where no event
    fired: e, e_dot (eq18) and how far A, B, U and the HDV estimate moved from the last event
    (R(t_k)'s boxes). An oracle from the recorded run alone: without an event each ratio must
    stay below 1 (the lookahead fires before it reaches 1)."""
    tr, m = traj.scenario.trigger, traj.scenario.sim.inner_steps
    worst = 0.0
    last = 0
    for k in range(traj.steps):
        if traj.triggered[k]:
            last = k
            continue
        now, ev = traj.x[k * m], traj.x[last * m]
        ratios = [np.abs(traj.e_pre[k]) / np.asarray(tr.w),
                  np.abs(traj.e_dot_pre[k]) / np.asarray(tr.nu),
                  np.abs(traj.xbar_h[k * m] - ev[2]) / np.asarray(tr.s_H)]
        ratios += [np.abs(now[i] - ev[i]) / np.asarray(box)
                   for i, box in ((0, tr.s_A), (1, tr.s_B), (3, tr.s_U))]
        worst = max(worst, float(np.max(ratios)))
    return worst


@pytest.mark.parametrize("seed", range(10))
def test_trigger_saves_solves_and_keeps_its_promise(seed: int) -> None:
    """The trigger that saves solves (docs/REPAIR.md): on the acceptance runs (kappa 0.2)
    edsr_repaired solves at most 0.65 of its samples (0.55-0.60 measured), every solve is
    usable, eq18 holds between events, and no held sample has an eq21 quantity at its bound.
    Planted bugs it catches (docs/REPAIR.md; 10 of 10 seeds fail, fraction 0.99-1.00): nu
    read from s_H in edsr.trigger.lookahead_bits (nu_y = 0.3), and eq21's e_dot compared with
    w (the mutant eq21-nu-read-from-w). Not caught: w read from nu (e_y never nears w_y before
    a box or e_dot fires on these runs)."""
    sc = load_scenario("paper_drivable", ["attack.kappa=0.2"])
    traj = simulate(sc, "edsr_repaired", seed=seed)
    assert traj.completed
    assert traj.qp_infeasible == 0
    assert traj.qp_solves / traj.steps <= 0.65
    assert trigger_promise(traj).held
    assert _held_sample_excess(traj) < 1.0


def test_repaired_refuses_a_field_it_would_override(tmp_path) -> None:
    """``--set cbf.alpha_gain=3`` with edsr_repaired ran alpha 5 silently (until 2026-12-24)."""
    from edsr.controllers import scenario_for
    from edsr.errors import InvalidScenario

    sc = load_scenario("paper_drivable", [*SHORT, "cbf.alpha_gain=3"])
    with pytest.raises(InvalidScenario, match=r"forces cbf\.alpha_gain") as err:
        simulate(sc, "edsr_repaired", seed=0)
    assert err.value.field == "cbf.alpha_gain"
    with pytest.raises(InvalidScenario, match=r"forces cbf\.alpha_gain"):
        scenario_for("edsr_repaired", sc)
    # the repair's own value (a recorded repaired scenario) and the paper's pass; edsr ignores it
    for ok in (load_scenario("paper_drivable", SHORT),
               load_scenario("paper_drivable", SHORT).with_overrides(REPAIR)):
        assert scenario_for("edsr_repaired", ok) == ok.with_overrides(REPAIR)
    assert scenario_for("edsr", sc) is sc


def test_repaired_conflicts_are_bad_input_before_any_run(tmp_path) -> None:
    from click.testing import CliRunner

    from edsr.cli import main

    runner = CliRunner()
    sim = runner.invoke(main, ["simulate", "paper_drivable", "--controller", "edsr_repaired",
                               "--set", "trigger.w=[1.0, 1.0, 1.0, 1.0]", "--set",
                               "sim.t_final_s=0.2"])
    assert sim.exit_code == 2 and "forces trigger.w" in sim.output
    fal = runner.invoke(main, ["falsify", "paper_drivable", "--controller", "edsr_repaired",
                               "--set", "qp.on_infeasible=hold", "--budget", "2",
                               "--out", str(tmp_path / "f")])
    assert fal.exit_code == 2 and "forces qp.on_infeasible" in fal.output
    assert not (tmp_path / "f").exists() or not any((tmp_path / "f").iterdir())
    space = tmp_path / "sp.toml"
    space.write_text('name = "sp"\noverrides = ["cbf.alpha_gain={g}"]\n'
                     '[dims.g]\nlow = 4.0\nhigh = 8.0\n')
    fal = runner.invoke(main, ["falsify", "paper_drivable", "--controller", "edsr_repaired",
                               "--space", str(space), "--budget", "2",
                               "--out", str(tmp_path / "g")])
    assert fal.exit_code == 2 and "forces cbf.alpha_gain" in fal.output
    gate = tmp_path / "gate.toml"
    gate.write_text('[[case]]\nname = "x"\nscenario = "paper_drivable"\n'
                    'controller = "edsr_repaired"\noverrides = ["cbf.alpha_gain=3"]\n'
                    'seeds = [0]\n')
    (tmp_path / "ci").mkdir()
    (tmp_path / "ci" / "baselines.json").write_text("{}")
    res = runner.invoke(main, ["gate", "--config", str(gate), "--update"])
    assert res.exit_code == 2 and "forces cbf.alpha_gain" in res.output


def test_a_refused_scenario_leaves_no_recorder_temporary(tmp_path) -> None:
    """simulate(..., recorder=McapRecorder(path)) refused by edsr_repaired left a 0-byte
    path.XXXXXXXX.tmp behind in a process that went on (the report's property cases)."""
    from edsr.errors import InvalidScenario
    from edsr.recording import McapRecorder

    sc = load_scenario("paper_drivable", [*SHORT, "qp.on_infeasible=hold"])
    with pytest.raises(InvalidScenario, match="forces qp"):
        simulate(sc, "edsr_repaired", seed=0, recorder=McapRecorder(tmp_path / "r.mcap"))
    assert not list(tmp_path.iterdir())
