"""The benchmark's pieces still run (figures are printed by `python -m benchmarks`, never
asserted: only that they are produced and that the agreement rule says what it should)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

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
    # safe on one path and unsafe on the other is no agreement, however close (a tolerance
    # audit, 2026-12-25: +4e-4 and -4e-4 agreed within 1e-3); 0 is safe on both sides
    assert not same_outcome(dict(a, min_barrier=4e-4), dict(a, min_barrier=-4e-4))
    assert not same_outcome(dict(a, min_barrier=-1e-15), dict(a, min_barrier=0.0), 1e-9)
    assert same_outcome(dict(a, min_barrier=0.0), dict(a, min_barrier=4e-4))


def test_the_benchmark_json_has_no_nan(capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """``python -m benchmarks --json`` wrote NaN and Infinity (no JSON) for a run whose
    min barrier is NaN (a 0/0 ellipse) or a ratio that is not finite; they are null now."""
    import json

    import benchmarks.__main__ as cli

    fake = {"agreement_detail": {"edsr": [{"fast": {"min_barrier": math.nan}}]},
            "ratio": {"edsr": math.inf}}
    monkeypatch.setattr(cli, "run_all", lambda **_k: fake)
    assert cli.main(["--json", "--quick"]) == 0
    out = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(c))
    assert out["agreement_detail"]["edsr"][0]["fast"]["min_barrier"] is None
    assert out["ratio"]["edsr"] is None


def test_qp_log_takes_arguments_and_help_writes_nothing(capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """``python -m benchmarks.qp_log --help`` (or any argument) rebuilt and overwrote the
    committed conformance fixture tests/qp/logged_qps.npz, exit 0."""
    import benchmarks.qp_log as qp_log

    def no_write(*_a, **_k):  # type: ignore[no-untyped-def]
        raise AssertionError("rebuilt the fixture")

    monkeypatch.setattr(qp_log, "build_fixture", no_write)
    monkeypatch.setattr(qp_log, "save_fixture", no_write)
    with pytest.raises(SystemExit) as exc:
        qp_log.main(["--help"])
    assert exc.value.code == 0 and "logged_qps" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        qp_log.main(["--bogus"])
    assert exc.value.code == 2 and "--bogus" in capsys.readouterr().err


def test_closed_loop_run_as_a_script_names_the_command_and_runs_nothing() -> None:
    """``python -m benchmarks.closed_loop --help`` printed nothing and exited 0, whatever the
    arguments: a library module without a ``__main__`` block. It names the command (``python
    -m benchmarks``) and exits 2 now, running nothing (a library may not import the command:
    tests/test_layering.py)."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    for args in (["--help"], ["--json"], []):
        res = subprocess.run([sys.executable, "-m", "benchmarks.closed_loop", *args], cwd=root,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 2 and not res.stdout, (args, res)
        assert "run python -m benchmarks [--json] [--quick]" in res.stderr, (args, res.stderr)
