"""The falsification benchmark still runs and has its documented shape (figures are printed by
`python -m benchmarks.falsification`, never asserted)."""

from __future__ import annotations

import json
import math

import pytest

from benchmarks.falsification import PROBLEMS, _seeds, _versus, main, pooled, run_all
from falsification.optimizers import DEFAULT_OPTIMIZER


def test_quick_run_has_the_documented_shape() -> None:
    out = run_all(quick=True)
    assert out["default_optimizer"] == DEFAULT_OPTIMIZER
    assert len(out["problems"]) == 2
    for p in out["problems"]:
        assert {"name", "dimension", "random_fr", "results"} <= set(p)
        assert set(p["results"]) == {"random", DEFAULT_OPTIMIZER}
        for r in p["results"].values():
            assert set(r) == {"fr", "mean_sims", "median_sims", "best"}
            assert 0.0 <= r["fr"] <= 1.0
            assert (r["mean_sims"] is None) == (r["fr"] == 0.0)
        assert p["random_fr"] == p["results"]["random"]["fr"]


def test_problem_set_covers_what_the_issue_asks() -> None:
    assert len(PROBLEMS) >= 6
    assert {p.controller for p in PROBLEMS} >= {"edsr", "baseline"}
    assert any(p.spec for p in PROBLEMS)
    assert max(len(p.space()["dims"]) for p in PROBLEMS) >= 10


def test_cli_prints_one_json_object(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["--json", "--quick", "--problems", PROBLEMS[1].name, "--optimizers",
                 "random"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in data["problems"]] == [PROBLEMS[1].name]


def test_seeds_pool_every_run() -> None:
    """Known answers: two seeds' cells pooled run by run (not a mean of means)."""
    a = {"fr": 0.5, "mean_sims": 3.0, "median_sims": 3.0, "best": -1.0, "sims_total": 20,
         "sims_to_falsify": [2, 4, None, None]}
    b = {"fr": 0.25, "mean_sims": 30.0, "median_sims": 30.0, "best": -2.0, "sims_total": 50,
         "sims_to_falsify": [30, None, None, None]}
    p = pooled([a, b])
    assert p["fr"] == 3 / 8 and p["mean_sims"] == 12.0 and p["median_sims"] == 4
    assert p["best"] == -2.0 and p["sims_total"] == 70
    none = pooled([dict(a, sims_to_falsify=[None, None], best=None)])
    assert none["fr"] == 0.0 and none["mean_sims"] is None and none["best"] is None
    # a cell whose best is -inf (a counterexample at -inf) was dropped: measure() had already
    # made it None, so the pooled best was the other cell's -0.3
    from benchmarks.falsification import Problem, measure
    from falsification.spaces import get_space

    minus_inf = Problem(name="minus_inf", description="", controller="edsr", scenario="paper",
                        space=lambda: get_space("eq30").to_dict(),
                        objective="falsification.synthetic:step(value=-inf,above=0.5)")
    cell = measure(minus_inf, "random", budget=20, runs=2, seed=0)
    assert cell["best"] == -math.inf
    assert pooled([cell, dict(b, best=-0.3)])["best"] == -math.inf
    assert pooled([dict(a, best=math.nan), dict(b, best=-0.3)])["best"] == -0.3  # NaN last


def test_the_json_output_is_json_with_an_infinite_best(capsys, monkeypatch) -> None:
    """-inf and NaN are written as null (json.dumps wrote -Infinity, NaN: no JSON)."""
    import benchmarks.falsification as bench

    fake = {"problems": [{"name": "p", "results": {"random": {"best": -math.inf}}}],
            "default_optimizer": "bandit_gp", "nan": math.nan}
    monkeypatch.setattr(bench, "run_all", lambda **_k: fake)
    assert main(["--json", "--quick"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["problems"][0]["results"]["random"]["best"] is None and out["nan"] is None


def test_the_target_where_random_falsified_nothing() -> None:
    hit = {"fr": 1.0, "mean_sims": 9.0}
    assert _versus(hit, {"fr": 0.0, "mean_sims": None})["target_met"]
    assert not _versus({"fr": 0.0, "mean_sims": None}, {"fr": 0.0, "mean_sims": None})[
        "target_met"]
    assert not _versus(hit, {"fr": 1.0, "mean_sims": 20.0})["target_met"]  # 0.45 > 1/3
    assert _versus(hit, {"fr": 1.0, "mean_sims": 27.0})["target_met"]


def test_seed_lists_parse_or_exit_2(capsys) -> None:  # type: ignore[no-untyped-def]
    assert _seeds("0-3") == [0, 1, 2, 3] and _seeds("0,5,7") == [0, 5, 7]
    assert _seeds("1-2,9") == [1, 2, 9]
    for bad in ("", "a", "3-1", "-1", "1,1"):
        with pytest.raises(ValueError):
            _seeds(bad)
    with pytest.raises(SystemExit) as exc:
        main(["--seeds", "3-1"])
    assert exc.value.code == 2 and "--seeds '3-1'" in capsys.readouterr().err


def test_quick_run_over_seeds_has_by_seed_figures() -> None:
    out = run_all(quick=True, problems=[PROBLEMS[1].name], seeds=[0, 1])
    assert out["seeds"] == [0, 1]
    (p,) = out["problems"]
    for r in p["results"].values():
        assert set(r["by_seed"]) == {"0", "1"}
        assert set(r) == {"fr", "mean_sims", "median_sims", "best", "by_seed"}
    assert 0 <= p["default_vs_random"]["seeds_met"] <= 2


@pytest.mark.parametrize(("argv", "needle"), [
    (["--problems", "nosuch"], "--problems 'nosuch' is unknown"),  # ran nothing, exit 0
    (["--optimizers", "nosuch"], "--optimizers 'nosuch' is unknown"),  # a traceback
    (["--runs", "0"], "--runs must be >= 1"),  # silently the default 10
    (["--seed", "-1"], "--seed must be >= 0"),  # a traceback
    (["--workers", "0"], "--workers must be >= 1"),  # silently serial
    (["--workers", "100000"], "per CPU of this machine"),
])
def test_bad_arguments_exit_2_before_any_run(argv: list[str], needle: str,
                                             capsys) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SystemExit) as exc:
        main(["--quick", *argv])
    assert exc.value.code == 2 and needle in capsys.readouterr().err


def test_hdv_oracle_runs_and_counts_every_simulation(capsys) -> None:  # type: ignore[no-untyped-def]
    from benchmarks.hdv_oracle import main as oracle_main
    from benchmarks.hdv_oracle import oracle_run

    # seed 0 run 4 falsifies in its first bisection, at the 7th simulation (6 uniform points
    # before it count); a budget of 6 stops just before it
    assert oracle_run(0, 4, width=0.02, rebisect=False) == 7
    assert oracle_run(0, 4, width=0.02, rebisect=False, budget=6) is None
    assert oracle_main(["--json", "--seeds", "0", "--runs", "1", "--rebisect"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) >= {"fr", "mean_sims", "median_sims", "sims_to_falsify"}
    assert len(data["sims_to_falsify"]) == 1 and data["rebisect"] is True


@pytest.mark.parametrize(("argv", "needle"), [
    # a plug-in optimizer that cannot be imported: a traceback and exit 1 (a "finding")
    (["--optimizers", "nosuch.module:Opt"], "--optimizers 'nosuch.module:Opt'"),
    # empty lists ran the defaults (without --quick: the whole benchmark) with exit 0
    (["--problems", ""], "--problems ''"),
    (["--optimizers", ""], "--optimizers ''"),
    (["--seeds", ""], "--seeds ''"),
])
def test_more_bad_arguments_exit_2_with_one_line(argv: list[str], needle: str, capsys,
                                                 monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import benchmarks.falsification as bench

    def no_run(**_k):  # type: ignore[no-untyped-def]
        raise AssertionError("ran the benchmark")

    monkeypatch.setattr(bench, "run_all", no_run)
    with pytest.raises(SystemExit) as exc:
        main(["--quick", "--json", *argv])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and needle in err and "Traceback" not in err


def test_hdv_oracle_refuses_workers_above_the_machine_limit(capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """--workers 500 started a pool of 500 processes (the benchmark refuses it, exit 2)."""
    import benchmarks.hdv_oracle as oracle

    def no_run(_job):  # type: ignore[no-untyped-def]
        raise AssertionError("ran the study")

    monkeypatch.setattr(oracle, "_job", no_run)
    monkeypatch.setattr(oracle, "ProcessPoolExecutor", no_run)
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    for argv, needle in ((["--workers", "500"], "--workers 500"),
                         (["--runs", "0"], "--runs must be >= 1, got 0"),
                         (["--width", "nan"], "--width must be in (0, 1], got nan")):
        with pytest.raises(SystemExit) as exc:
            oracle.main(["--json", *argv])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and needle in err, (argv, err)
