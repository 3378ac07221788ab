"""The evidence a report shows, gathered with the suite's own functions (never re-implemented).

Each part is one call into the package that owns it:

* the run: :func:`edsr.simulator.simulate` recorded by :class:`edsr.recording.McapRecorder`;
* properties: :func:`property_tests.runs.results` (:func:`edsr.properties.check_all` on one
  simulation) over a derandomized sample of :func:`property_tests.strategies.cases`;
* falsification: :func:`falsification.run_campaign` with its ledger and MCAP sink, as
  ``edsr falsify`` runs it;
* certificates: :func:`verification.certify.certify_all` against
  :data:`verification.expected.EXPECTED`;
* the audit: :func:`verification.audit.audit_trajectory` on the run file read back by
  :func:`edsr.recording.load_run`, as ``edsr audit`` does.

Every number comes with the command that reproduces it (:attr:`Evidence.commands`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import shlex
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from edsr.controllers import make_controller, scenario_for
from edsr.errors import InvalidScenario
from edsr.outputs import output_dir, output_files
from edsr.properties import (
    CLAIMED_UUB_SIGNAL,
    PROPERTIES,
    PropertyResult,
    UubBound,
    run_uub_bound,
)
from edsr.recording import McapRecorder, load_run
from edsr.scenario import Scenario, load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory, summary
from property_tests.strategies import BASE, Case

from .html import PAGE_NAME
from .profiles import Profile

#: Files of the report directory written by the report itself (removed before a rewrite).
FALSIFY_DIR = "falsify"
PROPERTIES_DIR = "properties"
RUN_FILE = "run.mcap"

Progress = Callable[[str], None]


def _sets(overrides: Sequence[str]) -> str:
    return "".join(f" --set {shlex.quote(o)}" for o in overrides)


@dataclass(frozen=True, slots=True, kw_only=True)
class RunEvidence:
    """The report's own run: the scenario as given, recorded to ``run.mcap``."""

    trajectory: Trajectory
    summary: dict[str, Any]
    uub: UubBound
    mcap: str
    command: str


@dataclass(frozen=True, slots=True, kw_only=True)
class PropertyEvidence:
    """One property of :data:`edsr.properties.PROPERTIES` over the generated sample.

    ``worst`` is the result with the smallest margin (the first such case), ``worst_case`` its
    case, recorded to ``worst_mcap`` and re-run by ``worst_command``.
    """

    name: str
    cases: int
    held: int
    margins: tuple[float, ...]
    worst: PropertyResult
    worst_case: Case
    worst_trajectory: Trajectory
    worst_mcap: str
    worst_command: str
    #: cases on which the property held only vacuously (nothing to check: a run that ended
    #: before t_settle, a bound no run inside the speed box can break); counted in ``held``
    vacuous: int = 0

    @property
    def violated(self) -> int:
        return self.cases - self.held


@dataclass(frozen=True, slots=True, kw_only=True)
class CampaignEvidence:
    """A short falsification campaign and its best (lowest-robustness) run.

    ``robustness[r]`` is run ``r``'s robustness per simulation, in simulation order (from the
    campaign's ledger). ``best_mcap`` is the best counterexample's run file when a run was
    falsified, else a recording of the least robust point found (``best_is_counterexample``
    False).
    """

    result: Any  # falsification.CampaignResult
    robustness: tuple[tuple[float, ...], ...]
    best_run: int
    best_robustness: float
    best_is_counterexample: bool
    best_trajectory: Trajectory
    best_mcap: str
    command: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Evidence:
    """Everything one report page shows."""

    scenario_arg: str
    overrides: tuple[str, ...]
    controller: str
    seed: int
    profile: Profile
    scenario: Scenario
    paper: Scenario
    run: RunEvidence
    properties: tuple[PropertyEvidence, ...]
    campaign: CampaignEvidence
    claims: tuple[dict[str, Any], ...]
    claims_expected: dict[str, tuple[str, str]]
    audit: Any  # verification.AuditReport
    commands: dict[str, str]
    wall_s: dict[str, float]


# --------------------------------------------------------------------------- the run


def gather_run(scenario: Scenario, scenario_arg: str, overrides: Sequence[str], controller: str,
               seed: int, out: Path) -> RunEvidence:
    """Simulate and record the report's run to ``out/run.mcap``."""
    path = out / RUN_FILE
    traj = simulate(scenario, controller, seed=seed, recorder=McapRecorder(path))
    cmd = (f"edsr simulate {shlex.quote(scenario_arg)} --controller {controller} --seed {seed}"
           f"{_sets(overrides)} --mcap {RUN_FILE} --json")
    return RunEvidence(trajectory=traj, summary=summary(traj),
                       uub=run_uub_bound(traj, signal=CLAIMED_UUB_SIGNAL), mcap=RUN_FILE,
                       command=cmd)


# --------------------------------------------------------------------------- properties


@contextlib.contextmanager
def _without_local_constants() -> Iterator[None]:
    """Hypothesis without the constants of the local modules imported so far.

    Since 6.131 Hypothesis sometimes draws a literal found in the source of the *local* modules
    loaded (not site-packages, not the stdlib), so a derandomized sample depended on what else
    the process had imported: the report's fourth case moved from seed 2023 to 670 once the
    audit and the falsifier were imported, and pytest drew other cases than ``edsr report``
    (found by helper 61, 2026-12-25). That pool is private (``providers._get_local_constants``
    and its cache ``CONSTANTS_CACHE``); where it does not exist there is nothing to hold back,
    and ``tests/report/test_verdict.py`` fails if a later Hypothesis moves it.
    """
    try:
        from hypothesis.internal.conjecture import providers
        from hypothesis.internal.constants_ast import Constants
    except ImportError:   # a Hypothesis without local constants
        yield
        return
    original = getattr(providers, "_get_local_constants", None)
    cache = getattr(getattr(providers, "CONSTANTS_CACHE", None), "cache", None)
    if original is None or cache is None:
        yield
        return
    empty = Constants()
    cache.clear()         # it holds the pool's values per kind of draw
    providers._get_local_constants = lambda: empty
    try:
        yield
    finally:
        providers._get_local_constants = original
        cache.clear()


def sample_cases(n: int, *, scenario_arg: str, overrides: Sequence[str],
                 controller: str | None = None) -> list[Case]:
    """``n`` cases of :func:`property_tests.strategies.cases`, derandomized (the same every time,
    whatever else the process imported: :func:`_without_local_constants`).

    Each case runs on the report's scenario with the report's ``--set`` overrides first, then
    the property suite's :data:`~property_tests.strategies.BASE` and the drawn overrides (less
    those of a field ``controller`` forces: ``edsr_repaired`` runs its own fallback, backup,
    where BASE says hold). Each is checked as ``controller`` will run it.
    """
    from hypothesis import HealthCheck, Phase, given, settings

    from property_tests.strategies import cases

    drawn: list[Case] = []

    @settings(max_examples=n, derandomize=True, database=None, deadline=None,
              phases=(Phase.generate,), suppress_health_check=list(HealthCheck))
    @given(case=cases(base=(*overrides, *BASE)))
    def collect(case: Case) -> None:
        drawn.append(case)

    with _without_local_constants():
        collect()
    out = [dataclasses.replace(c, scenario_name=scenario_arg) for c in drawn[:n]]
    for c in out:  # bad input before anything is simulated or written
        try:
            sc = c.scenario(controller)
            if controller is not None:
                scenario_for(controller, sc)
        except InvalidScenario as exc:
            raise InvalidScenario(
                f"a property case of the report is not a valid scenario: {exc}. The cases "
                f"apply your --set overrides, then {' '.join(BASE)} and their own draws "
                f"({' '.join(c.overrides[len(overrides) + len(BASE):])}), so an override "
                "that only some HDV policies accept cannot be reported on", field=exc.field
            ) from None
    return out


def _record_case(case: Case, controller: str, path: Path) -> Trajectory:
    # the case as property_tests.runs.results judged it (edsr_repaired refused BASE's
    # qp.on_infeasible=hold here, after every property case had been simulated)
    return simulate(case.scenario(controller), controller, seed=case.seed,
                    recorder=McapRecorder(path))


def gather_properties(cases: Sequence[Case], controller: str, out: Path
                      ) -> tuple[PropertyEvidence, ...]:
    """Every property's verdict on every case; the worst case of each is recorded."""
    from property_tests.runs import results

    verdicts = [results(c, controller) for c in cases]
    _clean(out / PROPERTIES_DIR, ("case*.mcap",))
    (out / PROPERTIES_DIR).mkdir(parents=True, exist_ok=True)
    recorded: dict[Case, tuple[Trajectory, str]] = {}
    rows = []
    for name in PROPERTIES:
        margins = [v[name].margin for v in verdicts]
        k = min(range(len(cases)), key=lambda i: (_order(margins[i]), i))
        case = cases[k]
        if case not in recorded:
            rel = f"{PROPERTIES_DIR}/case{k:03d}.mcap"
            recorded[case] = (_record_case(case, controller, out / rel), rel)
        traj, rel = recorded[case]
        rows.append(PropertyEvidence(
            name=name, cases=len(cases), held=sum(v[name].held for v in verdicts),
            vacuous=sum(v[name].held and v[name].vacuous for v in verdicts),
            margins=tuple(margins), worst=verdicts[k][name], worst_case=case,
            worst_trajectory=traj, worst_mcap=rel,
            worst_command=case.command(controller).replace(" --json", f" --mcap {rel} --json")))
    return tuple(rows)


def _order(margin: float) -> float:
    return -math.inf if math.isnan(margin) else margin


# --------------------------------------------------------------------------- falsification


def _clean(directory: Path, patterns: Sequence[str]) -> None:
    """Remove what an earlier report wrote into ``directory`` (only files of ``patterns``)."""
    if not directory.is_dir():
        return
    for pattern in patterns:
        for p in directory.glob(pattern):
            p.unlink()


def gather_campaign(scenario: Scenario, scenario_arg: str, overrides: Sequence[str],
                    controller: str, profile: Profile, out: Path, *, workers: int = 1
                    ) -> CampaignEvidence:
    """Run the profile's campaign exactly as ``edsr falsify`` builds it (same Campaign, sink,
    ledger), then read each run's robustness per simulation back from the ledger."""
    from falsification import (
        Campaign,
        Ledger,
        default_sink,
        get_space,
        open_executor,
        run_campaign,
    )
    from falsification.ledger import LEDGER_NAME

    directory = out / FALSIFY_DIR
    _clean(directory, ("ledger.sqlite*", "cx_*.mcap", "cx_*.json", "closest_*.mcap"))
    directory.mkdir(parents=True, exist_ok=True)
    campaign = Campaign(scenario=scenario, space=get_space(profile.space).bind(scenario),
                        controller=controller, optimizer=profile.optimizer,
                        objective=profile.objective, budget=profile.campaign_budget,
                        runs=profile.campaign_runs, seed=0)
    ledger = Ledger(directory / LEDGER_NAME)
    try:
        with open_executor(workers=workers) as executor:
            result = run_campaign(campaign, executor=executor, workers=workers, ledger=ledger,
                                  sink=default_sink(directory))
        curves = []
        for r in range(campaign.runs):
            sims = ledger.sims(r)
            curves.append(tuple(float(sims[s][1].robustness) for s in sorted(sims)))
    finally:
        ledger.close()
    cmd = (f"edsr falsify {shlex.quote(scenario_arg)} --controller {controller} "
           f"--space {profile.space} --optimizer {profile.optimizer} "
           f"--objective {profile.objective} --budget {profile.campaign_budget} "
           f"--runs {profile.campaign_runs} --seed 0{_sets(overrides)} "
           f"--out {FALSIFY_DIR}-again --json")
    found = {rr.run: (rr, Path(rr.counterexample), rr.sims_to_falsify - 1)
             for rr in result.run_results
             if rr.counterexample is not None and rr.sims_to_falsify is not None}
    if found:
        values = {r: curves[r][k] for r, (_, _, k) in found.items()}
        best, path, _ = found[min(values, key=lambda r: (values[r], r))]
        traj = load_run(path).trajectory
        return CampaignEvidence(result=result, robustness=tuple(curves), best_run=best.run,
                                best_robustness=values[best.run], best_is_counterexample=True,
                                best_trajectory=traj, best_mcap=f"{FALSIFY_DIR}/{path.name}",
                                command=cmd)
    best = min(result.run_results, key=lambda rr: (rr.best_robustness, rr.run))
    point = tuple(best.best_point[n] for n in campaign.space.names)
    name = f"closest_{controller}_run{best.run}.mcap"
    traj = simulate(campaign.space.scenario_at(point, scenario), controller,
                    seed=best.sim_seed, recorder=McapRecorder(
                        directory / name, extra_metadata={"point": best.best_point,
                                                          "robustness": best.best_robustness}))
    return CampaignEvidence(result=result, robustness=tuple(curves), best_run=best.run,
                            best_robustness=best.best_robustness, best_is_counterexample=False,
                            best_trajectory=traj, best_mcap=f"{FALSIFY_DIR}/{name}", command=cmd)


# --------------------------------------------------------------------------- verification


def gather_claims() -> tuple[tuple[dict[str, Any], ...], dict[str, tuple[str, str]]]:
    """``edsr certify --json``'s claims and the pinned (status, kind) of each."""
    from verification.certify import certify_all
    from verification.expected import EXPECTED

    claims = tuple(r.to_json() for r in certify_all())
    return claims, {k: (s.value, kind) for k, (s, kind) in EXPECTED.items()}


def gather_audit(out: Path) -> Any:
    """``edsr audit run.mcap``: the audit of the recorded run, read back from its file."""
    from verification.audit import audit_trajectory

    return audit_trajectory(load_run(out / RUN_FILE).trajectory)


# --------------------------------------------------------------------------- all of it


def page_scenario_arg(scenario_arg: str) -> str:
    """The SCENARIO the page's commands name: a scenario file as an absolute path (they are run
    from the page's directory), a built-in name as it is. A file is a file whatever its name
    (``load_scenario`` reads ``myscen`` as one; only ``*.toml`` was resolved, and every command
    on such a page exited 2 "unknown scenario")."""
    if Path(scenario_arg).is_file() or scenario_arg.lower().endswith(".toml"):
        return str(Path(scenario_arg).resolve())
    return scenario_arg



def gather(scenario_arg: str, *, controller: str, profile: Profile, out: Path, seed: int = 0,
           overrides: Sequence[str] = (), workers: int = 1,
           progress: Progress | None = None) -> Evidence:
    """Gather every part of the page (the slow part of ``edsr report``).

    Raises
    ------
    edsr.errors.EdsrError
        A bad scenario, override or controller name (before anything is simulated).
    """
    import time

    say = progress or (lambda _msg: None)
    overrides = tuple(overrides)
    scenario_arg = page_scenario_arg(scenario_arg)
    scenario = load_scenario(scenario_arg, overrides)
    make_controller(controller, scenario)  # an unknown name is bad input, before any work
    # the property cases are built from the same overrides: a case they make invalid is bad
    # input too, found before anything is written
    cases = sample_cases(profile.property_cases, scenario_arg=scenario_arg, overrides=overrides,
                         controller=controller)
    # so is a directory that cannot be made, or one in the way of a file it writes
    output_files(output_dir(out, "--out"), (PAGE_NAME, RUN_FILE), "--out",
                 subdirs=(PROPERTIES_DIR, FALSIFY_DIR))
    # the old page goes first: a report killed or failing midway leaves no page that links
    # evidence it has already removed or replaced (index.html is written last, atomically)
    (out / PAGE_NAME).unlink(missing_ok=True)
    wall: dict[str, float] = {}

    def timed(part: str, fn: Callable[[], Any]) -> Any:
        say(f"{part} ...")
        t0 = time.perf_counter()
        value = fn()
        wall[part] = time.perf_counter() - t0
        return value

    run = timed("run", lambda: gather_run(scenario, scenario_arg, overrides, controller, seed,
                                          out))
    props = timed("properties", lambda: gather_properties(cases, controller, out))
    campaign = timed("falsification", lambda: gather_campaign(
        scenario, scenario_arg, overrides, controller, profile, out, workers=workers))
    claims, expected = timed("certificates", gather_claims)
    audit = timed("audit", lambda: gather_audit(out))
    commands = {
        "report": (f"edsr report {shlex.quote(scenario_arg)} --controller {controller} "
                   f"--profile {profile.name} --seed {seed}{_sets(overrides)} --out DIR"),
        "run": run.command,
        "replay": f"edsr replay {RUN_FILE} --json",
        "falsify": campaign.command,
        "certify": "edsr certify --json",
        "audit": f"edsr audit {RUN_FILE} --json",
    }
    return Evidence(scenario_arg=scenario_arg, overrides=overrides, controller=controller,
                    seed=seed, profile=profile, scenario=scenario,
                    paper=load_scenario("paper"), run=run, properties=props,
                    campaign=campaign, claims=claims, claims_expected=expected, audit=audit,
                    commands=commands, wall_s=wall)
