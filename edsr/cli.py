"""The ``edsr`` command line: ``simulate`` and ``figures`` here, others from entry points.

Exit codes (DESIGN.md): 0 ok; 1 a property was violated; 2 bad input; 3 internal error.
Every subcommand takes ``--json``: exactly one JSON object on stdout, human output on stderr.
"""

from __future__ import annotations

import functools
import json
import os
import sys
import traceback
from collections.abc import Callable
from importlib import metadata
from typing import Any

import click

from .errors import EdsrError

EXIT_OK, EXIT_VIOLATED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def emit_json(obj: Any) -> None:
    """Write one JSON object to stdout (NaN/inf become null: stdout stays valid JSON)."""
    click.echo(json.dumps(_json_safe(obj), sort_keys=False))


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    return obj


def guarded(fn: Callable[..., int | None]) -> Callable[..., None]:
    """Map the suite's errors to exit codes: EdsrError -> 2 (message only), others -> 3."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        try:
            code = fn(*args, **kwargs)
        except EdsrError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(EXIT_BAD_INPUT)
        except (click.exceptions.Exit, click.ClickException, KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # an internal error is a bug: say so, keep the trace optional
            click.echo(f"internal error: {type(exc).__name__}: {exc}", err=True)
            if os.environ.get("EDSR_DEBUG"):
                traceback.print_exc()
            else:
                click.echo("(set EDSR_DEBUG=1 for the traceback)", err=True)
            sys.exit(EXIT_INTERNAL)
        sys.exit(code or EXIT_OK)

    return wrapper


class _LazyGroup(click.Group):
    """Adds subcommands declared under the ``edsr.commands`` entry-point group on demand."""

    def _entry_points(self) -> dict[str, metadata.EntryPoint]:
        return {ep.name: ep for ep in metadata.entry_points(group="edsr.commands")}

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(self._entry_points()))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        cmd = super().get_command(ctx, cmd_name)
        if cmd is not None:
            return cmd
        ep = self._entry_points().get(cmd_name)
        if ep is None:
            return None
        try:
            loaded = ep.load()
        except (ImportError, AttributeError) as exc:
            return _unavailable(cmd_name, str(exc))
        return loaded if isinstance(loaded, click.Command) else None


def _unavailable(name: str, why: str) -> click.Command:
    @click.command(name=name, help=f"(unavailable: {why})",
                   context_settings={"ignore_unknown_options": True})
    @click.argument("args", nargs=-1, type=click.UNPROCESSED)
    def cmd(args: tuple[str, ...]) -> None:
        click.echo(f"error: edsr {name} is not available in this installation ({why}); "
                   "reinstall with `pip install -e .`", err=True)
        sys.exit(EXIT_INTERNAL)

    return cmd


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="edsr-suite")
def main() -> None:
    """Verification and falsification suite for the EDSR lane-change controller."""


scenario_argument = click.argument("scenario", required=False, default="paper")
set_option = click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                          help="Override one scenario field, e.g. --set attack.kappa=0.3.")
json_option = click.option("--json", "as_json", is_flag=True,
                           help="Print one JSON object on stdout.")


@main.command()
@scenario_argument
@click.option("--controller", default="edsr", show_default=True,
              help="Registered controller: edsr, baseline or edsr_repaired (docs/REPAIR.md).")
@click.option("--seed", default=0, show_default=True, type=int, help="HDV random seed.")
@set_option
@click.option("--mcap", "mcap_path", type=click.Path(dir_okay=False), default=None,
              help="Record the run to this MCAP file.")
@json_option
@guarded
def simulate(scenario: str, controller: str, seed: int, overrides: tuple[str, ...],
             mcap_path: str | None, as_json: bool) -> int:
    """Run the closed loop once. Exit 0 if every barrier stayed >= 0, else 1 (also when the
    run diverged)."""
    from .controllers import make_controller
    from .scenario import load_scenario
    from .simulator import kernel_for
    from .simulator import simulate as run
    from .trajectory import summary

    sc = load_scenario(scenario, overrides)
    ctrl = make_controller(controller, sc)
    recorder = None
    if mcap_path is not None:
        from .recording import McapRecorder  # the one module that imports mcap

        recorder = McapRecorder(mcap_path)
    traj = run(sc, ctrl, seed=seed, recorder=recorder)
    out = summary(traj)
    out["kernel"] = kernel_for(sc, ctrl)
    if mcap_path is not None:
        out["mcap"] = mcap_path
    if as_json:
        emit_json(out)
    else:
        _print_summary(out)
    return EXIT_OK if _safe(out) else EXIT_VIOLATED


def _safe(out: dict[str, Any]) -> bool:
    """Every barrier >= 0 and the run did not diverge (a diverged run is never safe)."""
    return bool(out["min_barrier"] >= 0 and not out["diverged"])


def _print_summary(out: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(stderr=False)
    verdict = ("[green]safe[/green]" if _safe(out) else
               "[red]UNSAFE (diverged)[/red]" if out["diverged"] else "[red]UNSAFE[/red]")
    con.print(f"[bold]{out['controller']}[/bold] on {out['scenario']} (seed {out['seed']}): "
              f"{out['termination']} at t={out['t_end']:.2f} s, {verdict}, "
              f"{out['qp_solves']} QP solves, {out['qp_infeasible']} infeasible")
    tab = Table("barrier", "min", "unsafe intervals [s]")
    for k, v in out["min_barrier_by_pair"].items():
        iv = out["unsafe_intervals"].get(k, [])
        tab.add_row(f"b_{k}", f"{v:.3f}", ", ".join(f"[{a:.2f}, {b:.2f}]" for a, b in iv))
    for k, v in out["min_barrier_other"].items():
        tab.add_row(k, f"{v:.3f}", "")
    con.print(tab)
    ea, eb = out["eps_range"]["A"], out["eps_range"]["B"]
    con.print(f"speed error eps_A in [{ea[0]:.2f}, {ea[1]:.2f}] m/s, "
              f"eps_B in [{eb[0]:.2f}, {eb[1]:.2f}] m/s; wall {out['wall_s']:.2f} s")


@main.command()
@scenario_argument
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Directory for the PNG files.")
@click.option("--seed", default=0, show_default=True, type=int)
@set_option
@json_option
@guarded
def figures(scenario: str, out_dir: str, seed: int, overrides: tuple[str, ...],
            as_json: bool) -> int:
    """Write the paper's figures 2-11 for EDSR and the baseline as PNG."""
    from .figures import write_figures
    from .scenario import load_scenario

    sc = load_scenario(scenario, overrides)
    paths = write_figures(sc, out_dir, seed=seed)
    if as_json:
        emit_json({"scenario": sc.name, "seed": seed, "figures": [str(p) for p in paths]})
    else:
        for p in paths:
            click.echo(str(p))
    return EXIT_OK
