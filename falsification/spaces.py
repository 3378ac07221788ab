"""Search spaces: named, bounded boxes whose points map to scenario overrides.

A :class:`SearchSpace` is data. Each dimension has a name and bounds; a bound is a number or a
reference to a scenario field (``"attack.eta_bar"``, ``"-attack.eta_bar"``,
``"3*attack.kappa_bar"``, ``"hdv.u_range[1]"``), resolved by :meth:`SearchSpace.bind` against
the campaign's base scenario. A point maps to ``KEY=VALUE`` override strings through templates
(``"attack.eta=[{eta_A},{eta_B}]"``); a template without placeholders is a fixed override.
Optionally, ``builder = "pkg.mod:func"`` names a function ``func(point, scenario) -> Scenario``
applied after the overrides. The TOML format is in ``docs/FALSIFICATION.md``.

Example
-------
>>> from edsr.scenario import load_scenario
>>> base = load_scenario("paper")
>>> space = get_space("eq30").bind(base)
>>> space.names[:2], space.highs[:2]
(('eta_A', 'eta_B'), (5.0, 5.0))
>>> space.scenario_at(space.from_unit([0.5] * space.dim), base).attack.eta
(2.5, 2.5)
"""

from __future__ import annotations

import math
import re
import string
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from edsr.controllers import scenario_for
from edsr.errors import EdsrError, PluginError
from edsr.plugins import check_plugin_result, load_callable
from edsr.scenario import Scenario
from edsr.tomlfile import read_toml

from .errors import InvalidSpace

Bound = float | str

_REF = re.compile(
    r"^\s*(?P<sign>-)?\s*(?:(?P<k>\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*\*\s*)?"
    r"(?P<sec>[a-z_]+)\.(?P<field>[A-Za-z_][A-Za-z_0-9]*)(?:\[(?P<i>\d+)\])?\s*$"
)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z_0-9]*$")
_TOP_KEYS = ("name", "description", "dims", "overrides", "builder", "spec", "optimizer")
_DIM_KEYS = ("low", "high", "step")
#: Most grid steps a stepped dimension may have: beyond ~1e15 steps float64 cannot tell
#: neighbouring grid points apart, and (high - low) / step can overflow (step = 5e-324).
MAX_GRID_STEPS = 1e15
_DIM_FLAGS = ("periodic",)
#: Facts of the nominal run a bound may reference as ``run.FIELD`` (see :meth:`SearchSpace.bind`).
RUN_FIELDS = ("t_end_s",)
#: A nominal-run value in an overrides entry, ``{run.t_end_s}`` or ``{K*run.t_end_s}``:
#: written as a number by :meth:`SearchSpace.bind` (e.g. knot times over the run that happens).
_RUN_PLACEHOLDER = re.compile(
    r"\{\s*(?:(?P<k>\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*\*\s*)?run\.(?P<field>[A-Za-z_]\w*)\s*\}")


@dataclass(frozen=True, slots=True, kw_only=True)
class Dim:
    """One coordinate of a search space: ``low <= x <= high``, optionally on a grid of ``step``.

    A ``periodic`` dimension (a phase) wraps around instead of being clipped: ``high`` is the
    same point as ``low``, and an optimizer may step across it.
    """

    name: str
    low: Bound
    high: Bound
    step: Bound = 0.0
    periodic: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchSpace:
    """A named box of :class:`Dim` plus the map from a point to a scenario.

    Parameters
    ----------
    name : str
        Name shown in reports (``eq30``, or the TOML file's ``name``).
    dims : tuple of Dim
        The coordinates, in order; a point is a tuple of floats in this order.
    overrides : tuple of str
        ``KEY=VALUE`` templates with ``{dim}`` placeholders, applied in order.
    builder : str
        Optional ``"pkg.mod:func"``; ``func(point: dict, scenario) -> Scenario``.
    description : str
        One line for humans.
    spec : str
        Optional STL requirement (:mod:`falsification.stl`), the campaign's default ``--spec``.
    optimizer : str
        Optional optimizer name (the file's ``[optimizer] name``), the campaign's default
        ``--optimizer``.
    optimizer_options : tuple of (str, str)
        The file's other ``[optimizer]`` keys as ``(field, Python literal)`` pairs, validated
        like ``--optimizer-option`` (see :func:`falsification.optimizers.get_optimizer`).
    """

    name: str
    dims: tuple[Dim, ...]
    overrides: tuple[str, ...] = ()
    builder: str = ""
    description: str = ""
    spec: str = ""
    optimizer: str = ""
    optimizer_options: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        src = f"space {self.name!r}"
        if not self.dims:
            raise InvalidSpace(f"dims must not be empty (in {src}); give at least one [dims.NAME]")
        seen: set[str] = set()
        for d in self.dims:
            if not _NAME.match(d.name):
                raise InvalidSpace(f"dims name {d.name!r} must be an identifier (in {src}); "
                                   "use letters, digits and _")
            if d.name in seen:
                raise InvalidSpace(f"dims name {d.name!r} appears twice (in {src}); rename one")
            seen.add(d.name)
            for key in _DIM_KEYS:
                _check_bound(getattr(d, key), f"[dims.{d.name}] {key}", src)
        used: set[str] = set()
        keys: dict[str, str] = {}
        for text in self.overrides:
            if not isinstance(text, str) or "=" not in text:
                raise InvalidSpace(f"overrides entry {text!r} must be a 'section.field=VALUE' "
                                   f"string (in {src}); e.g. \"attack.eta=[{{eta_A}},{{eta_B}}]\"")
            key = text.split("=", 1)[0].strip()
            if key in keys:  # the later one would win at every point, silently
                raise InvalidSpace(f"overrides entries {keys[key]!r} and {text!r} both set {key} "
                                   f"(in {src}); keep one", field="overrides")
            keys[key] = text
            for m in _RUN_PLACEHOLDER.finditer(text):
                if m["field"] not in RUN_FIELDS:
                    raise InvalidSpace(f"overrides entry {text!r} uses {m[0]}: the nominal run "
                                       f"has no field {m['field']!r} (in {src}); use "
                                       f"{', '.join('{run.' + f + '}' for f in RUN_FIELDS)}")
            for ref in _placeholders(_RUN_PLACEHOLDER.sub("0", text), src):
                if ref not in seen:
                    raise InvalidSpace(f"overrides entry {text!r} uses {{{ref}}}, which is not a "
                                       f"dimension (in {src}); dims are {', '.join(self.names)}")
                used.add(ref)
        if self.builder and not re.match(r"^[\w.]+:[\w.]+$", self.builder):
            raise InvalidSpace(f"builder must be 'package.module:function', got "
                               f"builder={self.builder!r} (in {src})")
        if self.spec:
            from .stl import parse_stl

            try:
                parse_stl(self.spec)
            except EdsrError as exc:
                why = str(exc).removeprefix("--spec ")  # the file's key, not the flag
                raise InvalidSpace(f"spec (in {src}): {why}", field="spec") from None
        if self.overrides and not self.builder:
            unused = [n for n in self.names if n not in used]
            if unused:
                raise InvalidSpace(f"dims {unused[0]!r} is not used by any overrides entry (in "
                                   f"{src}); add {{{unused[0]}}} to an override or remove the dim")

    # -- the box ---------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dims)

    @property
    def lows(self) -> tuple[float, ...]:
        return tuple(self._num(d.low, d.name) for d in self.dims)

    @property
    def highs(self) -> tuple[float, ...]:
        return tuple(self._num(d.high, d.name) for d in self.dims)

    @property
    def dim(self) -> int:
        return len(self.dims)

    @property
    def periodic(self) -> tuple[bool, ...]:
        return tuple(d.periodic for d in self.dims)

    @property
    def is_bound(self) -> bool:
        """True when every bound is a number and no override refers to the nominal run (see
        :meth:`bind`)."""
        return (all(isinstance(getattr(d, k), float | int) for d in self.dims for k in _DIM_KEYS)
                and not _overrides_use_run(self))

    def _num(self, v: Bound, name: str) -> float:
        if isinstance(v, str):
            raise InvalidSpace(f"space {self.name!r} dimension {name!r} has an unresolved bound "
                               f"{v!r}; call SearchSpace.bind(scenario) first")
        return float(v)

    def bind(self, scenario: Scenario, *, controller: str | None = None) -> SearchSpace:
        """Resolve scenario references in the bounds and check the box and its overrides.

        A bound may also reference the nominal run, ``run.t_end_s`` (or ``K*run.t_end_s``):
        the length of one simulation of ``scenario`` itself (seed 0) by ``controller``, so that
        times such as an attack's onset range over the run that actually happens rather than
        over ``sim.t_final_s``; so may an overrides entry, as ``{run.t_end_s}`` or
        ``{K*run.t_end_s}``, written here as a number (``repr``), e.g. an input signal's knot
        times spread over the run. That costs one simulation, done here, before any search.

        Raises
        ------
        InvalidSpace
            A reference names no scenario field, a box is empty, or an override at the centre,
            the lower or the upper corner gives an invalid scenario.
        """
        src = f"space {self.name!r}"
        run = _nominal_run(self, scenario, controller, src)
        dims = []
        for d in self.dims:
            low, high, step = (_resolve(getattr(d, k), scenario, f"[dims.{d.name}] {k}", src,
                                        run) for k in _DIM_KEYS)
            if not low < high:
                raise InvalidSpace(f"[dims.{d.name}] low must be < high, got low={low!r}, "
                                   f"high={high!r} (in {src}); widen the interval")
            if not math.isfinite(high - low):  # from_unit's low + u (high - low) would be inf
                raise InvalidSpace(f"[dims.{d.name}] high - low overflows a float, got "
                                   f"low={low!r}, high={high!r} (in {src}); narrow the interval")
            if step < 0:
                raise InvalidSpace(f"[dims.{d.name}] step must be >= 0, got step={step!r} "
                                   f"(in {src}); use 0 for a continuous dimension")
            if step > high - low:
                raise InvalidSpace(f"[dims.{d.name}] step={step!r} is wider than the interval "
                                   f"[{low!r}, {high!r}], which then holds one grid point "
                                   f"(in {src}); use a step <= high - low, or 0 for a "
                                   "continuous dimension")
            if step > 0 and not (high - low) / step <= MAX_GRID_STEPS:
                raise InvalidSpace(f"[dims.{d.name}] step={step!r} puts more than "
                                   f"{MAX_GRID_STEPS:.0e} grid steps in [{low!r}, {high!r}] "
                                   f"(in {src}); use a larger step, or 0 for a continuous "
                                   f"dimension")
            dims.append(Dim(name=d.name, low=low, high=high, step=step, periodic=d.periodic))
        overrides = tuple(_RUN_PLACEHOLDER.sub(
            lambda m: repr((float(m["k"]) if m["k"] else 1.0) * run[m["field"]]), t)
            for t in self.overrides) if run else self.overrides
        bound = SearchSpace(name=self.name, dims=tuple(dims), overrides=overrides,
                            builder=self.builder, description=self.description, spec=self.spec,
                            optimizer=self.optimizer, optimizer_options=self.optimizer_options)
        if controller is not None:   # the base scenario's own fields first (a --set, named)
            scenario_for(controller, scenario)
        for label, u in (("centre", 0.5), ("lower corner", 0.0), ("upper corner", 1.0)):
            point = bound.from_unit([u] * bound.dim)
            try:
                sc = bound.scenario_at(point, scenario)
                if controller is not None:   # edsr_repaired refuses a field it overrides
                    scenario_for(controller, sc)
            except EdsrError as exc:
                raise InvalidSpace(f"{src} gives an invalid scenario at its {label} "
                                   f"{bound.as_dict(point)}: {exc}",
                                   field=getattr(exc, "field", None)) from None
        return bound

    # -- coordinates -----------------------------------------------------------------------
    def from_unit(self, u: Sequence[float]) -> tuple[float, ...]:
        """Map a point of [0, 1]^dim (clipped, periodic dimensions wrapped) to the box,
        snapping stepped dimensions."""
        out = []
        for d, ui in zip(self.dims, u, strict=True):
            lo, hi, step = float(d.low), float(d.high), float(d.step)
            ui = float(ui) % 1.0 if d.periodic else min(1.0, max(0.0, float(ui)))
            x = lo + ui * (hi - lo)
            if step > 0:
                x = min(hi, lo + round((x - lo) / step) * step)
                x = round(x, 12)
            out.append(float(x))
        return tuple(out)

    def to_unit(self, point: Sequence[float]) -> tuple[float, ...]:
        """Inverse of :meth:`from_unit` (up to snapping)."""
        return tuple((float(x) - lo) / (hi - lo)
                     for x, lo, hi in zip(point, self.lows, self.highs, strict=True))

    def as_dict(self, point: Sequence[float]) -> dict[str, float]:
        return {n: float(x) for n, x in zip(self.names, point, strict=True)}

    # -- the map to a scenario -------------------------------------------------------------
    def overrides_at(self, point: Sequence[float]) -> list[str]:
        """The ``KEY=VALUE`` strings for ``point`` (floats written with ``repr``: exact)."""
        values = {n: repr(float(x)) for n, x in zip(self.names, point, strict=True)}
        return [text.format(**values) for text in self.overrides]

    def scenario_at(self, point: Sequence[float], base: Scenario) -> Scenario:
        """The validated scenario that ``point`` stands for."""
        sc = base.with_overrides(self.overrides_at(point)) if self.overrides else base
        if self.builder:
            try:
                built = _load_builder(self.builder)(self.as_dict(point), sc)
            except EdsrError:
                raise
            except Exception as exc:  # the user's builder is broken: bad input, named
                raise PluginError(f"builder {self.builder!r} raised {type(exc).__name__}: "
                                  f"{exc}; expected {_BUILDER_EXPECTED}", field="builder"
                                  ) from None
            sc = check_plugin_result(self.builder, built, isinstance(built, Scenario),
                                     role="builder", expected=_BUILDER_EXPECTED)
        return sc

    def to_dict(self) -> dict[str, Any]:
        """TOML layout (see :func:`space_from_dict`)."""
        out: dict[str, Any] = {"name": self.name, "description": self.description,
                               "overrides": list(self.overrides),
                               "dims": {d.name: {"low": d.low, "high": d.high, "step": d.step,
                                                 **({"periodic": True} if d.periodic else {})}
                                        for d in self.dims}}
        if self.builder:
            out["builder"] = self.builder
        if self.spec:
            out["spec"] = self.spec
        if self.optimizer or self.optimizer_options:
            from .optimizers import option_literal

            out["optimizer"] = ({"name": self.optimizer} if self.optimizer else {}) | {
                k: option_literal(v) for k, v in self.optimizer_options}
        return out


def _placeholders(text: str, src: str) -> list[str]:
    try:
        fields = [(f, spec, conv) for _, f, spec, conv in string.Formatter().parse(text)
                  if f is not None]
    except ValueError as exc:
        raise InvalidSpace(f"overrides entry {text!r} is not a valid template ({exc}) (in {src}); "
                           "write placeholders as {dim_name}") from None
    for f, spec, conv in fields:
        if spec or conv:  # {eta:.2f} formatted the value's text: exit 3 at the first point
            raise InvalidSpace(f"overrides entry {text!r}: {{{f}{'!' + conv if conv else ''}"
                               f"{':' + spec if spec else ''}}} has a format; a value is written "
                               f"exactly, so write {{{f}}} (in {src})", field="overrides")
    return [f for f, _, _ in fields]


def _check_bound(v: object, where: str, src: str) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float | str):
        raise InvalidSpace(f"{where} must be a number or a scenario reference like "
                           f"\"attack.eta_bar\", got {v!r} (in {src})")
    if isinstance(v, str) and not _REF.match(v):
        raise InvalidSpace(f"{where} = {v!r} is not a scenario reference (in {src}); write "
                           "section.field, -section.field, K*section.field or section.field[i]")
    if isinstance(v, int | float) and not math.isfinite(v):
        raise InvalidSpace(f"{where} must be finite, got {v!r} (in {src})")


def _overrides_use_run(space: SearchSpace) -> bool:
    """Some overrides entry holds a ``{run.FIELD}`` value, written by :meth:`SearchSpace.bind`."""
    return any(_RUN_PLACEHOLDER.search(t) for t in space.overrides)


def _nominal_run(space: SearchSpace, scenario: Scenario, controller: str | None,
                 src: str) -> dict[str, float] | None:
    refs = [getattr(d, k) for d in space.dims for k in _DIM_KEYS]
    if not any(isinstance(v, str) and (m := _REF.match(v)) and m["sec"] == "run" for v in refs) \
            and not _overrides_use_run(space):
        return None
    if not controller:
        raise InvalidSpace(f"{src} has bounds or overrides relative to the nominal run "
                           "(run.t_end_s), which needs the controller: "
                           "bind(scenario, controller=...)")
    from edsr.simulator import simulate

    traj = simulate(scenario, controller, seed=0)
    if not traj.t_end > 0:  # every run-relative interval would be empty: say why
        raise InvalidSpace(
            f"{src} has bounds or overrides relative to the nominal run, but {controller}'s "
            f"nominal run of this scenario ends at t = {traj.t_end:g} s (run.t_end_s = 0: "
            f"{traj.termination.value} at the first sample), so they are empty; use a space "
            "with absolute times (e.g. eq30 for eq30_run), or a scenario whose run lasts")
    return {"t_end_s": float(traj.t_end)}


def _resolve(v: Bound, scenario: Scenario, where: str, src: str,
             run: dict[str, float] | None = None) -> float:
    if not isinstance(v, str):
        return float(v)
    m = _REF.match(v)
    assert m is not None  # checked in __post_init__
    k = float(m["k"]) if m["k"] else 1.0
    if m["sec"] == "run":
        if m["field"] not in RUN_FIELDS:
            raise InvalidSpace(f"{where} = {v!r}: the nominal run has no field {m['field']!r} "
                               f"(in {src}); use {', '.join('run.' + f for f in RUN_FIELDS)}")
        assert run is not None  # _nominal_run ran
        return (-k if m["sign"] else k) * run[m["field"]]
    section = getattr(scenario, m["sec"], None)
    if section is None or m["sec"] in ("name", "description"):
        raise InvalidSpace(f"{where} = {v!r}: the scenario has no section {m['sec']!r} (in {src})")
    if not hasattr(section, m["field"]):
        raise InvalidSpace(f"{where} = {v!r}: [{m['sec']}] has no field {m['field']!r} (in {src})")
    value = getattr(section, m["field"])
    if m["i"] is not None:
        if not isinstance(value, tuple) or int(m["i"]) >= len(value):
            raise InvalidSpace(f"{where} = {v!r}: {m['sec']}.{m['field']}={value!r} has no entry "
                               f"[{m['i']}] (in {src})")
        value = value[int(m["i"])]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidSpace(f"{where} = {v!r}: {m['sec']}.{m['field']}={value!r} is not a number "
                           f"(in {src}); reference a numeric field")
    return (-k if m["sign"] else k) * float(value)


_BUILDER_EXPECTED = "a function (point: dict[str, float], scenario: Scenario) -> Scenario"


def _load_builder(path: str) -> Callable[[dict[str, float], Scenario], Scenario]:
    return load_callable(path, role="builder", expected=_BUILDER_EXPECTED, args=2)


# -- loading -------------------------------------------------------------------------------
def space_from_dict(data: Mapping[str, Any], *, source: str = "<dict>") -> SearchSpace:
    """Build a :class:`SearchSpace` from the TOML layout, naming the field on any error."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise InvalidSpace(f"unknown key {unknown[0]!r} (in {source}); a space file has "
                           f"{', '.join(_TOP_KEYS)}")
    name = data.get("name", Path(source).stem)
    desc = data.get("description", "")
    builder = data.get("builder", "")
    requirement = data.get("spec", "")
    for key, val in (("name", name), ("description", desc), ("builder", builder),
                     ("spec", requirement)):
        if not isinstance(val, str):
            raise InvalidSpace(f"{key} must be a string, got {key}={val!r} (in {source}); quote it")
    if "spec" in data and not requirement.strip():  # it meant "no spec", where --spec "" exits 2
        raise InvalidSpace(f"spec (in {source}) is empty: give an STL formula, e.g. "
                           "\"always(b_B_H >= 0)\", or leave spec out", field="spec")
    raw_dims = data.get("dims")
    if not isinstance(raw_dims, Mapping) or not raw_dims:
        raise InvalidSpace(f"dims must be a non-empty table, got dims={raw_dims!r} (in {source}); "
                           "add [dims.NAME] tables with low and high")
    dims = []
    for dname, spec in raw_dims.items():
        where = f"[dims.{dname}]"
        if isinstance(spec, list):
            if len(spec) != 2:
                raise InvalidSpace(f"{where} as a list must be [low, high], got {spec!r} "
                                   f"(in {source})")
            spec = {"low": spec[0], "high": spec[1]}
        if not isinstance(spec, Mapping):
            raise InvalidSpace(f"{where} must be a table with low and high, got {spec!r} "
                               f"(in {source})")
        extra = sorted(set(spec) - set(_DIM_KEYS) - set(_DIM_FLAGS))
        if extra:
            raise InvalidSpace(f"{where} has no field {extra[0]!r} (in {source}); its fields are "
                               f"{', '.join(_DIM_KEYS + _DIM_FLAGS)}")
        if not isinstance(spec.get("periodic", False), bool):
            raise InvalidSpace(f"{where} periodic must be true or false, got "
                               f"{spec['periodic']!r} (in {source})")
        for key in ("low", "high"):
            if key not in spec:
                raise InvalidSpace(f"{where} {key} is missing (in {source}); give {key} = number "
                                   "or a scenario reference")
        dims.append(Dim(name=str(dname), low=spec["low"], high=spec["high"],
                        step=spec.get("step", 0.0), periodic=spec.get("periodic", False)))
    overrides = data.get("overrides", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise InvalidSpace(f"overrides must be a list of strings, got overrides={overrides!r} "
                           f"(in {source})")
    optimizer, options = _optimizer_table(data.get("optimizer", {}), source)
    try:
        return SearchSpace(name=name, dims=tuple(dims), overrides=tuple(overrides),
                           builder=builder, description=desc, spec=requirement,
                           optimizer=optimizer, optimizer_options=options)
    except InvalidSpace as exc:
        raise InvalidSpace(str(exc).replace(f"space {name!r}", source),
                           field=exc.field) from None


def _optimizer_table(table: Any, source: str) -> tuple[str, tuple[tuple[str, str], ...]]:
    """``[optimizer]``: an optional ``name`` and the optimizer's options, checked against the
    named optimizer's fields here (without a name, when the campaign picks its optimizer)."""
    if not isinstance(table, Mapping):
        raise InvalidSpace(f"optimizer must be a table, got optimizer={table!r} (in {source}); "
                           "write [optimizer] with name = \"...\" and the optimizer's options")
    name = table.get("name", "")
    if not isinstance(name, str):
        raise InvalidSpace(f"[optimizer] name must be a string, got name={name!r} (in {source})",
                           field="optimizer.name")
    for k, v in table.items():
        items = v if isinstance(v, list) else [v]
        if k != "name" and not all(isinstance(x, str | int | float) for x in items):
            raise InvalidSpace(f"[optimizer] {k} = {v!r}: an option is a string, a number, a "
                               f"boolean or a list of them (in {source})",
                               field=f"optimizer.{k}")
    options = tuple((str(k), repr(v)) for k, v in table.items() if k != "name")
    if name:
        from .optimizers import get_optimizer

        get_optimizer(name, options, where=f"[optimizer] in {source}:")
    return name, options


def load_space_file(path: str | Path) -> SearchSpace:
    """Read a space from a TOML file."""
    path = Path(path)
    if not path.is_file():
        what = "is a directory, not a file" if path.is_dir() else "does not exist"
        raise InvalidSpace(f"space file {str(path)!r} {what}; check the --space path",
                           field="--space")
    data = read_toml(path, what="space file", error=InvalidSpace)
    return space_from_dict(data, source=path.name)


def get_space(name_or_path: str) -> SearchSpace:
    """A built-in space by name, or a TOML file by path."""
    if name_or_path in BUILTIN_SPACES:
        return space_from_dict(BUILTIN_SPACES[name_or_path](), source=f"built-in {name_or_path}")
    if name_or_path.endswith(".toml") or Path(name_or_path).exists():
        return load_space_file(name_or_path)
    raise InvalidSpace(f"unknown space {name_or_path!r}: not a file and not a built-in "
                       f"(built-ins: {', '.join(BUILTIN_SPACES)}); pass a .toml path or a name",
                       field="--space")


# -- built-ins (written in the TOML layout, so they double as examples) -----------------------
def _pair(sec_field: str, name: str) -> str:
    return f"{sec_field}=[{{{name}_A}},{{{name}_B}}]"


def _eq30(kappa: tuple[Bound, Bound] = (0.0, "attack.kappa_bar"),
          onset_high: Bound = 10.0) -> dict[str, Any]:
    dims: dict[str, Any] = {}
    for cav in ("A", "B"):
        dims[f"eta_{cav}"] = {"low": 0.0, "high": "attack.eta_bar"}
    for cav in ("A", "B"):
        dims[f"kappa_{cav}"] = {"low": kappa[0], "high": kappa[1]}
    for cav in ("A", "B"):
        dims[f"omega_{cav}"] = {"low": 0.0, "high": 10.0}
    for cav in ("A", "B"):
        dims[f"phase_{cav}"] = {"low": 0.0, "high": 2 * math.pi, "periodic": True}
    for cav in ("A", "B"):
        dims[f"onset_{cav}"] = {"low": 0.0, "high": onset_high}
    return {
        "name": "eq30",
        "description": "eq30 family: gamma_i = eta_i exp(kappa_i t) sin(omega_i t + phase_i), "
                       "t >= onset_i, within Assumption 1",
        "dims": dims,
        "overrides": ['attack.kind="sinusoid"', _pair("attack.eta", "eta"),
                      _pair("attack.kappa", "kappa"), _pair("attack.omega", "omega"),
                      _pair("attack.phase", "phase"), _pair("attack.onset_s", "onset")],
    }


def _eq30_run() -> dict[str, Any]:
    d = _eq30(onset_high="run.t_end_s")
    d["name"] = "eq30_run"
    d["description"] = ("eq30 family with each onset in [0, t_end] of the nominal run (not "
                        "[0, 10] s) and periodic phases")
    return d


def _amp_rate(name: str, desc: str, kappa: tuple[Bound, Bound]) -> dict[str, Any]:
    dims = {f"eta_{c}": {"low": 0.0, "high": "attack.eta_bar"} for c in "AB"}
    dims |= {f"kappa_{c}": {"low": kappa[0], "high": kappa[1]} for c in "AB"}
    return {"name": name, "description": desc, "dims": dims,
            "overrides": ['attack.kind="sinusoid"', _pair("attack.eta", "eta"),
                          _pair("attack.kappa", "kappa")]}


PIECEWISE_KNOTS_S = (0.0, 3.75, 7.5, 11.25)
HDV_KNOTS_S = (0.0, 2.5, 5.0, 7.5, 10.0, 12.5)


def _piecewise_attack() -> dict[str, Any]:
    n = len(PIECEWISE_KNOTS_S)
    dims: dict[str, Any] = {}
    overrides = ['attack.kind="piecewise"', f"attack.knots_s={list(PIECEWISE_KNOTS_S)}"]
    for param, bar in (("eta", "attack.eta_bar"), ("kappa", "attack.kappa_bar")):
        for cav in "AB":
            names = [f"{param}_{cav}{k}" for k in range(n)]
            dims |= {nm: {"low": f"-{bar}", "high": bar} for nm in names}
            overrides.append(f"attack.{param}_values_{cav}=[" + ",".join(
                "{" + nm + "}" for nm in names) + "]")
    return {"name": "piecewise_attack",
            "description": f"piecewise-constant eta_i(t), kappa_i(t) on knots {PIECEWISE_KNOTS_S}"
                           " s, |eta| <= eta_bar, |kappa| <= kappa_bar (Assumption 1)",
            "dims": dims, "overrides": overrides}


def _hdv_adversarial() -> dict[str, Any]:
    n = len(HDV_KNOTS_S)
    dims = {f"u_H{k}": {"low": "hdv.u_range[0]", "high": "hdv.u_range[1]"} for k in range(n)}
    dims |= {f"phi_H{k}": {"low": "hdv.phi_range[0]", "high": "hdv.phi_range[1]"}
             for k in range(n)}
    return {"name": "hdv_adversarial",
            "description": f"scripted HDV: u_H, phi_H piecewise constant on knots {HDV_KNOTS_S} s"
                           " within hdv.u_range and hdv.phi_range",
            "dims": dims,
            "overrides": ['hdv.policy="scripted"', f"hdv.script_knots_s={list(HDV_KNOTS_S)}",
                          "hdv.script_u=[" + ",".join(f"{{u_H{k}}}" for k in range(n)) + "]",
                          "hdv.script_phi=[" + ",".join(f"{{phi_H{k}}}" for k in range(n)) + "]"]}


def _hdv_adversarial_run() -> dict[str, Any]:
    d = _hdv_adversarial()
    n = len(HDV_KNOTS_S)
    knots = ["0.0", *(f"{{{k / n!r}*run.t_end_s}}" for k in range(1, n))]
    d["name"] = "hdv_adversarial_run"
    d["description"] = (f"scripted HDV: u_H, phi_H piecewise constant on {n} knots spread evenly "
                        f"over the nominal run, k t_end / {n} (not every 2.5 s to 12.5 s, where "
                        "the knots after a short run's end change nothing)")
    d["overrides"] = [("hdv.script_knots_s=[" + ",".join(knots) + "]"
                       if o.startswith("hdv.script_knots_s=") else o) for o in d["overrides"]]
    return d


def _hdv_accel_script() -> dict[str, Any]:
    n = len(HDV_KNOTS_S)
    dims = {f"a_H{k}": {"low": "hdv.u_range[0]", "high": "hdv.u_range[1]"} for k in range(n)}
    return {"name": "hdv_accel_script",
            "description": f"drivable HDV (lane keeping) with its acceleration scripted: u_H "
                           f"piecewise linear on knots {HDV_KNOTS_S} s within hdv.u_range",
            "dims": dims,
            "overrides": ['hdv.policy="drivable"', 'hdv.accel_script_interp="linear"',
                          f"hdv.accel_script_knots_s={list(HDV_KNOTS_S)}",
                          "hdv.accel_script=[" + ",".join(f"{{a_H{k}}}" for k in range(n)) + "]"]}


def _kappa_above_bar() -> dict[str, Any]:
    return _amp_rate("kappa_above_bar", "assumption-breaking: kappa_i in [kappa_bar, 3 kappa_bar]",
                     ("attack.kappa_bar", "3*attack.kappa_bar"))


def _saturation() -> dict[str, Any]:
    d = _eq30()
    d["name"] = "saturation"
    d["description"] = "eq30 family with eq2's box saturating the applied input u = u_s - gamma_hat"
    d["overrides"].append('qp.input_bounds="saturate_applied"')
    return d


def _long_horizon() -> dict[str, Any]:
    d = _amp_rate("long_horizon", "assumption-breaking: horizon T_f in [T_f, 4 T_f], no stop at "
                  "lane-change completion", (0.0, "attack.kappa_bar"))
    d["dims"]["t_final_s"] = {"low": "sim.t_final_s", "high": "4*sim.t_final_s"}
    d["overrides"] += ["sim.stop_on_completion=false", "sim.t_final_s={t_final_s}"]
    return d


def _large_ts() -> dict[str, Any]:
    d = _amp_rate("large_ts", "assumption-breaking: sampling period Ts in [0.05, 0.2] s on the "
                  "inner_dt_s grid", (0.0, "attack.kappa_bar"))
    d["dims"]["ts_s"] = {"low": 0.05, "high": 0.2, "step": "sim.inner_dt_s"}
    d["overrides"].append("sim.ts_s={ts_s}")
    return d


BUILTIN_SPACES: dict[str, Callable[[], dict[str, Any]]] = {
    "eq30": _eq30,
    "eq30_run": _eq30_run,
    "piecewise_attack": _piecewise_attack,
    "hdv_adversarial": _hdv_adversarial,
    "hdv_adversarial_run": _hdv_adversarial_run,
    "hdv_accel_script": _hdv_accel_script,
    "kappa_above_bar": _kappa_above_bar,
    "saturation": _saturation,
    "long_horizon": _long_horizon,
    "large_ts": _large_ts,
}
