"""The acceptance table of docs/REPAIR.md: edsr_repaired beside edsr and baseline.

``python docs/repair_table.py`` runs ``paper_drivable`` with ``attack.kappa`` in {0.1, 0.2,
0.5} and seeds 0-9 for the three controllers (exactly what ``edsr simulate paper_drivable
--controller C --set attack.kappa=K --seed S`` runs; its exit code is 0 iff min_barrier >= 0)
and prints the Markdown table. For each (controller, kappa): how runs end, how many are safe
(every eq2-eq4 barrier >= 0 on the grid), the min barrier, the UUB checks of
:func:`edsr.properties.speed_error_uub` on v - v_d (Theorem 1's eps) and on the error eq24 is
fed (v - v_ref for edsr_repaired: Theorem 1''s conclusion), infeasible QPs and the fraction of
samples that solved the QP.
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # this checkout's edsr

from edsr.properties import compensator_error, speed_error_uub
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import summary

CONTROLLERS = ("edsr_repaired", "edsr", "baseline")
KAPPAS = (0.1, 0.2, 0.5)
SEEDS = range(10)


def _cell(values: list[float]) -> str:
    a = np.asarray(values, dtype=float)
    return f"{np.median(a):.2f} [{a.min():.2f}, {a.max():.2f}]"


def row(controller: str, kappa: float) -> str:
    ends: collections.Counter[str] = collections.Counter()
    safe = uub_eps = uub_comp = exit0 = vac = 0
    minb, max_eps_c, t_end, infeas, frac = [], [], [], [], []
    for seed in SEEDS:
        sc = load_scenario("paper_drivable", [f"attack.kappa={kappa}"])
        traj = simulate(sc, controller, seed=seed)
        out = summary(traj)
        ends[traj.termination] += 1
        exit0 += out["min_barrier"] >= 0
        safe += bool(out["min_barrier"] >= 0)
        minb.append(out["min_barrier"])
        r_eps, r_comp = speed_error_uub(traj), speed_error_uub(traj, signal="compensator")
        uub_eps += r_eps.held
        uub_comp += r_comp.held
        vac += r_comp.margin == float("inf")
        max_eps_c.append(float(np.nanmax(np.abs(compensator_error(traj)))))
        t_end.append(traj.t_end)
        infeas.append(out["qp_infeasible"])
        frac.append(out["qp_solves"] / max(traj.steps, 1))
    how = ", ".join(f"{k} {v}" for k, v in sorted(ends.items()))
    n = len(SEEDS)
    return (f"| {controller} | {kappa} | {how} | {_cell(t_end)} | {safe}/{n} | {_cell(minb)} | "
            f"{uub_eps}/{n} | {uub_comp}/{n}{f' ({vac} vacuous)' if vac else ''} | "
            f"{_cell(max_eps_c)} | {_cell(infeas)} | "
            f"{_cell(frac)} | {exit0}/{n} |")


def main() -> int:
    print("| controller | kappa | how runs end | t_end [s] | safe | min barrier | "
          "UUB v - v_d | UUB eq24 error | max abs eq24 error [m/s] | infeasible QPs | "
          "samples solved | exit 0 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for controller in CONTROLLERS:
        for kappa in KAPPAS:
            print(row(controller, kappa), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
