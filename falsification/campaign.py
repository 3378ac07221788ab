"""Campaigns: R independent falsification runs with spawned seeds, measured like ARCH-COMP.

Run ``r`` uses ``SeedSequence(seed, spawn_key=(r,))``: its child 0 drives the optimizer, its
child 1 gives the simulation seed (the HDV's random policy). Each run stops at its first
counterexample (robustness < 0) or at the budget. The result reports the falsification rate
and the mean and median number of simulations to the first counterexample over falsified runs
(the index of the first falsifying simulation + 1; a batch optimizer may have run the rest of
that batch, counted in ``sims_total``).

Example
-------
>>> from edsr.scenario import load_scenario
>>> from falsification.spaces import get_space
>>> base = load_scenario("paper")
>>> c = Campaign(scenario=base, space=get_space("eq30").bind(base), controller="edsr",
...              optimizer="random", objective="falsification.synthetic:safe", budget=20, runs=2)
>>> run_campaign(c).falsified_runs
0
"""

from __future__ import annotations

import json
import math
import statistics
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from edsr.scenario import Scenario

from .errors import ClusterLost, InvalidCampaign
from .executors import Outcome, SerialExecutor, concurrency, evaluate_all, executor_slots
from .ledger import Ledger
from .objectives import make_objective
from .optimizers import DEFAULT_OPTIMIZER, StopSearch, get_optimizer
from .sinks import CounterexampleSink
from .spaces import SearchSpace
from .stl import parse_stl

#: What an optimizer sees for a simulation that failed (robustness NaN) or was infinitely
#: robust (+inf): bad, but finite. -inf never reaches an optimizer: it falsifies, so the run
#: stops first.
FAILED_PENALTY = 1e12


def rank(robustness: float) -> tuple[float, bool]:
    """Sort key of robustness values, most falsifying first: -inf first, then the numbers,
    +inf, and NaN (a failed simulation: never a pass, never a falsification) last.
    A value falsifies when ``robustness < 0``, which is False for NaN."""
    nan = math.isnan(robustness)
    return (math.inf if nan else robustness, nan)


def failed(out: Outcome) -> bool:
    """A simulation that gave no robustness: the objective raised, the worker died, or the
    value is NaN."""
    return out.status != "ok" or math.isnan(out.robustness)

Progress = Callable[[int, int, float], None]


@dataclass(frozen=True, slots=True, kw_only=True)
class Campaign:
    """Everything that determines a campaign's result (the executor does not)."""

    scenario: Scenario
    space: SearchSpace
    controller: str
    optimizer: str = DEFAULT_OPTIMIZER
    optimizer_options: tuple[tuple[str, str], ...] = ()
    objective: str = "safety"
    spec: str = ""
    budget: int = 300
    runs: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("budget", "runs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidCampaign(f"--{name} must be an integer >= 1, got --{name}={v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidCampaign(f"--seed must be an integer >= 0, got --seed={self.seed!r}")
        if self.spec:
            parse_stl(self.spec)
        get_optimizer(self.optimizer, self.optimizer_options)  # a bad option fails here
        if not self.objective and not self.spec:
            raise InvalidCampaign("the campaign has no objective; give --objective or --spec")
        if not self.space.is_bound:
            raise InvalidCampaign(f"space {self.space.name!r} is not bound to the scenario; "
                                  "call space.bind(scenario)")

    def fingerprint(self) -> dict[str, Any]:
        """JSON-able identity of the campaign, stored in the ledger to guard ``--resume``."""
        return {"scenario": self.scenario.to_dict(), "space": self.space.to_dict(),
                "controller": self.controller, "optimizer": self.optimizer,
                "objective": self.objective, "budget": self.budget, "runs": self.runs,
                "seed": self.seed, **({"spec": self.spec} if self.spec else {}),
                **({"optimizer_options": [list(o) for o in self.optimizer_options]}
                   if self.optimizer_options else {})}

    def run_seeds(self, run: int) -> tuple[np.random.SeedSequence, int]:
        """(optimizer seed, simulation seed) of run ``run``."""
        ss = np.random.SeedSequence(self.seed, spawn_key=(run,))
        opt, sim = ss.spawn(2)
        return opt, int(sim.generate_state(1)[0])


@dataclass(frozen=True, slots=True, kw_only=True)
class RunResult:
    """One run: ``sims_to_falsify`` is None when the run was not falsified."""

    run: int
    sim_seed: int
    sims: int
    falsified: bool
    sims_to_falsify: int | None
    best_robustness: float
    best_point: dict[str, float]
    failed_sims: int
    counterexample: str | None = None
    first_error: str | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class CampaignResult:
    """The campaign's figures; :meth:`to_json` gives the CLI's JSON object."""

    controller: str
    space: str
    optimizer: str
    objective: str
    scenario: str
    budget: int
    runs: int
    seed: int
    falsified_runs: int
    falsification_rate: float
    sims_mean: float | None
    sims_median: float | None
    sims_total: int
    failed_sims: int
    best_robustness: float
    counterexamples: tuple[str, ...]
    run_results: tuple[RunResult, ...]
    first_error: str | None = None
    spec: str = ""
    wall_s: float = field(default=0.0, compare=False)

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["counterexamples"] = list(self.counterexamples)
        out["runs_detail"] = out.pop("run_results")
        return _finite(out)


def all_failed(result: CampaignResult) -> bool:
    """No simulation gave a robustness, or none ran at all (an optimizer that evaluated no
    point): the campaign searched nothing (``edsr falsify`` exits 3, not "safe"; the report
    says so too)."""
    return result.failed_sims == result.sims_total


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v


#: The evaluation cache identifies unit points on this grid: a point within it of one already
#: simulated (scipy's finite-difference probes are ~1.5e-8 apart) is answered from the cache.
CACHE_QUANTUM = 1e-6
#: A run whose optimizer asks only already simulated points this many times the budget is over.
REPEAT_LIMIT = 20


class _RunEvaluator:
    """The ``evaluate`` an optimizer calls: budget, cache, ledger replay, first counterexample.

    Every point is snapped to the :data:`CACHE_QUANTUM` grid of the unit cube; a point already
    simulated in this run is answered from the cache and costs no simulation. New points are
    simulated in index order, ``window`` at a time, and the run stops at the first
    counterexample: simulations after it in its batch are not started (serially) or not kept
    (at most ``window - 1`` in flight on a pool), so ``sims`` and ``sims_to_falsify`` count
    exactly the simulations started before it, whatever the executor.
    """

    def __init__(self, c: Campaign, run: int, objective: Any, sim_seed: int, executor: Executor,
                 ledger: Ledger | None, progress: Progress | None, window: int = 1,
                 cancel: threading.Event | None = None) -> None:
        self.cancel = cancel or threading.Event()  # set: the campaign was interrupted
        self.c, self.run, self.objective, self.sim_seed = c, run, objective, sim_seed
        self.executor, self.ledger, self.progress = executor, ledger, progress
        self.window = max(1, window)
        self.replayed = ledger.sims(run) if ledger else {}
        self.points: list[tuple[float, ...]] = []
        self.outcomes: list[Outcome] = []
        self.cache: dict[str, Outcome] = {}
        self.repeats = 0
        self.stopped = False
        #: Which unit coordinates wrap (periodic dimensions); optimizers may read it.
        self.periodic = c.space.periodic
        names = getattr(objective, "part_names", None)
        self.width: int | None = len(names) if names is not None else (
            None if hasattr(objective, "parts") else 1)

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        return self.evaluate_parts(batch)[0]

    def evaluate_parts(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robustness ``(k,)`` and per-conjunct robustness ``(k, m)`` of a ``(k, dim)`` batch
        (``m = 1`` when the objective has no parts); failed simulations give
        :data:`FAILED_PENALTY`."""
        if self.stopped or self.cancel.is_set():
            raise StopSearch
        batch = np.atleast_2d(np.asarray(batch, dtype=float))
        wrap = np.asarray(self.periodic, dtype=bool)
        units = np.where(wrap, np.mod(batch, 1.0), np.clip(batch, 0.0, 1.0))
        units = np.round(units / CACHE_QUANTUM) * CACHE_QUANTUM
        points = [self.c.space.from_unit(u) for u in units]
        keys = [json.dumps(p) for p in points]
        new: list[int] = []
        seen: set[str] = set()
        for j, key in enumerate(keys):
            if key in self.cache or key in seen:
                continue
            if len(self.points) + len(new) >= self.c.budget:
                break
            seen.add(key)
            new.append(j)
        for i in range(0, len(new), self.window):
            if self.cancel.is_set():  # interrupted: start nothing more
                self.stopped = True
                raise StopSearch
            chunk = new[i:i + self.window]
            done, lost = self._simulate([points[j] for j in chunk], [keys[j] for j in chunk])
            for j, out in zip(chunk, done, strict=True):
                if out is None:  # the cluster was lost with it in flight: the rest waits
                    break        # for --resume, which asks the same points again
                self.points.append(points[j])
                self.outcomes.append(out)
                self.cache[keys[j]] = out
                if self.ledger is not None and len(self.points) - 1 not in self.replayed:
                    self.ledger.record(self.run, len(self.points) - 1, keys[j], out)
                self._tick(out)
                if out.robustness < 0:
                    self.stopped = True
                    raise StopSearch
            if lost is not None:
                raise lost
        self.repeats += len(keys) - len(new)
        if (len(self.points) >= self.c.budget or any(k not in self.cache for k in keys)
                or self.repeats > REPEAT_LIMIT * self.c.budget):
            self.stopped = True
            raise StopSearch
        outs = [self.cache[k] for k in keys]
        values = np.array([o.robustness for o in outs], dtype=float)
        if self.width is None:  # a plug-in's parts without names: as many as the first batch's
            self.width = max(1, max(len(o.parts) for o in outs))
        width = self.width  # one width for the whole run: a batch of failures has no parts,
        # and its rows of width 1 among rows of 14 crashed the bandits (exit 3)
        parts = np.array([o.parts if len(o.parts) == width else (o.robustness,) * width
                          for o in outs], dtype=float)
        return (np.where(np.isfinite(values), values, FAILED_PENALTY),
                np.where(np.isfinite(parts), parts, FAILED_PENALTY))

    def _simulate(self, points: list[tuple[float, ...]], keys: list[str]
                  ) -> tuple[list[Outcome | None], ClusterLost | None]:
        """Outcomes of simulations ``len(self.points) + i``, from the ledger where it has them;
        when the executor's cluster was lost, the error and None for each unfinished one."""
        n0 = len(self.points)
        outcomes: list[Outcome | None] = [None] * len(points)
        todo = []
        for j, key in enumerate(keys):
            hit = self.replayed.get(n0 + j)
            if hit is None:
                todo.append(j)
                continue
            if hit[0] != key:
                raise InvalidCampaign(
                    f"--resume: run {self.run} simulation {n0 + j} was {hit[0]} in the ledger "
                    f"but is {key} now; the optimizer or its options changed, start a new --out")
            outcomes[j] = hit[1]

        def done(i: int, out: Outcome) -> None:
            outcomes[todo[i]] = out

        try:
            evaluate_all(self.executor,
                         [(self.objective, points[j], self.sim_seed) for j in todo], done)
        except ClusterLost as exc:  # the finished ones are kept (recorded by the caller)
            return outcomes, exc
        return outcomes, None

    def _tick(self, out: Outcome) -> None:
        if self.progress is not None:
            self.progress(self.run, len(self.points), out.robustness)


def _run_one(c: Campaign, run: int, objective: Any, executor: Executor, ledger: Ledger | None,
             sink: CounterexampleSink | None, progress: Progress | None,
             window: int = 1, cancel: threading.Event | None = None) -> RunResult:
    opt_seed, sim_seed = c.run_seeds(run)
    ev = _RunEvaluator(c, run, objective, sim_seed, executor, ledger, progress, window, cancel)
    try:
        optimizer = get_optimizer(c.optimizer, c.optimizer_options)
        optimizer.minimize(ev, c.space.dim, budget=c.budget, seed=opt_seed)
    except StopSearch:
        pass
    values = np.array([o.robustness for o in ev.outcomes], dtype=float)
    best = min(range(len(values)), key=lambda i: rank(float(values[i])), default=-1)
    falsifying = np.flatnonzero(values < 0)
    first = int(falsifying[0]) if len(falsifying) else None
    path = None
    if first is not None and sink is not None:
        known = ledger.counterexample(run) if ledger else None
        if known is not None and known[0] == first and Path(known[1]).is_file():
            path = known[1]
        else:
            point = ev.points[first]
            path = str(sink.write(c.space.as_dict(point), _scenario_of(objective, c, point),
                                  c.controller, sim_seed, float(values[first])))
            if ledger is not None:
                ledger.set_counterexample(run, first, path)
    return RunResult(
        run=run, sim_seed=sim_seed, sims=len(values), falsified=first is not None,
        sims_to_falsify=None if first is None else first + 1,
        best_robustness=float(values[best]) if best >= 0 else math.nan,
        best_point=c.space.as_dict(ev.points[best]) if best >= 0 else {},
        failed_sims=sum(map(failed, ev.outcomes)), counterexample=path,
        first_error=next((_first_line(o) for o in ev.outcomes if failed(o)), None))


def _first_line(out: Outcome) -> str:
    return (out.error or f"robustness {out.robustness}").splitlines()[0]


def _scenario_of(objective: Any, c: Campaign, point: tuple[float, ...]) -> Scenario:
    """The scenario the objective simulated at ``point`` (it may set its own horizon)."""
    if hasattr(objective, "scenario_for"):
        return objective.scenario_for(point)
    for member in getattr(objective, "members", ()):
        if hasattr(member, "scenario_for"):
            return member.scenario_for(point)
    return c.space.scenario_at(point, c.scenario)


def _result(future: Future[RunResult]) -> RunResult:
    """``future.result()``, waking every 0.2 s: a SIGINT that the kernel delivered to another
    thread sets Python's flag but does not interrupt the main thread's untimed lock wait, so
    the Ctrl-C was never seen and the campaign hung (1 in ~5 group interrupts, measured); the
    main thread runs the handler when it wakes."""
    while True:
        try:
            return future.result(timeout=0.2)
        except TimeoutError:
            continue


def run_campaign(c: Campaign, *, executor: Executor | None = None, workers: int = 1,
                 ledger: Ledger | None = None, sink: CounterexampleSink | None = None,
                 progress: Progress | None = None) -> CampaignResult:
    """Run the campaign; same :class:`Campaign` gives the same result on any executor.

    Parameters
    ----------
    c : Campaign
        What to run.
    executor : concurrent.futures.Executor, optional
        Where simulations run (default: serially in this thread).
    workers : int
        Size of the executor's pool; sets how many runs are driven at once.
    ledger : Ledger, optional
        Commit every simulation; on a ledger that already holds some, replay them.
    sink : CounterexampleSink, optional
        Where each run's first counterexample is written.
    progress : callable, optional
        ``progress(run, sims_done_in_run, robustness)`` after each simulation.

    Raises
    ------
    ClusterLost
        The executor's dask cluster has had no worker for its grace period; the simulations
        finished until then are in ``ledger`` (a ``--resume`` continues).
    """
    t0 = time.perf_counter()
    executor = executor or SerialExecutor()
    objective = make_objective(c.objective, space=c.space, scenario=c.scenario,
                               controller=c.controller, stl=c.spec)
    if ledger is not None:
        ledger.check_config(c.fingerprint())
    workers = executor_slots(executor, workers)
    drivers = min(c.runs, concurrency(executor, workers))

    window = 1 if isinstance(executor, SerialExecutor) else workers

    cancel = threading.Event()

    def one(r: int) -> RunResult:
        return _run_one(c, r, objective, executor, ledger, sink, progress, window, cancel)

    if drivers == 1:
        results = [one(r) for r in range(c.runs)]
    else:
        pool = ThreadPoolExecutor(drivers, thread_name_prefix="falsify-run")
        futures = [pool.submit(one, r) for r in range(c.runs)]
        try:
            results = [_result(f) for f in futures]
        except BaseException:
            # Ctrl-C (or a failing run) in the main thread: the drivers stop at their next
            # evaluation and runs not started never start; pool.map's exit joined every
            # driver to its full budget (25 s and 4000 simulations after a Ctrl-C)
            cancel.set()
            for f in futures:
                f.cancel()
            pool.shutdown(wait=True)
            raise
        pool.shutdown(wait=True)
    hits = [r.sims_to_falsify for r in results if r.sims_to_falsify is not None]
    return CampaignResult(
        controller=c.controller, space=c.space.name, optimizer=c.optimizer,
        objective=c.objective, spec=c.spec, scenario=c.scenario.name, budget=c.budget, runs=c.runs,
        seed=c.seed, falsified_runs=len(hits), falsification_rate=len(hits) / c.runs,
        sims_mean=float(statistics.fmean(hits)) if hits else None,
        sims_median=float(statistics.median(hits)) if hits else None,
        sims_total=sum(r.sims for r in results), failed_sims=sum(r.failed_sims for r in results),
        best_robustness=min((r.best_robustness for r in results), key=rank),
        first_error=next((r.first_error for r in results if r.first_error), None),
        counterexamples=tuple(r.counterexample for r in results if r.counterexample),
        run_results=tuple(results), wall_s=time.perf_counter() - t0)
