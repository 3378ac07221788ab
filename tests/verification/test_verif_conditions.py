"""Trajectory conditions on hand-built runs."""

import numpy as np
import pytest

from verification.conditions import (
    dominance_onset,
    rho_hat_integral,
    strong_dominance,
    t1_dominance,
    uub,
    vdot_nonpositive_outside,
)
from verification.errors import InvalidTrajectory

T = np.linspace(0.0, 10.0, 1001)


def test_t1_dominance_held_and_violated():
    eps = np.ones_like(T)
    rho = 1.0 * T  # alpha = 1, |eps| = 1
    gamma = 2 * np.exp(0.5 * T)
    res = t1_dominance(T, eps, rho, gamma, kappa=0.5, t1_s=0.0)
    assert not res.held and res.first_violation_t == 0.0
    onset = dominance_onset(T, eps, rho, gamma, kappa=0.5)
    assert onset == pytest.approx(2 * np.log(2), abs=0.02)
    assert t1_dominance(T, eps, rho, gamma, kappa=0.5, t1_s=onset).held


def test_dominance_onset_none_when_violated_at_the_end():
    assert dominance_onset(T, np.ones_like(T), np.zeros_like(T), 5 * np.ones_like(T),
                           kappa=0.5) is None


def test_strong_dominance_needs_the_extra_margin():
    eps = np.ones_like(T)
    gamma = np.ones_like(T)
    rho = np.zeros_like(T)  # exp(rho) = |gamma| exactly: the paper's step holds, the repair not
    assert t1_dominance(T, eps, rho, gamma, kappa=0.5, t1_s=0.0).held
    assert not strong_dominance(T, eps, rho, gamma, kappa=0.5, c=1.0, t1_s=0.0).held


def test_vdot_and_uub_and_integral():
    eps = np.exp(-T)
    assert vdot_nonpositive_outside(T, eps, 0 * T, 0 * T, kappa=0.1, t1_s=0.0).held
    grow = np.exp(0.1 * T)
    res = vdot_nonpositive_outside(T, grow, 0 * T, 0 * T, kappa=0.1, t1_s=1.0)
    assert not res.held and res.first_violation_t == pytest.approx(1.0)
    assert uub(T, eps, 0 * T, 0 * T, bound=0.01, t_settle_s=5.0).held
    assert not uub(T, grow, 0 * T, 0 * T, bound=2.0, t_settle_s=5.0).held
    rho = 1 - np.exp(-T)  # exact integral of |eps|
    assert rho_hat_integral(T, eps, rho, 0 * T, alpha=1.0).held
    assert not rho_hat_integral(T, eps, 2 * rho, 0 * T, alpha=1.0).held


def test_bad_arrays_are_rejected_with_a_fix():
    with pytest.raises(InvalidTrajectory, match="1-D"):
        uub(T, np.ones((T.size, 2)), T, T, bound=1.0, t_settle_s=0.0)
    with pytest.raises(InvalidTrajectory, match="increasing"):
        uub(T[::-1], T, T, T, bound=1.0, t_settle_s=0.0)
