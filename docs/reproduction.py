"""Regenerate the measured tables of docs/REPRODUCTION.md: ``python docs/reproduction.py``.

Runs both controllers over seeds 0-9 for the paper-literal defaults and for the alternative
readings the outcome is most sensitive to, and prints a Markdown table (and ``--json``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

from edsr.barriers import PAIRS
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import summary, unsafe_intervals

VARIANTS: dict[str, list[str]] = {
    "paper-literal (defaults)": [],
    "drivable HDV": ["hdv.policy='drivable'"],
    "fallback hold": ["qp.on_infeasible='hold'"],
    "drivable HDV + hold": ["hdv.policy='drivable'", "qp.on_infeasible='hold'"],
    "drivable + hold + nominal CBF": ["hdv.policy='drivable'", "qp.on_infeasible='hold'",
                                      "cbf.robust=false"],
    "drivable + hold, kappa=1.0": ["hdv.policy='drivable'", "qp.on_infeasible='hold'",
                                   "attack.kappa=1.0", "attack.kappa_bar=1.0"],
    "drivable + hold, gamma_hat held over Ts": ["hdv.policy='drivable'",
                                                "qp.on_infeasible='hold'",
                                                "compensator.evaluation='hold'"],
    "drivable + hold, no stop at completion": ["hdv.policy='drivable'",
                                               "qp.on_infeasible='hold'",
                                               "sim.stop_on_completion=false"],
    # eq19 with a rigorous bound over R(t_k) (interval arithmetic; the reference kernel)
    "drivable HDV, interval bound": ["hdv.policy='drivable'", "cbf.robust_min='interval'"],
    "drivable + hold, interval bound": ["hdv.policy='drivable'", "qp.on_infeasible='hold'",
                                        "cbf.robust_min='interval'"],
}


def run_one(overrides: list[str], controller: str, seed: int) -> dict[str, object]:
    traj = simulate(load_scenario("paper", overrides), controller, seed=seed)
    s = summary(traj)
    bh = traj.barriers()["B-H"]
    iv = unsafe_intervals(traj.t, bh)
    pairs_ok = all(s["min_barrier_by_pair"][f"{i}-{j}"] >= 0 for i, j in PAIRS)
    return {"termination": traj.termination, "t_end": traj.t_end, "t_complete": traj.t_complete,
            "pairs_safe": pairs_ok, "min_pair": min(s["min_barrier_by_pair"].values()),
            "min_bBH": float(bh.min()), "bBH_neg": [iv[0][0], iv[-1][1]] if iv else None,
            "epsA_max": s["eps_range"]["A"][1], "epsB_min": s["eps_range"]["B"][0],
            "min_all": s["min_barrier"], "qp_infeasible": traj.qp_infeasible,
            "wall_s": traj.wall_s}


def _fmt_range(vals: list[float]) -> str:
    if not vals:
        return "-"
    lo, hi = min(vals), max(vals)
    med = statistics.median(vals)
    return f"{med:.2f} [{lo:.2f}, {hi:.2f}]"


def aggregate(rows: list[dict[str, object]]) -> dict[str, str]:
    terms: dict[str, int] = {}
    for r in rows:
        terms[str(r["termination"])] = terms.get(str(r["termination"]), 0) + 1
    return {
        "ends": ", ".join(f"{k} {v}" for k, v in sorted(terms.items())),
        "t_end": _fmt_range([float(r["t_end"]) for r in rows]),  # type: ignore[arg-type]
        "pairs_safe": f"{sum(bool(r['pairs_safe']) for r in rows)}/{len(rows)}",
        "min_bBH": _fmt_range([float(r["min_bBH"]) for r in rows]),  # type: ignore[arg-type]
        "epsA_max": _fmt_range([float(r["epsA_max"]) for r in rows]),  # type: ignore[arg-type]
        "epsB_min": _fmt_range([float(r["epsB_min"]) for r in rows]),  # type: ignore[arg-type]
        "infeasible": _fmt_range([float(r["qp_infeasible"]) for r in rows]),  # type: ignore
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    results: dict[str, dict[str, list[dict[str, object]]]] = {}
    for name, ov in VARIANTS.items():
        results[name] = {}
        for ctrl in ("edsr", "baseline"):
            results[name][ctrl] = [run_one(ov, ctrl, s) for s in range(args.seeds)]
            print(f"done {name} / {ctrl}", file=sys.stderr)
    if args.json:
        print(json.dumps(results))
        return 0
    print("| reading | controller | how runs end | t_end [s] | all b_ij >= 0 | min b_BH | "
          "max eps_A [m/s] | min eps_B [m/s] | infeasible QPs |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, per in results.items():
        for ctrl, rows in per.items():
            a = aggregate(rows)
            print(f"| {name} | {ctrl} | {a['ends']} | {a['t_end']} | {a['pairs_safe']} | "
                  f"{a['min_bBH']} | {a['epsA_max']} | {a['epsB_min']} | {a['infeasible']} |")
    print(f"\nCells: median [min, max] over seeds 0-{args.seeds - 1}.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
