"""The run's signals are declared once (edsr/trajectory.py); the guard fails on drift."""

from __future__ import annotations

import dataclasses

import pytest

import edsr.trajectory as tr
from edsr import replay
from edsr.runfile import layout


def test_declarations_match_the_trajectory_fields() -> None:
    tr._check_declarations()  # positive control (it also runs at import)


def test_a_signal_declared_but_not_a_field_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(tr, "GRID_SIGNALS", (*tr.GRID_SIGNALS, ("jerk", (2,))))
    with pytest.raises(AssertionError, match="only declared \\['jerk'\\]"):
        tr._check_declarations()


def test_a_field_not_declared_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    @dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
    class Wider(tr.Trajectory):
        jerk: object = None

    monkeypatch.setattr(tr, "Trajectory", Wider)
    with pytest.raises(AssertionError, match="only fields \\['jerk'\\]"):
        tr._check_declarations()


def test_a_field_dropped_from_the_declaration_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(tr, "SAMPLE_SIGNALS", tr.SAMPLE_SIGNALS[:-1])
    with pytest.raises(AssertionError, match="only fields \\['min_margin'\\]"):
        tr._check_declarations()


def test_layout_and_replay_derive_from_the_declaration() -> None:
    assert [n for n, _ in layout.GRID_COLUMNS] == [n for n, _ in tr.GRID_SIGNALS]
    assert (layout.GRID_WIDTH, layout.SAMPLE_WIDTH) == (37, 29)  # as the file's schema says
    compared = {*replay.GRID_SIGNALS, *replay.SAMPLE_SIGNALS, *replay.SAMPLE_LABELS}
    declared = {*(n for n, _ in tr.GRID_SIGNALS), *(n for n, _ in tr.SAMPLE_SIGNALS),
                *tr.SAMPLE_LABELS}
    assert compared == declared - set(tr.TIMING_SIGNALS)
