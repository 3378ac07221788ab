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


def _falsify_on(cluster, box_file: Path, log: Path, out: Path, grace_s: str, *extra: str):
    """``falsify`` in a child process on ``cluster``, 10 simulations of 0.2 s each, writing
    each evaluated point to ``log``; returns the Popen."""
    import subprocess
    import sys

    from _falsification_support import ROOT, subprocess_env

    env = {**subprocess_env(), "EDSR_NO_WORKER_GRACE_S": grace_s}
    return subprocess.Popen(
        [sys.executable, "-m", "falsification", "paper", "--controller", "edsr", "--space",
         str(box_file), "--objective",
         f"falsification.synthetic:ball(radius=0.01,delay_s=0.2,log={log})",
         "--optimizer", "random", "--budget", "10", "--executor", cluster.scheduler_address,
         "--out", str(out), "--json", *extra],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_lines(log: Path, n: int, proc) -> None:  # type: ignore[no-untyped-def]
    import time

    while not log.exists() or len(log.read_text().splitlines()) < n:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)


def _finish(proc, timeout_s: float = 120.0):  # type: ignore[no-untyped-def]
    """``proc``'s (rc, stdout, stderr); a campaign still waiting after ``timeout_s`` is killed
    and the test fails (before 2026-12-25 it waited for ever)."""
    import subprocess

    try:
        stdout, stderr = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, stderr = proc.communicate()
        pytest.fail(f"the campaign was still waiting after {timeout_s} s:\n{stderr[-600:]}")
    return proc.returncode, stdout, stderr


def _reference(make_campaign):  # type: ignore[no-untyped-def]
    return run_campaign(make_campaign("falsification.synthetic:ball(radius=0.01)",
                                      budget=10)).run_results[0]


def test_a_dask_cluster_without_workers_for_the_grace_period_stops_the_campaign(
        tmp_path: Path, box_file: Path, make_campaign) -> None:
    """A cluster that lost every worker (its nannies gave up after ~9 crashes, helper 73's
    probe) left the campaign waiting in as_completed for ever, the progress line repeating
    the same count: a CI job hung to its limit. After NO_WORKER_GRACE_S without a worker
    (2 s here) it stops: exit 3, one line naming the cause, the time and the fix, the
    finished simulations in the ledger; --resume on a cluster with workers again ends the
    campaign as an uninterrupted run would."""
    import json

    distributed = pytest.importorskip("distributed")
    from falsification.ledger import Ledger

    log, out = tmp_path / "evaluated", tmp_path / "out"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=":0") as cluster:
        proc = _falsify_on(cluster, box_file, log, out, "2")
        _wait_for_lines(log, 3, proc)
        cluster.scale(0)
        rc, stdout, stderr = _finish(proc)
        assert rc == 3, stderr
        error = json.loads(stdout)["error"]
        assert error["code"] == 3 and error["field"] == "--executor"
        said = [line for line in stderr.splitlines() if "no worker" in line]
        assert len(said) == 1 and "--resume" in said[0] and " s" in said[0], stderr
        assert "internal error" not in stderr and "Traceback" not in stderr
        ledger = Ledger(out / "ledger.sqlite")
        try:
            kept = ledger.count()
        finally:
            ledger.close()
        assert kept >= 3
        cluster.scale(1)
        cluster.wait_for_workers(1)
        rc, stdout, stderr = _finish(_falsify_on(cluster, box_file, log, out, "2",
                                                 "--resume"))
    assert rc == 0, stderr
    run, ref = json.loads(stdout)["runs_detail"][0], _reference(make_campaign)
    assert (run["sims"], run["best_robustness"], run["best_point"]) == (
        ref.sims, ref.best_robustness, ref.best_point)


def test_a_dask_cluster_whose_workers_come_back_within_the_grace_period_goes_on(
        tmp_path: Path, box_file: Path, make_campaign) -> None:
    """No worker for a moment (a worker restarted) is not a lost cluster: the campaign waits
    and ends as an uninterrupted run would."""
    import json
    import time

    distributed = pytest.importorskip("distributed")

    log, out = tmp_path / "evaluated", tmp_path / "out"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=":0") as cluster, \
            distributed.Client(cluster, set_as_default=False) as client:
        proc = _falsify_on(cluster, box_file, log, out, "60")
        _wait_for_lines(log, 3, proc)
        cluster.scale(0)
        while client.nthreads():
            time.sleep(0.05)
        time.sleep(3)  # several of the campaign's looks at the cluster see no worker
        cluster.scale(1)
        rc, stdout, stderr = _finish(proc)
    assert rc == 0, stderr
    run, ref = json.loads(stdout)["runs_detail"][0], _reference(make_campaign)
    assert (run["sims"], run["best_robustness"], run["best_point"]) == (
        ref.sims, ref.best_robustness, ref.best_point)


def test_a_worker_count_back_within_the_grace_stops_nothing_and_none_for_longer_stops() -> None:
    from falsification.errors import ClusterLost
    from falsification.executors import WorkerWatch

    workers, now = [1], [0.0]
    watch = WorkerWatch(lambda: workers[0], grace_s=60.0, clock=lambda: now[0], where="c")
    for t, n in [(10.0, 1), (69.0, 0), (69.5, 2), (129.0, 0)]:  # none from 10 s to 69.5 s
        workers[0], now[0] = n, t
        watch.poll()
        watch.check()
    now[0] = 130.0
    with pytest.raises(ClusterLost, match=r"no worker for 60\.5 s") as info:
        watch.check()
    assert info.value.seconds == 60.5

    def unanswered() -> int:
        raise OSError("the scheduler is gone")

    watch = WorkerWatch(unanswered, grace_s=5.0, clock=lambda: now[0], where="c")
    now[0] = 136.0
    watch.poll()
    with pytest.raises(ClusterLost, match=r"no worker for 6\.0 s .*scheduler does not answer"):
        watch.check()


def test_evaluate_all_stops_waiting_when_the_cluster_is_lost() -> None:
    """The first wait and a retry's wait both end in ClusterLost (not a task recorded
    "worker died twice"); what finished before is handed to on_done."""
    from concurrent.futures import Executor, Future

    from falsification.errors import ClusterLost
    from falsification.executors import Outcome, evaluate_all

    class Lost(Executor):
        def __init__(self, answered: int, crashed: int) -> None:
            self.answered, self.crashed = answered, crashed

        def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
            fut: Future[Outcome] = Future()
            if self.answered:
                self.answered -= 1
                fut.set_result(Outcome(robustness=1.0))
            elif self.crashed:
                self.crashed -= 1
                fut.set_exception(OSError("worker lost"))
            return fut   # the rest never finish: no worker

        def check_cluster(self) -> None:
            raise ClusterLost("no worker", seconds=61.0)

    tasks = [(None, (0.0,), 0)] * 3
    for answered, crashed in [(1, 0), (2, 1)]:
        done: list[int] = []
        with pytest.raises(ClusterLost):
            evaluate_all(Lost(answered, crashed), tasks, lambda i, out, d=done: d.append(i))
        assert sorted(done) == list(range(answered))


@pytest.mark.parametrize("address", ["foo://host:8786", "tcp://host", "tcp://host:port",
                                     "inproc://192.0.2.2/8889/1"])
def test_a_malformed_executor_address_is_bad_input(tmp_path: Path, address: str) -> None:
    """An unknown scheme, no port, a port that is not a number, or another process's
    in-process address: distributed raised ValueError from Client(), which was "internal
    error: ValueError: ...", exit 3, after a 20 s wait for the half-made client to close."""
    import json

    pytest.importorskip("distributed")
    from click.testing import CliRunner

    from falsification.cli import falsify

    res = CliRunner().invoke(falsify, ["--controller", "baseline", "--executor", address,
                                       "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 2, res.output
    error = json.loads(res.stdout)["error"]
    assert error["field"] == "--executor" and address in error["message"]
    assert "internal error" not in res.output
    assert not (tmp_path / "o").exists()
