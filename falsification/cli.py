"""``edsr falsify``: run a falsification campaign from the command line.

Exit codes: 0 nothing falsified, 1 a counterexample was found, 2 bad input, 3 internal error,
no simulation ran (every one failed: ``failed_sims == sims_total``) or the ``--executor``
cluster has had no worker for its grace period (``--resume`` continues), 130 interrupted. With
``--json``, one JSON object on stdout and nothing else; the summary and the progress (a bar on
a terminal, a plain line at least every 10 s otherwise) go to stderr.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import pickle
import re
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from edsr.cli import (
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_VIOLATED,
    ContractCommand,
    emit_error,
    emit_json,
    guarded,
)
from edsr.outputs import named_dir, output_dir, path_kind
from edsr.progress import ProgressLine, stderr_is_terminal
from edsr.scenario import distinct_assignments, load_scenario

from .campaign import Campaign, CampaignResult, all_failed, rank, run_campaign
from .errors import ClusterLost, InvalidCampaign, InvalidSpace
from .executors import open_executor
from .ledger import LEDGER_NAME, Ledger
from .objectives import is_simulated, make_objective
from .optimizers import DEFAULT_OPTIMIZER, OPTIMIZERS, get_optimizer
from .sinks import default_sink
from .spaces import BUILTIN_SPACES, SearchSpace, get_space

#: Parameters a ``--resume`` takes from the ledger when they are not given again (the
#: campaign's inputs; ``workers`` and ``address`` are not stored: the results do not depend
#: on them). docs/FALSIFICATION.md's ``--resume`` row lists them (tests/test_docs_contract.py).
_CAMPAIGN_ARGS = ("scenario", "controller", "space", "optimizer", "optimizer_options",
                  "objective", "spec", "budget", "runs", "seed", "overrides")

_LIST_ARGS = ("overrides", "optimizer_options")


@click.command(name="falsify", cls=ContractCommand)
@click.argument("scenario", required=False, default="paper")
@click.option("--controller", default=None, metavar="NAME",
              help="Controller to falsify: edsr, baseline, ...  [required; a --resume takes "
                   "it from the ledger]")
@click.option("--space", default="eq30", show_default=True,
              help=f"Search space: a built-in ({', '.join(BUILTIN_SPACES)}) or a TOML file.")
@click.option("--optimizer", default=DEFAULT_OPTIMIZER, show_default=True,
              help=f"One of {', '.join(OPTIMIZERS)}, or pkg.module:Class.")
@click.option("--optimizer-option", "optimizer_options", multiple=True, metavar="KEY=VALUE",
              help="An option of the optimizer's class, e.g. --optimizer-option popsize=12 "
                   "(cmaes), --optimizer-option no_local_search=True (dual_annealing).")
@click.option("--objective", default=None,
              help="Robustness: safety, uub(bound=5,t_settle=10), feasible, "
                   "pkg.mod:factory(...); join with + for the minimum. Default: safety, or "
                   "none when an STL --spec is given.")
@click.option("--spec", default=None, metavar="STL",
              help="STL requirement (rtamt syntax) over the run's signals, e.g. "
                   "\"always((b_B_H >= 0) and (v_max_A >= 0))\"; default: the space file's spec.")
@click.option("--budget", default=300, show_default=True, type=click.IntRange(min=1),
              help="Simulations per run.")
@click.option("--runs", default=1, show_default=True, type=click.IntRange(min=1),
              help="Independent runs (spawned seeds).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
              help="Campaign seed.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1),
              help="Local worker processes (1: serial).")
@click.option("--executor", "address", default=None, metavar="URL",
              help="dask.distributed scheduler, e.g. tcp://host:8786.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a field of the base scenario, e.g. --set hdv.policy=drivable.")
@click.option("--out", default=None, type=click.Path(file_okay=False),
              help="Campaign directory (ledger and counterexamples); default falsify-out/<...>.")
@click.option("--resume", is_flag=True,
              help="Continue the campaign in --out; the flags of its inputs not given "
                   "again come from its ledger (not --workers or --executor: give "
                   "them again, or it runs serially).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.pass_context
@guarded
def falsify(ctx: click.Context, **args: Any) -> int:
    """Search SCENARIO (default: paper) for an attack or HDV behaviour that defeats a controller."""
    t0 = time.perf_counter()
    given = ctx.get_parameter_source("workers") != click.core.ParameterSource.DEFAULT
    if args["address"] and given:
        raise click.BadParameter("give either --workers or --executor, not both",
                                 param_hint="--workers")
    out = _out_dir(args)
    ledger_path = out / LEDGER_NAME
    # path_kind, not Path.is_file: a name over NAME_MAX raised from there (exit 3)
    ledger_kind = path_kind(ledger_path, "--out", shown=str(out))
    stored: dict[str, Any] = {}
    if args["resume"]:
        if ledger_kind != "file":
            raise click.BadParameter(f"{out} holds no campaign ledger ({LEDGER_NAME}); "
                                     "check the path, or drop --resume to start one",
                                     param_hint="--out")
        ledger = Ledger(ledger_path)
        try:
            _check_state(ledger, out, resume=True)
            stored = ledger.get_dict("args") or {}
        finally:
            ledger.close()
        for name in _CAMPAIGN_ARGS:
            source = ctx.get_parameter_source(name)
            if source == click.core.ParameterSource.DEFAULT and name in stored:
                args[name] = (tuple(stored[name]) if name in _LIST_ARGS else stored[name])
    elif ledger_kind != "file" and ledger_kind != "missing":
        raise click.BadParameter(f"{out} already holds a campaign; pass --resume to continue "
                                 "it or choose another --out", param_hint="--out")
    elif ledger_kind == "file":
        # a ledger killed before its config was stored holds no campaign: it is taken over
        ledger = Ledger(ledger_path)
        try:
            _check_state(ledger, out, resume=False)
        finally:
            ledger.close()
    if not args["controller"]:
        raise click.UsageError("Missing option '--controller' (the controller to falsify, "
                               "e.g. --controller baseline).")
    # Every bad input is found here, before anything is written: a rejected command leaves no
    # ledger behind that would refuse the corrected one ("already holds a campaign").
    chosen = (ctx.get_parameter_source("optimizer") != click.core.ParameterSource.DEFAULT
              or (args["resume"] and "optimizer" in stored))
    campaign = _campaign(args, optimizer_given=chosen)
    args["optimizer"] = campaign.optimizer
    try:
        simulated = _simulated(campaign, pickled=args["workers"] > 1 and not args["address"])
    except InvalidCampaign as exc:
        if exc.field != "--spec" or args["spec"] is not None:
            raise
        # the space file's spec: name its key, as its parse errors do (spaces.py)
        why = str(exc).removeprefix("--spec ")
        raise InvalidSpace(f"spec (in {args['space']}): {why}", field="spec") from None
    lost = ""
    # The executor too (a bad or unreachable --executor) is checked before the ledger is made.
    with open_executor(workers=args["workers"], address=args["address"]) as executor:
        output_dir(out, "--out")
        with _campaign_lock(out):
            ledger = Ledger(ledger_path)
            try:
                # the check again, under the lock: two fresh starts at once both passed it
                _check_state(ledger, out, resume=args["resume"])
                _remove_stale_temporaries(out)
                # a refused --resume changes nothing; config and args are one transaction
                ledger.start(campaign.fingerprint(),
                             {k: list(v) if k in _LIST_ARGS else _portable(k, v)
                              for k, v in args.items() if k in _CAMPAIGN_ARGS})
                sink = default_sink(out, simulated=simulated)
                with _progress(campaign, enabled=True) as tick:
                    try:
                        result = run_campaign(campaign, executor=executor,
                                              workers=args["workers"], ledger=ledger,
                                              sink=sink, progress=tick)
                    except ClusterLost as exc:
                        lost = f"{exc}; {_kept(ledger.count())} in {out / LEDGER_NAME}"
            finally:
                ledger.close()
    if lost:
        return _cluster_lost(lost, out, as_json=args["as_json"])
    _report(result, args, out, time.perf_counter() - t0)
    if result.falsified_runs:
        return EXIT_VIOLATED
    return EXIT_INTERNAL if all_failed(result) else EXIT_OK


def _kept(sims: int) -> str:
    return f"{sims} finished simulation{'' if sims == 1 else 's'} kept"


def _cluster_lost(why: str, out: Path, *, as_json: bool) -> int:
    """Exit 3 with one line: the dask cluster has had no worker for the grace period, what is
    kept and what to do (the campaign waited in as_completed for ever until 2026-12-25)."""
    message = (f"{why}; restart the cluster's workers, then run the same command with "
               f"--resume --out {out}")
    if as_json:
        emit_error(EXIT_INTERNAL, message, "--executor")
    click.echo(f"error: {message}", err=True)
    return EXIT_INTERNAL


#: The file a running campaign holds an exclusive lock on, in its directory.
LOCK_NAME = ".lock"


@contextlib.contextmanager
def _campaign_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``DIR/.lock`` while the campaign runs; exit 2 naming
    ``--out`` when another process holds it. Two campaigns started at once both passed the
    "already holds a campaign" check and ran into the same ledger (until 2026-12-25)."""
    try:
        handle = open(out / LOCK_NAME, "a")  # held for the whole campaign
    except OSError as exc:
        raise InvalidCampaign(f"--out {str(out)!r}: cannot open {LOCK_NAME} "
                              f"({exc.strerror or exc})", field="--out") from None
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InvalidCampaign(f"--out {str(out)!r}: another campaign is running in {out}; "
                                  "wait for it to end or choose another --out",
                                  field="--out") from None
        yield  # the lock goes with the file's closing, or with the process


#: A counterexample's temporary (``edsr.outputs.temporary_beside``: NAME.XXXXXXXX.tmp), or
#: the recorder's inside the sink's (NAME.XXXXXXXX.tmp.YYYYYYYY.tmp, what a SIGKILL while
#: recording leaves: McapRecorder writes its PATH as PATH.YYYYYYYY.tmp).
_CX_TEMPORARY = re.compile(r"cx_.+\.(?:mcap|json)(?:\.[0-9a-f]{8}\.tmp){1,2}")


def _remove_stale_temporaries(out: Path) -> list[str]:
    """Remove the counterexample temporaries a killed campaign left in ``out`` and return
    their names. Safe only under :func:`_campaign_lock`: no other campaign can be writing
    them then (a SIGTERM while a counterexample was recorded left its ``.tmp`` for good, and
    ``--resume`` left it there, until 2026-12-25). Other files are left alone."""
    removed = []
    for path in sorted(out.iterdir()):
        if _CX_TEMPORARY.fullmatch(path.name) and path.is_file():
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
                removed.append(path.name)
    return removed


def _check_state(ledger: Ledger, out: Path, *, resume: bool) -> None:
    """Refuse a ``--resume`` of a ledger that holds no campaign (killed after the file was
    created, before its config was stored: the ``--resume`` asked for ``--controller``, or ran a
    new campaign from the defaults), and a fresh start over a ledger that holds one."""
    if ledger.has_campaign() == resume:
        return
    if resume:
        raise InvalidCampaign(f"--out {str(out)!r}: the campaign in {out} was killed before it "
                              "started; run it again without --resume", field="--out")
    raise click.BadParameter(f"{out} already holds a campaign; pass --resume to continue it or "
                             "choose another --out", param_hint="--out")


def _portable(name: str, value: Any) -> Any:
    """A scenario or space given as a TOML file is stored as its absolute path, so that a
    ``--resume`` from another directory finds it (a relative path was looked up from there)."""
    if name in ("scenario", "space") and isinstance(value, str) and value.endswith(".toml") \
            and Path(value).is_file():
        return str(Path(value).resolve())
    return value


def _simulated(campaign: Campaign, *, pickled: bool = False) -> bool:
    """Whether the campaign's objective simulates; ``pickled``: also refuse (exit 2) an
    objective that cannot be pickled, as ``--workers`` ships it to its processes (dask
    ships with cloudpickle, which takes local functions). Every simulation of such a plug-in
    was recorded "worker died twice" (no worker had died), exit 3 after the whole budget."""
    objective = make_objective(campaign.objective, space=campaign.space,
                               scenario=campaign.scenario, controller=campaign.controller,
                               stl=campaign.spec)
    if pickled:
        try:
            pickle.dumps(objective)
        except Exception as exc:  # PicklingError, AttributeError, TypeError: all "cannot"
            raise InvalidCampaign(
                f"--objective {campaign.objective!r} cannot be pickled to worker processes "
                f"({type(exc).__name__}: {exc}); make the plug-in return an instance of a "
                "module-level class or a module-level function, or run with --workers 1",
                field="--objective") from None
    return is_simulated(objective)


def _out_dir(args: dict[str, Any]) -> Path:
    """The campaign directory: ``--out``, or a new ``falsify-out/<...>`` when it is not given.
    An empty ``--out ''`` is bad input (:func:`edsr.outputs.named_dir`); it was taken for no
    ``--out`` and the campaign ran into ./falsify-out/ (until 2026-12-24)."""
    if args["out"] is not None:
        return Path(named_dir(args["out"], "--out"))
    if args["resume"]:
        raise click.BadParameter("--resume needs the campaign directory: pass --out DIR",
                                 param_hint="--out")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    name = f"{args['controller'] or 'none'}-{Path(args['space']).stem}-{args['optimizer']}"
    return Path("falsify-out") / f"{name}-seed{args['seed']}-{stamp}"


def _campaign(args: dict[str, Any], *, optimizer_given: bool = True) -> Campaign:
    """The campaign the flags describe. The space file's ``[optimizer]`` table gives the
    optimizer when ``--optimizer`` is not given, and its options (before ``--optimizer-option``,
    which wins on the same key) when the campaign runs the optimizer it names."""
    sets = distinct_assignments(args["overrides"])
    base = load_scenario(args["scenario"], overrides=sets)
    space = get_space(args["space"])
    _refuse_sets_the_space_replaces(sets, space)
    space = space.bind(base, controller=args["controller"])
    optimizer = args["optimizer"]
    if not optimizer_given and space.optimizer:
        optimizer = space.optimizer
    if optimizer not in OPTIMIZERS and ":" not in optimizer:
        raise click.BadParameter(f"unknown optimizer {optimizer!r}; use one of "
                                 f"{', '.join(OPTIMIZERS)} or pkg.module:Class",
                                 param_hint="--optimizer")
    if args["spec"] is not None and not args["spec"].strip():  # it ran safety, exit 0
        raise InvalidCampaign(f"--spec {args['spec']!r} is empty: give an STL formula, e.g. "
                              "\"always(b_B_H >= 0)\", or leave --spec out", field="--spec")
    spec = args["spec"] if args["spec"] is not None else space.spec
    objective = args["objective"] if args["objective"] is not None else (
        "" if spec else "safety")
    options = []
    for text in args["optimizer_options"]:
        key, eq, value = text.partition("=")
        if not eq or not key.strip():
            raise click.BadParameter(f"{text!r} is not KEY=VALUE, e.g. popsize=12",
                                     param_hint="--optimizer-option")
        options.append((key.strip(), value.strip()))
    if space.optimizer_options and space.optimizer in ("", optimizer):
        get_optimizer(optimizer, space.optimizer_options,
                      where=f"[optimizer] in space {space.name!r}:")
        given = {k for k, _ in options}
        options = [o for o in space.optimizer_options if o[0] not in given] + options
    return Campaign(scenario=base, space=space, controller=args["controller"],
                    optimizer=optimizer, optimizer_options=tuple(options),
                    objective=objective, spec=spec,
                    budget=args["budget"], runs=args["runs"], seed=args["seed"])


def _refuse_sets_the_space_replaces(sets: Sequence[str], space: SearchSpace) -> None:
    """A ``--set`` of a field an overrides entry of the space also sets: the space's is
    applied after the base scenario's at every point, so the ``--set`` would change no
    simulation of the campaign (it did, silently, until 2026-12-25)."""
    searched = {text.split("=", 1)[0].strip(): text for text in space.overrides}
    for text in sets:
        key = text.split("=", 1)[0].strip()
        if key in searched:
            raise InvalidCampaign(
                f"--set {text.strip()!r}: space {space.name!r} sets {key} at every point "
                f"(its overrides entry {searched[key]!r}), after the base scenario's --set, so "
                f"the --set would change no simulation; drop it, or use a space that leaves "
                f"{key} alone", field=key)


class _progress:
    """Progress on stderr: a rich bar on a terminal, else a plain line at least every
    ``EDSR_PROGRESS_S`` seconds (simulations done, falsified runs so far, best robustness)."""

    def __init__(self, campaign: Campaign, *, enabled: bool) -> None:
        self.console = Console(stderr=True)
        terminal = stderr_is_terminal() and self.console.is_terminal
        self.total = campaign.runs * campaign.budget
        self.bar = Progress(TextColumn("falsify"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("sims  best {task.fields[best]}"), TimeElapsedColumn(),
                            console=self.console, disable=not (enabled and terminal))
        self.task = self.bar.add_task("sims", total=self.total, best="-")
        self.line = ProgressLine("falsify") if enabled and not terminal else None
        self.best = math.nan
        self.sims = 0
        self.falsified: set[int] = set()
        self.lock = threading.Lock()

    def __enter__(self) -> Any:
        self.bar.start()
        if self.line is not None:
            self.line.__enter__()

        def tick(run: int, sims: int, robustness: float) -> None:
            with self.lock:
                self.sims += 1
                if rank(robustness) < rank(self.best):
                    self.best = robustness
                if robustness < 0:
                    self.falsified.add(run)
                self.bar.update(self.task, advance=1, best=f"{self.best:.4g}")
                status = (f"{self.sims}/{self.total} sims, {len(self.falsified)} run(s) "
                          f"falsified, best robustness {self.best:.4g}")
            if self.line is not None:
                self.line.update(status)

        return tick

    def __exit__(self, *exc: object) -> None:
        self.bar.stop()
        if self.line is not None:
            self.line.__exit__(*exc)


def _report(result: CampaignResult, args: dict[str, Any], out: Path, wall_s: float) -> None:
    data = result.to_json()
    data["wall_s"] = wall_s
    data["out"] = str(out)
    data["executor"] = args["address"] or ("serial" if args["workers"] == 1 else
                                           f"process_pool({args['workers']})")
    for line in summary_lines(result, wall_s):  # first: a stdout that fails ends the command
        click.echo(line, err=True)
    if args["as_json"]:
        emit_json(data)


def summary_lines(result: CampaignResult, wall_s: float) -> list[str]:
    """The human summary: what was falsified, how fast, and whether simulations failed."""
    if result.falsified_runs:
        speed = (f"sims to first counterexample: mean {result.sims_mean:.1f}, median "
                 f"{result.sims_median:g}")
    else:
        speed = "no counterexample found"
    lines = [f"{result.controller} on {result.space} with {result.optimizer}: falsified "
             f"{result.falsified_runs}/{result.runs} runs (FR {result.falsification_rate:.2f}), "
             f"{speed}; best robustness {result.best_robustness:.4g}; {result.sims_total} sims "
             f"in {wall_s:.1f} s"]
    if not result.sims_total:
        lines.append(f"FAILED: no simulation was run ({result.optimizer} evaluated no point), "
                     "so nothing was searched")
    elif all_failed(result):
        lines.append(f"FAILED: every simulation failed ({result.failed_sims} of "
                     f"{result.sims_total}), so nothing was searched; first error: "
                     f"{result.first_error}")
    elif result.failed_sims:
        lines.append(f"warning: {result.failed_sims} of {result.sims_total} simulations failed "
                     f"(robustness NaN, never counted as a pass); first error: "
                     f"{result.first_error}")
    lines += [f"  counterexample: {path}" for path in result.counterexamples]
    return lines
