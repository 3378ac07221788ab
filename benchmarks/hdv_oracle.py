"""``python -m benchmarks.hdv_oracle [--seeds 1-6] [--width 0.02] [--rebisect] [--json]``:
how fast a search that is *told* where ``baseline_hdv_narrow_drivable`` fails can falsify it.

A feasibility study for issue 14's target (mean simulations <= 1/3 of uniform random's), not
an optimizer: it knows what the other searches must find out, that this problem fails only on
a narrow band of ``phi_H0`` just above the step where B's ``v_max_B`` margin drops from 10 to
~5.6 m/s (docs/FALSIFICATION.md). Per run (the benchmark's runs, each with its own simulation
seed, so its own disturbance draw):

1. 6 uniform points (the default's initial design is 6 points too);
2. a bisection of ``phi_H0`` over its whole unit range, the 11 other coordinates fixed at a
   uniform draw, on whether ``v_max_B``'s margin is above 8 m/s (below the step), down to a
   bracket 0.005 wide; its upper end is the step ``s``;
3. until the budget: a point with the 11 other coordinates drawn uniformly and ``phi_H0`` =
   ``s`` + U(0, ``width``). With ``--rebisect`` each such point is followed by a bisection of
   ``phi_H0`` on ``[s - 0.06, s + 0.06]`` at its other coordinates (the step moves by ~0.03
   with them), which becomes the next ``s``.

Every simulation counts, the bisections' included. ``--random`` also runs uniform random
search on the same seeds and runs (:func:`benchmarks.falsification.measure`) and prints the
ratio of the means. Figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from benchmarks.falsification import BUDGET, PROBLEMS, RUNS, _seeds, measure, pooled
from falsification.errors import InvalidCampaign
from falsification.executors import check_workers, run_task
from falsification.objectives import make_objective

PROBLEM = next(p for p in PROBLEMS if p.name == "baseline_hdv_narrow_drivable")
INITIAL = 6
STEP_PART = "safety:v_max_B"
STEP_MARGIN = 8.0        # m/s: v_max_B's margin is 10 below the step and ~5.6 above it
BRACKET = 0.005          # unit range of phi_H0: where a bisection stops
REBISECT_HALF = 0.06     # unit range: half the bracket of a re-bisection


def oracle_run(seed: int, run: int, *, width: float, rebisect: bool,
               budget: int = BUDGET) -> int | None:
    """Simulations to the first counterexample of one run (None: not within ``budget``)."""
    c = PROBLEM.campaign("random", budget=budget, runs=RUNS, seed=seed)
    obj = make_objective(c.objective, space=c.space, scenario=c.scenario,
                         controller=c.controller, stl=c.spec)
    step_part = obj.part_names.index(STEP_PART)
    phi0 = [d.name for d in c.space.dims].index("phi_H0")
    _, sim_seed = c.run_seeds(run)
    rng = np.random.default_rng([seed, run])
    sims = 0

    class Falsified(Exception):
        pass

    def below_step(u: np.ndarray) -> bool:
        """Simulate ``u``; True when it lies below the step (raise Falsified if it fails)."""
        nonlocal sims
        if sims >= budget:
            raise StopIteration
        sims += 1
        out = run_task(obj, c.space.from_unit(u.tolist()), sim_seed)
        if out.robustness < 0:
            raise Falsified
        return bool(out.parts[step_part] > STEP_MARGIN)

    def bisect(u: np.ndarray, lo: float, hi: float) -> float:
        u = u.copy()
        while hi - lo > BRACKET:
            u[phi0] = (lo + hi) / 2
            lo, hi = (u[phi0], hi) if below_step(u) else (lo, u[phi0])
        return hi

    try:
        for _ in range(INITIAL):
            below_step(rng.random(len(c.space.dims)))
        step = bisect(rng.random(len(c.space.dims)), 0.0, 1.0)
        while True:
            u = rng.random(len(c.space.dims))
            u[phi0] = min(1.0, step + width * rng.random())
            below_step(u)
            if rebisect:
                step = bisect(u, max(0.0, step - REBISECT_HALF), min(1.0, step + REBISECT_HALF))
    except Falsified:
        return sims
    except StopIteration:
        return None


def _job(args: tuple[int, int, float, bool]) -> int | None:
    seed, run, width, rebisect = args
    return oracle_run(seed, run, width=width, rebisect=rebisect)


def main(argv: list[str] | None = None) -> int:
    """Run the study; one JSON object on stdout (indented without ``--json``)."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.hdv_oracle", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--seeds", default="0", help="benchmark seeds, '1-6' or '0,3,5'")
    ap.add_argument("--runs", type=int, default=RUNS, help=f"runs per seed (default {RUNS})")
    ap.add_argument("--width", type=float, default=0.02,
                    help="unit range of phi_H0 above the step that is sampled (default 0.02)")
    ap.add_argument("--rebisect", action="store_true",
                    help="re-bisect the step at every sampled point's other coordinates")
    ap.add_argument("--random", action="store_true",
                    help="also run uniform random search on the same runs, and the ratio")
    ap.add_argument("--workers", type=int, default=1, help="processes")
    args = ap.parse_args(argv)
    try:
        seeds = _seeds(args.seeds)
    except ValueError:
        ap.error(f"--seeds {args.seeds!r}: give seeds as '0-6' or '0,3,5' (non-negative "
                 "integers)")
    # each field on its own, naming its value; --workers through falsify's check (>= 1, at
    # most the machine's limit): --workers 500 started a pool of 500 processes
    if args.runs < 1:
        ap.error(f"--runs must be >= 1, got {args.runs}")
    if not 0 < args.width <= 1:
        ap.error(f"--width must be in (0, 1], got {args.width}")
    try:
        check_workers(args.workers)
    except InvalidCampaign as exc:
        ap.error(str(exc))
    jobs = [(s, r, args.width, args.rebisect) for s in seeds for r in range(args.runs)]
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            per_run = list(pool.map(_job, jobs))
    else:
        per_run = [_job(j) for j in jobs]
    hits = [n for n in per_run if n is not None]
    out: dict[str, Any] = {
        "problem": PROBLEM.name, "seeds": seeds, "runs": args.runs, "budget": BUDGET,
        "width": args.width, "rebisect": args.rebisect, "fr": len(hits) / len(per_run),
        "mean_sims": statistics.mean(hits) if hits else None,
        "median_sims": statistics.median(hits) if hits else None, "sims_to_falsify": per_run}
    if args.random:
        rand = pooled([measure(PROBLEM, "random", budget=BUDGET, runs=args.runs, seed=s)
                       for s in seeds])
        out["random"] = {k: rand[k] for k in ("fr", "mean_sims", "median_sims")}
        out["mean_ratio"] = (out["mean_sims"] / rand["mean_sims"]
                             if hits and rand["mean_sims"] else None)
    print(json.dumps(out) if args.json else json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
