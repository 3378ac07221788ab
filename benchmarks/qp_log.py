"""Capture the QPs a closed-loop run solves (for the conformance fixture and the QP timings).

Example
-------
>>> from edsr.scenario import load_scenario
>>> qps = log_qps(load_scenario("paper", ["sim.t_final_s=0.1"]), "edsr", seeds=[0])
>>> len(qps) >= 1, qps[0].P.shape
(True, (8, 8))
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from edsr.qp.problem import QpProblem, QpResult, get_backend
from edsr.scenario import Scenario

FIXTURE = Path(__file__).resolve().parent.parent / "tests" / "qp" / "logged_qps.npz"


class _Capture:
    """A backend that copies every problem it is asked to solve, then delegates."""

    def __init__(self, inner: str) -> None:
        self.name = f"capture({inner})"
        self._inner = get_backend(inner)
        self.problems: list[QpProblem] = []

    def solve(self, problem: QpProblem) -> QpResult:
        self.problems.append(QpProblem(P=problem.P.copy(), q=problem.q.copy(),
                                       G=problem.G.copy(), h=problem.h.copy(),
                                       lb=problem.lb.copy(), ub=problem.ub.copy()))
        return self._inner.solve(problem)


def log_qps(scenario: Scenario, controller: str, seeds: Iterable[int],
            inner: str = "quadprog") -> list[QpProblem]:
    """Every QP the fast kernel solves for ``controller`` over ``seeds`` (vertex form)."""
    from edsr.fast_loop import simulate_fast

    cap = _Capture(inner)
    for seed in seeds:
        simulate_fast(scenario, controller == "edsr", seed=seed, backend=cap)
    return cap.problems


def save_fixture(problems: Sequence[QpProblem], path: Path = FIXTURE) -> None:
    """Write problems of one shape to an .npz (arrays stacked along axis 0)."""
    arrays: dict[str, Any] = {k: np.stack([getattr(p, k) for p in problems])
                              for k in ("P", "q", "G", "h", "lb", "ub")}
    np.savez_compressed(path, **arrays)


def load_fixture(path: Path = FIXTURE) -> list[QpProblem]:
    """The problems of :func:`save_fixture`."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in ("P", "q", "G", "h", "lb", "ub")}
    return [QpProblem(**{k: v[i] for k, v in arrays.items()}) for i in range(len(arrays["q"]))]


def build_fixture() -> list[QpProblem]:
    """The committed fixture: QPs of the paper scenario, full-length runs, both controllers."""
    from edsr.scenario import load_scenario

    out: list[QpProblem] = []
    for ov in (["qp.on_infeasible=hold", "sim.stop_on_completion=false"],
               ["attack.kind=none", "qp.on_infeasible=hold", "sim.stop_on_completion=false"],
               []):
        sc = load_scenario("paper", ov)
        for ctrl in ("edsr", "baseline"):
            qps = log_qps(sc, ctrl, seeds=range(2))
            out += qps[:: max(1, len(qps) // 40)]
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.qp_log``: rebuild the committed fixture. It took no arguments and
    ignored any: ``--help`` overwrote tests/qp/logged_qps.npz (exit 0)."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m benchmarks.qp_log",
        description=f"Rebuild the QP conformance fixture {FIXTURE.relative_to(FIXTURE.parents[2])}"
                    " from closed-loop runs of the paper scenario (overwrites it).")
    ap.parse_args(argv)
    probs = build_fixture()
    save_fixture(probs)
    print(f"wrote {len(probs)} QPs to {FIXTURE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
