"""Objectives: the robustness of one run at a search point; negative means falsified.

This is the only module of the package that touches the simulator (``edsr.simulator`` and
``edsr.robustness``), and it imports them only when a simulation is run. An objective is a
picklable callable ``objective(point, *, seed) -> float`` so executors can ship it to workers.

Objective specs (the CLI's ``--objective``) are ``+``-joined terms, the campaign minimises the
minimum over them:

- ``safety``: :func:`edsr.robustness.safety_robustness` (min barrier on the integration grid);
- ``uub(bound=5.0,t_settle=10.0)``: :func:`edsr.robustness.uub_robustness`, bound in m/s and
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

from edsr.plugins import check_plugin_result, load_object
from edsr.scenario import Scenario

from .errors import InvalidCampaign, ObjectiveUnavailable
from .spaces import SearchSpace

#: UUB defaults (CHOICE: the paper proves UUB without a numeric bound; see docs/FALSIFICATION.md)
UUB_BOUND_MPS = 5.0
UUB_T_SETTLE_S = 10.0
KNOWN_CONTROLLERS = ("edsr", "baseline")
EARLY_TERMINATIONS = ("qp_infeasible", "diverged")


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
    """Simulate ``space.scenario_at(point, scenario)`` once; minimum over ``terms``."""

    space: SearchSpace
    scenario: Scenario
    controller: str
    terms: tuple[Term, ...]

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        simulate, safety, uub = _simulator()
        sc = self.space.scenario_at(point, self.scenario)
        traj = simulate(sc, self.controller, seed=seed)
        values = []
        for term in self.terms:
            if term.name == "safety":
                values.append(float(safety(traj)))
            elif term.name == "feasible":
                values.append(-1.0 if traj.termination in EARLY_TERMINATIONS else 1.0)
            else:
                p = dict(term.params)
                values.append(float(uub(traj, bound=p.get("bound", UUB_BOUND_MPS),
                                        t_settle=p.get("t_settle", UUB_T_SETTLE_S))))
        return min(values)


@dataclass(frozen=True, slots=True, kw_only=True)
class MinObjective:
    """The minimum of several objectives (each evaluated at the same point and seed)."""

    parts: tuple[Any, ...]

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return min(float(p(point, seed=seed)) for p in self.parts)


def _simulator() -> tuple[Callable[..., Any], Callable[..., float], Callable[..., float]]:
    try:
        from edsr.robustness import safety_robustness, uub_robustness
        from edsr.simulator import simulate
    except ImportError as exc:
        raise ObjectiveUnavailable(
            f"the simulator is not available ({exc}); the safety/uub objectives need "
            "edsr.simulator and edsr.robustness") from None
    return simulate, safety_robustness, uub_robustness


def record_run(path: str, scenario: Scenario, controller: str, *, seed: int,
               extra_metadata: dict[str, Any]) -> None:
    """Re-simulate one run into an MCAP run file (``edsr.recording.McapRecorder``)."""
    simulate, _, _ = _simulator()
    from edsr.recording import McapRecorder

    simulate(scenario, controller, seed=seed,
             recorder=McapRecorder(path, extra_metadata=extra_metadata))


def simulator_available() -> bool:
    """True when ``edsr.simulator`` and ``edsr.robustness`` import."""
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
        terms.append((name, params))
    return terms


def _number(raw: str) -> Any:
    try:
        return float(raw)
    except ValueError:
        return raw.strip("'\"")


def make_objective(spec: str, *, space: SearchSpace, scenario: Scenario,
                   controller: str) -> Any:
    """Build the objective for a campaign from its spec (see the module docstring)."""
    builtin: list[Term] = []
    custom: list[Any] = []
    for name, params in parse_spec(spec):
        if ":" in name:
            try:
                factory = load_object(name)
            except (ImportError, AttributeError, ValueError) as exc:
                raise InvalidCampaign(f"--objective {name!r} cannot be imported ({exc}); check "
                                      "the module path") from None
            try:
                made = factory(space=space, scenario=scenario, controller=controller, **params)
            except TypeError as exc:
                raise InvalidCampaign(f"--objective {name!r}: {exc}") from None
            custom.append(check_plugin_result(name, made, callable(made), role="--objective",
                                              expected="a callable (point, *, seed) -> float"))
        else:
            builtin.append(Term(name=name, params=tuple(sorted(params.items()))))
    parts = list(custom)
    if builtin:
        if controller not in _controllers():
            raise InvalidCampaign(f"--controller {controller!r} is unknown; controllers are "
                                  f"{', '.join(_controllers())}")
        parts.insert(0, SimulationObjective(space=space, scenario=scenario,
                                            controller=controller, terms=tuple(builtin)))
    return parts[0] if len(parts) == 1 else MinObjective(parts=tuple(parts))


def _controllers() -> tuple[str, ...]:
    try:
        from edsr.controllers import CONTROLLERS
    except ImportError:
        return KNOWN_CONTROLLERS
    return tuple(CONTROLLERS)
