"""Each verdict's tolerance at its boundary: a subject just inside it must pass and one just
beyond it must fail, at the scale the judged quantity really has (a tolerance audit of
2026-12-25, helper 93).

Each test states the defect it was written for; its positive and negative controls sit
side by side, so a check that refuses everything fails as well as one that accepts everything.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from edsr import properties as P
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory


@functools.lru_cache(maxsize=4)
def _run(t: float = 0.3, sets: tuple[str, ...] = ()) -> Trajectory:
    return simulate(load_scenario("safe", [f"sim.t_final_s={t}", *sets]), "edsr", seed=0)


# -- compensator_sanity: |gamma_hat| <= exp(rho_hat) -------------------------------------------

def _saturated(rho: float, factor: float) -> Trajectory:
    """The run with rho_hat = ``rho`` throughout and |gamma_hat| = factor * exp(rho), as numpy
    computes it: eq24 once exp(-c t^2) has underflowed is copysign(exp(rho_hat), eps), exactly
    the cap."""
    tr = _run()
    rho_hat = np.full_like(tr.rho_hat, rho)
    cap = np.exp(rho_hat)
    g = cap * factor if factor != 1.0 else cap
    return dataclasses.replace(tr, rho_hat=rho_hat, gamma_hat=-g)


def test_compensator_sanity_forgives_the_last_bit_of_a_large_exp() -> None:
    """Defect: ``|gamma_hat| - exp(rho_hat) > 1e-9`` was absolute, and the cap is numpy's exp
    while eq24's gain is math.exp (or the compiled kernel's): they differ in the last bit at
    ~5 % of arguments on an AVX-512 CPU. Once eq24's factor is exactly 1 (exp(-c t^2)
    underflowed) a correct compensator with rho_hat >= 16 (ulp > 1e-9) was called insane:
    reproduced on ``paper`` with compensator.rho0=[20,20], c=[1e6,1e6],
    qp.input_bounds=saturate_applied (held=False at t=0.010 s, over by 5.96e-8 = 1 ulp)."""
    tr = _saturated(20.0, 1.0)
    assert P.compensator_sanity(tr).held                             # exactly the cap
    one_ulp = dataclasses.replace(tr, gamma_hat=-np.nextafter(np.exp(tr.rho_hat), np.inf))
    res = P.compensator_sanity(one_ulp)
    assert res.held and res.margin == 0.0, res.detail                # the last bit of another exp
    # negative controls: beyond rounding, at both scales
    assert not P.compensator_sanity(_saturated(20.0, 1.0 + 1e-12)).held   # 4.85e8 * 1e-12
    assert not P.compensator_sanity(_saturated(0.0, 1.0 + 2e-9)).held     # cap 1: tol 1e-9


# -- trigger_fires: eq21 fires at |q| >= its bound ---------------------------------------------

def _no_event_run(at_bound: float) -> Trajectory:
    """A run without events after t0 whose thresholds are all 1e9, e_pre[3, x] = ``at_bound``."""
    tr = _run(0.3, ("trigger.mode=never",))
    big = (1e9,) * 4
    trig = dataclasses.replace(tr.scenario.trigger, w=big, nu=big, s_A=big, s_B=big, s_H=big)
    e = tr.e_pre.copy()
    e[3, 0] = at_bound
    return dataclasses.replace(tr, scenario=dataclasses.replace(tr.scenario, trigger=trig),
                               e_pre=e)


def test_trigger_fires_at_its_threshold_has_a_negative_margin() -> None:
    """Defect: |e| = w exactly at a sample without an event is a violation (eq21 fires at
    >=) but its margin 1 - |e|/w = 0 was returned with held=False, against the Verdict
    contract (margin >= 0 when held, < 0 when violated) that the gate's and the report's
    readings of a margin rely on."""
    res = P.trigger_fires(_no_event_run(1e9))
    assert not res.held and res.margin < 0, res
    assert res.first_violation_t is not None
    inside = P.trigger_fires(_no_event_run(1e9 * (1 - 1e-12)))
    assert inside.held and inside.margin > 0


def test_every_property_violated_at_its_boundary_has_a_negative_margin() -> None:
    """The same contract for the other properties: 0 exactly holds (forward invariance and
    UUB at their bound), and just beyond each boundary the margin is < 0."""
    tr = _run()
    v_max = tr.scenario.cav.v_max

    def at_v_max(v: float) -> Trajectory:
        x = tr.x.copy()
        x[7, 0, 3] = v
        return dataclasses.replace(tr, x=x)

    on = P.forward_invariance(at_v_max(v_max))
    assert on.held and on.margin == 0.0, on                           # b = 0 is safe
    e = float(np.abs(tr.eps).max())
    on = P.speed_error_uub(tr, bound_mps=(e, e), t_settle_s=0.0)
    assert on.held and on.margin == 0.0, on                           # |eps| = B holds
    beyond = [P.forward_invariance(at_v_max(math.nextafter(v_max, math.inf))),
              P.speed_error_uub(tr, bound_mps=(math.nextafter(e, 0.0),) * 2, t_settle_s=0.0)]
    k = next(k for k, s in enumerate(tr.qp_status) if s == "optimal")
    ph = tr.phi.copy()
    ph[k, 0] = tr.scenario.cav.phi_max + 1e-6 * (1 + 1e-9)
    beyond.append(P.qp_solutions_valid(dataclasses.replace(tr, phi=ph)))
    rho = tr.rho_hat.copy()
    rho[5:, 0] -= 2e-9
    beyond.append(P.compensator_sanity(dataclasses.replace(tr, rho_hat=rho)))
    for res in beyond:
        assert not res.held and res.margin < 0, res


# -- eq2's input box: one tolerance for qp_solutions_valid and the audit -----------------------

def test_qp_solutions_valid_and_the_audit_judge_eq2_s_box_alike() -> None:
    """Defect: qp_solutions_valid allowed u^s past eq2's box by 1e-6 while the audit's
    eq2_qp_input (the theorem's hypothesis on the same u^s) allowed 1e-7: u_max + 5e-7 at an
    optimal solve held qp_solutions_valid and violated eq2_qp_input, so an audit said
    assumption_violated on a run whose solutions the property suite called valid."""
    from verification.audit import eq2_qp_input

    tr = _run()
    k = next(k for k, s in enumerate(tr.qp_status) if s == "optimal")
    cav = tr.scenario.cav
    for field, bound in (("u_s", cav.u_max), ("phi", cav.phi_min)):
        sign = 1.0 if bound == cav.u_max else -1.0
        for over, held in ((0.9e-7, True), (1.1e-7, False), (5e-7, False)):
            arr = np.array(getattr(tr, field), dtype=float)
            arr[k, 0] = bound + sign * over
            t2 = dataclasses.replace(tr, **{field: arr})
            assert P.qp_solutions_valid(t2).held is held, (field, over)
            assert eq2_qp_input(t2).held is held, (field, over)


def test_compensator_sanity_s_rounding_slack_is_a_few_ulps_not_more() -> None:
    """The negative control above is 1e-12 relative, 1000 times GAIN_ROUNDING (4 eps): a slack
    of 1e-12 relative (4.9e-4 m/s^2 on this cap) passed every test of it (review, helper 96,
    2026-12-25). Here the boundary itself: 2 eps over the cap holds, 8 eps does not (the cap's
    relative ulp lies in [eps/2, eps], so 8 eps is >= 8 ulps, 4 eps is 4-8)."""
    eps = float(np.finfo(float).eps)
    assert P.GAIN_ROUNDING == 4 * eps
    for rho in (20.0, 16.3, 40.0):
        inside = P.compensator_sanity(_saturated(rho, 1.0 + 2 * eps))
        assert inside.held, (rho, inside.detail)
        assert not P.compensator_sanity(_saturated(rho, 1.0 + 8 * eps)).held, rho
