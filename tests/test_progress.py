"""Plain progress lines for CI logs (edsr.progress), driven by a fake clock: no timed asserts."""

from __future__ import annotations

import io

import pytest

from edsr.progress import DEFAULT_INTERVAL_S, ProgressLine, interval_from_env


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_a_line_at_most_once_per_interval_and_at_least_when_due() -> None:
    clock, out = FakeClock(), io.StringIO()
    line = ProgressLine("falsify", stream=out, interval_s=10.0, clock=clock)
    for t in range(0, 35):  # one update a second for 34 s
        clock.now = float(t)
        line.update(f"{t} sims")
    assert out.getvalue().splitlines() == ["falsify: 10 sims (10 s)", "falsify: 20 sims (20 s)",
                                           "falsify: 30 sims (30 s)"]


def test_poll_prints_the_last_status_when_no_update_arrives() -> None:
    """What the heartbeat thread does while one slow simulation runs."""
    clock, out = FakeClock(), io.StringIO()
    line = ProgressLine("gate", stream=out, interval_s=10.0, clock=clock)
    line.update("simulating 104 pinned runs")
    clock.now = 9.9
    line.poll()
    assert out.getvalue() == ""  # negative control: not yet due
    clock.now = 10.0
    line.poll()
    clock.now = 25.0
    line.poll()
    assert out.getvalue().splitlines() == ["gate: simulating 104 pinned runs (10 s)",
                                           "gate: simulating 104 pinned runs (25 s)"]


@pytest.mark.parametrize(("env", "expected"), [
    ("2.5", 2.5), ("0", 0.0), ("nan", DEFAULT_INTERVAL_S), ("-1", DEFAULT_INTERVAL_S),
    ("soon", DEFAULT_INTERVAL_S)])
def test_interval_from_env(env: str, expected: float, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("EDSR_PROGRESS_S", env)
    assert interval_from_env() == expected


def test_the_heartbeat_thread_starts_and_stops() -> None:
    out = io.StringIO()
    with ProgressLine("x", stream=out, interval_s=1e9) as line:
        assert line._thread is not None and line._thread.is_alive()
    assert not line._thread.is_alive() and out.getvalue() == ""


def test_interval_zero_prints_every_update_but_the_heartbeat_not_more_than_once_a_second() -> None:
    """``EDSR_PROGRESS_S=0`` asks for every status; until 2026-12-25 the heartbeat thread also
    reprinted the unchanged status every 50 ms (20 identical lines a second in a CI log)."""
    clock, out = FakeClock(), io.StringIO()
    line = ProgressLine("falsify", stream=out, interval_s=0.0, clock=clock)
    line.update("1 sims")
    line.update("2 sims")
    for k in range(1, 20):  # the heartbeat's polls over 0.95 s without an update
        clock.now = 0.05 * k
        line.poll()
    assert out.getvalue().splitlines() == ["falsify: 1 sims (0 s)", "falsify: 2 sims (0 s)"]
    clock.now = 1.0
    line.poll()  # a slow step: the heartbeat still says what is going on once a second
    assert out.getvalue().splitlines()[-1] == "falsify: 2 sims (1 s)"
