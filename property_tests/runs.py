"""One cached run per (case, controller): every check of a run is computed from one simulation.

The cache serves a case that several items draw: the explicit examples, which every
parametrization of ``test_properties.py`` runs, and the rare generated case two items share.
Generated cases are not shared: Hypothesis' pytest plugin gives each parametrization its own
digest (the item's node id), so even under the derandomized ``ci`` profile every item draws
its own cases (measured 2026-12-25: two items of ``test_property`` for edsr, 214 lookups,
203 misses; until then this docstring said every parametrization drew the same cases).
:data:`CHECKS` is
:data:`edsr.properties.PROPERTIES` plus the variants that hold for the paper's controllers
where the whole property does not (docs/FINDINGS.md).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

from edsr.properties import (
    PROPERTIES,
    PropertyResult,
    safe_until_infeasible,
    trigger_promise,
    uub_while_feasible,
)
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

from .strategies import Case


def trigger_promise_after_t0(traj: Trajectory) -> PropertyResult:
    """:func:`edsr.properties.trigger_promise` from one sample after t0 on: past the paper's
    initialisation h(t0) = 0, which violates eq18 on [t0, t0 + Ts) (F4)."""
    return trigger_promise(traj, t_from_s=traj.scenario.sim.ts_s * 1.0001)


def e_dot_events(traj: Trajectory) -> PropertyResult:
    """Not a property, a statistic to pin: at how many samples eq21's e_dot condition fired
    (``margin`` = that count; always held). A threshold read from the wrong vector (w for nu)
    fires it at other samples; the safety properties do not notice, as the trigger only
    fires more."""
    n = sum(1 for r in traj.reasons if "e_dot" in r.split(","))
    return PropertyResult(name="e_dot_events", held=True, margin=float(n),
                          first_violation_t=None,
                          detail=f"e_dot fired at {n} of {traj.steps} samples")


#: Every check by name: the properties and their variants, each ``f(traj) -> PropertyResult``.
CHECKS: dict[str, Callable[[Trajectory], PropertyResult]] = {
    **PROPERTIES,
    "safe_until_infeasible": safe_until_infeasible,
    "uub_while_feasible": uub_while_feasible,
    "trigger_promise_after_t0": trigger_promise_after_t0,
    "e_dot_events": e_dot_events,
}


@functools.lru_cache(maxsize=32)
def trajectory(case: Case, controller: str) -> Trajectory:
    """The run of ``case`` (cached for the pinned examples; a 5 s run is ~1.5 MB)."""
    return simulate(case.scenario(controller), controller, seed=case.seed)


@functools.lru_cache(maxsize=256)
def results(case: Case, controller: str) -> dict[str, PropertyResult]:
    """Every check of :data:`CHECKS` on the run of ``case`` (only the small results are
    cached, not the trajectory)."""
    traj = simulate(case.scenario(controller), controller, seed=case.seed)
    return {name: check(traj) for name, check in CHECKS.items()}


def explain(case: Case, controller: str, result: PropertyResult) -> str:
    """The failure message: the verdict and the command that reproduces it."""
    return (f"{result.name} violated for {controller}: {result.detail}\n"
            f"margin={result.margin:.6g}, first violation at t={result.first_violation_t}\n"
            f"reproduce: {case.command(controller)}")
