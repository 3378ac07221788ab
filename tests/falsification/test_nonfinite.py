"""Non-finite robustness: -inf is the most falsifying value, NaN a failed simulation (never a
pass), +inf a pass; all three round-trip through the ledger exactly; a campaign whose
simulations failed says so, and exits 3 when every one failed."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from falsification.campaign import rank, run_campaign
from falsification.cli import falsify
from falsification.executors import Outcome
from falsification.ledger import Ledger


def step(value: str, above: float) -> str:
    return f"falsification.synthetic:step(value={value},above={above})"


def test_rank_orders_minus_inf_first_and_nan_last() -> None:
    values = [math.nan, 1.0, math.inf, -math.inf, -2.0, 0.0]
    ordered = sorted(values, key=rank)
    assert ordered[:5] == [-math.inf, -2.0, 0.0, 1.0, math.inf] and math.isnan(ordered[5])


@pytest.mark.parametrize("value", [-math.inf, math.inf, math.nan, 1e308, -5e-324, 0.1])
def test_ledger_round_trips_every_float_exactly(value: float, tmp_path: Path) -> None:
    ledger = Ledger(tmp_path / "ledger.sqlite")
    ledger.record(0, 0, "[0.5]", Outcome(robustness=value))
    ledger.close()
    (_, got), = Ledger(tmp_path / "ledger.sqlite").sims(0).values()
    if math.isnan(value):
        assert math.isnan(got.robustness)
    else:
        assert got.robustness == value  # (sqlite keeps no sign of zero: -0.0 == 0.0 anyway)


def test_minus_inf_falsifies_at_once(make_campaign) -> None:  # type: ignore[no-untyped-def]
    res = run_campaign(make_campaign(step("-inf", 0.0), budget=20, runs=2))
    assert res.falsified_runs == 2 and res.best_robustness == -math.inf
    assert all(r.sims_to_falsify == 1 for r in res.run_results)
    assert res.failed_sims == 0


@pytest.mark.parametrize("value", ["0.0", "-0.0"])
def test_robustness_exactly_zero_does_not_falsify(make_campaign, value: str) -> None:  # type: ignore[no-untyped-def]
    """A value falsifies when ``robustness < 0`` (rank's docstring; b >= 0 is safe): a run
    whose every simulation gives exactly 0 runs its whole budget and finds nothing. A ``<= 0``
    where the evaluator stops its run, or where the run picks its first counterexample
    (helper 98's plants), passed every test here; the least negative float falsifies at
    once."""
    res = run_campaign(make_campaign(step(value, 0.0), budget=20, runs=2))
    assert res.falsified_runs == 0 and res.falsification_rate == 0.0
    assert res.sims_mean is None and res.counterexamples == ()
    assert [(r.sims, r.falsified, r.sims_to_falsify) for r in res.run_results] == [
        (20, False, None)] * 2
    assert res.best_robustness == 0.0 and res.failed_sims == 0
    res = run_campaign(make_campaign(step("-5e-324", 0.0), budget=20, runs=2))
    assert res.falsified_runs == 2
    assert [(r.sims, r.sims_to_falsify) for r in res.run_results] == [(1, 1)] * 2


def test_minus_inf_region_is_found_and_is_the_best(make_campaign) -> None:  # type: ignore[no-untyped-def]
    res = run_campaign(make_campaign(step("-inf", 0.8), budget=200, runs=3))
    assert res.falsified_runs == 3 and res.best_robustness == -math.inf


def test_nan_is_a_failed_simulation_never_a_pass(make_campaign) -> None:  # type: ignore[no-untyped-def]
    res = run_campaign(make_campaign(step("nan", 0.5), budget=40, runs=1))
    (run,) = res.run_results
    assert res.falsified_runs == 0 and run.sims == 40
    assert 0 < res.failed_sims < 40  # the points with u0 >= 0.5
    assert 1.0 <= res.best_robustness < 1.5  # the best is a number, never the NaN
    assert res.first_error is not None and "nan" in res.first_error


def test_plus_inf_is_a_pass(make_campaign) -> None:  # type: ignore[no-untyped-def]
    res = run_campaign(make_campaign(step("inf", 0.0), budget=10, runs=1))
    assert res.falsified_runs == 0 and res.failed_sims == 0
    assert res.best_robustness == math.inf


@pytest.mark.parametrize(("value", "above"), [("-inf", 0.9), ("nan", 0.5), ("inf", 0.3)])
def test_resume_replays_non_finite_values_to_the_same_result(
        value: str, above: float, make_campaign, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    c = make_campaign(step(value, above), budget=60, runs=3, optimizer="cmaes")
    first = run_campaign(c, ledger=Ledger(tmp_path / "ledger.sqlite"))
    ledger = Ledger(tmp_path / "ledger.sqlite")
    n = ledger.count()
    again = run_campaign(c, ledger=ledger)
    assert ledger.count() == n  # nothing re-simulated
    assert again.sims_total == first.sims_total
    assert again.falsified_runs == first.falsified_runs
    assert again.failed_sims == first.failed_sims
    assert rank(again.best_robustness) == rank(first.best_robustness)


def _cli(box_file: Path, out: Path, objective: str, *extra: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(falsify, ["--controller", "edsr", "--space", str(box_file),
                                        "--objective", objective, "--optimizer", "random",
                                        "--out", str(out), "--json", *extra])


def test_cli_exit_3_when_every_simulation_failed(box_file: Path, tmp_path: Path) -> None:
    res = _cli(box_file, tmp_path / "o", step("nan", 0.0), "--budget", "7", "--runs", "2")
    assert res.exit_code == 3, res.stderr
    data = json.loads(res.stdout)
    assert data["failed_sims"] == data["sims_total"] == 14
    assert data["falsified_runs"] == 0 and data["best_robustness"] is None
    assert "every simulation failed (14 of 14)" in res.stderr


def test_cli_warns_when_some_simulations_failed(box_file: Path, tmp_path: Path) -> None:
    res = _cli(box_file, tmp_path / "o", step("nan", 0.5), "--budget", "20")
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    assert 0 < data["failed_sims"] < data["sims_total"]
    assert f"warning: {data['failed_sims']} of 20 simulations failed" in res.stderr


def test_cli_minus_inf_exits_1(box_file: Path, tmp_path: Path) -> None:
    res = _cli(box_file, tmp_path / "o", step("-inf", 0.0), "--budget", "5")
    assert res.exit_code == 1, res.stderr
    assert json.loads(res.stdout)["falsified_runs"] == 1
    assert "best robustness -inf" in res.stderr
    # the counterexample record is JSON (it held -Infinity, which a strict parser refuses):
    # null, the only non-finite value a counterexample can have being -inf
    (record,) = (tmp_path / "o").glob("cx_*.json")

    def refuse(constant: str) -> float:
        raise ValueError(f"{constant} is not JSON")

    assert json.loads(record.read_text(), parse_constant=refuse)["robustness"] is None


def test_space_whose_every_scenario_is_invalid_exits_3(tmp_path: Path) -> None:
    """Ts continuous (step = 0): every point but the grid's gives an invalid scenario."""
    space = tmp_path / "ts.toml"
    space.write_text('overrides = ["sim.ts_s={ts_s}"]\n[dims.ts_s]\nlow = 0.05\nhigh = 0.2\n'
                     "step = 0\n")
    res = CliRunner().invoke(falsify, ["--controller", "edsr", "--space", str(space),
                                       "--optimizer", "random", "--budget", "10",
                                       "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 3, res.stderr
    data = json.loads(res.stdout)
    assert data["failed_sims"] == data["sims_total"] == 10
    assert "every simulation failed" in res.stderr and "inner_dt_s must divide" in res.stderr
