"""The throughput benchmark of the fast closed loop against the reference path.

Measured, in one process, side by side:

* ``qp_us``: median microseconds per solve for every installed backend on the logged QPs
  (``tests/qp/logged_qps.npz``, vertex form, from real runs);
* ``qp_us_in_loop``: the same for ``goldfarb_idnani`` called as the fast loop calls it, from
  compiled code (no Python call, no conversion), median over the logged QPs of the mean of
  :data:`IN_LOOP_REPEATS` solves;
* ``run_ms``: median milliseconds per full 15 s run of the paper scenario
  (:data:`BENCH_OVERRIDES`: ``qp.on_infeasible=hold``, ``sim.stop_on_completion=false``, so
  that every run lasts T_f unless it diverges), per controller, on the fast path (default
  scenario: ``sim.kernel=fast``, ``qp.backend=goldfarb_idnani`` solved in the compiled loop) and
  on the reference path
  (:data:`REFERENCE_OVERRIDES`: the Python loop, corner enumeration, cvxpy);
* ``run_cpu_ms``: the same runs in CPU time of the process (``time.process_time``), which
  other tenants of a shared machine disturb less than the wall clock;
* ``ratio``: reference / fast medians (wall);
* ``repaired_vs_edsr``: ``edsr_repaired`` / ``edsr`` fast-path medians, wall and CPU (the
  repaired controller's runs last T_f; EDSR's diverge near 13 s on these settings);
* ``pool_start_s``: seconds to start a pool and warm every worker (imports, numba cache load).
* ``runs_per_s``: fast-path runs per second with :func:`edsr.simulator.simulate_many` and 1
  or 2 worker processes;
* ``agreement``: per controller, whether both paths give the same outcome on seeds 0-9 —
  same termination, steps (completion step), QP solve and infeasibility counts, and min
  barrier within 1e-3 * max(1, |min barrier|) and of the same sign — on the benchmark runs;
  ``agreement_default`` the same on the unmodified paper scenario (the ``edsr simulate``
  default);
  ``agreement_default_exact`` the same again against the reference kernel with quadprog
  (:data:`EXACT_REFERENCE_OVERRIDES`), min barrier within :data:`EXACT_TOL`: the kernels
  without cvxpy's tolerance, which on ``edsr_repaired``'s backup QPs (objective ~1e6) moves
  A's steering by ~1e-3 rad where the exact optimum is 0;
* ``agreement_count``: on how many of the seeds the two paths agree;
* ``agreement_controls``: the same agreement count for pairs that differ in one thing only, to
  tell an implementation error from the runs' own sensitivity. ``reference_exact_vs_cvxpy``:
  the reference kernel with the exact active-set QP (``goldfarb_idnani``) against the reference
  path (cvxpy), i.e. the QP solver alone; ``fast_vs_reference_exact``: the two kernels with the
  same exact QP; ``fast_vs_fast_perturbed``: the fast path against itself with x_A(0) moved by
  :data:`PERTURB_M`;
* ``first_run_s``: the first fast run of the process (numba compiling, or loading its cache).
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from edsr.controllers import without_forced
from edsr.jit import njit
from edsr.qp.goldfarb_idnani import gi_factor, gi_solve, gi_workspace
from edsr.qp.problem import BACKENDS, get_backend
from edsr.scenario import load_scenario
from edsr.simulator import simulate, simulate_many
from edsr.trajectory import summary

BENCH_OVERRIDES = ("qp.on_infeasible=hold", "sim.stop_on_completion=false")
REFERENCE_OVERRIDES = ("qp.backend=cvxpy", "sim.kernel=reference")
#: The kernel check without cvxpy's interior-point tolerance: the reference kernel with
#: quadprog, an exact active-set solver written apart from the fast loop's goldfarb_idnani.
EXACT_REFERENCE_OVERRIDES = ("qp.backend=quadprog", "sim.kernel=reference")
#: Min-barrier tolerance against :data:`EXACT_REFERENCE_OVERRIDES` (relative if large).
EXACT_TOL = 1e-9
CONTROLLERS = ("edsr", "baseline", "edsr_repaired")
MIN_BARRIER_TOL = 1e-3
IN_LOOP_REPEATS = 200
#: The initial-state perturbation of the ``fast_vs_fast_perturbed`` control, m (in x_A).
PERTURB_M = 1e-9


def _outcome(traj: Any) -> dict[str, Any]:
    s = summary(traj)
    return {"termination": s["termination"], "steps": s["steps"], "qp_solves": s["qp_solves"],
            "qp_infeasible": s["qp_infeasible"], "qp_failures": s["qp_failures"],
            "min_barrier": s["min_barrier"]}


def same_outcome(a: dict[str, Any], b: dict[str, Any], tol: float = MIN_BARRIER_TOL) -> bool:
    """Outcome agreement as the issue states it (min barrier within ``tol``, default 1e-3,
    relative if large, and on the same side of 0: a run safe on one path and unsafe on the
    other, +4e-4 against -4e-4, agreed until 2026-12-25)."""
    keys = ("termination", "steps", "qp_solves", "qp_infeasible", "qp_failures")
    if any(a[k] != b[k] for k in keys):
        return False
    ma, mb = a["min_barrier"], b["min_barrier"]
    return bool((ma >= 0) == (mb >= 0) and abs(ma - mb) <= tol * max(1.0, abs(mb)))


def qp_timings(log: Callable[[str], None], quick: bool) -> dict[str, float]:
    """Median microseconds per solve over the logged QPs, per installed backend."""
    from .qp_log import load_fixture

    problems = load_fixture()
    out: dict[str, float] = {}
    for name in BACKENDS:
        try:
            backend = get_backend(name)
        except KeyError:
            continue
        probs = problems[: 30 if name == "cvxpy" or quick else len(problems)]
        for p in probs[:3]:
            backend.solve(p)
        times = []
        for p in probs:
            t0 = time.perf_counter()
            backend.solve(p)
            times.append(time.perf_counter() - t0)
        out[name] = statistics.median(times) * 1e6
        log(f"qp {name:9s} median {out[name]:9.1f} us over {len(probs)} QPs")
    return out


@njit
def _repeat_solve(reps: int, J0: Any, z0: Any, G: Any, h: Any, lb: Any, ub: Any, z: Any,
                  work: Any, active: Any, aux: Any) -> int:
    code = 0
    for _ in range(reps):
        code = gi_solve(J0, z0, G, h, lb, ub, z, work, active, aux)
    return code


def qp_in_loop_us(log: Callable[[str], None]) -> float:
    """Median microseconds per compiled in-loop solve over the logged QPs."""
    from .qp_log import load_fixture

    times = []
    for p in load_fixture():
        n = p.n
        J0, z0 = np.empty((n, n)), np.empty(n)
        gi_factor(p.P, p.q, J0, z0)
        G = np.ascontiguousarray(p.G)
        work, active, aux = gi_workspace(n, G.shape[0])
        args = (J0, z0, G, p.h.copy(), p.lb.copy(), p.ub.copy(), np.empty(n), work, active,
                aux)
        _repeat_solve(1, *args)
        t0 = time.perf_counter()
        _repeat_solve(IN_LOOP_REPEATS, *args)
        times.append((time.perf_counter() - t0) / IN_LOOP_REPEATS)
    out = statistics.median(times) * 1e6
    log(f"qp goldfarb_idnani in the compiled loop: median {out:.2f} us over {len(times)} QPs")
    return out


def run_all(*, quick: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Every figure of the module docstring, as the JSON object ``--json`` prints."""
    seeds = list(range(3 if quick else 10))
    ref_seeds = seeds[:1] if quick else seeds
    bench = load_scenario("paper", BENCH_OVERRIDES)
    t0 = time.perf_counter()
    simulate(bench, "edsr", seed=0)
    first_run_s = time.perf_counter() - t0
    log(f"first fast run (compile or cache load): {first_run_s:.2f} s")
    simulate(bench, "baseline", seed=0)
    out: dict[str, Any] = {"qp_us": qp_timings(log, quick), "qp_us_in_loop": qp_in_loop_us(log),
                           "first_run_s": first_run_s}
    run_ms: dict[str, dict[str, float]] = {"fast": {}, "reference": {}}
    run_cpu_ms: dict[str, dict[str, float]] = {"fast": {}, "reference": {}}
    agreement: dict[str, bool] = {}
    detail: dict[str, list[Any]] = {}
    for ctrl in CONTROLLERS:
        # edsr_repaired refuses BENCH_OVERRIDES' hold (it runs its own backup, as it always did)
        bench_c = load_scenario("paper", without_forced(ctrl, BENCH_OVERRIDES))
        ref_c = load_scenario("paper", without_forced(ctrl, BENCH_OVERRIDES + REFERENCE_OVERRIDES))
        fast_ms, ref_ms, fast_cpu, ref_cpu, rows = [], [], [], [], []
        for seed in ref_seeds:
            tf, wall, cpu = _timed(simulate, bench_c, ctrl, seed=seed)
            fast_ms.append(wall)
            fast_cpu.append(cpu)
            tr, wall, cpu = _timed(simulate, ref_c, ctrl, seed=seed)
            ref_ms.append(wall)
            ref_cpu.append(cpu)
            of, orf = _outcome(tf), _outcome(tr)
            rows.append({"seed": seed, "fast": of, "reference": orf,
                         "same": same_outcome(of, orf)})
            log(f"{ctrl:8s} seed {seed}: fast {fast_ms[-1]:8.1f} ms  reference "
                f"{ref_ms[-1]:8.1f} ms  same={rows[-1]['same']}  "
                f"({of['termination']} {of['steps']} vs {orf['termination']} {orf['steps']}, "
                f"min b {of['min_barrier']:.6g} vs {orf['min_barrier']:.6g})")
        for seed in seeds[len(ref_seeds):]:
            _, wall, cpu = _timed(simulate, bench_c, ctrl, seed=seed)
            fast_ms.append(wall)
            fast_cpu.append(cpu)
        run_ms["fast"][ctrl] = statistics.median(fast_ms)
        run_ms["reference"][ctrl] = statistics.median(ref_ms)
        run_cpu_ms["fast"][ctrl] = statistics.median(fast_cpu)
        run_cpu_ms["reference"][ctrl] = statistics.median(ref_cpu)
        agreement[ctrl] = all(r["same"] for r in rows)
        detail[ctrl] = rows
    out["run_cpu_ms"] = run_cpu_ms
    out["run_ms"] = run_ms
    out["ratio"] = {c: run_ms["reference"][c] / run_ms["fast"][c] for c in CONTROLLERS}
    # issue 13: edsr_repaired must cost at most 1.5x edsr per run on the fast path
    out["repaired_vs_edsr"] = {
        "wall": run_ms["fast"]["edsr_repaired"] / run_ms["fast"]["edsr"],
        "cpu": run_cpu_ms["fast"]["edsr_repaired"] / run_cpu_ms["fast"]["edsr"]}
    out["agreement"] = agreement
    out["agreement_count"] = {c: sum(r["same"] for r in detail[c]) for c in CONTROLLERS}
    out["agreement_controls"] = _controls(ref_seeds, detail, log)
    default = load_scenario("paper")
    default_ref = load_scenario("paper", REFERENCE_OVERRIDES)
    out["agreement_default"] = {
        c: all(same_outcome(_outcome(simulate(default, c, seed=s)),
                            _outcome(simulate(default_ref, c, seed=s))) for s in seeds)
        for c in CONTROLLERS}
    log(f"agreement on the unmodified paper scenario: {out['agreement_default']}")
    default_exact = load_scenario("paper", EXACT_REFERENCE_OVERRIDES)
    out["agreement_default_exact"] = {
        c: all(same_outcome(_outcome(simulate(default, c, seed=s)),
                            _outcome(simulate(default_exact, c, seed=s)), EXACT_TOL)
               for s in seeds)
        for c in CONTROLLERS}
    log("the same, against the reference kernel with quadprog (an exact QP), min barrier "
        f"within {EXACT_TOL:g}: {out['agreement_default_exact']}")
    pairs = [(bench, s) for s in range(8 if quick else 24)]
    rps: dict[str, float] = {}
    from concurrent.futures import ProcessPoolExecutor

    start_s: dict[str, float] = {}
    for workers in (1, 2):
        # Steady-state throughput of warm workers, as a campaign sees it; the start-up of a
        # pool (spawn, imports, numba cache load per worker) is reported apart.
        t = time.perf_counter()
        with ProcessPoolExecutor(max_workers=workers) as pool:
            simulate_many(pairs[:2 * workers], controller="edsr", workers=workers,
                          reduce=_steps, executor=pool, chunksize=1)
            start_s[str(workers)] = time.perf_counter() - t
            t = time.perf_counter()
            simulate_many(pairs, controller="edsr", workers=workers, reduce=_steps,
                          executor=pool)
            rps[str(workers)] = len(pairs) / (time.perf_counter() - t)
        log(f"runs/s with {workers} warm worker(s): {rps[str(workers)]:.1f} "
            f"(pool start-up {start_s[str(workers)]:.2f} s)")
    out["runs_per_s"] = rps
    out["pool_start_s"] = start_s
    out["agreement_detail"] = detail
    out["scenario_overrides"] = list(BENCH_OVERRIDES)
    out["cpu_count"] = _cpus()
    return out


def _controls(seeds: list[int], detail: dict[str, list[Any]],
              log: Callable[[str], None]) -> dict[str, dict[str, int]]:
    """Agreement counts of the one-difference pairs (module docstring)."""
    out: dict[str, dict[str, int]] = {}
    for ctrl in CONTROLLERS:
        # edsr_repaired refuses BENCH_OVERRIDES' hold (it runs its own backup)
        base = load_scenario("paper", without_forced(ctrl, BENCH_OVERRIDES))
        a = base.vehicles.A
        moved = base.replace(vehicles=dataclasses.replace(
            base.vehicles, A=(a[0] + PERTURB_M, a[1], a[2], a[3])))
        ref_exact = load_scenario("paper", without_forced(
            ctrl, (*BENCH_OVERRIDES, "sim.kernel=reference")))
        counts = {"reference_exact_vs_cvxpy": 0, "fast_vs_reference_exact": 0,
                  "fast_vs_fast_perturbed": 0}
        for row, seed in zip(detail[ctrl], seeds, strict=True):
            exact = _outcome(simulate(ref_exact, ctrl, seed=seed))
            counts["reference_exact_vs_cvxpy"] += same_outcome(exact, row["reference"])
            counts["fast_vs_reference_exact"] += same_outcome(row["fast"], exact)
            counts["fast_vs_fast_perturbed"] += same_outcome(
                row["fast"], _outcome(simulate(moved, ctrl, seed=seed)))
        out[ctrl] = counts
        log(f"{ctrl:8s} agreement controls over {len(seeds)} seeds: {counts}")
    return out


def _timed(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, float, float]:
    """(result, wall ms, CPU ms of this process) of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    res = fn(*args, **kwargs)
    return res, (time.perf_counter() - w0) * 1e3, (time.process_time() - c0) * 1e3


def _steps(traj: Any) -> int:
    return int(traj.steps)


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)


if __name__ == "__main__":
    # A library module (tests/test_layering.py: it may not import the command, benchmarks/
    # __main__.py); run as a script it did nothing and exited 0, --help too, until 2026-12-25.
    print("benchmarks.closed_loop is the benchmarks' library, not a command: run "
          "python -m benchmarks [--json] [--quick]", file=sys.stderr)
    raise SystemExit(2)
