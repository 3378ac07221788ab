"""Scenario loading, overrides and validation: every invalid field names itself."""

from __future__ import annotations

import dataclasses

import pytest

from edsr.errors import InvalidScenario
from edsr.scenario import SECTIONS, Scenario, load_scenario


def test_paper_toml_holds_section_iv(paper):
    assert paper.vehicles.A == (50.0, 4.0, 0.0, 29.0)
    assert paper.vehicles.B == (20.0, 0.0, 0.0, 25.0)
    assert paper.vehicles.H == (10.0, 4.0, 0.0, 28.0)
    assert paper.vehicles.U == (60.0, 0.0, 0.0, 20.0)
    assert (paper.cav.v_min, paper.cav.v_max, paper.cav.u_min, paper.cav.u_max) == \
        (15.0, 35.0, -7.0, 3.3)
    assert paper.cav.ellipse_a == (0.6, 0.6) and paper.cav.ellipse_b == (0.1, 0.1)
    assert paper.sim.ts_s == 0.05 and paper.sim.t_final_s == 15.0 and paper.sim.sigma_m == 0.3
    assert paper.trigger.w == (0.2, 0.1, 0.1, 1.0) and paper.trigger.nu == (0.5, 0.2, 0.1, 1.0)
    assert paper.qp.p == (1.0, 1.0, 100.0, 1.0)
    assert paper.hdv.u_range == (-1.7, 1.7)


def test_paper_toml_matches_dataclass_defaults(paper):
    """The TOML states every field, and the built-in defaults are the same numbers."""
    assert dataclasses.replace(paper, name="paper", description=paper.description) == \
        Scenario(name="paper", description=paper.description)


def test_round_trip_through_dict(paper):
    from edsr.scenario import scenario_from_dict

    assert scenario_from_dict(paper.to_dict()) == paper


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("cav.v_min=0", "v_min"),
        ("cav.v_min=-3", "v_min"),
        ("cav.v_max=10", "v_min"),
        ("vehicles.B=[20, 0, 0, -1]", "B"),
        ("vehicles.A=[50, 4, 0, nan]", "A"),
        ("sim.ts_s=0", "ts_s"),
        ("sim.inner_dt_s=0.003", "inner_dt_s"),
        ("sim.ts_s=1e308", "ts_s gives ts_s/inner_dt_s = inf integration steps per sample"),
        ("qp.p=[1, 1, 1e308, 1]", "p must be <= 1e\\+150"),  # the Hessian was inf, exit 0
        ("qp.alpha_u=[1e151, 1]", "alpha_u must be <= 1e\\+150"),
        ("qp.steer_weight=1e200", "steer_weight must be <= 1e\\+150"),
        ("sim.integrator='leapfrog'", "integrator"),
        ("qp.on_infeasible='explode'", "on_infeasible"),
        ("attack.kind='laser'", "kind"),
        ("attack.knots_s=[0, 1]", "eta_values_A"),
        ("trigger.w=[0.1, 0.1, 0.1]", "w"),
        ("compensator.alpha=0", "alpha"),
        ("hdv.u_range=[2, 1]", "u_range"),
        ("cav.wheelbase_m='long'", "wheelbase_m"),
        ("cav.nonsense=1", "nonsense"),
        ("nosection.x=1", "nosection"),
        # an integer beyond the largest float: OverflowError, exit 3, before 2026-12-24
        ("sim.t_final_s=1" + "0" * 400, "t_final_s .*integer of 1329 bits, too large"),
        ("vehicles.A=[50, 4, 0, 1" + "0" * 400 + "]", "A .*\\[3\\] is an integer"),
    ],
)
def test_invalid_fields_are_named(paper, override, field):
    with pytest.raises(InvalidScenario, match=field):
        paper.with_overrides([override])


@pytest.mark.parametrize(("overrides", "field"), [
    (["attack.kind='piecewise'", "attack.knots_s=[1, 1]", "attack.eta_values_A=[1, 1]",
      "attack.eta_values_B=[1, 1]", "attack.kappa_values_A=[0, 0]",
      "attack.kappa_values_B=[0, 0]"], "knots_s"),
    (["hdv.policy='scripted'", "hdv.script_knots_s=[0, 0]", "hdv.script_u=[0, 0]",
      "hdv.script_phi=[0, 0]"], "script_knots_s"),
    (["hdv.policy='drivable'", "hdv.accel_script_knots_s=[1, 0.5]", "hdv.accel_script=[0, 1]"],
     "accel_script_knots_s"),
])
def test_knots_must_be_strictly_increasing(paper, overrides, field):
    with pytest.raises(InvalidScenario, match=rf"\] {field} must be strictly increasing.*sort"):
        paper.with_overrides(overrides)


def test_every_section_is_documented():
    for cls in SECTIONS.values():
        assert cls.__doc__ and cls.__doc__.strip(), cls


def test_every_field_is_documented():
    """Each field is named in its section's docstring, in paper.toml or in MODEL_CHOICES.md."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    text = (root / "docs" / "MODEL_CHOICES.md").read_text() + \
        (root / "scenarios" / "paper.toml").read_text()
    missing = [f"{sec}.{f.name}" for sec, cls in SECTIONS.items()
               for f in dataclasses.fields(cls)
               if f.name not in (cls.__doc__ or "") and f"{sec}.{f.name}" not in text
               and f"{f.name} =" not in text]
    assert missing == []


def test_a_directory_does_not_shadow_a_builtin(tmp_path, monkeypatch):
    (tmp_path / "paper").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_scenario("paper").name == "paper"


def test_unknown_scenario_name():
    with pytest.raises(InvalidScenario, match="built-in"):
        load_scenario("does-not-exist")


def test_scalar_broadcasts_to_pair(paper):
    assert paper.with_overrides(["attack.kappa=0.25"]).attack.kappa == (0.25, 0.25)


@pytest.mark.parametrize("t_final", [1e-300, 1e-11, 1e-6, 0.05])
def test_a_positive_horizon_has_at_least_one_sample(t_final):
    """The horizon is rounded up to whole sampling periods. A horizon below 1e-9 Ts used to
    round to 0 samples: the reference kernel returned a run of one point and the fast kernel
    wrote past its grid (an IndexError, then a segmentation fault of the process)."""
    from edsr.scenario import Sim

    assert Sim(t_final_s=t_final).n_samples == 1


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_a_tiny_horizon_runs_one_sample_on_both_kernels(kernel):
    from edsr.simulator import simulate

    traj = simulate(load_scenario("safe", ["sim.t_final_s=1e-300", f'sim.kernel="{kernel}"']),
                    "edsr", seed=0)
    assert traj.termination == "horizon" and abs(traj.t_end - 0.05) < 1e-12
    assert len(traj.t) == 51


@pytest.mark.parametrize("overrides", [
    ["sim.ts_s=0.1", "sim.ts_s=0.025"],
    ["attack.kappa=0.3", " attack.kappa = [0.3, 0.3]"],   # the same key, spelt with spaces
    ["description='a'", "description='a'"],
])
def test_an_override_given_twice_is_refused(overrides):
    """The last one won silently: `--set sim.ts_s=0.1 --set sim.ts_s=0.025` ran at 0.025 s
    and said nothing of the 0.1 the user also asked for. (Code that layers settings still
    calls with_overrides, where the later one wins: property_tests' Case does.)"""
    from edsr.scenario import distinct_assignments

    key = overrides[0].split("=", 1)[0].strip()
    with pytest.raises(InvalidScenario, match=rf"--set key '{key}' is given twice") as info:
        distinct_assignments(overrides)
    assert info.value.field == key
    assert distinct_assignments(overrides[:1]) == tuple(overrides[:1])


@pytest.mark.parametrize("command", ["simulate", "figures", "falsify", "report"])
def test_every_command_refuses_a_set_key_given_twice(command, tmp_path):
    from click.testing import CliRunner

    from edsr.cli import main

    args = [command, "--set", "sim.ts_s=0.1", "--set", "sim.ts_s=0.025", "--json"]
    if command in ("figures", "report", "falsify"):
        args += ["--out", str(tmp_path / "o")]
    if command in ("falsify", "report"):
        args += ["--controller", "edsr"]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    assert '"field": "sim.ts_s"' in res.stdout and "is given twice" in res.stdout


@pytest.mark.parametrize("override", ["description=x\udcff", "name=\udcffpaper",
                                      "hdv.policy=drivable\udcff"])
def test_a_string_that_is_not_utf8_is_refused(paper, override):
    """A command-line byte that is not UTF-8 arrives as a lone surrogate (\\udcff); it was
    accepted into the scenario, and `simulate --mcap` then failed writing the run file's
    scenario.toml: exit 3, UnicodeEncodeError."""
    key = override.split("=", 1)[0]
    with pytest.raises(InvalidScenario, match="is not valid UTF-8 text") as info:
        paper.with_overrides([override])
    assert key.split(".")[-1] in str(info.value)


@pytest.mark.parametrize(("overrides", "field"), [
    (["sim.ts_s=1e10", "sim.inner_dt_s=1e9", "sim.t_final_s=2e10"], "t_final_s"),
    # one sample longer than the horizon: the run lasts ts_s
    (["sim.ts_s=2e10", "sim.inner_dt_s=1e10", "sim.t_final_s=1.0"], "ts_s"),
])
def test_a_run_longer_than_a_run_file_can_time_is_refused(paper, overrides, field):
    """A run file stamps every message with a uint64 log time in ns, so no run past
    2^64 ns ~ 1.8e10 s can be recorded: such a horizon was accepted, and ``simulate --mcap``
    (or a falsifier's counterexample) failed after the run, struct.error, exit 3 (a probe by
    helper 101, 2026-12-25)."""
    with pytest.raises(InvalidScenario, match=f"{field} .*1e\\+10 s"):
        paper.with_overrides(overrides)

