"""The ``edsr`` command line: ``simulate`` and ``figures`` here, others from entry points.

Exit codes (DESIGN.md): 0 ok; 1 a property was violated; 2 bad input (also an output that
cannot be written, stdout included); 3 internal error; 130 interrupted (Ctrl-C). Every
subcommand takes ``--json``: exactly one JSON object on stdout, carrying
:data:`SCHEMA_VERSION`, also on an error (``{"schema_version", "error": {"code", "message",
"field"}}``); human output (tables, summaries, progress) goes to stderr.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import re
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from importlib import metadata
from typing import Any

import click

from .errors import EdsrError, RunFileError
from .outputs import json_safe

EXIT_OK, EXIT_VIOLATED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
#: 128 + SIGINT, what a shell reports for a command stopped by Ctrl-C.
EXIT_INTERRUPTED = 130

#: Version of every ``--json`` object (docs/schemas/): bump it when a documented key is removed
#: or changes type; adding keys does not change it.
SCHEMA_VERSION = 1


def emit_json(obj: Any) -> None:
    """Write one JSON object to stdout (NaN/inf become null: stdout stays valid JSON), with
    ``schema_version`` first. A stdout that cannot be written (a full disk, a reader that has
    gone) ends the command: exit 2, an output that cannot be written (docs/CLI.md), with one
    line on stderr (:func:`_write_stdout`)."""
    if not _write_stdout(_json_line(obj)):
        sys.exit(EXIT_BAD_INPUT)


def emit_error(code: int, message: str, field: str | None) -> None:
    """The ``--json`` form of an error: one object on stdout (the message also goes to stderr).
    When stdout cannot be written, one line on stderr says so and the caller goes on to exit
    with the error's ``code``."""
    _write_stdout(_json_line({"error": {"code": code, "message": message, "field": field}}))


def _json_line(obj: Any) -> str:
    return json.dumps(json_safe({"schema_version": SCHEMA_VERSION, **obj}), sort_keys=False)


def _write_stdout(line: str) -> bool:
    """Write ``line`` to stdout and flush it; False when that fails (ENOSPC on ``> /dev/full``,
    EPIPE as ``BrokenPipeError`` on ``| head -c0``), after one line on stderr naming stdout.

    stdout is not written again (an error object after a failed result failed too, with a
    second traceback, and exit 1, the code for "violated"), and it is pointed at os.devnull:
    the interpreter's last flush would retry the buffered text and fail with a message of its
    own."""
    try:
        click.echo(line)
    except OSError as exc:
        _abandon_stdout()
        with contextlib.suppress(OSError):  # stderr gone too: nothing is left to tell
            click.echo(f"error: cannot write the JSON object to stdout "
                       f"({exc.strerror or exc}); it is lost: send it to a file with room, or "
                       "to a reader that reads it whole", err=True)
        return False
    return True


def _abandon_stdout() -> None:
    """Point stdout at os.devnull: its descriptor when it has one, else ``sys.stdout``."""
    if not _devnull_onto(sys.stdout):  # no descriptor (a test runner's buffer)
        sys.stdout = _DEVNULL.setdefault("stdout", open(os.devnull, "w"))


def _devnull_onto(stream: Any) -> bool:
    """Point ``stream``'s file descriptor at os.devnull; False when it has none."""
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, stream.fileno())
        return True
    except (AttributeError, OSError, ValueError):
        return False
    finally:
        os.close(null)


#: The stand-in for a ``sys.stdout`` without a descriptor, kept open until the interpreter ends.
_DEVNULL: dict[str, Any] = {}


#: How messages name a field, most specific first: "[attack] kappa ...", "--set key 'a.b'",
#: "--budget", "'run.mcap' is truncated", "builder='x'", "unknown key 'dimz'", and last the
#: file: "(in space.toml)".
_FIELD_PATTERNS = (
    re.compile(r"unexpected extra arguments? \((?P<f>[^)]+)\)"),  # click's: the argument
    re.compile(r"--set key '(?P<f>[^']+)'"),  # before "[attack] has no field": the key given
    re.compile(r"\[(?P<f>[\w.]+)\] has no field '(?P<g>[^']+)'"),  # -> "section.name"
    re.compile(r"\[(?P<f>[\w.]+\] \w+)"),
    re.compile(r"(?P<f>--[a-z][\w-]*)"),
    re.compile(r"'(?P<f>[^']+\.(?:mcap|toml|json))'"),
    re.compile(r"\b(?P<f>[a-z_][\w.]*)=\S"),
    re.compile(r"\b(?:key|field|section|dimension|space|scenario|command) '(?P<f>[^']+)'"),
    re.compile(r"\(in (?P<f>[^)]+)\)"),
    re.compile(r"\[\[(?P<f>\w+)\]\]"),
    re.compile(r"^(?P<f>\S+\.toml): "),
)

#: A run file named in a message (``RunFileError`` quotes its path first, whatever its name:
#: ``x.mcap.1a2b3c4d.tmp``, or a ``.toml`` given by mistake, were named "t" and "--mcap"); an
#: empty path is named ``""``, as given (it was null, the value of an internal error).
_RUN_FILE_PATTERN = re.compile(r"'(?P<f>[^']*)'")


def field_of(exc: BaseException) -> str | None:
    """The input an error is about: its ``field`` if it names one, else read off the message
    (``"[attack] kappa must be ..."`` -> ``"attack.kappa"``)."""
    explicit = getattr(exc, "field", None)
    if explicit:
        return str(explicit)
    if isinstance(exc, click.ClickException):
        param = getattr(exc, "param", None)
        hint = getattr(exc, "param_hint", None)
        if param is not None and getattr(param, "opts", None):
            return str(param.opts[0]) if param.param_type_name == "option" else str(param.name)
        if isinstance(hint, str) and hint:
            return hint.strip("'\"")
        if isinstance(hint, Sequence) and hint:
            return str(hint[0])
        if isinstance(exc, click.NoSuchOption):
            return exc.option_name
    text = exc.format_message() if isinstance(exc, click.ClickException) else str(exc)
    patterns: tuple[re.Pattern[str], ...] = _FIELD_PATTERNS
    if isinstance(exc, RunFileError):  # the file, not the "--mcap" of the hint that follows
        patterns = (_RUN_FILE_PATTERN, *patterns)
    for pattern in patterns:
        m = pattern.search(text)
        if m:
            named = m.groupdict()
            return m["f"].replace("] ", ".") + (f".{named['g']}" if named.get("g") else "")
    return None


def guarded(fn: Callable[..., int | None]) -> Callable[..., None]:
    """Map the suite's errors to exit codes: EdsrError -> 2 (message only), Ctrl-C -> 130,
    others -> 3; with ``--json`` each error is also one JSON object on stdout."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        as_json = bool(kwargs.get("as_json"))
        with _guarded_stderr() as stderr:
            try:
                _run_guarded(fn, as_json, args, kwargs)
            except SystemExit as done:
                if stderr.lost and not as_json and done.code in (None, EXIT_OK, EXIT_VIOLATED):
                    # the human output (on stderr) is lost: exit 2 whatever the verdict, as for
                    # a stdout that cannot be written (an error's own code stands); there is
                    # nowhere left to say so
                    sys.exit(EXIT_BAD_INPUT)
                raise

    return wrapper


def _run_guarded(fn: Callable[..., int | None], as_json: bool, args: Any, kwargs: Any) -> None:
    """Run the command body; every outcome leaves as ``SystemExit`` with its exit code."""
    try:
        with _noting_sigint() as sigint:
            code = fn(*args, **kwargs)
        if sigint.seen:  # a library swallowed the KeyboardInterrupt (numba while compiling)
            raise KeyboardInterrupt
    except EdsrError as exc:
        if as_json:
            emit_error(EXIT_BAD_INPUT, str(exc), field_of(exc))
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        interrupted(as_json)
    except click.ClickException as exc:  # raised by the command body: a usage error
        if as_json:
            emit_error(exc.exit_code, exc.format_message(), field_of(exc))
            exc.edsr_reported = True  # type: ignore[attr-defined]
        raise
    except (click.exceptions.Exit, click.exceptions.Abort, SystemExit):
        raise
    except Exception as exc:  # an internal error is a bug: say so, keep the trace optional
        if as_json:
            emit_error(EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {exc}", None)
        click.echo(f"internal error: {type(exc).__name__}: {exc}", err=True)
        if os.environ.get("EDSR_DEBUG"):
            traceback.print_exc()
        else:
            click.echo("(set EDSR_DEBUG=1 for the traceback)", err=True)
        sys.exit(EXIT_INTERNAL)
    sys.exit(code or EXIT_OK)


class _StderrState:
    lost = False


class _GuardedStderr:
    """``sys.stderr`` for a command's duration: a write or flush that fails (ENOSPC on
    ``2>/dev/full``, EPIPE on ``2>&1 | head -c1``) is noted, fd 2 is pointed at os.devnull and
    the command goes on, so that its files are still written and its exit code says what
    happened: rich's EPIPE handler exited 1 and any other failure ended the interpreter on the
    OSError (exit 1, the code for "violated", on a safe run)."""

    def __init__(self, inner: Any, state: _StderrState) -> None:
        self._inner, self._state = inner, state

    def _lose(self) -> None:
        self._state.lost = True
        with contextlib.suppress(OSError):   # no descriptor left to open: nothing to do
            _devnull_onto(self._inner)

    def write(self, text: str) -> int:
        if not self._state.lost:
            try:
                return int(self._inner.write(text))
            except OSError:
                self._lose()
        return len(text)

    def flush(self) -> None:
        if not self._state.lost:
            try:
                self._inner.flush()
            except OSError:
                self._lose()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


@contextlib.contextmanager
def _guarded_stderr() -> Iterator[_StderrState]:
    state = _StderrState()
    inner = sys.stderr
    if inner is None or isinstance(inner, _GuardedStderr):  # closed (2>&-), or already guarded
        yield state
        return
    sys.stderr = _GuardedStderr(inner, state)
    try:
        yield state
    finally:
        sys.stderr = inner


class _SigintSeen:
    seen = False


@contextlib.contextmanager
def _noting_sigint() -> Iterator[_SigintSeen]:
    """SIGINT raises KeyboardInterrupt as usual and is also noted, so that a command whose
    interrupt was caught by a library still exits 130 once it returns."""
    note = _SigintSeen()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield note  # SIGINT ignored (a background job) or handled by the caller: leave it
        return

    def handler(signum: int, frame: Any) -> None:
        note.seen = True
        signal.default_int_handler(signum, frame)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield note
    finally:
        signal.signal(signal.SIGINT, previous)


def interrupted(as_json: bool) -> None:
    """Ctrl-C: say so, exit 130 (never 1, which means "violated / falsified")."""
    if as_json:
        emit_error(EXIT_INTERRUPTED, "interrupted (SIGINT)", None)
    click.echo("interrupted", err=True)
    sys.exit(EXIT_INTERRUPTED)


def run_standalone(main: Callable[..., Any], args: Sequence[str] | None,
                   **extra: Any) -> None:
    """Run a click command's ``main`` so that errors click raises while parsing the command
    line also honour the contract: a JSON error object with ``--json``, Ctrl-C exit 130."""
    argv = list(sys.argv[1:] if args is None else args)
    try:
        rv = main(argv, standalone_mode=False, **extra)
    except click.ClickException as exc:
        if "--json" in argv and not getattr(exc, "edsr_reported", False):
            emit_error(exc.exit_code, exc.format_message(), field_of(exc))
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:  # click turns KeyboardInterrupt into Abort
        interrupted("--json" in argv)
    sys.exit(rv if isinstance(rv, int) else EXIT_OK)


class FiniteFloat(click.ParamType):
    """A finite number (NaN and infinities are bad input), optionally ``>= min``, ``> above``
    and ``<= max`` (click's ``FloatRange`` lets NaN through every bound)."""

    name = "number"

    def __init__(self, min: float | None = None, *, above: float | None = None,
                 max: float | None = None) -> None:
        self.min, self.above, self.max = min, above, max

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> float:
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(x):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        if self.min is not None and x < self.min:
            self.fail(f"{value!r} is below the minimum {self.min:g}", param, ctx)
        if self.above is not None and not x > self.above:
            self.fail(f"{value!r} must be > {self.above:g}", param, ctx)
        if self.max is not None and x > self.max:
            self.fail(f"{value!r} is above the maximum {self.max:.10g}", param, ctx)
        return x


class _ContractMain:
    """``main`` under the contract (see :func:`run_standalone`), for commands and groups."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **extra: Any) -> Any:
        sup = functools.partial(super().main,  # type: ignore[misc]
                                prog_name=prog_name, complete_var=complete_var)
        if not standalone_mode:
            return sup(args, standalone_mode=False, **extra)
        return run_standalone(sup, args, **extra)


class ContractCommand(_ContractMain, click.Command):
    """A command that is its own program (``python -m falsification``) under the contract."""


class _LazyGroup(_ContractMain, click.Group):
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
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
              help="HDV random seed.")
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
    from .scenario import distinct_assignments, load_scenario
    from .simulator import kernel_for
    from .simulator import simulate as run
    from .trajectory import summary

    sc = load_scenario(scenario, distinct_assignments(overrides))
    ctrl = make_controller(controller, sc)
    recorder = None
    if mcap_path is not None:
        from .outputs import output_file
        from .recording import McapRecorder  # the one module that imports mcap

        recorder = McapRecorder(output_file(mcap_path, "--mcap"))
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

    from .trajectory import Termination, backup_note, misreport_note, unusable_note

    con = Console(stderr=True)
    verdict = ("[green]safe[/green]" if _safe(out) else
               "[red]UNSAFE (diverged)[/red]" if out["diverged"] else "[red]UNSAFE[/red]")
    con.print(f"[bold]{out['controller']}[/bold] on {out['scenario']} (seed {out['seed']}): "
              f"{out['termination']} at t={out['t_end']:.2f} s, {verdict}, "
              f"{out['qp_solves']} QP solves, {out['qp_infeasible']} infeasible"
              + unusable_note(out) + backup_note(out))
    con.print(f"{out['termination']}: {Termination(out['termination']).message}")
    if note := misreport_note(out):
        con.print(note)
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
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@set_option
@json_option
@guarded
def figures(scenario: str, out_dir: str, seed: int, overrides: tuple[str, ...],
            as_json: bool) -> int:
    """Write the paper's figures 2-11 for EDSR and the baseline as PNG."""
    from .figures import FIGURE_FILES, write_figures
    from .outputs import output_dir, output_files
    from .scenario import distinct_assignments, load_scenario

    sc = load_scenario(scenario, distinct_assignments(overrides))
    out = output_files(output_dir(out_dir, "--out"), FIGURE_FILES, "--out")
    paths = write_figures(sc, out, seed=seed)
    if as_json:
        emit_json({"scenario": sc.name, "seed": seed, "figures": [str(p) for p in paths]})
    else:
        for p in paths:
            click.echo(str(p), err=True)
    return EXIT_OK
