"""The compensator of eq24-eq25 against the paper's expressions, and its numeric guards."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edsr.compensator import EXP_MAX, eq24_decay, gamma_hat, gamma_hat_of, rho_hat_rate
from edsr.jit import AVAILABLE
from edsr.scenario import load_scenario
from edsr.simulator import simulate


@pytest.mark.parametrize("t", [0.0, 0.3, 1.0, 4.0])
@pytest.mark.parametrize("eps", [-5.0, -0.01, 0.0, 0.2, 15.0])
@pytest.mark.parametrize("rho", [0.0, 1.5, 7.0])
def test_gamma_hat_is_eq24(t, eps, rho):
    c = 0.7
    expected = eps / (abs(eps) + math.exp(-c * t**2)) * math.exp(rho)
    assert gamma_hat(t, eps, rho, c, 0.0) == pytest.approx(expected, rel=1e-14)


def test_gamma_hat_bounded_by_exp_rho_and_sign_of_eps():
    for eps in np.linspace(-20, 20, 41):
        g = gamma_hat(2.0, float(eps), 3.0, 1.0, 0.0)
        assert abs(g) <= math.exp(3.0)
        assert np.sign(g) == np.sign(eps)


def test_rho_rate_is_eq25():
    assert rho_hat_rate(-2.5, 0.4, 0.0) == pytest.approx(1.0)
    assert rho_hat_rate(0.0, 3.0, 0.0) == 0.0


def test_huge_rho_saturates_instead_of_overflowing():
    g = gamma_hat(10.0, 1.0, 1e6, 1.0, 0.0)
    assert math.isfinite(g)
    assert g == pytest.approx(math.exp(EXP_MAX), rel=1e-12)


def _formula(t: float, eps: float, rho: float, c: float) -> float:
    """eq24 exactly as printed, with libm's exp (0/0 = nan, as in IEEE arithmetic)."""
    den = abs(eps) + math.exp(-c * t * t)
    return math.nan if den == 0.0 else eps / den * math.exp(min(rho, EXP_MAX))


@pytest.mark.parametrize(("t", "c"), [(27.3, 1.0), (54.6, 0.25), (1.0, 1e3), (0.9, 1e3)])
def test_eq24_is_exact_where_eps_is_zero_and_the_decay_underflows(t: float, c: float) -> None:
    """Issue 11: exp(-c t^2) underflows to 0 for t > sqrt(745 / c); the formula is 0/0 there
    at eps = 0. gamma_hat is the formula's limit, 0, and keeps eps's sign elsewhere."""
    assert eq24_decay(t, c) == 0.0
    assert math.isnan(_formula(t, 0.0, 1.0, c))  # the formula as printed (the old code)
    assert gamma_hat(t, 0.0, 1.0, c, 0.0) == 0.0
    assert math.copysign(1.0, gamma_hat(t, -0.0, 1.0, c, 0.0)) == -1.0  # the sign of a zero eps
    for eps in (5e-324, 1e-300, 0.3, 40.0, math.inf):  # |eps| / (|eps| + 0) = 1 exactly
        assert gamma_hat(t, eps, 1.0, c, 0.0) == math.exp(1.0)
        assert gamma_hat(t, -eps, 1.0, c, 0.0) == -math.exp(1.0)


def test_eq24_matches_the_formula_bit_for_bit_wherever_it_is_defined() -> None:
    rng = np.random.default_rng(0)
    for _ in range(2000):
        t, c = float(rng.uniform(0, 40)), float(10 ** rng.uniform(-2, 3))
        eps = float(rng.choice([0.0, 1e-310, -1e-12, 1.0]) * rng.normal() * 10)
        rho = float(rng.uniform(-5, 800))
        want = _formula(t, eps, rho, c)
        if math.isfinite(want):
            assert gamma_hat(t, eps, rho, c, 0.0) == want, (t, eps, rho, c)


@pytest.mark.parametrize("rho", [700.0, 1e6, 1e300, math.inf])
def test_eq24_caps_exp_rho_hat(rho: float) -> None:
    g = gamma_hat_of(-1.0, 0.0, rho, 0.0)
    assert g == -math.exp(EXP_MAX) and math.isfinite(g)
    assert gamma_hat_of(0.0, 0.0, rho, 0.0) == 0.0
    assert math.isnan(gamma_hat_of(1.0, 0.5, math.nan, 0.0))  # a non-finite gain is not hidden


@pytest.mark.skipif(not AVAILABLE, reason="numba not installed")
def test_compiled_and_python_eq24_agree() -> None:
    py = gamma_hat.py_func  # type: ignore[attr-defined]
    for args in [(27.3, 0.0, 2.0, 1.0, 0.0), (0.3, -2.0, 1.0, 0.7, 0.0),
                 (1.0, 1e-300, 1e6, 1e3, 0.0), (27.3, 0.1, 2.0, 1.0, 0.5)]:
        assert gamma_hat(*args) == py(*args)


def test_boundary_layer_and_drift_of_the_repair() -> None:
    """compensator.boundary_layer floors exp(-c t^2); 0 is the paper's eq24 bit for bit.
    compensator.rho_drift adds to eq25; 0 is alpha |eps| exactly."""
    rng = np.random.default_rng(1)
    for _ in range(500):
        t, c = float(rng.uniform(0, 40)), float(10 ** rng.uniform(-2, 3))
        eps, rho = float(rng.normal() * 3), float(rng.uniform(-5, 50))
        want = _formula(t, eps, rho, c)
        if math.isfinite(want):
            assert gamma_hat(t, eps, rho, c, 0.0) == want
        bl = float(rng.uniform(0.01, 2.0))
        layered = eps / (abs(eps) + max(math.exp(-c * t * t), bl)) * math.exp(rho)
        assert gamma_hat(t, eps, rho, c, bl) == pytest.approx(layered, rel=1e-14)
    # the layer is a linear law near eps = 0: slope exp(rho)/bl, not a relay
    assert gamma_hat(30.0, 1e-6, 2.0, 1.0, 0.5) == pytest.approx(1e-6 * math.exp(2.0) / 0.5,
                                                                 rel=1e-5)
    assert gamma_hat(30.0, 1e-6, 2.0, 1.0, 0.0) == pytest.approx(math.exp(2.0))   # the relay
    assert rho_hat_rate(-2.5, 0.4, 0.5) == pytest.approx(1.5)
    assert rho_hat_rate(0.0, 3.0, 0.5) == 0.5


def test_long_run_reaches_the_horizon() -> None:
    """The issue's command: the safe scenario for 28 s used to end ``diverged`` at 27.297 s."""
    sc = load_scenario("safe", ["sim.stop_on_completion=false", "sim.t_final_s=28"])
    traj = simulate(sc, "edsr", seed=0)
    assert traj.termination == "horizon" and traj.t_end == 28.0
    assert np.isfinite(traj.gamma_hat).all()


@pytest.mark.parametrize("evaluation", ["continuous", "hold"])
def test_both_kernels_pass_the_underflow_at_large_c(evaluation: str) -> None:
    """c = 1e3: exp(-c t^2) underflows at t = 0.863 s while eps_A = 0 exactly (A drives at
    v_d): the reference kernel, the fast kernel and its time table all reach the horizon."""
    ov = ["compensator.c=[1e3,1e3]", "sim.stop_on_completion=false", "sim.t_final_s=1.2",
          f"compensator.evaluation={evaluation}"]
    fast = simulate(load_scenario("safe", ov), "edsr", seed=0)
    ref = simulate(load_scenario("safe", [*ov, "sim.kernel=reference"]), "edsr", seed=0)
    for traj in (fast, ref):
        assert traj.termination == "horizon", traj.termination
        assert (traj.eps[traj.t > 0.9, 0] == 0.0).all()  # the 0/0 point is reached
    np.testing.assert_array_equal(fast.gamma_hat, ref.gamma_hat)
    np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-9)
