"""hold vs backup for edsr_repaired over the property suite's first 100 ``ci`` cases.

``python3 docs/backup_measure.py`` (from the repository root; docs/REPAIR.md, "The backup
law"): draws the cases exactly as ``property_tests/test_repaired.py`` does under the ``ci``
profile (derandomized, 100 examples of :func:`property_tests.strategies.cases`), runs each with
edsr + REPAIR and ``qp.on_infeasible`` = hold, then backup (``edsr_repaired`` is the second),
and prints per fallback the unsafe runs, the barriers that fail, the runs with an unusable eq20
and the backup levels used. ``--json`` prints the per-case rows.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hypothesis import given, settings

import property_tests.conftest  # noqa: F401  (registers the ci profile)
from edsr.barriers import PAIRS
from edsr.controllers.repaired import REPAIR
from edsr.simulator import simulate
from property_tests.strategies import Case, cases
from property_tests.test_repaired import OWN_BARRIERS

OWN = OWN_BARRIERS


def ci_cases() -> list[Case]:
    """The first 100 cases the ci profile draws from ``cases()``."""
    drawn: list[Case] = []

    @settings(settings.get_profile("ci"))
    @given(case=cases())
    def collect(case: Case) -> None:
        drawn.append(case)

    collect()
    return drawn


def row(case: Case, fallback: str) -> dict[str, object]:
    sc = case.scenario().with_overrides(REPAIR).with_overrides(
        (f"qp.on_infeasible={fallback}",))
    traj = simulate(sc, "edsr", seed=case.seed)
    bars = traj.barriers()
    failed = sorted(n for n, b in bars.items() if (b < 0).any())
    first = {n: float(traj.t[int((bars[n] < 0).argmax())]) for n in failed}
    return {"seed": case.seed, "fallback": fallback, "failed": failed, "first_s": first,
            "own_failed": [n for n in failed if n in OWN],
            "pair_failed": [n for n in failed if n in {f"{i}-{j}" for i, j in PAIRS}],
            "infeasible": traj.qp_infeasible, "backup": dict(Counter(b for b in traj.qp_backup
                                                                     if b)),
            "min_barrier": float(min(b.min() for b in bars.values())),
            "termination": traj.termination.value}


def main() -> None:
    drawn = ci_cases()
    rows = [row(c, fb) for c in drawn for fb in ("hold", "backup")]
    if "--json" in sys.argv:
        print(json.dumps(rows, indent=1))
        return
    print(f"{len(drawn)} ci cases")
    for fb in ("hold", "backup"):
        rs = [r for r in rows if r["fallback"] == fb]
        unsafe = [r for r in rs if r["failed"]]
        own = [r for r in rs if r["own_failed"]]
        bars = Counter(n for r in unsafe for n in r["failed"])  # type: ignore[attr-defined]
        levels: Counter[str] = Counter()
        for r in rs:
            levels.update(r["backup"])  # type: ignore[arg-type]
        print(f"{fb}: unsafe {len(unsafe)}/{len(rs)}, own barrier failed {len(own)}, "
              f"runs with an unusable eq20 {sum(1 for r in rs if r['infeasible'])}, "
              f"barriers failing (runs) {dict(sorted(bars.items()))}, backup samples "
              f"{dict(levels)}")
        for r in own:
            print("   own failure:", r["seed"], r["own_failed"], r["first_s"], r["backup"])


if __name__ == "__main__":
    main()
