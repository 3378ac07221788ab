"""Same seed, same campaign result: serially, in a process pool and on dask; dead workers."""

from __future__ import annotations

from pathlib import Path

import pytest

from falsification.campaign import run_campaign
from falsification.errors import InvalidCampaign
from falsification.executors import ResilientProcessPool, SerialExecutor, open_executor

CASES = [("cmaes", 120), ("de", 100), ("nelder_mead", 80)]


def _results(make_campaign, executor, workers: int) -> list:
    out = []
    for optimizer, budget in CASES:
        c = make_campaign("falsification.synthetic:ball(radius=0.1)", optimizer=optimizer,
                          budget=budget, runs=3, seed=7)
        out.append(run_campaign(c, executor=executor, workers=workers))
    return out


@pytest.fixture(scope="module")
def serial_results(box_file, paper):  # type: ignore[no-untyped-def]
    from falsification.campaign import Campaign
    from falsification.spaces import load_space_file

    def make(objective, **kw):  # type: ignore[no-untyped-def]
        return Campaign(scenario=paper, space=load_space_file(box_file).bind(paper),
                        controller="edsr", objective=objective, **kw)

    return _results(make, SerialExecutor(), 1)


def test_process_pool_matches_serial(make_campaign, serial_results) -> None:
    with open_executor(workers=2) as ex:
        assert isinstance(ex, ResilientProcessPool)
        assert _results(make_campaign, ex, 2) == serial_results


def test_dask_matches_serial(make_campaign, serial_results, monkeypatch) -> None:
    distributed = pytest.importorskip("distributed")
    from _falsification_support import ROOT

    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # spawned dask workers import the checkout
    # ":0", a free port: with None the scheduler's HTTP server still asks for 8787, and when
    # another cluster holds it distributed's warning (an error under our filterwarnings)
    # stops the cluster (seen with a dask cluster running beside the suite)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            open_executor(address=cluster.scheduler_address) as ex:
        assert _results(make_campaign, ex, 2) == serial_results


def test_a_dask_executor_runs_as_many_runs_as_the_cluster_has_threads() -> None:
    """With ``--executor`` (``--workers`` refused beside it, so 1) a campaign drove 2 runs and a
    window of 1: 32 one-second tasks on 4 connected workers took 18.8 s (a probe by helper 42).
    The concurrency is the cluster's worker threads now."""
    distributed = pytest.importorskip("distributed")
    from falsification.executors import executor_slots

    with distributed.LocalCluster(n_workers=2, threads_per_worker=2, processes=False,
                                  dashboard_address=":0") as cluster, \
            open_executor(address=cluster.scheduler_address) as ex:
        assert executor_slots(ex, 1) == 4
    assert executor_slots(SerialExecutor(), 1) == 1
    with open_executor(workers=2) as pool:
        assert executor_slots(pool, 2) == 2


def test_a_worker_that_dies_once_costs_only_a_retry(tmp_path: Path, make_campaign) -> None:
    once = tmp_path / "crashed-once"
    spec = f"falsification.synthetic:crash(above=0.7,once={once},radius=0.1)"
    with open_executor(workers=2) as ex:
        result = run_campaign(make_campaign(spec, optimizer="random", budget=64, runs=2, seed=1),
                              executor=ex, workers=2)
    assert once.exists()  # it did crash a worker
    assert result.failed_sims == 0
    reference = run_campaign(make_campaign("falsification.synthetic:ball(radius=0.1)",
                                           optimizer="random", budget=64, runs=2, seed=1))
    assert result.run_results == reference.run_results


def test_a_task_that_always_kills_its_worker_is_reported(make_campaign) -> None:
    spec = "falsification.synthetic:crash(above=0.9,radius=0.01)"
    with open_executor(workers=2) as ex:
        result = run_campaign(make_campaign(spec, optimizer="random", budget=32, runs=1, seed=3),
                              executor=ex, workers=2)
    reference = run_campaign(make_campaign("falsification.synthetic:ball(radius=0.01)",
                                           optimizer="random", budget=32, runs=1, seed=3))
    run, ref = result.run_results[0], reference.run_results[0]
    assert run.sims == ref.sims == 32
    assert 0 < run.failed_sims < 32  # only the killing tasks fail, the rest are answered
    assert run.best_robustness >= ref.best_robustness


def test_workers_above_four_per_cpu_are_refused_naming_the_limit(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A typo such as --workers 500 would spawn 500 processes of ~190 MB each: exit 2 before
    anything runs or is written; the limit itself is accepted."""
    import json

    from click.testing import CliRunner

    from edsr.workers import MAX_WORKERS_PER_CPU
    from falsification.cli import falsify
    from falsification.executors import check_workers

    monkeypatch.setattr("os.cpu_count", lambda: 2)
    check_workers(2 * MAX_WORKERS_PER_CPU)
    with pytest.raises(InvalidCampaign, match="at most 8") as info:
        check_workers(2 * MAX_WORKERS_PER_CPU + 1)
    assert info.value.field == "--workers"
    res = CliRunner().invoke(falsify, ["--controller", "baseline", "--workers", "500",
                                       "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 2 and json.loads(res.stdout)["error"]["field"] == "--workers"
    assert not (tmp_path / "o").exists()


def test_with_several_runs_in_flight_only_the_killing_tasks_fail(tmp_path: Path,
                                                                 make_campaign) -> None:
    """Runs share one pool: a retry that killed its worker broke the tasks of the other runs'
    threads, and theirs broke it, so healthy points were recorded failed (20 of 33 in a probe
    of 2026-12-24, --workers 2) and --resume kept them. Retries now run in a worker of their
    own: the failed simulations are exactly the points that kill a worker (u0 > 0.9)."""
    import json

    from falsification.ledger import Ledger

    spec = "falsification.synthetic:crash(above=0.9,radius=0,delay_s=0.05)"
    c = make_campaign(spec, optimizer="random", budget=24, runs=4, seed=1)
    ledger = Ledger(tmp_path / "ledger.sqlite")
    try:
        with open_executor(workers=2) as ex:
            result = run_campaign(c, executor=ex, workers=2, ledger=ledger)
        lows, highs = c.space.lows, c.space.highs
        killing = failed = 0
        for run in range(4):
            for _, (key, out) in ledger.sims(run).items():
                u0 = (json.loads(key)[0] - lows[0]) / (highs[0] - lows[0])
                killing += u0 > 0.9
                failed += out.status == "failed"
                assert (out.status == "failed") == (u0 > 0.9), (run, u0, out)
    finally:
        ledger.close()
    assert killing > 0 and result.failed_sims == failed == killing


def test_a_counterexample_interrupted_while_recorded_leaves_no_file(tmp_path: Path,
                                                                    monkeypatch) -> None:
    """A Ctrl-C while the sink re-simulated a counterexample: the recorder ended the run early
    and finished the file under the counterexample's name, a safe prefix whose metadata
    claimed robustness -2.66. The files go; --resume records the run again, whole."""
    import falsification.objectives as objectives
    from edsr.scenario import load_scenario
    from falsification.sinks import McapSink

    def interrupted(path: str, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        Path(path).write_bytes(b"a prefix")
        raise KeyboardInterrupt

    monkeypatch.setattr(objectives, "record_run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        McapSink(tmp_path).write({"eta_A": 1.0}, load_scenario("paper"), "edsr", 0, -2.66)
    assert not list(tmp_path.iterdir())
