"""``edsr_repaired``: EDSR with the departures from the paper that its findings call for.

Not the paper's controller. It is :class:`~edsr.controllers.event_qp.EdsrController` run on
the scenario with :data:`REPAIR` applied: every departure is a named scenario option, so
``--controller edsr_repaired`` and ``--controller edsr`` with the same ``--set`` list give the
same run (``tests/test_repaired.py``). docs/REPAIR.md gives each option's finding and its
safety argument; docs/MODEL_CHOICES.md has a row for each.
"""

from __future__ import annotations

from ..scenario import Scenario
from .event_qp import EdsrController

#: The repair, as ``--set`` assignments (docs/REPAIR.md: which finding motivates each).
REPAIR: tuple[str, ...] = (
    # F1: eq24 fed v - v_ref with v_ref' = u^s, so it cancels gamma and not the QP's braking
    "compensator.error=reference_model",
    # the relay of eq24 starts at Assumption 1's amplitude: exp(rho0) = eta_bar
    "compensator.rho0=[1.6094379124341003, 1.6094379124341003]",
    # mean |v - v_ref| >= kappa_bar / alpha is necessary (docs/FINDINGS.md, UUB): alpha = 2
    # halves it (alpha = 1 reaches 2.17 m/s > B = 2 at kappa = 0.5; docs/REPAIR.md)
    "compensator.alpha=[2.0, 2.0]",
    # F4: eq13's match at t0 (e_dot(t0+) = 0) and eq14's heading row without v/L_w
    "estimator.init=match",
    "estimator.heading_model=zero",
    # a trigger that keeps every state and e, e_dot inside R(t_k) between checks, to first
    # order (lookahead), with boxes along the road wide enough to skip a sample at 30 m/s
    "trigger.lookahead=true",
    "trigger.s_A=[3.0, 0.005, 0.01, 1.0]",
    "trigger.s_B=[3.0, 0.005, 0.01, 1.0]",
    "trigger.s_H=[3.0, 0.005, 0.01, 1.0]",
    "trigger.s_U=[2.1, 0.005, 0.01, 1.0]",
    # an infeasible QP keeps the last input (recorded; docs/REPAIR.md: no feasibility proof)
    "qp.on_infeasible=hold",
)


class EdsrRepairedController(EdsrController):
    """EDSR on the repaired scenario options (:data:`REPAIR`); never the paper's EDSR."""

    name = "edsr_repaired"
    theorem = "theorem1_prime"   # docs/REPAIR.md; edsr audit checks its runs against it

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(self.adapt_scenario(scenario))

    @staticmethod
    def adapt_scenario(scenario: Scenario) -> Scenario:
        """The scenario the repaired controller runs on: ``scenario`` with :data:`REPAIR`."""
        return scenario.with_overrides(REPAIR)
