"""The benchmark's pieces still run (figures are printed by `python -m benchmarks`, never
asserted: only that they are produced and that the agreement rule says what it should)."""

from __future__ import annotations

import math

from benchmarks.closed_loop import qp_in_loop_us, qp_timings, same_outcome


def test_qp_timings_cover_every_installed_backend() -> None:
    out = qp_timings(lambda _msg: None, quick=True)
    assert {"goldfarb_idnani", "quadprog", "cvxpy"} <= set(out)
    assert all(math.isfinite(v) and v > 0 for v in out.values())
    assert math.isfinite(qp_in_loop_us(lambda _msg: None))


def test_same_outcome_rule() -> None:
    a = {"termination": "diverged", "steps": 261, "qp_solves": 200, "qp_infeasible": 3,
         "qp_failures": 3, "min_barrier": -1000.0}
    assert same_outcome(a, dict(a, min_barrier=-1000.9))          # within 1e-3 relative
    assert not same_outcome(a, dict(a, min_barrier=-1002.0))
    assert not same_outcome(a, dict(a, steps=262))
    assert same_outcome(dict(a, min_barrier=0.5), dict(a, min_barrier=0.5009))
    assert not same_outcome(dict(a, min_barrier=0.5), dict(a, min_barrier=0.502))
    # the exact-QP comparison's tolerance: 1e-9, so cvxpy's 1.6e-3 on edsr_repaired's seed 2
    # (0.8648 vs 0.8632) would fail it, and the last bits of an exact solver pass
    assert not same_outcome(dict(a, min_barrier=0.8648), dict(a, min_barrier=0.8632), 1e-9)
    assert same_outcome(dict(a, min_barrier=0.8648), dict(a, min_barrier=0.8648 + 1e-13), 1e-9)
