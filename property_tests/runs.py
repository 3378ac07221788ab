"""One cached run per (case, controller): every property of a run is checked from one simulation.

Under the ``ci`` profile (derandomized) Hypothesis draws the same cases for every
parametrization of one test function, so the properties of ``test_properties.py`` share their
simulations through this cache instead of paying for one run per property.
"""

from __future__ import annotations

import functools

from edsr.properties import PropertyResult, check_all
from edsr.simulator import simulate

from .strategies import Case


@functools.lru_cache(maxsize=256)
def results(case: Case, controller: str) -> dict[str, PropertyResult]:
    """Every property of :data:`edsr.properties.PROPERTIES` on the run of ``case``.

    Only the small results are cached, not the trajectory (a 5 s run is ~1.5 MB).
    """
    traj = simulate(case.scenario(), controller, seed=case.seed)
    return check_all(traj)


def explain(case: Case, controller: str, result: PropertyResult) -> str:
    """The failure message: the verdict and the command that reproduces it."""
    return (f"{result.name} violated for {controller}: {result.detail}\n"
            f"margin={result.margin:.6g}, first violation at t={result.first_violation_t}\n"
            f"reproduce: {case.command(controller)}")
