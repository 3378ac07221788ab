"""A SIGTERM while a counterexample is being recorded leaves no file under its name that is not
the whole counterexample, and ``--resume`` records it again, whole.

The recorder catches SIGTERM while it records, ends the run early (termination "stopped"),
finishes the file and re-delivers the signal, which kills the process before the sink's
clean-up runs: the sink recorded under the counterexample's name, so a safe 0.1 s prefix
whose metadata claimed robustness -2.84 was left as ``cx_baseline_<hash>.mcap`` (with its JSON
record), and the ledger had no counterexample row (until 2026-12-24).
"""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
from _falsification_support import ROOT, subprocess_env

from falsification.objectives import simulator_available

pytestmark = pytest.mark.skipif(not simulator_available(),
                                reason="edsr.simulator / edsr.run_margins not available")

#: Runs ``python -m edsr ARGS`` with a SIGTERM sent to itself at the first chunk a recorder
#: writes: only the sink records, so it arrives while the counterexample is being recorded
#: (deterministically, where a test polling for a ``cx_*`` file raced the recording).
_TERM_WHILE_RECORDING = """
import os, runpy, signal, sys
from edsr.runfile import writer

original = writer.McapRecorder.progress

def progress(self, k_done, window):
    if not self.stop_requested():
        os.kill(os.getpid(), signal.SIGTERM)
    original(self, k_done, window)

writer.McapRecorder.progress = progress
sys.argv = ["edsr", *sys.argv[1:]]
runpy.run_module("edsr", run_name="__main__")
"""

CAMPAIGN = ["falsify", "safe", "--controller", "baseline", "--budget", "50", "--runs", "1",
            "--seed", "5"]


def _counterexample_files(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir()
                  if p.name.startswith("cx_") and p.suffix in (".mcap", ".json"))


def _temporaries(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.endswith(".tmp"))


def _killed_while_recording(script: str, sig: signal.Signals, out: Path,
                            env: dict[str, str]) -> None:
    """Run :data:`CAMPAIGN` into ``out`` under ``script``, which sends ``sig`` while the first
    counterexample is recorded: the process dies of it and publishes no counterexample file."""
    killed = subprocess.run([sys.executable, "-c", script, *CAMPAIGN, "--out", str(out)],
                            capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert killed.returncode == -sig, killed.stderr
    assert _counterexample_files(out) == []   # no cx_*.mcap / cx_*.json


def _resumed(out: Path, env: dict[str, str]) -> Path:
    """``edsr falsify --out out --resume``, beside a temporary not of the campaign's: it
    records the counterexample whole (its .mcap and .json the only cx_* files), removes the
    campaign's temporaries and leaves the other one. Returns the counterexample's .mcap."""
    (out / "notes.txt.0123abcd.tmp").write_text("not the campaign's")
    res = subprocess.run([sys.executable, "-m", "edsr", "falsify", "--out", str(out),
                          "--resume", "--json"],
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert res.returncode == 1, res.stderr
    [path] = json.loads(res.stdout)["counterexamples"]
    mcap = Path(path)
    assert _counterexample_files(out) == sorted([mcap.name, mcap.with_suffix(".json").name])
    # the next campaign in DIR, which holds DIR/.lock, removes the killed one's temporaries
    # (no other campaign can be writing them); a temporary of a name not the campaign's is
    # left alone
    assert _temporaries(out) == ["notes.txt.0123abcd.tmp"]
    return mcap


def _ledger_counterexamples(out: Path) -> list[tuple[int, int, str]]:
    with sqlite3.connect(out / "ledger.sqlite") as db:
        return db.execute("SELECT run, sim, path FROM counterexamples").fetchall()


@pytest.mark.slow
def test_sigterm_while_a_counterexample_is_recorded_leaves_no_prefix(tmp_path: Path) -> None:
    env = subprocess_env()
    out = tmp_path / "c"
    _killed_while_recording(_TERM_WHILE_RECORDING, signal.SIGTERM, out, env)
    assert _ledger_counterexamples(out) == []
    # the killed recording's temporary stays (SIGTERM's default action runs no clean-up) ...
    assert _temporaries(out), sorted(p.name for p in out.iterdir())
    mcap = _resumed(out, env)   # ... until the next campaign in DIR removes it
    assert [Path(p).name for _, _, p in _ledger_counterexamples(out)] == [mcap.name]
    record = json.loads(mcap.with_suffix(".json").read_text())
    assert record["robustness"] < 0

    replay = subprocess.run([sys.executable, "-m", "edsr", "replay", str(mcap), "--json"],
                            capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert replay.returncode in (0, 1), replay.stderr
    report = json.loads(replay.stdout)
    assert report["reproduced"] and report["complete_file"] and report["prefix"] is False, report
    assert report["recorded_termination"] != "stopped"


def test_a_recording_stopped_by_a_handler_that_returns_is_no_counterexample(
        tmp_path: Path, paper, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A SIGTERM handler that returns (an embedding program's): the recorder finishes the run
    as "stopped" and returns it; the sink publishes no prefix and interrupts the campaign."""
    from edsr.runfile import writer
    from falsification.sinks import McapSink

    original = writer.McapRecorder.progress

    def progress(self, k_done, window):  # type: ignore[no-untyped-def]
        if not self.stop_requested():
            signal.raise_signal(signal.SIGTERM)
        original(self, k_done, window)

    monkeypatch.setattr(writer.McapRecorder, "progress", progress)
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: None)
    try:
        with pytest.raises(KeyboardInterrupt):
            McapSink(tmp_path).write({"eta_A": 1.0}, paper, "baseline", 0, -2.84)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert list(tmp_path.iterdir()) == []


#: As :data:`_TERM_WHILE_RECORDING`, with a SIGKILL (the OOM killer, ``kill -9``, a batch
#: system's time limit): nothing runs after it, so the recorder's own temporary inside the
#: sink's is left too.
_KILL_WHILE_RECORDING = _TERM_WHILE_RECORDING.replace("signal.SIGTERM", "signal.SIGKILL")


@pytest.mark.slow
def test_sigkill_while_recording_leaves_temporaries_the_next_campaign_removes(
        tmp_path: Path) -> None:
    """A SIGKILL while a counterexample is recorded leaves the sink's temporary
    ``cx_*.mcap.XXXXXXXX.tmp`` and, inside it, the recorder's ``cx_*.mcap.XXXXXXXX.tmp.
    YYYYYYYY.tmp`` (McapRecorder writes PATH.YYYYYYYY.tmp for its PATH). The next campaign in
    DIR removes both, as docs/FALSIFICATION.md says: until 2026-12-25 the second name did not
    match the clean-up's pattern and stayed after every ``--resume``."""
    env = subprocess_env()
    out = tmp_path / "c"
    _killed_while_recording(_KILL_WHILE_RECORDING, signal.SIGKILL, out, env)
    left = _temporaries(out)
    assert any(name.count(".tmp") == 2 for name in left), left   # the recorder's, nested
    _resumed(out, env)
