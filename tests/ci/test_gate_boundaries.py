"""The gate's comparisons at their exact boundaries, on synthetic records (no simulation).

docs/GATE.md: ``safety_robustness`` fails when the margin "dropped by more than the tolerance"
and is ``improved`` when it "rose by more than the tolerance", so a move of exactly the
tolerance passes both ways (``ci.config.Tolerances``: a drop counts when
``new < old - allowed``); ``qp_infeasible`` and ``qp_failures`` fail on one solve more; ``safe``
holds at a margin of exactly 0; a NaN, where a comparison meets one, is a failure, never a pass.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from ci.baselines import stored
from ci.config import Tolerances
from ci.gate import Check, GateReport, GateStatus, compare_outcome, replay_check
from edsr.properties import PROPERTIES


def _record(robustness: float = 1.0, **fields: Any) -> dict[str, Any]:
    """A whole :func:`ci.baselines.outcome` record whose worst constraint is b_A-B."""
    out: dict[str, Any] = {
        "termination": "completed", "completed": True, "t_complete": 1.0, "t_end": 1.0,
        "steps": 100, "qp_solves": 10, "qp_infeasible": 0, "qp_failures": 0,
        "min_barrier": robustness, "min_barrier_by_pair": {"A-B": robustness},
        "min_barrier_other": {"v_max_A": 2.0}, "eps_range": {"A": [0.0, 1.0]},
        "safety_robustness": robustness,
        "properties": {name: {"held": True, "margin": 0.5, "detail": "d"}
                       for name in PROPERTIES}}
    out.update(fields)
    return out


def _rows(old: dict[str, Any], new: dict[str, Any]) -> dict[str, Check]:
    return {c.metric: c for c in compare_outcome("c", 0, stored(old), new, Tolerances())}


@pytest.mark.parametrize("r0", [1.0, 0.5, -4e5, 7e3])
def test_a_drop_of_exactly_the_tolerance_passes_and_one_ulp_more_fails(r0: float) -> None:
    """At r0 = -4e5 (a diverged run) the tolerance is the relative one, 0.4; else 1e-4."""
    allowed = Tolerances().allowed(r0)
    assert allowed == max(1e-4, 1e-6 * abs(r0))
    edge = r0 - allowed
    row = _rows(_record(r0), _record(edge))["safety_robustness"]
    assert row.status == GateStatus.PASS, row.detail
    below = math.nextafter(edge, -math.inf)
    row = _rows(_record(r0), _record(below))["safety_robustness"]
    assert row.status == GateStatus.FAIL, row.detail
    # the detail names the constraint that moved by more than the tolerance, and only then
    assert "lower: b_A-B" in row.detail


@pytest.mark.parametrize("r0", [1.0, -4e5])
def test_a_rise_of_exactly_the_tolerance_passes_and_one_ulp_more_improves(r0: float) -> None:
    edge = r0 + Tolerances().allowed(r0)
    assert _rows(_record(r0), _record(edge))["safety_robustness"].status == GateStatus.PASS
    above = math.nextafter(edge, math.inf)
    row = _rows(_record(r0), _record(above))["safety_robustness"]
    assert row.status == GateStatus.IMPROVED, row.detail


def test_a_margin_from_positive_to_exactly_0_is_still_safe() -> None:
    """The safe set is b >= 0: 0.0 (and -0.0) is safe; a larger drop to 0 fails on the
    tolerance row only."""
    for zero in (0.0, -0.0):
        rows = _rows(_record(1.0), _record(zero))
        assert rows["safe"].status == GateStatus.PASS, rows["safe"].detail
        assert rows["safety_robustness"].status == GateStatus.FAIL
        rows = _rows(_record(0.0), _record(zero))
        assert rows["safe"].status == rows["safety_robustness"].status == GateStatus.PASS


@pytest.mark.parametrize("with_failures", [True, False])
def test_exactly_one_more_infeasible_qp_fails(with_failures: bool) -> None:
    """One more infeasible solve fails ``qp_infeasible`` (and ``qp_failures``, which counts it
    too); a hand-written record without ``qp_failures`` is judged on ``qp_infeasible`` alone."""
    old = _record(qp_infeasible=2, qp_failures=2)
    new = _record(qp_infeasible=3, qp_failures=3)
    if not with_failures:
        del old["qp_failures"], new["qp_failures"]
    rows = _rows(old, new)
    assert rows["qp_infeasible"].status == GateStatus.FAIL, rows["qp_infeasible"].detail
    assert "3 infeasible QPs, baseline 2" in rows["qp_infeasible"].detail
    if with_failures:
        assert rows["qp_failures"].status == GateStatus.FAIL
    else:
        assert "qp_failures" not in rows
    # the positive control: the same counts pass
    rows = _rows(old, dict(new, qp_infeasible=2, **({"qp_failures": 2} if with_failures else {})))
    assert rows["qp_infeasible"].status == GateStatus.PASS


def test_exactly_one_more_unusable_solve_fails_qp_failures() -> None:
    rows = _rows(_record(qp_failures=4), _record(qp_failures=5))
    assert rows["qp_failures"].status == GateStatus.FAIL, rows["qp_failures"].detail
    assert rows["qp_infeasible"].status == GateStatus.PASS
    rows = _rows(_record(qp_failures=4), _record(qp_failures=3))
    assert rows["qp_failures"].status == GateStatus.IMPROVED


def test_a_nan_margin_in_the_new_run_fails_whatever_the_baseline() -> None:
    """:func:`ci.baselines.outcome` maps a NaN margin to -inf, so this is the comparison's own
    guard: ``nan < x`` is False, and without it a NaN run would pass the tolerance row."""
    for r0 in (1.0, 0.0, -0.5, -math.inf):
        row = _rows(_record(r0), _record(math.nan))["safety_robustness"]
        assert row.status == GateStatus.FAIL, (r0, row.detail)
    rows = _rows(_record(1.0), _record(math.nan))
    assert rows["safe"].status == GateStatus.FAIL   # NaN is not >= 0


def test_a_nan_constraint_minimum_in_the_new_run_is_named_as_lower() -> None:
    """A barrier that became NaN (eq4's 0/0): outcome() stores the margin as -inf, and the
    detail names the NaN constraint among those that went down."""
    new = _record(-math.inf, min_barrier=math.nan, min_barrier_by_pair={"A-B": math.nan})
    rows = _rows(_record(1.0), new)
    assert rows["safety_robustness"].status == rows["safe"].status == GateStatus.FAIL
    assert "lower: b_A-B 1->nan" in rows["safety_robustness"].detail


def test_a_nan_stored_constraint_minimum_reproduces_itself() -> None:
    """NaN equals NaN for ``reproduces`` (the gate stores "nan"), so an unsafe baseline with a
    NaN barrier that the run gives again passes every row."""
    rec = _record(-math.inf, min_barrier=math.nan, min_barrier_by_pair={"A-B": math.nan})
    rows = _rows(rec, _record(-math.inf, min_barrier=math.nan,
                              min_barrier_by_pair={"A-B": math.nan}))
    assert {m: c.status for m, c in rows.items() if c.status != GateStatus.PASS} == {}


def test_one_failed_check_among_many_fails_the_gate() -> None:
    """The verdict is ``fail`` on a single failed check, whatever else passed or improved."""
    statuses = [GateStatus.PASS] * 5 + [GateStatus.IMPROVED, GateStatus.CHANGED]

    def report(extra: list[GateStatus]) -> GateReport:
        return GateReport(checks=tuple(Check(name=f"c[seed=0].m{i}", status=s, case="c",
                                             seed=0, metric=f"m{i}")
                                       for i, s in enumerate(statuses + extra)),
                          wall_s=0.0, config="g.toml", baselines="b.json")

    assert report([]).verdict == GateStatus.PASS
    assert report([GateStatus.FAIL]).verdict == GateStatus.FAIL
    assert report([GateStatus.FAIL]).to_dict()["verdict"] == "fail"
    assert [c.held for c in report([GateStatus.FAIL]).checks].count(False) == 1


def _run(margin: float) -> SimpleNamespace:
    """A stand-in for a Trajectory with one barrier whose minimum is ``margin``."""
    return SimpleNamespace(controller="edsr", seed=0, termination="completed", diverged=False,
                           steps=3, t=np.array([0.0, 0.05, 0.1]),
                           disturbance=np.zeros((3, 4)),
                           barriers=lambda: {"b_A_B": np.array([2.0, margin, 3.0])})


def _replayed(monkeypatch: pytest.MonkeyPatch, recorded: float, rerun: float) -> Check:
    """replay_check of a corpus file recorded with margin ``recorded`` whose re-run does not
    reproduce and has margin ``rerun`` (the file and the re-simulation are stand-ins)."""
    import edsr.recording
    import edsr.replay

    rf = SimpleNamespace(trajectory=_run(recorded), extra={}, intact=True)
    cmp = {"reproduced": False, "compared_points": 3, "mismatched": ["x_B"],
           "first_diff_t": 0.05, "max_abs_state_diff": 1e-3}
    monkeypatch.setattr(edsr.recording, "load_run", lambda path, allow_partial: rf)
    monkeypatch.setattr(edsr.replay, "rerun", lambda f: (_run(rerun), cmp, False))
    from pathlib import Path

    return replay_check(Path("cx.mcap"), Tolerances())


@pytest.mark.parametrize("r_rec", [1.0, -0.5, -4e5])
def test_a_corpus_replay_at_exactly_the_tolerance_is_changed_and_one_ulp_below_fails(
        monkeypatch: pytest.MonkeyPatch, r_rec: float) -> None:
    edge = r_rec - Tolerances().allowed(r_rec)
    assert _replayed(monkeypatch, r_rec, edge).status == GateStatus.CHANGED
    below = _replayed(monkeypatch, r_rec, math.nextafter(edge, -math.inf))
    assert below.status == GateStatus.FAIL and "worse than recorded" in below.detail
    top = r_rec + Tolerances().allowed(r_rec)
    assert _replayed(monkeypatch, r_rec, top).status == GateStatus.CHANGED
    above = _replayed(monkeypatch, r_rec, math.nextafter(top, math.inf))
    assert above.status == GateStatus.IMPROVED, above.detail


def test_a_corpus_replay_with_a_nan_barrier_fails(monkeypatch: pytest.MonkeyPatch) -> None:
    """A NaN barrier is -inf (never safe): worse than any recorded margin."""
    chk = _replayed(monkeypatch, -0.5, math.nan)
    assert chk.status == GateStatus.FAIL and chk.new == -math.inf, chk.detail


def test_a_corpus_file_recorded_safe_that_replays_unsafe_fails(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """As the pinned runs' ``safe`` row: a margin that goes below 0 fails even when the drop is
    inside the tolerance (5e-5 -> -4e-5 is a drop of 9e-5 < 1e-4). It was ``changed``, "as
    safe as recorded", a pass without strict mode; and a margin of exactly 0 is still safe."""
    chk = _replayed(monkeypatch, 5e-5, -4e-5)
    assert chk.status == GateStatus.FAIL, chk.detail
    assert "was safe" in chk.detail and "now unsafe" in chk.detail
    assert _replayed(monkeypatch, 5e-5, 0.0).status == GateStatus.CHANGED
    assert _replayed(monkeypatch, 0.0, -5e-324).status == GateStatus.FAIL
    # an unsafe recording that stays unsafe within the tolerance is only changed
    assert _replayed(monkeypatch, -4e-5, -5e-5).status == GateStatus.CHANGED


def test_a_counterexample_that_replays_safe_inside_the_tolerance_improves(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The other way across 0 (as the pinned runs' ``safe`` row, ``improved``): a file recorded
    unsafe at -4e-5 whose re-run is safe at 5e-5 no longer fails; it was ``changed``, "as safe
    as recorded"."""
    chk = _replayed(monkeypatch, -4e-5, 5e-5)
    assert chk.status == GateStatus.IMPROVED, chk.detail
    assert "the counterexample no longer fails" in chk.detail
    assert _replayed(monkeypatch, -4e-5, 0.0).status == GateStatus.IMPROVED
    assert _replayed(monkeypatch, -4e-5, -1e-5).status == GateStatus.CHANGED
