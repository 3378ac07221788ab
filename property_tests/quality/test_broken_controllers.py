"""Known-bad controllers ARE caught: a property suite that cannot fail is worthless.

Each test searches, with Hypothesis and within the ci budget (``QUALITY_EXAMPLES``), for a case
on which the broken controller violates a property *and the unbroken reference controller
satisfies it*, so the catch is the breakage's doing, not a finding the reference shares.
The regime is attack-free (the baseline holds forward invariance there, see FINDINGS.md) with a
3 s horizon; the robust-margin search uses the paper's full HDV disturbance bounds and the HDV
ellipses b_AH, b_BH, the rows that margin protects.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, find, settings
from hypothesis import strategies as st

from edsr.controllers.repaired import REPAIR
from edsr.properties import PROPERTIES, PropertyResult, forward_invariance, speed_error_uub
from edsr.scenario import Scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory
from property_tests.conftest import QUALITY_EXAMPLES
from property_tests.quality.broken import (  # registers RowBlindBackend
    SignFlippedEdsr,
    SignFlippedRepaired,
)
from property_tests.strategies import (
    BASE,
    Case,
    cases,
    eq30_attacks,
    hdv_behaviours,
    no_attack,
    worst_case_disturbance_hdv,
)

QUALITY_BASE = (*BASE[:-1], "sim.t_final_s=3.0")

Factory = Callable[[Scenario], Any] | str


def hdv_pair_invariance(traj: Trajectory) -> PropertyResult:
    """Forward invariance of the two HDV ellipses b_AH, b_BH: the rows eq19's robust margin
    protects (the HDV is the uncertain vehicle)."""
    return forward_invariance(traj, names=("A-H", "B-H"))


def uub_compensator_error(traj: Trajectory) -> PropertyResult:
    """UUB of the error eq24 is fed (v - v_ref for edsr_repaired; Theorem 1')."""
    return speed_error_uub(traj, signal="compensator")


CHECKS: dict[str, Callable[[Trajectory], PropertyResult]] = {
    **PROPERTIES, "hdv_pair_invariance": hdv_pair_invariance,
    "uub_compensator_error": uub_compensator_error}


def _run(case: Case, controller: Factory, extra: tuple[str, ...], prop: str) -> PropertyResult:
    sc = case.scenario(controller)
    sc = sc.with_overrides(extra) if extra else sc
    ctrl = controller if isinstance(controller, str) else controller(sc)
    return CHECKS[prop](simulate(sc, ctrl, seed=case.seed))


def _caught(broken: Factory, extra: tuple[str, ...], reference: str, prop: str,
            hdv: st.SearchStrategy[tuple[str, ...]],
            attack: st.SearchStrategy[tuple[str, ...]] | None = None) -> Case:
    """The first case where ``broken`` (with overrides ``extra``) violates ``prop`` and
    ``reference`` (without them) satisfies it; raises if none within the budget. Attack-free
    cases unless ``attack`` is given."""

    def discriminates(case: Case) -> bool:
        if not _run(case, broken, extra, prop).held:
            return _run(case, reference, (), prop).held
        return False

    return find(cases(attack=no_attack() if attack is None else attack, hdv=hdv,
                      base=QUALITY_BASE,
                      t_max_s=3.0),
                discriminates,
                settings=settings(max_examples=QUALITY_EXAMPLES, derandomize=True,
                                  database=None, deadline=None, phases=[Phase.generate],
                                  suppress_health_check=[HealthCheck.too_slow]))


ANY_HDV = hdv_behaviours(t_max_s=3.0)
BROKEN = [
    pytest.param("baseline", ('cbf.enabled=["speed"]',), "baseline", "forward_invariance",
                 ANY_HDV, id="cbf-rows-dropped"),
    pytest.param(SignFlippedEdsr, (), "edsr", "compensator_sanity", ANY_HDV,
                 id="compensator-sign-flipped"),
    pytest.param("baseline", ("trigger.mode=never",), "baseline", "forward_invariance",
                 ANY_HDV, id="trigger-never-fires"),
    # since 2026-12-25 edsr.qp.checks.checked_solve refuses the row-blind answer
    # (misreported_optimal, unusable), so it is never applied and qp_solutions_valid, whose
    # own controls are in tests/test_negative_controls.py, has nothing to see
    pytest.param("baseline", ("qp.backend='row-blind'",), "baseline", "qp_feasibility",
                 ANY_HDV, id="solver-ignores-rows"),
    # the robust margin is there for HDV uncertainty: search where the disturbance is largest
    pytest.param("baseline", ("cbf.robust=false",), "baseline", "hdv_pair_invariance",
                 worst_case_disturbance_hdv(), id="robust-margin-removed"),
    # edsr_repaired as the unbroken reference: each repair undone, or its compensator broken
    pytest.param("edsr", (*REPAIR, "compensator.error=v_d"), "edsr_repaired",
                 "qp_feasibility", ANY_HDV, id="repaired-reference-model-removed"),
    # the lookahead watches e_y's drift between samples, which the HDV's lateral disturbance
    # drives: searched at the paper's full bounds (with any HDV the search's 15 cases all
    # held, its mutations staying near one scripted HDV)
    pytest.param("edsr", (*REPAIR, "trigger.lookahead=false"), "edsr_repaired",
                 "trigger_promise", worst_case_disturbance_hdv(),
                 id="repaired-trigger-lookahead-removed"),
    # Not here any more: estimator.init=paper. With nu sized to the disturbance, the paper's
    # h(t0) = 0 leaves e_dot(t0+) within nu (|e_dot_y(t0+)| <= d_bar_y + v_H |phi_H(t0)|), so
    # eq18 holds and nothing catches it; it is no bug under these bounds (docs/FINDINGS.md).
]


def test_repaired_sign_flip_is_caught_under_attack() -> None:
    """edsr_repaired's compensator with its sign flipped. With eq24's boundary layer and
    e_c(t0) = 0, e_c stays 0 without an attack whatever the sign (e_c' = +- z e_c / (|e_c| +
    eps_bl)), so the flip shows only under one: searched over eq30's attacks (Assumption 1).
    Under one, e_c runs away at up to exp(rho_hat) + |gamma| m/s^2 while gamma_hat stays within
    exp(rho_hat) (compensator_sanity holds): Theorem 1''s UUB of e_c catches it."""
    case = _caught(SignFlippedRepaired, (), "edsr_repaired", "uub_compensator_error", ANY_HDV,
                   attack=eq30_attacks())
    assert not _run(case, SignFlippedRepaired, (), "uub_compensator_error").held


@pytest.mark.parametrize(("broken", "extra", "reference", "prop", "hdv"), BROKEN)
def test_broken_controller_is_caught(broken: Factory, extra: tuple[str, ...], reference: str,
                                     prop: str, hdv: st.SearchStrategy[tuple[str, ...]]) -> None:
    case = _caught(broken, extra, reference, prop, hdv)
    assert not _run(case, broken, extra, prop).held
