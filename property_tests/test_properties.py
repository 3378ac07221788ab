"""Every property of :mod:`edsr.properties` for both controllers, under the suite's strategies.

One test item per (property, controller). Where a controller violates a property, that is a
finding (docs/FINDINGS.md): the item is a strict xfail pinned to its shrunk counterexample
(``@example``), so the suite notices when the behaviour changes either way. All items share one
simulation per (case, controller) (:mod:`property_tests.runs`): under the derandomized ci
profile every parametrization draws the same cases.

Runs use :data:`property_tests.strategies.BASE`: ``qp.on_infeasible=hold`` (judge the whole
5 s horizon, not a run cut short at the first infeasible QP), no stop at the lane change.
"""

from __future__ import annotations

import pytest
from hypothesis import example, given, note

from edsr.properties import PROPERTIES
from property_tests import examples as E
from property_tests.runs import explain, results
from property_tests.strategies import Case, cases

CONTROLLERS = ("edsr", "baseline")

#: (property, controller) -> the finding it is pinned to (docs/FINDINGS.md).
FINDINGS: dict[tuple[str, str], str] = {
    ("forward_invariance", "edsr"):
        "F1: the QP turns infeasible at ~1.75 s even without attack (the compensator cancels "
        "the QP's braking); holding the last input then leaves the road",
    ("forward_invariance", "baseline"):
        "F2: without compensation an admissible attack pushes the baseline out of the safe set",
    ("speed_error_uub", "baseline"):
        "F3: the baseline's |eps_B| exceeds the bound even without attack (CBF braking, no "
        "compensation); with attack it diverges",
    ("trigger_promise", "edsr"):
        "F4: e_dot_theta = -v/L_w from t0 (eq14's heading row with h(t0) = 0), 100x nu_theta",
    ("trigger_promise", "baseline"): "F4: same estimator and trigger as EDSR",
    ("qp_feasibility", "edsr"): "F1: infeasible at ~1.75 s in every regime, even unattacked",
    ("speed_error_uub", "edsr"):
        "F7: under an eq30-family attack |eps_A| exceeds 2 kappa_bar/alpha + w_v",
    ("qp_feasibility", "baseline"): "F8: infeasible once an attack forces B below its CBFs",
}


def _params() -> list[object]:
    out = []
    for prop in PROPERTIES:
        for ctrl in CONTROLLERS:
            reason = FINDINGS.get((prop, ctrl))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(prop, ctrl, marks=marks, id=f"{prop}-{ctrl}"))
    return out


@pytest.mark.parametrize(("prop", "controller"), _params())
@given(case=cases())
@example(case=E.MINIMAL)
@example(case=E.BASELINE_UNSAFE)
@example(case=E.EDSR_UUB)
@example(case=E.BASELINE_INFEASIBLE)
@example(case=E.DAQP_NUMERICAL)
def test_property(prop: str, controller: str, case: Case) -> None:
    result = results(case, controller)[prop]
    note(f"{controller}: {result}")
    assert result.held, explain(case, controller, result)


@pytest.mark.parametrize("controller", [
    pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=(
        "F9: the paper's literal HDV policy violates eq18 at once and the robust QP is "
        "infeasible at t=0.05 s")), id=c) for c in CONTROLLERS])
def test_literal_hdv_policy_keeps_qp_feasible(controller: str) -> None:
    result = results(E.LITERAL, controller)["qp_feasibility"]
    assert result.held, explain(E.LITERAL, controller, result)
