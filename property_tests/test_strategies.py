"""The strategies stay inside the paper's bounds (cheap: no simulation)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings

from edsr.attacks import AttackSignal
from edsr.barriers import all_barriers
from edsr.scenario import load_scenario
from property_tests import strategies as S

FAST = settings(max_examples=200)
T = np.linspace(0.0, 5.0, 501)


@FAST
@given(attack=S.attacks())
def test_attacks_satisfy_assumption_1(attack: tuple[str, ...]) -> None:
    sc = load_scenario("paper", attack)
    eta_margin, kappa_margin = AttackSignal(sc.attack).assumption1_margin(T)
    assert eta_margin >= 0 and kappa_margin >= 0


@FAST
@given(hdv=S.hdv_behaviours(include_literal=True))
def test_hdv_within_paper_bounds(hdv: tuple[str, ...]) -> None:
    h = load_scenario("paper", hdv).hdv
    assert S.U_H_RANGE[0] <= h.u_range[0] <= h.u_range[1] <= S.U_H_RANGE[1]
    assert -S.PHI_H_MAX <= h.phi_range[0] <= h.phi_range[1] <= S.PHI_H_MAX
    assert all(0 <= d <= b for d, b in zip(h.disturbance_bound, S.DISTURBANCE_BOUND,
                                            strict=True))
    assert all(S.U_H_RANGE[0] <= u <= S.U_H_RANGE[1] for u in h.script_u)
    assert all(abs(p) <= S.PHI_H_MAX for p in h.script_phi)


@FAST
@given(case=S.cases())
def test_initial_states_inside_safe_set(case: S.Case) -> None:
    sc = case.scenario()
    v = sc.vehicles
    x0 = np.array([v.A, v.B, v.H, v.U], dtype=float)
    bars = all_barriers(x0, sc)
    assert all(float(b) >= 0 for b in bars.values()), bars  # a NaN is not >= 0


def test_minimal_case_is_the_paper_scenario_unattacked() -> None:
    sc = S.Case().scenario()
    paper = load_scenario("paper")
    assert sc.vehicles == paper.vehicles and sc.cav == paper.cav
    assert sc.attack.kind == "none" and sc.hdv.policy == "constant"


@settings(max_examples=50)
@given(case=S.cases(fallback=S.fallbacks()))
def test_the_reproduce_command_sets_each_key_once_and_gives_the_case(case: S.Case) -> None:
    """BASE's qp.on_infeasible=hold and a drawn fallback both went on the command line, which
    `edsr simulate` refuses (a --set key given twice); the command keeps the one that wins."""
    import shlex

    from edsr.scenario import distinct_assignments

    words = shlex.split(case.command("edsr"))
    sets = [words[i + 1] for i, w in enumerate(words) if w == "--set"]
    assert load_scenario("paper", distinct_assignments(sets)) == case.scenario()
