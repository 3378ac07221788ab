"""Crash safety: truncation, salvage, SIGKILL, SIGTERM and Ctrl-C while recording."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _recording_support import DRIVABLE_FULL, assert_same_trajectory, invoke, record
from mcap.reader import make_reader

from edsr.errors import RunFileError
from edsr.recording import McapRecorder, load_run, salvage
from edsr.runfile.reader import scan
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

GRID = ("t", "x", "xbar_h", "rho_hat", "gamma", "gamma_hat", "u_applied", "e", "e_dot")
SAMPLES = ("sample_t", "u_s", "phi", "delta", "h", "xi_h", "disturbance", "triggered",
           "solve_s", "e_pre", "e_dot_pre", "min_margin")


def assert_prefix(part: Trajectory, full: Trajectory) -> None:
    n, k = part.t.shape[0], part.sample_t.shape[0]
    assert 0 < n <= full.t.shape[0] and k <= full.sample_t.shape[0]
    for name in GRID:
        assert getattr(part, name).tobytes() == getattr(full, name)[:n].tobytes(), name
    for name in SAMPLES:
        assert getattr(part, name).tobytes() == getattr(full, name)[:k].tobytes(), name
    assert part.reasons == full.reasons[:k] and part.qp_status == full.qp_status[:k]


def test_truncation_at_random_offsets(recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    src, full = recorded
    data = src.read_bytes()
    rng = np.random.default_rng(2024)
    offsets = sorted({0, 1, 7, 8, 9, 40, len(data) - 1, len(data) - 8, len(data) - 9,
                      *rng.integers(0, len(data), 60).tolist()})
    cut, fixed = tmp_path / "cut.mcap", tmp_path / "fixed.mcap"
    recovered_before = -1
    for off in offsets:
        fixed.unlink(missing_ok=True)
        cut.write_bytes(data[:off])
        with pytest.raises(RunFileError, match=r"truncated|not an MCAP") as info:
            load_run(cut)
        if off >= 8:
            assert "last good timestamp" in str(info.value) or "no complete message" in \
                str(info.value)
        try:
            rep = salvage(cut, fixed)
        except RunFileError:
            assert off < 8  # not even the magic bytes survived
            continue
        assert not rep.source_complete
        assert rep.messages >= recovered_before  # more bytes never recover less
        recovered_before = rep.messages
        if not rep.written:   # no sample record survived: nothing to recover, no file
            assert rep.messages == 0 and not fixed.exists()
            continue
        with open(fixed, "rb") as f:  # the repaired file is valid and indexed
            summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == rep.messages
        part = load_run(fixed, allow_partial=True)   # every file written holds a run
        assert_prefix(part.trajectory, full)
        if rep.has_outcome:  # cut inside the summary section: the whole run survived
            assert_same_trajectory(load_run(fixed).trajectory, full)
        else:
            assert not part.complete and part.trajectory.termination == "stopped"
            with pytest.raises(RunFileError, match="holds only part of a run"):
                load_run(fixed)
    assert recovered_before > 0


def test_salvage_cli(recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    src, _ = recorded
    data = src.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    code, out, err = invoke("salvage", str(cut), "-o", str(tmp_path / "fixed.mcap"), "--json")
    assert code == 0, err
    assert out is not None and out["messages"] > 0 and out["last_good_t"] > 0
    code, out, _ = invoke("replay", str(tmp_path / "fixed.mcap"), "--json")
    assert code == 0 and out is not None and out["reproduced"] and out["prefix"]
    code, _, err = invoke("salvage", str(tmp_path / "none.mcap"), "-o", str(tmp_path / "o"))
    assert code == 2 and "does not exist" in err


def test_salvage_with_no_sample_record_writes_nothing(recorded: tuple[Path, Trajectory],
                                                      tmp_path: Path) -> None:
    """A file cut before its first sample record: salvage wrote a ~600-byte MCAP (exit 1)
    that every reader then refused as "not an edsr run file"; now it writes nothing."""
    head = tmp_path / "head.mcap"
    head.write_bytes(recorded[0].read_bytes()[:700])
    fixed = tmp_path / "fixed.mcap"
    code, out, err = invoke("salvage", str(head), "-o", str(fixed), "--json")
    assert code == 1 and out is not None and out["written"] is False and out["messages"] == 0
    assert not fixed.exists() and not list(tmp_path.glob("fixed.mcap.*.tmp"))
    code, _, err = invoke("salvage", str(head), "-o", str(fixed))
    assert code == 1 and "nothing written" in err and not fixed.exists()


def test_salvage_of_an_empty_temporary_says_nothing_was_recorded(tmp_path: Path) -> None:
    """A recording killed before its first chunk leaves the 0-byte ``PATH.XXXXXXXX.tmp`` that
    McapRecorder creates when constructed; salvage called it "not an MCAP file (bad magic
    bytes)" (exit 2), and docs/RUN_FILES.md said there was no .tmp yet. It is a recording of
    which nothing survived: exit 1, nothing written, as for a file cut before its first record."""
    rec = McapRecorder(tmp_path / "k.mcap")
    empty = Path(rec.tmp_path)
    assert empty.stat().st_size == 0
    fixed = tmp_path / "fixed.mcap"
    code, out, err = invoke("salvage", str(empty), "-o", str(fixed), "--json")
    assert code == 1, err
    assert out is not None and out["written"] is False and out["messages"] == 0
    assert out["source_bytes"] == 0 and out["source_complete"] is False
    assert "killed before its first chunk" in str(out["error"])
    code, _, err = invoke("salvage", str(empty), "-o", str(fixed))
    assert code == 1 and "empty" in err and "killed before its first chunk" in err, err
    assert "nothing written" in err and not fixed.exists()
    assert not list(tmp_path.glob("fixed.mcap.*.tmp"))
    rec.close()


#: A run that takes several seconds of wall time: the readable Python kernel (no JIT warm-up
#: whose length varies), at half the paper's integration step.
LONG_RUN = (*DRIVABLE_FULL, "sim.kernel=reference", "sim.inner_dt_s=0.0005")


def _temporaries(path: Path) -> list[Path]:
    """The recorder's temporaries of ``path`` (``NAME.XXXXXXXX.tmp``, edsr.outputs)."""
    return sorted(path.parent.glob(path.name + ".*.tmp"))


def _start_recording(path: Path) -> subprocess.Popen[bytes]:
    args = ["simulate", *(a for s in LONG_RUN for a in ("--set", s)), "--mcap", str(path),
            "--json"]
    code = "import sys; from edsr.cli import main; main(prog_name='edsr')"
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not _temporaries(path):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    time.sleep(1.0)  # inside the simulation (the run takes several seconds)
    assert proc.poll() is None
    return proc


def test_sigkill_mid_run_leaves_a_salvageable_prefix(tmp_path: Path) -> None:
    """Killed 1 s into a run: no file under the final name, and the .tmp written so far holds
    complete chunks that salvage recovers and that replay accepts as a bit-exact prefix."""
    path = tmp_path / "killed.mcap"
    proc = _start_recording(path)
    [tmp] = _temporaries(path)
    deadline = time.monotonic() + 120  # a loaded machine may still be starting the run
    while scan(tmp.read_bytes()).chunks < 1:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.kill()
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert not path.exists()
    with pytest.raises(RunFileError, match="truncated or unfinished"):
        load_run(tmp)
    fixed = tmp_path / "fixed.mcap"
    rep = salvage(tmp, fixed)
    assert rep.chunks >= 1 and rep.messages_by_topic["/replay/record"] >= 1
    assert not rep.source_complete and not rep.has_outcome
    code, out, err = invoke("replay", str(fixed), "--json")
    assert code == 0, err
    assert out is not None and out["reproduced"] and out["bit_exact"] and out["prefix"]
    assert out["complete_file"] is False and out["compared_points"] > 0


def test_sigterm_mid_run_leaves_complete_indexed_file(tmp_path: Path) -> None:
    path = tmp_path / "terminated.mcap"
    proc = _start_recording(path)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    assert proc.returncode == -signal.SIGTERM  # re-delivered once the file was finished
    assert path.exists() and not _temporaries(path)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None and summary.chunk_indexes
    run = load_run(path)
    assert run.complete and run.trajectory.termination == "stopped"
    assert run.trajectory.t_end < 13.0
    # a complete file, but of a prefix of the run: replay says so (complete_file was true)
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 0 and out is not None, err
    assert out["prefix"] and out["complete_file"] is False


class _SignalAt(McapRecorder):
    """A recorder that sends ``sig`` to its own process when the simulator polls it at sample k."""

    def __init__(self, path: Path, sig: int, k: int) -> None:
        super().__init__(path)
        self._sig, self._k, self._polls = sig, k, 0

    def stop_requested(self) -> bool:
        if self._polls == self._k:
            signal.raise_signal(self._sig)
        self._polls += 1
        return super().stop_requested()


def test_sigterm_is_redelivered_to_the_previous_handler(tmp_path: Path) -> None:
    got: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda s, f: got.append(s))
    try:
        sc = load_scenario("paper", DRIVABLE_FULL)
        path = tmp_path / "term.mcap"
        traj = simulate(sc, "edsr", recorder=_SignalAt(path, signal.SIGTERM, 4))
        assert got == [signal.SIGTERM]
        assert traj.termination == "stopped" and traj.steps == 4
        assert_same_trajectory(load_run(path).trajectory, traj)
        code, out, _ = invoke("replay", str(path), "--json")  # a stopped run replays as a prefix
        assert code == 0 and out is not None and out["reproduced"] and out["prefix"]
        assert signal.getsignal(signal.SIGTERM) is not None
        assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, signal.SIG_IGN)
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_keyboard_interrupt_finishes_the_file(tmp_path: Path) -> None:
    sc = load_scenario("paper", DRIVABLE_FULL)
    path = tmp_path / "int.mcap"
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        simulate(sc, "edsr", recorder=_SignalAt(path, signal.SIGINT, 3))
    assert signal.getsignal(signal.SIGINT) is before
    run = load_run(path)
    assert run.trajectory.termination == "stopped" and run.trajectory.steps == 3


def test_temporary_name_until_finished(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    rec = McapRecorder(path)
    assert Path(rec.tmp_path).exists() and not path.exists()
    record_path = tmp_path / "other.mcap"
    record(record_path, "literal")
    rec.close()
    assert not Path(rec.tmp_path).exists() and os.path.exists(record_path)
