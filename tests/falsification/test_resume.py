"""A campaign killed with SIGKILL and resumed ends with the uninterrupted result, losing nothing
and redoing no finished simulation."""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _falsification_support import ROOT, subprocess_env


def _cmd(box_file: Path, out: Path, objective: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", "falsification", "--controller", "edsr", "--space",
            str(box_file), "--objective", objective, "--optimizer", "cmaes", "--budget", "60",
            "--runs", "5", "--seed", "3", "--out", str(out), "--json", *extra]


def _committed(out: Path) -> list[tuple[int, int, str]]:
    with sqlite3.connect(out / "ledger.sqlite") as db:
        return db.execute("SELECT run, sim, point FROM sims ORDER BY run, sim").fetchall()


def _comparable(data: dict) -> dict:
    data = dict(data)
    for key in ("wall_s", "out", "objective"):
        data.pop(key)
    data["counterexamples"] = [Path(p).name for p in data["counterexamples"]]
    for run in data["runs_detail"]:
        run["counterexample"] = run["counterexample"] and Path(run["counterexample"]).name
    return data


@pytest.mark.parametrize("workers", ["1", "2"])
def test_sigkill_then_resume_matches_uninterrupted(box_file: Path, tmp_path: Path,
                                                   workers: str) -> None:
    env = subprocess_env()
    ref = subprocess.run(_cmd(box_file, tmp_path / "ref", "falsification.synthetic:ball("
                              "radius=0.06)", "--workers", workers),
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert ref.returncode in (0, 1), ref.stderr
    reference = json.loads(ref.stdout)
    assert 0 < reference["falsified_runs"] < 5  # some runs falsify, some spend the budget

    log = tmp_path / "evals.log"
    spec = f"falsification.synthetic:ball(radius=0.06,delay_s=0.02,log={log})"
    out = tmp_path / "killed"
    proc = subprocess.Popen(_cmd(box_file, out, spec, "--workers", workers),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                            cwd=ROOT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        time.sleep(0.05)
        try:
            if (out / "ledger.sqlite").exists() and len(_committed(out)) >= 60:
                break
        except sqlite3.OperationalError:  # the schema is being created
            continue
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    before = _committed(out)
    assert 60 <= len(before) < reference["sims_total"]  # killed mid-campaign
    log.rename(tmp_path / "evals.before-kill.log")  # from here on the log is the resume's

    res = subprocess.run([sys.executable, "-m", "falsification", "--out", str(out), "--resume",
                          "--json", "--workers", workers],
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert res.returncode == ref.returncode, res.stderr
    resumed = json.loads(res.stdout)
    assert _comparable(resumed) == _comparable(reference)
    assert all(Path(p).is_file() for p in resumed["counterexamples"])

    after = _committed(out)
    assert set(before) <= set(after)  # nothing lost
    assert len(after) == reference["sims_total"]
    evaluated_again = {line.split(" ", 1)[1] for line in log.read_text().splitlines()}
    finished = {repr(tuple(json.loads(p))) for _, _, p in before}
    assert not evaluated_again & finished  # no finished simulation was redone
