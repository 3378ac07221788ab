"""``edsr_repaired``: EDSR with the departures from the paper that its findings call for.

Not the paper's controller. It is :class:`~edsr.controllers.event_qp.EdsrController` run on
the scenario with :data:`REPAIR` applied: every departure is a named scenario option, so
``--controller edsr_repaired`` and ``--controller edsr`` with the same ``--set`` list give the
same run (``tests/test_repaired.py``). docs/REPAIR.md gives each option's finding and its
safety argument; docs/MODEL_CHOICES.md has a row for each.
"""

from __future__ import annotations

import math

from ..scenario import Scenario
from .event_qp import EdsrController

#: Margin m of the envelope gain: exp(rho_hat(0)) = (1 + m) eta_bar (eta_bar = 5, the paper's).
ENVELOPE_MARGIN = 1.0
#: eq24's boundary layer eps_bl (m/s): >= 1 = max exp(-c t^2), so it replaces eq24's time part;
#: |e_c| <= eps_bl / m is the UUB bound (docs/REPAIR.md).
BOUNDARY_LAYER_MPS = 1.5
#: H6 keeps h exp(rho_hat) / eps_bl <= this (RK4's stability interval on the negative real axis
#: ends at 2.785; claims repaired_rk4_layer_stable/monotone certify |R| <= 1 up to here).
RK4_STEP_BOUND = 2.5
_RHO0 = math.log((1.0 + ENVELOPE_MARGIN) * 5.0)

#: The repair, as ``--set`` assignments (docs/REPAIR.md: which finding motivates each).
REPAIR: tuple[str, ...] = (
    # F1: eq24 fed v - v_ref with v_ref' = u^s, so it cancels gamma and not the QP's braking
    "compensator.error=reference_model",
    # F14: a gain that dominates Assumption 1's envelope from t0, whatever the onset:
    # rho_hat' = alpha |e_c| + kappa_bar and exp(rho0) = (1 + m) eta_bar with margin m = 1, so
    # exp(rho_hat(t)) >= 2 eta_bar exp(kappa_bar t) >= 2 |gamma(t)| (docs/REPAIR.md)
    f"compensator.rho0=[{_RHO0!r}, {_RHO0!r}]",
    "compensator.rho_drift=[0.5, 0.5]",
    # F13: eq24 with a boundary layer eps_bl = 1.5 m/s (>= 1 = max exp(-c t^2), so it replaces
    # eq24's time part): |e_c| <= eps_bl / m = 1.5 m/s is forward invariant from e_c(t0) = 0,
    # and RK4 stays stable while h exp(rho_hat) / eps_bl < 2.785; H6 keeps it <= 2.5, i.e.
    # T <= (ln(2.5 eps_bl / h) - rho0) / (kappa_bar + alpha B) = 11.51 s
    f"compensator.boundary_layer=[{BOUNDARY_LAYER_MPS!r}, {BOUNDARY_LAYER_MPS!r}]",
    # eq25's adaptive term is not needed for dominance any more; it only shortens H6's horizon
    # by the factor kappa_bar / (kappa_bar + alpha B), so alpha is small (0.01: 11.85 -> 11.51 s)
    "compensator.alpha=[0.01, 0.01]",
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
    # an infeasible eq20 is re-solved without H's rows, then with each CAV's own lane and
    # speed rows only (claim repaired_backup_feasible: feasible on the own-safe set), and only
    # then holds the last input (recorded per sample as qp_backup; docs/REPAIR.md)
    "qp.on_infeasible=backup",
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
