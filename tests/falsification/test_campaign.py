"""Campaign figures: budget, stop at first counterexample, safe-by-construction, sinks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _falsification_support import OPTIMIZER_NAMES

from falsification.campaign import run_campaign
from falsification.errors import InvalidCampaign
from falsification.executors import Outcome
from falsification.ledger import Ledger
from falsification.sinks import JsonSink


@pytest.mark.parametrize("name", OPTIMIZER_NAMES)
def test_safe_by_construction_is_never_falsified(name: str, make_campaign) -> None:
    c = make_campaign("falsification.synthetic:safe", optimizer=name, budget=80, runs=2)
    result = run_campaign(c)
    assert result.falsified_runs == 0 and result.falsification_rate == 0.0
    assert result.sims_mean is None and result.counterexamples == ()
    assert result.best_robustness > 0
    for run in result.run_results:
        assert run.sims <= 80
    assert result.sims_total == 160 or name in ("dual_annealing",)


def test_stops_at_first_counterexample_and_counts_it(make_campaign) -> None:
    result = run_campaign(make_campaign("falsification.synthetic:ball(radius=0.2)",
                                        optimizer="random", budget=300, runs=4, seed=2))
    for run in result.run_results:
        assert run.falsified
        # random asks batches of 16, yet the run stops at the counterexample itself: no
        # simulation after it in its batch is started
        assert run.sims == run.sims_to_falsify
    hits = sorted(r.sims_to_falsify for r in result.run_results)
    assert result.sims_median == (hits[1] + hits[2]) / 2
    assert result.sims_mean == sum(hits) / 4


def test_same_seed_same_result_other_seed_differs(make_campaign) -> None:
    a = run_campaign(make_campaign(optimizer="cmaes", budget=100, runs=3, seed=4))
    b = run_campaign(make_campaign(optimizer="cmaes", budget=100, runs=3, seed=4))
    c = run_campaign(make_campaign(optimizer="cmaes", budget=100, runs=3, seed=5))
    assert a == b
    assert a.run_results != c.run_results


def test_json_sink_writes_everything_needed_to_rerun(tmp_path: Path, make_campaign,
                                                     paper) -> None:
    c = make_campaign(optimizer="cmaes", budget=200, runs=2, seed=1)
    result = run_campaign(c, sink=JsonSink(tmp_path))
    assert len(result.counterexamples) == result.falsified_runs > 0
    rec = json.loads(Path(result.counterexamples[0]).read_text())
    assert set(rec) >= {"controller", "seed", "point", "robustness", "scenario"}
    assert rec["robustness"] < 0 and list(rec["point"]) == ["x", "y", "z"]
    assert rec["scenario"] == paper.to_dict()


def test_ledger_refuses_a_different_campaign(tmp_path: Path, make_campaign) -> None:
    ledger = Ledger(tmp_path / "ledger.sqlite")
    run_campaign(make_campaign(budget=20, runs=1), ledger=ledger)
    with pytest.raises(InvalidCampaign, match="budget"):
        run_campaign(make_campaign(budget=21, runs=1), ledger=ledger)


def test_ledger_replay_gives_the_same_result_without_simulating(tmp_path: Path,
                                                                 make_campaign) -> None:
    log = tmp_path / "evals.log"
    spec = f"falsification.synthetic:ball(radius=0.1,log={log})"
    ledger = Ledger(tmp_path / "ledger.sqlite")
    first = run_campaign(make_campaign(spec, optimizer="de", budget=120, runs=2), ledger=ledger)
    n = len(log.read_text().splitlines())
    again = run_campaign(make_campaign(spec, optimizer="de", budget=120, runs=2), ledger=ledger)
    assert again == first
    assert len(log.read_text().splitlines()) == n  # everything answered from the ledger
    assert ledger.count() == first.sims_total


@pytest.mark.parametrize(("kw", "field"), [({"budget": 0}, "--budget"), ({"runs": -1}, "--runs"),
                                          ({"seed": -3}, "--seed")])
def test_bad_campaign_parameters_are_named(kw: dict, field: str, make_campaign) -> None:
    with pytest.raises(InvalidCampaign, match=field):
        make_campaign(**kw)


def test_bad_objective_spec_is_named(make_campaign) -> None:
    for spec, field in [("safty", "'safty'"), ("uub(bond=3)", "'bond'"),
                        ("nope.mod:thing", "cannot be imported"),
                        ("uub(bound=nan)", "finite numbers"),
                        # a bound that can never hold (the search reported +inf: vacuous)
                        # and a settle time before the run (read as 0) ran as given
                        ("uub(bound=-1)", "bound \\(m/s\\) must be > 0"),
                        ("uub(bound=0)", "bound \\(m/s\\) must be > 0"),
                        ("uub(bound=5,t_settle=-5)", "t_settle \\(s\\) >= 0")]:
        with pytest.raises(InvalidCampaign, match=field):
            run_campaign(make_campaign(spec, budget=5))


def test_ledger_gives_back_the_parts_it_recorded(tmp_path: Path) -> None:
    ledger = Ledger(tmp_path / "ledger.sqlite")
    outcomes = {0: Outcome(robustness=-0.25, parts=(0.5, -0.25, float("inf"))),
                1: Outcome(robustness=1.0, parts=(1.0, 2.0)),
                2: Outcome(robustness=float("nan"), status="error", error="boom")}
    for sim, out in outcomes.items():
        ledger.record(0, sim, f"[{sim}]", out)
    back = ledger.sims(0)
    assert {s: p for s, (p, _) in back.items()} == {s: f"[{s}]" for s in outcomes}
    for sim, out in outcomes.items():
        got = back[sim][1]
        assert got.parts == out.parts and got.status == out.status and got.error == out.error
        assert got.robustness == out.robustness or (got.robustness != got.robustness
                                                    and out.robustness != out.robustness)
    ledger.close()
