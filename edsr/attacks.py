"""EU-FDI attacks on the CAVs' acceleration channel (eq5, Assumption 1, the eq30 instance).

gamma_i(t) = eta_i(t) exp(kappa_i(t) t) with |eta_i| <= eta_bar and |kappa_i| <= kappa_bar.
Two families are data (:class:`edsr.scenario.Attack`): ``sinusoid`` (eq30 and its relatives)
and ``piecewise`` (eta, kappa piecewise constant over knots, the falsifier's space).

Example
-------
>>> from edsr.scenario import Attack
>>> att = AttackSignal(Attack())          # the paper's eq30 with kappa = 0.5
>>> round(att.gamma(0, 0.0), 12), round(att.gamma(1, 0.0), 12)
(0.0, 5.0)
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from .jit import njit
from .numerics import EXP_MAX as EXP_MAX
from .numerics import exp_capped
from .scenario import Attack


@njit(inline=True)
def eq5_gamma(eta: float, kappa: float, t: float) -> float:
    """eq5: gamma = eta exp(kappa t), the exponential capped at EXP_MAX (both kernels)."""
    return 0.0 if eta == 0.0 else eta * exp_capped(kappa * t)


@njit(inline=True)
def eq30_eta(amplitude: float, omega: float, phase: float, t: float) -> float:
    """eq30's (and its relatives') eta(t) = amplitude sin(omega t + phase) (both kernels)."""
    return amplitude * math.sin(omega * t + phase)


class AttackSignal:
    """Evaluates gamma_i(t) for i in (A=0, B=1); also the (eta_i(t), kappa_i(t)) it is made of."""

    __slots__ = ("_spec",)

    def __init__(self, spec: Attack) -> None:
        self._spec = spec

    @property
    def spec(self) -> Attack:
        return self._spec

    def eta_kappa(self, i: int, t: float) -> tuple[float, float]:
        """Assumption 1's factors at t: gamma_i(t) = eta_i(t) * exp(kappa_i(t) * t)."""
        a = self._spec
        if a.kind == "none":
            return 0.0, 0.0
        if a.kind == "sinusoid":
            if t < a.onset_s[i]:
                return 0.0, a.kappa[i]
            return eq30_eta(a.eta[i], a.omega[i], a.phase[i], t), a.kappa[i]
        k = bisect.bisect_right(a.knots_s, t) - 1
        if k < 0:
            return 0.0, 0.0
        etas = a.eta_values_A if i == 0 else a.eta_values_B
        kappas = a.kappa_values_A if i == 0 else a.kappa_values_B
        return etas[k], kappas[k]

    def gamma(self, i: int, t: float) -> float:
        """gamma_i(t) in m/s^2 (eq5)."""
        eta, kappa = self.eta_kappa(i, t)
        return eq5_gamma(eta, kappa, float(t))

    def gamma_pair(self, t: float) -> tuple[float, float]:
        return self.gamma(0, t), self.gamma(1, t)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """gamma on a time grid, shape (len(t), 2)."""
        return np.array([[self.gamma(0, float(s)), self.gamma(1, float(s))] for s in t])

    def assumption1_margin(self, t: np.ndarray) -> tuple[float, float]:
        """min over the grid of eta_bar - |eta(t)| and kappa_bar - |kappa(t)| (>= 0 holds)."""
        eta = np.array([[self.eta_kappa(i, float(s))[0] for i in (0, 1)] for s in t])
        kap = np.array([[self.eta_kappa(i, float(s))[1] for i in (0, 1)] for s in t])
        if self._spec.kind == "sinusoid":
            kap = np.where(np.abs(eta) > 0, kap, 0.0)
        return (float(self._spec.eta_bar - np.abs(eta).max(initial=0.0)),
                float(self._spec.kappa_bar - np.abs(kap).max(initial=0.0)))
