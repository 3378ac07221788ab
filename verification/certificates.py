"""Certificates and refutations as plain data, shared by the producers and the checker.

Producers (:mod:`verification.lp`, :mod:`verification.sos`, :mod:`verification.refute`) fill
these in; :mod:`verification.checker` rebuilds every identity from the claim's own polynomials
and these numbers. Nothing here imports a solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from .poly import Monomial


@dataclass(frozen=True, slots=True, kw_only=True)
class IdentityCertificate:
    """The target is claimed identically zero; checked by exact expansion."""

    claim: str


@dataclass(frozen=True, slots=True, kw_only=True)
class LpCertificate:
    """Handelman-style: ``target = sum_j lambda_j * prod_{i in products[j]} g_i``, lambda >= 0.

    Parameters
    ----------
    products : tuple of tuple of int
        Each entry is a multiset of hypothesis indices (``()`` is the constant 1).
    multipliers : tuple of Fraction
        Exact lambda_j (what the checker verifies).
    float_multipliers : tuple of float
        The solver's raw lambda_j (for the numerical fallback only).
    """

    claim: str
    degree: int
    products: tuple[tuple[int, ...], ...]
    multipliers: tuple[Fraction, ...]
    float_multipliers: tuple[float, ...]
    residual: float
    solve_s: float
    backend: str = "highs"


@dataclass(frozen=True, slots=True, kw_only=True)
class SosBlock:
    """One SOS multiplier ``sigma = m^T Q m`` on hypothesis ``hypothesis`` (-1 means sigma_0)."""

    hypothesis: int
    basis: tuple[Monomial, ...]
    gram: tuple[tuple[Fraction, ...], ...]
    float_gram: tuple[tuple[float, ...], ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class SosCertificate:
    """Putinar form: ``target - sum_i sigma_i g_i = sigma_0`` with every Gram matrix PSD."""

    claim: str
    order: int
    blocks: tuple[SosBlock, ...]
    residual: float
    min_eig: float
    solve_s: float
    backend: str


@dataclass(frozen=True, slots=True, kw_only=True)
class PointRefutation:
    """A point in the ORIGINAL variables said to meet every hypothesis and violate the target."""

    claim: str
    point: tuple[tuple[str, Fraction], ...]

    @property
    def as_dict(self) -> dict[str, Fraction]:
        """The point as a dict."""
        return dict(self.point)


@dataclass(frozen=True, slots=True, kw_only=True)
class PulseTrajectoryRefutation:
    """A periodic speed-error pulse train refuting "there exists t1" (the final step).

    eps(t) is 0 on each period [kP, kP + P - 3d], ramps linearly to ``height`` over d, stays
    there for d, and ramps back to 0 over d; rho_hat is the exact integral of eq25 with
    rho_hat(0) = 0, and gamma(t) = eta exp(kappa t) (Assumption 1 with constant eta, kappa).
    At the plateau starts t_k = kP + P - 2d the final step's inequality fails for every k.
    """

    claim: str
    period: Fraction
    ramp: Fraction
    height: Fraction
    alpha: Fraction
    eta: Fraction
    kappa: Fraction
    upsilon_radius: Fraction
    eta_bar: Fraction
    kappa_bar: Fraction
    periods_sampled: int = 12


Certificate = IdentityCertificate | LpCertificate | SosCertificate
Refutation = PointRefutation | PulseTrajectoryRefutation
