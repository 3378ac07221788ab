"""The properties of :mod:`edsr.properties` for both paper controllers, under the suite's
strategies, and what holds where a whole property does not.

One test item per (check, controller) that holds on every generated case: the properties
that hold as stated, and the variants that hold where a property is a finding
(:data:`property_tests.runs.CHECKS`: "safe until the first infeasible QP", "UUB while the QP
is feasible", "the trigger promise from one sample after t0"). A property that fails is a
finding (docs/FINDINGS.md), pinned by its numbers in ``test_pins.py``
(:data:`property_tests.pins.PINS`: which property, barrier, when, by how much), not by a
strict xfail, which would still hold if the controller failed differently;
:func:`test_every_property_is_held_or_pinned` keeps the two lists complete. Each item draws
its own generated cases (Hypothesis' pytest plugin seeds every parametrization by its node id,
also under the derandomized ci profile), so the items check different cases; they share the
runs of the explicit examples (:mod:`property_tests.runs`).

Generated cases draw ``qp.on_infeasible`` from every fallback (terminate, hold, brake;
:func:`property_tests.strategies.fallbacks`) and keep running to 5 s otherwise.
"""

from __future__ import annotations

import pytest
from hypothesis import example, given, note

from edsr.properties import PROPERTIES
from property_tests import examples as E
from property_tests.pins import PINS
from property_tests.runs import CHECKS, explain, results
from property_tests.strategies import Case, cases, fallbacks, no_attack

CONTROLLERS = ("edsr", "baseline")

#: (check, controller) pairs that hold on every generated case, any fallback.
HOLDS: tuple[tuple[str, str], ...] = (
    ("compensator_sanity", "edsr"), ("compensator_sanity", "baseline"),
    ("qp_solutions_valid", "edsr"), ("qp_solutions_valid", "baseline"),
    # EDSR safe up to the first infeasible QP (F1, F7) was listed here until 2026-12-25: F17 is
    # a generated case, every QP optimal, where it is not (and its speed error bounded while
    # the QP is feasible until 2026-12-24: F16); both are pinned (pins.py)
    # F4: eq18 fails only on [t0, t0 + Ts), from the paper's initialisation h(t0) = 0
    ("trigger_promise_after_t0", "edsr"), ("trigger_promise_after_t0", "baseline"),
)

#: Holds only without attack (F2: under attack the baseline leaves the safe set with a
#: feasible QP: the uncompensated attack overrides its speed rows).
HOLDS_UNATTACKED: tuple[tuple[str, str], ...] = (("safe_until_infeasible", "baseline"),)


def _check(prop: str, controller: str, case: Case) -> None:
    result = results(case, controller)[prop]
    note(f"{controller}: {result}")
    assert result.held, explain(case, controller, result)


@pytest.mark.parametrize(("prop", "controller"),
                         [pytest.param(p, c, id=f"{p}-{c}") for p, c in HOLDS])
@given(case=cases(fallback=fallbacks()))
@example(case=E.MINIMAL)
@example(case=E.BASELINE_UNSAFE)
@example(case=E.EDSR_UUB)
@example(case=E.BASELINE_INFEASIBLE)
@example(case=E.DAQP_NUMERICAL)
@example(case=E.EDSR_UUB_FEASIBLE)
@example(case=E.EDSR_UNSAFE_FEASIBLE)
def test_property(prop: str, controller: str, case: Case) -> None:
    _check(prop, controller, case)


@pytest.mark.parametrize(("prop", "controller"),
                         [pytest.param(p, c, id=f"{p}-{c}") for p, c in HOLDS_UNATTACKED])
@given(case=cases(attack=no_attack(), fallback=fallbacks()))
@example(case=E.MINIMAL)
@example(case=E.DAQP_NUMERICAL)
def test_property_unattacked(prop: str, controller: str, case: Case) -> None:
    _check(prop, controller, case)


def test_every_property_is_held_or_pinned() -> None:
    """Each (property, controller) is a generated test that holds or a finding pinned by a
    failing :class:`~property_tests.pins.Pin`; every check named exists."""
    failing = {(p.check, p.controller) for p in PINS if not p.held}
    held = set(HOLDS) | set(HOLDS_UNATTACKED)
    missing = [(p, c) for p in PROPERTIES for c in CONTROLLERS
               if (p, c) not in held and (p, c) not in failing]
    assert not missing, f"neither held nor pinned: {missing}"
    assert {p for p, _ in held} | {p.check for p in PINS} <= set(CHECKS)
