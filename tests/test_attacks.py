"""Attacks (eq5, eq30, Assumption 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edsr.attacks import AttackSignal
from edsr.scenario import Attack


@pytest.mark.parametrize("t", [0.0, 0.4, 2.15, 6.5])
def test_paper_instance_is_eq30(t):
    att = AttackSignal(Attack(kappa=(0.3, 0.3)))
    assert att.gamma(0, t) == pytest.approx(2 * math.exp(0.3 * t) * math.sin(5 * t))
    assert att.gamma(1, t) == pytest.approx(5 * math.exp(0.3 * t) * math.cos(5 * t))


def test_piecewise_attack_switches_at_knots():
    spec = Attack(kind="piecewise", knots_s=(0.0, 1.0), eta_values_A=(1.0, -2.0),
                  eta_values_B=(0.0, 3.0), kappa_values_A=(0.1, 0.2),
                  kappa_values_B=(0.0, 0.5))
    att = AttackSignal(spec)
    assert att.gamma(0, 0.5) == pytest.approx(math.exp(0.05))
    assert att.gamma(0, 1.5) == pytest.approx(-2 * math.exp(0.3))
    assert att.gamma(1, 0.5) == 0.0


def test_onset_and_none():
    assert AttackSignal(Attack(onset_s=(1.0, 1.0))).gamma(1, 0.5) == 0.0
    assert AttackSignal(Attack(kind="none")).gamma_pair(3.0) == (0.0, 0.0)


def test_assumption1_margin():
    t = np.linspace(0, 5, 501)
    eta_m, kap_m = AttackSignal(Attack()).assumption1_margin(t)
    assert eta_m == pytest.approx(0.0, abs=1e-3)  # |eta_B| reaches eta_bar = 5
    assert kap_m == pytest.approx(0.0)
    eta_m, kap_m = AttackSignal(Attack(kappa=(1.0, 1.0))).assumption1_margin(t)
    assert kap_m == pytest.approx(-0.5)


def test_exponent_saturates_instead_of_overflowing():
    assert math.isfinite(AttackSignal(Attack(kappa=(100.0, 100.0))).gamma(1, 15.0))


#: Two knots inside the run; every knot the strategies or the falsifier draw lies on the
#: sample grid, so gamma is evaluated exactly at a knot at every switch.
KNOTTED = ("attack.kind=piecewise", "attack.knots_s=[0.5, 1.0]", "attack.eta_values_A=[1.0, -2.0]",
           "attack.eta_values_B=[3.0, 0.0]", "attack.kappa_values_A=[0.1, 0.2]",
           "attack.kappa_values_B=[0.0, 0.5]")


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_a_piecewise_segment_starts_at_its_knot(kernel: str) -> None:
    """eta_i(t), kappa_i(t) are the values of the last knot at or before t, so at t = knot
    the new segment's (eq5; docs/MODEL_CHOICES.md), on each kernel's own code: a plant taking
    the segment from just after its knot (``bisect_left``, ``<`` in the fast kernel's knot
    search) passed the property suite and the gate (helper 72). 0 before the first knot."""
    from edsr.integrate import gamma, plant_params
    from edsr.scenario import load_scenario

    sc = load_scenario("paper", KNOTTED)
    if kernel == "fast":
        prm, iprm, knots, vals = plant_params(sc, True)

        def of(i: int, t: float) -> float:
            return float(gamma(i, t, prm, iprm, knots, vals))
    else:
        of = AttackSignal(sc.attack).gamma
    want = {(0, 0.4999): 0.0, (1, 0.4999): 0.0, (0, 0.5): math.exp(0.05), (1, 0.5): 3.0,
            (0, 1.0): -2.0 * math.exp(0.2), (1, 1.0): 0.0, (0, 1.25): -2.0 * math.exp(0.25)}
    got = {key: of(*key) for key in want}
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-12, abs=0.0), (kernel, key, got)
