"""The gate's configuration (``ci/gate.toml``): pinned cases, tolerances, corpus directories.

Every field is checked when the file is read; a mistake raises :class:`GateConfigError` naming
the field, its value and the fix (``edsr gate`` exits 2). Relative paths are resolved against
``[gate] root``, itself relative to the directory of the config file (``".."`` for
``ci/gate.toml``: the repository root).

Example
-------
>>> cfg = load_config(DEFAULT_CONFIG)
>>> cfg.cases[0].name, cfg.tolerances.safety_robustness_abs > 0
('paper-edsr', True)
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from edsr.controllers import CONTROLLERS, scenario_for
from edsr.errors import EdsrError
from edsr.scenario import Scenario, load_scenario
from edsr.tomlfile import read_toml
from edsr.workers import too_many_workers

from .errors import GateConfigError

#: The JUnit suite of the corpus replays (ci.junit), which no pinned case may be named.
CORPUS_SUITE = "corpus"

#: The committed configuration, next to this module.
DEFAULT_CONFIG = Path(__file__).resolve().parent / "gate.toml"

_NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")
_TOP_KEYS = ("gate", "tolerances", "corpus", "case")
_GATE_KEYS = ("root", "baselines", "workers", "strict")
_TOL_KEYS = ("safety_robustness_abs", "safety_robustness_rel")
_CORPUS_KEYS = ("dirs",)
_CASE_KEYS = ("name", "scenario", "controller", "seeds", "overrides", "description",
              "kernel_parity_rel")


@dataclass(frozen=True, slots=True, kw_only=True)
class Tolerances:
    """How much a safety margin may drop before the gate calls it a regression.

    A drop counts when ``new < old - max(safety_robustness_abs, safety_robustness_rel * |old|)``
    (and a rise by as much is an improvement). Runs are bit-exact, so the tolerance only absorbs
    legitimate numerical noise: a change of kernel or QP backend moves b_ij by ~1e-6.

    Attributes
    ----------
    safety_robustness_abs
        Absolute tolerance (units of the worst barrier: b_ij dimensionless, lanes m, speeds m/s).
    safety_robustness_rel
        Relative tolerance, for diverged runs whose robustness is huge and negative.
    """

    safety_robustness_abs: float = 1e-4
    safety_robustness_rel: float = 1e-6

    def __post_init__(self) -> None:
        for name in _TOL_KEYS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (
                    math.isfinite(v) and v >= 0):
                raise GateConfigError(f"[tolerances] {name} must be a finite number >= 0, got "
                                      f"{name}={v!r}; write e.g. {name} = 1e-4")

    def allowed(self, old: float) -> float:
        """The largest accepted drop below ``old``."""
        scale = abs(old) if math.isfinite(old) else 0.0
        return max(self.safety_robustness_abs, self.safety_robustness_rel * scale)


@dataclass(frozen=True, slots=True, kw_only=True)
class Case:
    """One pinned case: a scenario (built-in name or TOML path), a controller, seeds, overrides.

    Attributes
    ----------
    name
        Unique key of the case in ``ci/baselines.json``.
    scenario
        Built-in scenario name (``paper``) or a TOML path, relative to the gate's root.
    controller
        A name registered in :data:`edsr.controllers.CONTROLLERS`.
    seeds
        HDV seeds; each (case, seed) is one run with its own baseline.
    overrides
        ``KEY=VALUE`` scenario overrides, as ``edsr simulate --set``.
    description
        Why the case is pinned (free text).
    kernel_parity_rel
        For a reference-kernel case, the relative tolerance of its comparison with its fast
        twin (:meth:`GateConfig.kernel_twin`; default None: the ``reproduces`` tolerance). Set
        only where the run is known to amplify rounding, with the reason in ``description``.
    resolved
        The validated scenario (loaded when the config is read).
    """

    name: str
    scenario: str
    controller: str
    seeds: tuple[int, ...]
    overrides: tuple[str, ...] = ()
    description: str = ""
    kernel_parity_rel: float | None = None
    resolved: Scenario = field(compare=False, repr=False)

    def spec(self) -> dict[str, Any]:
        """What the case is (not its seeds): stored beside its baselines to detect edits."""
        return {"scenario": self.scenario, "controller": self.controller,
                "overrides": list(self.overrides)}


@dataclass(frozen=True, slots=True, kw_only=True)
class GateConfig:
    """The whole gate configuration.

    Attributes
    ----------
    path
        The config file.
    root
        Directory that relative paths are resolved against.
    baselines
        The baselines file (``ci/baselines.json``).
    workers
        Processes for the pinned runs (1: in-process; more: :func:`edsr.simulator.simulate_many`
        with a process pool, each worker paying the ~1 s numba cache load).
    tolerances
        See :class:`Tolerances`.
    strict
        ``[gate] strict``: a check that moved without failing (``improved``, ``changed``)
        fails too, so every pinned run and corpus file must reproduce its record
        (``edsr gate --strict`` sets it for one run).
    corpus_dirs
        Directories whose ``*.mcap`` files are replayed, each once (an entry that resolves to
        a directory listed before it is dropped).
    cases
        The pinned cases, in the order they run and are reported.
    """

    path: Path
    root: Path
    baselines: Path
    workers: int
    tolerances: Tolerances
    corpus_dirs: tuple[Path, ...]
    cases: tuple[Case, ...]
    strict: bool = False

    def __post_init__(self) -> None:
        if not self.cases:
            raise GateConfigError(f"{self.path}: no [[case]] tables; add at least one pinned "
                                  "case (see docs/GATE.md)")

        for c in self.cases:
            if c.kernel_parity_rel is not None and self.kernel_twin(c) is None:
                raise GateConfigError(
                    f"{self.path}: [[case]] {c.name!r} sets kernel_parity_rel, which only a "
                    "reference-kernel case with a fast twin (the same scenario, controller "
                    "and overrides without sim.kernel=reference, a seed in common) has; "
                    "remove it or add the twin", field=f"case.{c.name}.kernel_parity_rel")

    def kernel_twins(self, case: Case) -> dict[int, Case]:
        """For ``case`` on the reference kernel, ``{seed: the fast-kernel case it must agree
        with on that seed}``: the first case with the same controller, that seed, and the same
        resolved model but for ``sim.kernel`` (a scenario's ``name`` and ``description`` do not
        count). Empty when ``case`` runs the fast kernel."""
        if case.resolved.sim.kernel != "reference":
            return {}
        model = _model(case.resolved)
        out: dict[int, Case] = {}
        for other in self.cases:
            if (other.controller != case.controller or other.resolved.sim.kernel == "reference"
                    or _model(other.resolved) != model):
                continue
            for seed in set(case.seeds) & set(other.seeds):
                out.setdefault(seed, other)
        return out

    def kernel_twin(self, case: Case) -> Case | None:
        """A fast twin of ``case`` for any of its seeds (:meth:`kernel_twins`), or None."""
        twins = self.kernel_twins(case)
        return twins[min(twins)] if twins else None

    def corpus_files(self) -> list[Path]:
        """Every ``*.mcap`` file of the corpus directories, sorted, each directory in turn."""
        out: list[Path] = []
        for d in self.corpus_dirs:
            out.extend(sorted(p for p in d.glob("*.mcap") if p.is_file()))
        return out

    def relative(self, path: Path) -> str:
        """``path`` relative to the root when it lies under it (for report names)."""
        try:
            return path.resolve().relative_to(self.root.resolve()).as_posix()
        except ValueError:
            return str(path)


def _model(sc: Scenario) -> Scenario:
    """What a run depends on: the scenario without its kernel, name and description."""
    return dataclasses.replace(sc.replace(sim=dataclasses.replace(sc.sim, kernel="fast")),
                               name="", description="")


def _table(data: dict[str, Any], key: str, src: str) -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise GateConfigError(f"{src}: [{key}] must be a table, got {key}={v!r}", field=key)
    return v


def _unknown(table: dict[str, Any], allowed: tuple[str, ...], where: str, src: str, *,
             field: str | None = None) -> None:
    extra = sorted(set(table) - set(allowed))
    if extra:
        raise GateConfigError(f"{src}: {where} has no field {extra[0]!r}; its fields are "
                              f"{', '.join(allowed)}",
                              field=None if field is None else f"{field}.{extra[0]}")


def _resolve(root: Path, text: str) -> Path:
    p = Path(text)
    return p if p.is_absolute() else root / p


def _culprit(target: str, overrides: list[str]) -> str:
    """The case field to blame when ``target`` with ``overrides`` does not make a valid case:
    ``overrides`` when the scenario alone loads, else ``scenario``."""
    if not overrides:
        return "scenario"
    try:
        load_scenario(target, [])
    except EdsrError:
        return "scenario"
    return "overrides"


def _case(raw: Any, i: int, root: Path, src: str) -> Case:
    where = f"[[case]] #{i + 1}"
    if not isinstance(raw, dict):
        raise GateConfigError(f"{src}: {where} must be a table")
    name = raw.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        raise GateConfigError(f"{src}: {where} name must be a string of letters, digits and "
                              f"'_.+-', got name={name!r}; e.g. name = \"paper-edsr\"",
                              field="case.name")
    if name == CORPUS_SUITE:   # its JUnit suite would merge with the corpus replays'
        raise GateConfigError(f"{src}: {where} name {name!r} is the corpus replays' JUnit "
                              "suite; name the case otherwise, e.g. name = \"corpus-edsr\"",
                              field="case.name")
    where = f"[[case]] {name!r}"
    _unknown(raw, _CASE_KEYS, where, src, field=f"case.{name}")
    scenario = raw.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise GateConfigError(f"{src}: {where} scenario must be a built-in name or a TOML path, "
                              f"got scenario={scenario!r}", field=f"case.{name}.scenario")
    controller = raw.get("controller")
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise GateConfigError(f"{src}: {where} controller={controller!r} is not a registered "
                              f"controller; use one of {', '.join(CONTROLLERS)}",
                              field=f"case.{name}.controller")
    seeds = raw.get("seeds")
    if (not isinstance(seeds, list) or not seeds
            or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)
            or len(set(seeds)) != len(seeds)):
        raise GateConfigError(f"{src}: {where} seeds must be a non-empty list of distinct "
                              f"integers >= 0, got seeds={seeds!r}; e.g. seeds = [0, 1, 2]",
                              field=f"case.{name}.seeds")
    overrides = raw.get("overrides", [])
    if not isinstance(overrides, list) or any(not isinstance(o, str) for o in overrides):
        raise GateConfigError(f"{src}: {where} overrides must be a list of \"KEY=VALUE\" "
                              f"strings, got overrides={overrides!r}",
                              field=f"case.{name}.overrides")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise GateConfigError(f"{src}: {where} description must be a string, got "
                              f"description={description!r}; quote it",
                              field=f"case.{name}.description")
    parity = raw.get("kernel_parity_rel")
    if parity is not None and (isinstance(parity, bool) or not isinstance(parity, int | float)
                               or not 0 < parity < 1):
        raise GateConfigError(f"{src}: {where} kernel_parity_rel must be a number in (0, 1), "
                              f"got kernel_parity_rel={parity!r}; e.g. kernel_parity_rel = 1e-3",
                              field=f"case.{name}.kernel_parity_rel")
    looks_like_path = scenario.endswith(".toml") or "/" in scenario
    target = str(_resolve(root, scenario)) if looks_like_path else scenario
    try:
        resolved = load_scenario(target, overrides)
        scenario_for(controller, resolved)   # edsr_repaired refuses a field it overrides
    except EdsrError as exc:
        raise GateConfigError(f"{src}: {where} scenario={scenario!r} with "
                              f"overrides={overrides!r} is invalid: {exc}",
                              field=f"case.{name}.{_culprit(target, overrides)}") from None
    return Case(name=name, scenario=scenario, controller=controller,
                seeds=tuple(sorted(seeds)), overrides=tuple(overrides),
                description=description,
                kernel_parity_rel=None if parity is None else float(parity), resolved=resolved)


def load_config(path: str | Path = DEFAULT_CONFIG) -> GateConfig:
    """Read and validate a gate configuration.

    Parameters
    ----------
    path
        A TOML file (default: ``ci/gate.toml``).

    Returns
    -------
    GateConfig

    Raises
    ------
    GateConfigError
        The file is missing or not TOML, or a field is unknown or malformed (named).
    """
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise GateConfigError(f"gate config {src!r} does not exist; pass --config PATH or "
                              "restore ci/gate.toml", field="--config")
    data = read_toml(p, what="gate config", error=GateConfigError)
    _unknown(data, _TOP_KEYS, "the config", src)
    gate = _table(data, "gate", src)
    _unknown(gate, _GATE_KEYS, "[gate]", src)
    root_text = gate.get("root", ".")
    if not isinstance(root_text, str):
        raise GateConfigError(f"{src}: [gate] root must be a path string, got root={root_text!r}")
    try:
        root = _resolve(p.resolve().parent, root_text).resolve()
    except (ValueError, OSError, RuntimeError) as exc:   # a NUL byte, a symlink loop (were exit 3)
        raise GateConfigError(f"{src}: [gate] root={root_text!r} is not a usable path ({exc}); "
                              "it is relative to the config file's directory",
                              field="gate.root") from None
    if not root.is_dir():
        raise GateConfigError(f"{src}: [gate] root={root_text!r} resolves to {root}, which is "
                              "not a directory; it is relative to the config file's directory")
    base_text = gate.get("baselines", "ci/baselines.json")
    if not isinstance(base_text, str) or not base_text.endswith(".json"):
        raise GateConfigError(f"{src}: [gate] baselines must be a .json path, got "
                              f"baselines={base_text!r}")
    if "\0" in base_text:   # --update's checks raised ValueError (exit 3)
        raise GateConfigError(f"{src}: [gate] baselines={base_text!r} holds a NUL character, "
                              "which no path can", field="gate.baselines")
    workers = gate.get("workers", 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise GateConfigError(f"{src}: [gate] workers must be an integer >= 1, got "
                              f"workers={workers!r}")
    why = too_many_workers(workers, "[gate] workers")
    if why:
        raise GateConfigError(f"{src}: {why}", field="gate.workers")
    strict = gate.get("strict", False)
    if not isinstance(strict, bool):
        raise GateConfigError(f"{src}: [gate] strict must be true or false, got "
                              f"strict={strict!r}")
    tol_raw = _table(data, "tolerances", src)
    _unknown(tol_raw, _TOL_KEYS, "[tolerances]", src)
    try:
        tol = Tolerances(**tol_raw)
    except GateConfigError as exc:
        raise GateConfigError(f"{src}: {exc}") from None
    corpus = _table(data, "corpus", src)
    _unknown(corpus, _CORPUS_KEYS, "[corpus]", src)
    dirs = corpus.get("dirs", [])
    if not isinstance(dirs, list) or any(not isinstance(d, str) for d in dirs):
        raise GateConfigError(f"{src}: [corpus] dirs must be a list of directory paths, got "
                              f"dirs={dirs!r}")
    corpus_dirs: list[Path] = []
    seen: set[Path] = set()
    for text in dirs:
        d = _resolve(root, text)
        if not d.is_dir():
            raise GateConfigError(f"{src}: [corpus] dirs entry {text!r} is not a directory "
                                  f"({d}); create it or remove the entry")
        # "ci/corpus", "ci/corpus/", "./ci/corpus" (or a symlink to it) are one directory,
        # replayed once: each file was replayed per spelling, under one testcase name
        if d.resolve() not in seen:
            seen.add(d.resolve())
            corpus_dirs.append(d)
    raw_cases = data.get("case", [])
    if not isinstance(raw_cases, list):
        raise GateConfigError(f"{src}: case must be an array of tables ([[case]]), got "
                              f"case={raw_cases!r}")
    cases = tuple(_case(c, i, root, src) for i, c in enumerate(raw_cases))
    names = [c.name for c in cases]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise GateConfigError(f"{src}: [[case]] name={dup!r} is used twice; case names are the "
                              "keys of the baselines and must be unique")
    return GateConfig(path=p, root=root, baselines=_resolve(root, base_text), workers=workers,
                      tolerances=tol, corpus_dirs=tuple(corpus_dirs), cases=cases, strict=strict)
