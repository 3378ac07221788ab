"""The compensator of eq24-eq25 against the paper's expressions, and its numeric guards."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edsr.compensator import EXP_MAX, gamma_hat, rho_hat_rate


@pytest.mark.parametrize("t", [0.0, 0.3, 1.0, 4.0])
@pytest.mark.parametrize("eps", [-5.0, -0.01, 0.0, 0.2, 15.0])
@pytest.mark.parametrize("rho", [0.0, 1.5, 7.0])
def test_gamma_hat_is_eq24(t, eps, rho):
    c = 0.7
    expected = eps / (abs(eps) + math.exp(-c * t**2)) * math.exp(rho)
    assert gamma_hat(t, eps, rho, c) == pytest.approx(expected, rel=1e-14)


def test_gamma_hat_bounded_by_exp_rho_and_sign_of_eps():
    for eps in np.linspace(-20, 20, 41):
        g = gamma_hat(2.0, float(eps), 3.0, 1.0)
        assert abs(g) <= math.exp(3.0)
        assert np.sign(g) == np.sign(eps)


def test_rho_rate_is_eq25():
    assert rho_hat_rate(-2.5, 0.4) == pytest.approx(1.0)
    assert rho_hat_rate(0.0, 3.0) == 0.0


def test_huge_rho_saturates_instead_of_overflowing():
    g = gamma_hat(10.0, 1.0, 1e6, 1.0)
    assert math.isfinite(g)
    assert g == pytest.approx(math.exp(EXP_MAX), rel=1e-12)
