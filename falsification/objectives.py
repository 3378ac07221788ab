"""Objectives: the robustness of one run at a search point; negative means falsified.

This is the only module of the package that touches the simulator (``edsr.simulator`` and
``edsr.run_margins``), and it imports them only when a simulation is run. An objective is a
picklable callable ``objective(point, *, seed) -> float`` so executors can ship it to workers.

Objective specs (the CLI's ``--objective``) are ``+``-joined terms, the campaign minimises the
minimum over them:

- ``safety``: :func:`edsr.run_margins.safety_margin` (min barrier on the integration grid);
- ``uub(bound=5.0,t_settle=10.0)``: :func:`edsr.run_margins.uub_margin`, bound in m/s and
  settle time in s;
- ``feasible``: -1 when the run ended early (QP infeasible: the baseline's "premature
  termination", or diverged), +1 otherwise;
- ``pkg.mod:factory(k=v,...)``: a user objective, ``factory(*, space, scenario, controller,
  **params)`` returning a callable ``(point, *, seed) -> float``.

Example
-------
>>> from edsr.scenario import load_scenario
>>> from falsification.spaces import get_space
>>> base = load_scenario("paper")
>>> obj = make_objective("safety+uub(bound=4)", space=get_space("eq30").bind(base),
...                      scenario=base, controller="edsr")
>>> [t.name for t in obj.terms]
['safety', 'uub']
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from edsr.errors import EdsrError, InvalidScenario, PluginError
from edsr.plugins import check_plugin_result, load_reference
from edsr.recording import barrier_field
from edsr.scenario import MAX_GRID_POINTS, Scenario
from edsr.trajectory import Termination, Trajectory

from .errors import InvalidCampaign, ObjectiveUnavailable
from .spaces import SearchSpace
from .stl import parse_stl

#: The barriers of eq2-eq4, in the order ``Trajectory.barriers()`` gives them (guarded in
#: :meth:`SimulationObjective.parts_of` through the dict lookup).
BARRIER_NAMES = ("A-B", "A-U", "A-H", "B-A", "B-U", "B-H", "lane_lo_A", "lane_hi_A", "v_min_A",
                 "v_max_A", "lane_lo_B", "lane_hi_B", "v_min_B", "v_max_B")

#: UUB defaults (CHOICE: the paper proves UUB without a numeric bound; see docs/FALSIFICATION.md)
UUB_BOUND_MPS = 5.0
UUB_T_SETTLE_S = 10.0
KNOWN_CONTROLLERS = ("edsr", "baseline")
EARLY_TERMINATIONS = (Termination.QP_INFEASIBLE, Termination.DIVERGED)


class Objective(Protocol):
    """Robustness of the run at ``point`` (natural coordinates of the space); < 0 = falsified."""

    def __call__(self, point: Sequence[float], *, seed: int) -> float: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class Term:
    """One robustness term of a :class:`SimulationObjective`."""

    name: str
    params: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationObjective:
    """Simulate ``space.scenario_at(point, scenario)`` once; minimum over ``terms`` and ``stl``.

    :meth:`parts` gives the robustness of each conjunct (one per barrier for ``safety``, one
    for ``uub`` and ``feasible``, one per top-level conjunct of the STL requirement), named by
    :attr:`part_names`; the robustness is their minimum.
    """

    space: SearchSpace
    scenario: Scenario
    controller: str
    terms: tuple[Term, ...]
    stl: str = ""
    #: Let a finite-horizon STL requirement set the run's horizon (see :meth:`scenario_for`);
    #: :func:`make_objective` sets it when the requirement is the whole objective.
    own_horizon: bool = False

    def __post_init__(self) -> None:
        if self.stl:
            parse_stl(self.stl)
        if not self.terms and not self.stl:
            raise InvalidCampaign("the objective is empty; give --objective or --spec")
        try:  # a horizon the run cannot have is bad input now, not a failure of every run
            self._with_own_horizon(self.scenario)
        except InvalidScenario:  # t_final_s > 0 always, so the run's length is the only cause
            dt = self.scenario.sim.inner_dt_s
            why = (f"a run lasts at most {MAX_GRID_POINTS * dt:g} s ({MAX_GRID_POINTS:.0e} "
                   f"integration steps of sim.inner_dt_s = {dt:g} s)")
            raise InvalidCampaign(
                f"--spec {self.stl!r} looks {parse_stl(self.stl).horizon_s:g} s ahead, which "
                f"sets the run's horizon sim.t_final_s, but {why}; shorten the requirement's "
                "time bounds", field="--spec") from None
        if self.stl:
            self._check_windows()

    def _check_windows(self) -> None:
        """Refuse a requirement whose timed window reads no grid point of the runs
        (:meth:`falsification.stl.StlSpec.check_grid`) at the centre and at both corners of
        the space (a space may set the grid or the horizon, ``long_horizon`` does): it would
        be +inf or -inf whatever the run."""
        spec = parse_stl(self.stl)
        first: InvalidCampaign | None = None
        for u in (0.5, 0.0, 1.0):
            try:
                sc = self._with_own_horizon(self.space.scenario_at(
                    self.space.from_unit([u] * self.space.dim), self.scenario))
            except EdsrError:   # bind checked these points; a plug-in space may refuse one
                continue
            try:
                spec.check_grid(sc.sim.inner_dt_s, sc.sim.t_final_s)
                return
            except InvalidCampaign as exc:
                first = first or exc
        if first is not None:
            raise first

    @property
    def part_names(self) -> tuple[str, ...]:
        names: list[str] = []
        for term in self.terms:
            names += ([f"safety:{barrier_field(b)}" for b in BARRIER_NAMES]
                      if term.name == "safety" else [term.name])
        if self.stl:
            names += [f"stl:{n}" for n in parse_stl(self.stl).part_names]
        return tuple(names)

    def scenario_for(self, point: Sequence[float]) -> Scenario:
        """The scenario simulated at ``point``: the space's, with the horizon the requirement
        needs when it sets one.

        With ``own_horizon``, an STL requirement with a finite horizon H (every temporal
        operator bounded) is judged on exactly [0, H]: the run goes on past the lane change's
        completion (``sim.stop_on_completion=false``) and ends at H rounded up to a sample
        (``sim.t_final_s``), whatever the base scenario says. A deadline requirement such as
        ``eventually[0:3](y_B >= 3.5)`` thus needs no ``--set`` by hand.
        """
        return self._with_own_horizon(self.space.scenario_at(point, self.scenario))

    def _with_own_horizon(self, sc: Scenario) -> Scenario:
        """``sc`` with the requirement's own horizon (:meth:`scenario_for`), if it sets one."""
        if not (self.stl and self.own_horizon) or self.terms:
            return sc
        horizon = parse_stl(self.stl).horizon_s
        if not math.isfinite(horizon):
            return sc
        ts = sc.sim.ts_s
        t_final = max(ts, math.ceil(round(horizon / ts, 9)) * ts)
        return sc.with_overrides(["sim.stop_on_completion=false",
                                  f"sim.t_final_s={t_final!r}"])

    def parts(self, point: Sequence[float], *, seed: int) -> tuple[float, ...]:
        simulate, _, _ = _simulator()
        traj = simulate(self.scenario_for(point), self.controller, seed=seed)
        return self.parts_of(traj)

    def parts_of(self, traj: Any) -> tuple[float, ...]:
        """:meth:`parts` of an already simulated (or recorded) trajectory."""
        _, _, uub = _simulator()
        values: list[float] = []
        for term in self.terms:
            if term.name == "safety":
                from edsr.run_margins import barrier_minima

                mins = barrier_minima(traj)
                assert set(mins) == set(BARRIER_NAMES), "BARRIER_NAMES drifted from the model"
                # a NaN barrier (0/0) is unsafe, as edsr simulate and safety_margin say
                values += [-math.inf if math.isnan(mins[b]) else mins[b]
                           for b in BARRIER_NAMES]
            elif term.name == "feasible":
                values.append(-1.0 if traj.termination in EARLY_TERMINATIONS else 1.0)
            else:
                p = dict(term.params)
                values.append(float(uub(traj, bound=p.get("bound", UUB_BOUND_MPS),
                                        t_settle=p.get("t_settle", UUB_T_SETTLE_S))))
        if self.stl:
            values += parse_stl(self.stl).parts(traj)
        if traj.diverged:
            # a diverged run falsifies every requirement: nothing recorded after the blow-up can
            # be judged, and a finite score would let a blow-up pass (docs/FALSIFICATION.md)
            return tuple(-math.inf for _ in values)
        return tuple(values)

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return worst(self.parts(point, seed=seed))


def as_robustness(value: Any) -> float:
    """A plug-in's robustness as a float; a string, a bool or bytes is refused (``float("-1")``
    would make "-1" a counterexample, and False a pass at 0.0): a TypeError, which the
    executor turns into a failed simulation."""
    if isinstance(value, str | bytes | bool | np.bool_):
        raise TypeError(f"the objective returned {value!r} ({type(value).__name__}), not a "
                        "number: return the robustness as a float")
    return float(value)


def worst(parts: Sequence[float]) -> float:
    """The robustness of a point from its parts: their minimum, NaN if any part is NaN (a part
    that could not be judged; Python's ``min`` skips a NaN that is not first)."""
    return float(min(parts, key=lambda v: (v == v, v)))


@dataclass(frozen=True, slots=True, kw_only=True)
class MinObjective:
    """The minimum of several objectives (each evaluated at the same point and seed)."""

    members: tuple[Any, ...]

    @property
    def part_names(self) -> tuple[str, ...] | None:
        """The members' part names (a member without ``parts`` has one part, named by its
        position), or None when a member has parts without names (their number is unknown)."""
        names: list[str] = []
        for i, p in enumerate(self.members):
            if hasattr(p, "parts"):
                own = getattr(p, "part_names", None)
                if own is None:
                    return None
                names += list(own)
            else:
                names.append(f"term{i}")
        return tuple(names)

    def parts(self, point: Sequence[float], *, seed: int) -> tuple[float, ...]:
        out: list[float] = []
        for p in self.members:  # a plug-in's "-1" or False is no robustness, here as alone
            out += ([as_robustness(v) for v in p.parts(point, seed=seed)]
                    if hasattr(p, "parts") else [as_robustness(p(point, seed=seed))])
        return tuple(out)

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return worst(self.parts(point, seed=seed))


def _simulator() -> tuple[Callable[..., Any], Callable[..., float], Callable[..., float]]:
    try:
        from edsr.run_margins import safety_margin, uub_margin
        from edsr.simulator import simulate
    except ImportError as exc:
        raise ObjectiveUnavailable(
            f"the simulator is not available ({exc}); the safety/uub objectives need "
            "edsr.simulator and edsr.run_margins") from None
    return simulate, safety_margin, uub_margin


def record_run(path: str, scenario: Scenario, controller: str, *, seed: int,
               extra_metadata: dict[str, Any]) -> Trajectory:
    """Re-simulate one run into an MCAP run file (``edsr.recording.McapRecorder``) and return
    its Trajectory (termination ``"stopped"`` when a signal ended the recording early)."""
    simulate, _, _ = _simulator()
    from edsr.recording import McapRecorder

    return simulate(scenario, controller, seed=seed,
                    recorder=McapRecorder(path, extra_metadata=extra_metadata))


def is_simulated(objective: Any) -> bool:
    """Whether a counterexample of ``objective`` is a closed-loop run worth recording as an
    MCAP file: True unless the objective (every member of a minimum) declares
    ``simulated = False``, as the synthetic ones do. A plug-in objective is simulated unless
    it says otherwise: its point maps to a scenario through the space like any other."""
    members = getattr(objective, "members", None)
    if members is not None:
        return any(is_simulated(m) for m in members)
    return bool(getattr(objective, "simulated", True))


def simulator_available() -> bool:
    """True when ``edsr.simulator`` and ``edsr.run_margins`` import."""
    try:
        _simulator()
    except ObjectiveUnavailable:
        return False
    return True


_TERM = re.compile(r"^\s*(?P<name>[\w.]+(?::[\w.]+)?)\s*(?:\((?P<args>[^()]*)\))?\s*$")
_BUILTIN_PARAMS = {"safety": (), "uub": ("bound", "t_settle"), "feasible": ()}


def parse_spec(spec: str) -> list[tuple[str, dict[str, Any]]]:
    """Split an objective spec into ``(name, params)`` terms, naming the bad part on error."""
    terms = []
    for part in spec.split("+"):
        m = _TERM.match(part)
        if not m:
            raise InvalidCampaign(f"--objective term {part!r} is malformed; write NAME or "
                                  "NAME(key=value,...), e.g. uub(bound=5,t_settle=10)")
        params: dict[str, Any] = {}
        for kv in filter(None, (s.strip() for s in (m["args"] or "").split(","))):
            key, eq, raw = kv.partition("=")
            if not eq or not key.strip():
                raise InvalidCampaign(f"--objective {part!r}: {kv!r} is not key=value")
            params[key.strip()] = _number(raw.strip())
        name = m["name"]
        if ":" not in name:
            if name not in _BUILTIN_PARAMS:
                raise InvalidCampaign(f"--objective {name!r} is unknown; use safety, uub, "
                                      "feasible or pkg.module:factory")
            bad = sorted(set(params) - set(_BUILTIN_PARAMS[name]))
            if bad:
                raise InvalidCampaign(f"--objective {name}: unknown parameter {bad[0]!r}; "
                                      f"{name} takes {', '.join(_BUILTIN_PARAMS[name]) or 'none'}")
            if not all(isinstance(v, float) and math.isfinite(v) for v in params.values()):
                raise InvalidCampaign(f"--objective {part!r}: parameters must be finite numbers")
            if params.get("bound", 1.0) <= 0 or params.get("t_settle", 0.0) < 0:
                raise InvalidCampaign(f"--objective {part!r}: uub's bound (m/s) must be > 0 "
                                      "and its t_settle (s) >= 0; a negative bound can never "
                                      "hold, and a negative t_settle reads as 0")
        terms.append((name, params))
    return terms


def _number(raw: str) -> Any:
    try:
        return float(raw)
    except ValueError:
        return raw.strip("'\"")


_FACTORY_EXPECTED = "a factory (*, space, scenario, controller, **params) -> callable"


def make_objective(spec: str, *, space: SearchSpace, scenario: Scenario,
                   controller: str, stl: str = "") -> Any:
    """Build the objective for a campaign from its spec (see the module docstring).

    ``stl`` is an STL requirement (``--spec``, see :mod:`falsification.stl`) joined to the
    spec's terms by the minimum; ``spec`` may then be empty.
    """
    if controller not in _controllers():  # a plug-in objective is told the name: checked too
        raise InvalidCampaign(f"--controller {controller!r} is unknown; controllers are "
                              f"{', '.join(_controllers())}", field="--controller")
    builtin: list[Term] = []
    custom: list[Any] = []
    for name, params in (parse_spec(spec) if spec or not stl else []):
        if ":" in name:
            try:
                factory = load_reference(name, role="--objective", expected=_FACTORY_EXPECTED)
            except PluginError as exc:  # one error type for a bad objective spec
                raise InvalidCampaign(str(exc), field="--objective") from None
            try:
                made = factory(space=space, scenario=scenario, controller=controller, **params)
            except Exception as exc:  # the builder refused its parameters: bad input
                raise InvalidCampaign(f"--objective {name!r}: its builder raised "
                                      f"{type(exc).__name__}: {exc}", field="--objective"
                                      ) from None
            custom.append(check_plugin_result(name, made, callable(made), role="--objective",
                                              expected="a callable (point, *, seed) -> float"))
        else:
            builtin.append(Term(name=name, params=tuple(sorted(params.items()))))
    parts = list(custom)
    if builtin or stl:
        if space.dims and not space.overrides and not space.builder:
            raise InvalidCampaign(
                f"space {space.name!r} maps none of its dims ({', '.join(space.names)}) to the "
                "scenario (no overrides, no builder), so every point would simulate the same "
                "run; add overrides such as \"attack.eta=[{eta_A},{eta_B}]\" (a space without "
                "them is for plug-in objectives that read the point)", field="overrides")
        parts.insert(0, SimulationObjective(space=space, scenario=scenario,
                                            controller=controller, terms=tuple(builtin),
                                            stl=stl, own_horizon=not builtin and not custom))
    return parts[0] if len(parts) == 1 else MinObjective(members=tuple(parts))


def _controllers() -> tuple[str, ...]:
    try:
        from edsr.controllers import CONTROLLERS
    except ImportError:
        return KNOWN_CONTROLLERS
    return tuple(CONTROLLERS)
