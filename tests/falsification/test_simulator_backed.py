"""Campaigns on the real closed loop (skipped until ``edsr.simulator`` exists)."""

from __future__ import annotations

import math

import pytest

from falsification.objectives import simulator_available

pytestmark = pytest.mark.skipif(not simulator_available(),
                                reason="edsr.simulator / edsr.run_margins not available")

SAFE = ["vehicles.A=[1000.0, 4.0, 0.0, 30.0]", "vehicles.B=[20.0, 0.0, 0.0, 30.0]",
        "vehicles.H=[-1000.0, 4.0, 0.0, 30.0]", "vehicles.U=[3000.0, 0.0, 0.0, 30.0]",
        'hdv.policy="constant"', "hdv.disturbance_bound=[0.0, 0.0, 0.0, 0.0]",
        "sim.t_final_s=1.0"]


def _safe_space():  # type: ignore[no-untyped-def]
    from falsification.spaces import space_from_dict

    # searches the amplitudes of an attack that is switched off: nothing can falsify
    return space_from_dict({"name": "no_attack", "dims": {"eta_A": [0.0, 5.0],
                                                          "eta_B": [0.0, 5.0]},
                            "overrides": ['attack.kind="none"', "attack.eta=[{eta_A},{eta_B}]"]})


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_safe_by_construction_scenario_is_never_falsified(controller: str, paper) -> None:
    from falsification.campaign import Campaign, run_campaign

    base = paper.with_overrides(SAFE)
    c = Campaign(scenario=base, space=_safe_space().bind(base), controller=controller,
                 optimizer="random", budget=8, runs=1, seed=0)
    result = run_campaign(c)
    assert result.falsified_runs == 0 and result.failed_sims == 0
    assert result.best_robustness > 0 and math.isfinite(result.best_robustness)


def test_real_objective_is_deterministic_per_seed(paper) -> None:
    from falsification.objectives import make_objective
    from falsification.spaces import get_space

    space = get_space("eq30").bind(paper)
    obj = make_objective("safety+uub", space=space, scenario=paper, controller="baseline")
    point = space.from_unit([0.5] * space.dim)
    assert obj(point, seed=3) == obj(point, seed=3)


@pytest.mark.slow
def test_cli_campaign_on_the_paper_scenario(tmp_path) -> None:
    import json

    from click.testing import CliRunner

    from falsification.cli import falsify

    res = CliRunner().invoke(falsify, ["--controller", "baseline", "--optimizer", "cmaes",
                                       "--budget", "10", "--runs", "1", "--out",
                                       str(tmp_path / "c"), "--json"])
    assert res.exit_code in (0, 1), res.stderr
    assert json.loads(res.stdout)["sims_total"] >= 1


def test_mcap_sink_writes_a_run_file_with_the_point(tmp_path, paper) -> None:
    recording = pytest.importorskip("edsr.recording")
    from falsification.sinks import McapSink, default_sink

    assert isinstance(default_sink(tmp_path), McapSink)
    sc = paper.with_overrides(["sim.t_final_s=0.1"])
    path = McapSink(tmp_path).write({"eta_A": 1.5}, sc, "baseline", 7, -0.25)
    run = recording.load_run(path)
    assert run.metadata["controller"] == "baseline" and int(run.metadata["seed"]) == 7
    assert path.with_suffix(".json").is_file()
