"""``edsr_repaired``: EDSR with the departures from the paper that its findings call for.

Not the paper's controller. It is :class:`~edsr.controllers.event_qp.EdsrController` run on
the scenario with :data:`REPAIR` applied: every departure is a named scenario option, so
``--controller edsr_repaired`` and ``--controller edsr`` with the same ``--set`` list give the
same run (``tests/test_repaired.py``). docs/REPAIR.md gives each option's finding and its
safety argument; docs/MODEL_CHOICES.md has a row for each.
"""

from __future__ import annotations

import functools
import math
from typing import Any

from ..errors import InvalidScenario
from ..scenario import Scenario, load_scenario, parse_assignment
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
#: eq18's heading and speed rate bounds from the HDV model (Section IV, drivable policy):
#: nu_v = (u_H range) + 2 d_bar_v (m/s^2); nu_theta = (35 m/s / L_w) (phi_H range) + 2 d_bar_theta
#: (rad/s). Neither enters eq19's rows; they keep e_dot from firing on what the QP never uses.
NU_V = 3.4 + 2 * 0.7
NU_THETA = math.ceil((35.0 / 2.8 * 0.4 * math.pi + 2 * 0.5) * 10.0) / 10.0   # 16.8 >= 16.71
#: eq19's class-K gain, alpha(b) = CBF_ALPHA_GAIN b (cbf.alpha_gain; the paper leaves it open).
CBF_ALPHA_GAIN = 5.0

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
    # order (lookahead)
    "trigger.lookahead=true",
    # a trigger that saves solves (docs/REPAIR.md, "The trigger"): eq18's bounds sized to the
    # HDV's own disturbance, which is redrawn every Ts. nu_x >= 2 d_bar_x = 1.4 and nu_y = 3
    # m/s (2 d_bar_y plus the drivable policy's steering change v_H dphi_H, measured max 3.2)
    # enter eq19's rows; nu_theta, nu_v and w_theta, w_v do not (the QP's HDV position rate is
    # f_a + e_dot_{x,y}), and nu_theta, nu_v are the HDV model's rate bounds, so e_dot fires
    # only on the position rates: nu_v = (u_H range 3.4) + 2 d_bar_v = 4.8 m/s^2, nu_theta =
    # (v/L_w)(phi_H range 0.4 pi at 35 m/s) + 2 d_bar_theta = 16.8 rad/s. w_y = 0.2 m: e_y grows
    # to second order (e_dot_y' ~ v_H e_dot_theta), which the first-order lookahead misses
    f"trigger.nu=[1.5, 3.0, {NU_THETA!r}, {NU_V!r}]",
    "trigger.w=[0.2, 0.2, 0.1, 1.0]",
    # boxes along the road wide enough to skip one sample at up to 30 m/s (3 m; U at 20 m/s:
    # 2.1 m), laterally 0.3 m and 0.05 rad (one skipped sample of a lane change)
    "trigger.s_A=[3.0, 0.3, 0.05, 1.0]",
    "trigger.s_B=[3.0, 0.3, 0.05, 1.0]",
    "trigger.s_H=[3.0, 0.3, 0.05, 1.0]",
    "trigger.s_U=[2.1, 0.005, 0.01, 1.0]",
    # eq19's class-K function alpha(b) = 5 b (the paper leaves alpha_n open; the suite's choice
    # is 1): with the wider R(t_k) above, alpha = 1 makes B-H and lane_lo_B contradict from t0
    # (B must outrun an HDV that may close laterally at nu_y + v_H s_theta); alpha in [4, 8]
    # keeps every acceptance QP feasible, alpha = 3 does not (docs/REPAIR.md)
    f"cbf.alpha_gain={CBF_ALPHA_GAIN!r}",
    # an infeasible eq20 is re-solved with H's rows soft (one shared slack, weight 1e4), then
    # with every pair row soft and each CAV's own lane and speed rows hard (claim
    # repaired_backup_feasible: feasible on the own-safe set), and only then holds the last
    # input (recorded per sample as qp_backup; docs/REPAIR.md, "The backup law")
    "qp.on_infeasible=backup",
)


#: The scenario fields :data:`REPAIR` sets (a scenario may leave them as the paper's or give
#: the repair's value; any other value is refused, :func:`refuse_forced_conflicts`).
FORCED_FIELDS: frozenset[str] = frozenset(parse_assignment(text)[0] for text in REPAIR)


class EdsrRepairedController(EdsrController):
    """EDSR on the repaired scenario options (:data:`REPAIR`); never the paper's EDSR."""

    name = "edsr_repaired"
    forced_fields = FORCED_FIELDS
    theorem = "theorem1_prime"   # docs/REPAIR.md; edsr audit checks its runs against it

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(self.adapt_scenario(scenario))

    @staticmethod
    def adapt_scenario(scenario: Scenario) -> Scenario:
        """The scenario the repaired controller runs on: ``scenario`` with :data:`REPAIR`.

        Raises InvalidScenario when ``scenario`` gives a field that the repair forces a value
        other than the paper's or the repair's own (a ``--set`` or a scenario file's): the run
        would silently use the repair's value instead."""
        repaired = scenario.with_overrides(REPAIR)
        refuse_forced_conflicts(scenario, repaired)
        return repaired


def _value(data: dict[str, Any], key: str) -> Any:
    for part in key.split("."):
        data = data[part]
    return data


@functools.lru_cache(maxsize=1)
def _paper() -> dict[str, Any]:
    return load_scenario("paper").to_dict()


def refuse_forced_conflicts(scenario: Scenario, repaired: Scenario) -> None:
    """Refuse a scenario whose value of a field :data:`REPAIR` forces is neither the paper
    scenario's (a field left as it is) nor the repair's (a scenario recorded by a repaired run,
    which ``edsr replay`` reads back)."""
    given = scenario.to_dict()
    paper, forced_values = _paper(), repaired.to_dict()
    for key in sorted(FORCED_FIELDS):
        value = _value(given, key)
        if value not in (_value(paper, key), _value(forced_values, key)):
            forced = _value(forced_values, key)
            raise InvalidScenario(
                f"{key} = {value!r}: --controller edsr_repaired forces {key} = {forced!r} "
                "(docs/REPAIR.md) and would ignore this value; drop it (the --set or the "
                "scenario file's), or run --controller edsr with the repair's options "
                "(edsr.controllers.repaired.REPAIR) and this one", field=key)
