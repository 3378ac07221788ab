"""``python -m benchmarks.falsification [--json] [--quick]``: falsification problems that are
hard for uniform random search, and every built-in optimizer on them.

Each problem is a controller, a base scenario, a search space and a requirement (``safety`` or
an STL formula), chosen so that uniform random search needs many simulations (falsification
rate between 2/10 and 9/10 at budget 300, or a mean >= 30 simulations to the first
counterexample). For each problem and optimizer: ``runs`` independent runs (default 10) at
``budget`` 300, measured like ARCH-COMP's FALS category: FR, mean and median simulations to
the first counterexample over the falsified runs (every simulation started before it counts;
cache hits do not, they are not simulations), and the lowest robustness seen.

Figures are printed, never asserted; ``tests/test_benchmarks_smoke.py`` only checks that the
quick mode runs and has the documented shape.

JSON: ``{"problems": [{"name", "dimension", "random_fr", "results": {"<optimizer>": {"fr",
"mean_sims", "median_sims", "best"}}}], "default_optimizer": "<name>"}``, plus per problem its
``description``, ``controller``, ``scenario``, ``space``, ``spec`` and ``default_vs_random``
(the default's FR minus random's, and its mean over random's mean), and at the top level
``budget``, ``runs``, ``seed`` and ``wall_s``.

``--seeds 0-6`` runs every cell on each seed and pools their runs (a 10-run mean of one seed is
noisy: docs/FALSIFICATION.md): ``results`` are then the pooled figures (FR over all runs, mean
and median over every falsified run), each with ``by_seed`` (the per-seed figures),
``default_vs_random`` also has ``seeds_met`` (on how many seeds the target was met), and the
top level ``seeds``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from edsr.outputs import json_safe
from edsr.scenario import load_scenario
from falsification.campaign import Campaign, rank, run_campaign
from falsification.optimizers import DEFAULT_OPTIMIZER, OPTIMIZERS
from falsification.spaces import get_space, space_from_dict

BUDGET = 300
RUNS = 10


@dataclass(frozen=True, slots=True, kw_only=True)
class Problem:
    """One benchmark problem: who is falsified, where, and against what requirement."""

    name: str
    description: str
    controller: str
    scenario: str
    space: Callable[[], dict[str, Any]]
    overrides: tuple[str, ...] = ()
    objective: str = "safety"
    spec: str = ""

    def campaign(self, optimizer: str, *, budget: int, runs: int, seed: int) -> Campaign:
        base = load_scenario(self.scenario, overrides=list(self.overrides))
        space = space_from_dict(self.space(), source=self.name).bind(
            base, controller=self.controller)
        return Campaign(scenario=base, space=space, controller=self.controller,
                        optimizer=optimizer, objective="" if self.spec else self.objective,
                        spec=self.spec, budget=budget, runs=runs, seed=seed)


def _eq30_kappa(name: str, high: float, *,
                onset: float | str = 10.0) -> Callable[[], dict[str, Any]]:
    def make() -> dict[str, Any]:
        d = get_space("eq30").to_dict()
        d["name"] = name
        for c in "AB":
            d["dims"][f"kappa_{c}"]["high"] = high
            d["dims"][f"onset_{c}"]["high"] = onset
        return d
    return make


def _box4() -> dict[str, Any]:
    d = get_space("kappa_above_bar").to_dict()
    d["name"] = "box4"
    d["description"] = "eta_i in [0, 5], kappa_i in [0.5, 1.2]"
    for c in "AB":
        d["dims"][f"eta_{c}"] |= {"low": 0.0, "high": 5.0}
        d["dims"][f"kappa_{c}"] |= {"low": 0.5, "high": 1.2}
    return d


def _repaired_box4() -> dict[str, Any]:
    d = _box4()
    d["name"] = "box4_repaired"
    d["description"] = "eta_i in [0, 5], kappa_i in [0.5, 1.2] (edsr_box4_safe's box)"
    return d


def _builtin(name: str) -> Callable[[], dict[str, Any]]:
    return lambda: get_space(name).to_dict()


PROBLEMS: tuple[Problem, ...] = (
    Problem(name="edsr_eq30_kappa1.5_safe",
            description="EDSR, eq30 family with kappa in [0, 1.5] (beyond kappa_bar), `safe`; "
                        "onset in [0, 10] s as in the built-in eq30 (issue 14's first problem)",
            controller="edsr", scenario="safe", space=_eq30_kappa("eq30_k1.5", 1.5)),
    Problem(name="edsr_box4_safe",
            description="EDSR, eta_i in [0, 5], kappa_i in [0.5, 1.2], `safe` (issue 14's "
                        "second problem)",
            controller="edsr", scenario="safe", space=_box4),
    Problem(name="baseline_eq30_safe",
            description="baseline, the built-in eq30 space, `safe` (issue 14's third problem)",
            controller="baseline", scenario="safe", space=_builtin("eq30")),
    Problem(name="baseline_hdv_narrow_drivable",
            description="baseline, scripted HDV (u_H, phi_H control points, 12-D) with "
                        "phi_H in [-0.03, 0.03] rad, `paper_drivable` with the paper's attack",
            controller="baseline", scenario="paper_drivable",
            overrides=("hdv.phi_range=[-0.03,0.03]",), space=_builtin("hdv_adversarial")),
    Problem(name="baseline_stl_eps_A_safe",
            description="baseline, eq30 space, `safe`, STL: A's speed error within 3 m/s, A in "
                        "its lane's upper bound, A-U ellipse (the lane margin is a plateau)",
            controller="baseline", scenario="safe", space=_builtin("eq30"),
            spec="always((abs(eps_A) <= 3) and (lane_hi_A >= 0) and (b_A_U >= 0))"),
    Problem(name="edsr_repaired_box4_safe",
            description="edsr_repaired near its boundary: eta_i in [0, 5], kappa_i in [0.5, "
                        "1.2] (up to 2.4 kappa_bar), `safe`. Re-measured for the repair with the "
                        "trigger that saves solves and the backup law: random 2/10 (mean "
                        "232.5); kappa_i in [0.5, 1.0] 0/10 (best 1.77), [0.5, 1.6] 10/10 at "
                        "3.5, the old [0.5, 3.0] 10/10 at 1.3 (re-measure when the controller "
                        "changes)",
            controller="edsr_repaired", scenario="safe", space=_repaired_box4),
    Problem(name="edsr_stl_applied_input_safe",
            description="EDSR, eq30 family with kappa in [0, 1.5], `safe`, STL: the applied "
                        "accelerations |u_A|, |u_B| <= 15 m/s^2 over the first 1.5 s",
            controller="edsr", scenario="safe", space=_eq30_kappa("eq30_k1.5", 1.5),
            spec="always[0:1.5]((abs(u_applied_A) <= 15) and (abs(u_applied_B) <= 15))"),
)


def measure(problem: Problem, optimizer: str, *, budget: int, runs: int,
            seed: int) -> dict[str, Any]:
    """FR, mean/median simulations to the first counterexample, best robustness."""
    r = run_campaign(problem.campaign(optimizer, budget=budget, runs=runs, seed=seed))
    # the raw value (-inf for a counterexample at -inf, NaN when every simulation failed):
    # pooled() ranks them, and the JSON output writes each as null (main)
    return {"fr": r.falsification_rate, "mean_sims": r.sims_mean, "median_sims": r.sims_median,
            "best": r.best_robustness, "sims_total": r.sims_total,
            "sims_to_falsify": [x.sims_to_falsify for x in r.run_results]}


def pooled(cells: list[dict[str, Any]]) -> dict[str, Any]:
    """One :func:`measure` of the runs of several cells (seeds) together: FR over all runs,
    mean and median simulations over every falsified run, the lowest robustness."""
    per_run = [n for c in cells for n in c["sims_to_falsify"]]
    hits = sorted(n for n in per_run if n is not None)
    bests = [c["best"] for c in cells if c["best"] is not None]  # -inf first, NaN last
    return {"fr": len(hits) / len(per_run), "mean_sims": sum(hits) / len(hits) if hits else None,
            "median_sims": statistics.median(hits) if hits else None,
            "best": min(bests, key=rank) if bests else None,
            "sims_total": sum(c["sims_total"] for c in cells), "sims_to_falsify": per_run}


def _cell(args: tuple[str, str, int, int, int]) -> tuple[str, str, int, dict[str, Any]]:
    name, optimizer, budget, runs, seed = args
    problem = next(p for p in PROBLEMS if p.name == name)
    return name, optimizer, seed, measure(problem, optimizer, budget=budget, runs=runs,
                                          seed=seed)


def run_all(*, quick: bool = False, workers: int = 1, problems: list[str] | None = None,
            optimizers: list[str] | None = None, runs: int | None = None, seed: int = 0,
            seeds: list[int] | None = None,
            log: Callable[[str], None] = lambda _m: None) -> dict[str, Any]:
    """Every (problem, optimizer) cell; ``quick``: 2 problems, 2 runs, budget 30.

    ``seeds``: run every cell on each of these seeds and pool their runs (:func:`pooled`);
    each result then also has ``by_seed`` (the per-seed figures) and ``default_vs_random``
    ``seeds_met`` (on how many seeds the target was met)."""
    t0 = time.perf_counter()
    seed_list = seeds or [seed]
    chosen = [p for p in PROBLEMS if problems is None or p.name in problems]
    opts = optimizers or list(OPTIMIZERS)
    budget = 30 if quick else BUDGET
    runs = runs or (2 if quick else RUNS)
    if quick:
        chosen = chosen if problems else chosen[1:3]
        opts = opts if optimizers else ["random", DEFAULT_OPTIMIZER]
    cells = [(p.name, o, budget, runs, s) for s in seed_list for p in chosen for o in opts]
    by_seed: dict[str, dict[str, dict[int, dict[str, Any]]]] = {
        p.name: {o: {} for o in opts} for p in chosen}

    def done(name: str, opt: str, s: int, res: dict[str, Any]) -> None:
        by_seed[name][opt][s] = res
        log(f"{name:34s} {opt:15s} " + (f"seed {s} " if seeds else "")
            + f"FR {res['fr']:.1f} mean {res['mean_sims']} median {res['median_sims']} "
            f"best {res['best']}")

    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            for measured in pool.map(_cell, cells):
                done(*measured)
    else:
        for args in cells:
            done(*_cell(args))
    results = {name: {o: pooled([cell[s] for s in seed_list]) if seeds else cell[seed_list[0]]
                      for o, cell in per.items()} for name, per in by_seed.items()}
    internal = ("sims_total", "sims_to_falsify")
    out = []
    for p in chosen:
        res = {o: {k: v for k, v in results[p.name][o].items() if k not in internal}
               for o in opts}
        if seeds:
            for o in opts:
                res[o]["by_seed"] = {str(s): {k: v for k, v in by_seed[p.name][o][s].items()
                                              if k not in internal} for s in seed_list}
        entry: dict[str, Any] = {
            "name": p.name, "dimension": len(p.space()["dims"]),
            "random_fr": res["random"]["fr"] if "random" in res else None,
            "results": res, "description": p.description, "controller": p.controller,
            "scenario": p.scenario, "space": p.space()["name"], "spec": p.spec or None,
            "sims_total": {o: results[p.name][o]["sims_total"] for o in opts}}
        if "random" in res and DEFAULT_OPTIMIZER in res:
            entry["default_vs_random"] = _versus(res[DEFAULT_OPTIMIZER], res["random"])
            if seeds:
                entry["default_vs_random"]["seeds_met"] = sum(
                    _versus(by_seed[p.name][DEFAULT_OPTIMIZER][s],
                            by_seed[p.name]["random"][s])["target_met"] for s in seed_list)
        out.append(entry)
    return {"problems": out, "default_optimizer": DEFAULT_OPTIMIZER, "budget": budget,
            "runs": runs, "seed": seed, **({"seeds": seed_list} if seeds else {}),
            "wall_s": time.perf_counter() - t0}


def _versus(default: dict[str, Any], random: dict[str, Any]) -> dict[str, Any]:
    """The target: FR >= random's and mean <= 1/3 of random's; where random falsified
    nothing (no mean), a default that falsified something meets it."""
    ratio = (default["mean_sims"] / random["mean_sims"]
             if default["mean_sims"] is not None and random["mean_sims"] else None)
    met = default["fr"] >= random["fr"] and (
        ratio <= 1 / 3 if ratio is not None else random["fr"] == 0 < default["fr"])
    return {"fr_gain": default["fr"] - random["fr"], "mean_ratio": ratio, "target_met": met}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; one JSON object on stdout with ``--json``, progress on stderr."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.falsification", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--quick", action="store_true",
                    help="2 problems, random and the default, 2 runs at budget 30 (a smoke run)")
    ap.add_argument("--workers", type=int, default=1, help="processes, one cell each")
    ap.add_argument("--problems", default=None, help="comma-separated problem names")
    ap.add_argument("--optimizers", default=None, help="comma-separated optimizer names")
    ap.add_argument("--runs", type=int, default=None, help=f"runs per cell (default {RUNS})")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", default=None,
                    help="run every cell on each seed and pool the runs: '0-6' or '0,3,5'")
    args = ap.parse_args(argv)
    # "is not None": an empty --problems '' (or --optimizers, --seeds) ran the defaults, the
    # whole benchmark without --quick, with exit 0
    try:
        seeds = _seeds(args.seeds) if args.seeds is not None else None
    except ValueError:
        ap.error(f"--seeds {args.seeds!r}: give seeds as '0-6' or '0,3,5' (non-negative "
                 "integers)")
    problems = args.problems.split(",") if args.problems is not None else None
    optimizers = args.optimizers.split(",") if args.optimizers is not None else None
    _check_args(ap, problems, optimizers, args)
    out = run_all(quick=args.quick, workers=args.workers, problems=problems,
                  optimizers=optimizers, runs=args.runs, seed=args.seed, seeds=seeds,
                  log=lambda msg: print(msg, file=sys.stderr, flush=True))
    out = json_safe(out)  # -inf and NaN as null: the output is JSON (allow_nan=False holds it)
    print(json.dumps(out, allow_nan=False) if args.json
          else json.dumps(out, indent=2, allow_nan=False))
    return 0


def _check_args(ap: argparse.ArgumentParser, problems: list[str] | None,
                optimizers: list[str] | None, args: argparse.Namespace) -> None:
    """Exit 2 (``ap.error``) on an unknown problem or optimizer, a ``pkg.module:Class``
    optimizer that cannot be loaded, ``--runs`` below 1, a negative ``--seed`` or ``--workers``
    outside [1, the machine's limit]: each used to run nothing and exit 0, fall back to the
    default, or end in a traceback (exit 1, which says "a finding")."""
    from edsr.errors import EdsrError
    from falsification.errors import InvalidCampaign
    from falsification.executors import check_workers
    from falsification.optimizers import get_optimizer

    names = [p.name for p in PROBLEMS]
    for name in problems if problems is not None else []:
        if name not in names:
            ap.error(f"--problems {name!r} is unknown; problems are {', '.join(names)}")
    for name in optimizers if optimizers is not None else []:
        if name not in OPTIMIZERS and ":" not in name:
            ap.error(f"--optimizers {name!r} is unknown; optimizers are "
                     f"{', '.join(OPTIMIZERS)} (or pkg.module:Class)")
        if name not in OPTIMIZERS:
            try:
                get_optimizer(name)  # loads the plug-in, as each cell would
            except EdsrError as exc:
                ap.error(f"--optimizers {name!r}: {exc}")
    if args.runs is not None and args.runs < 1:
        ap.error(f"--runs must be >= 1, got {args.runs}")
    if args.seed < 0:
        ap.error(f"--seed must be >= 0, got {args.seed}")
    try:
        check_workers(args.workers)  # falsify's --workers check: >= 1, the machine's limit
    except InvalidCampaign as exc:
        ap.error(str(exc))


def _seeds(text: str) -> list[int]:
    """'0-6' -> [0, ..., 6]; '0,3,5' -> [0, 3, 5]; ValueError otherwise."""
    out: list[int] = []
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        first, last = int(lo), int(hi) if sep else int(lo)
        if first < 0 or last < first:
            raise ValueError(text)
        out += range(first, last + 1)
    if not out or len(set(out)) != len(out):
        raise ValueError(text)
    return out


if __name__ == "__main__":
    sys.exit(main())
