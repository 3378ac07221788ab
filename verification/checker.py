"""Independent checker: re-verifies certificates and refutations with exact arithmetic, no solver.

The checker rebuilds every identity from the claim's own polynomials and the certificate's
numbers. It imports no optimization package (no cvxpy, no scipy.optimize); the only numerics are
:class:`fractions.Fraction`, :mod:`decimal` and, for the numerical fallback, numpy's eigvalsh.

Verdicts (:class:`~verification.status.Status`):

- ``verified``: the identity holds exactly over the rationals and every multiplier is exactly
  non-negative (LP) or every Gram matrix is exactly PSD by LDL^T (SOS);
- ``numerically_certified``: the exact check failed, but the solver's float numbers satisfy the
  identity within ``residual_tol`` and PSD within ``eig_tol``, both times
  :func:`target_scale` (min(1, the target's largest coefficient));
- ``refuted``: a point in the original variables satisfies every original hypothesis and
  violates the original target, each by more than the decimal tolerance, at 60 digits;
- ``inconclusive``: anything else.
"""

from __future__ import annotations

import dataclasses
import decimal
import math
import time
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from .cells import CellCertificate, CellProblem, check_cells, not_fractions
from .certificates import (
    IdentityCertificate,
    LpCertificate,
    PointRefutation,
    PulseTrajectoryRefutation,
    SosCertificate,
)
from .errors import MalformedCertificate
from .poly import Monomial, Poly, mono_mul, product
from .precision import DIGITS, decimal_backend, decimal_context, decimal_tolerance
from .spec import Claim
from .status import Status

#: Largest coefficient of the float identity residual accepted as ``numerically_certified``,
#: times :func:`target_scale`.
RESIDUAL_TOL = 1e-6
#: Most negative float eigenvalue / multiplier accepted as ``numerically_certified``, times
#: :func:`target_scale`.
EIG_TOL = 1e-8


def target_scale(target: Poly) -> float:
    """min(1, largest |coefficient| of the target): the factor of both numerical tolerances.

    Scaling a claim's target (and its certificate) by s scales the residual and the
    multipliers by s, so an absolute tolerance certified any claim whose coefficients are all
    below it, whatever the certificate (r >= 0 => -1e-7 r >= 0, false at every r > 0, was
    ``numerically_certified`` with every multiplier 0 until 2026-12-25). Capped at 1, so a
    claim with large coefficients is held to the absolute tolerances as before.
    """
    big = max((abs(c) for _, c in target.terms), default=Fraction(0))
    return float(min(Fraction(1), big)) if big else 1.0


def _float_holds(target: Poly, resid: float, most_negative: float, residual_tol: float,
                 eig_tol: float) -> bool:
    """The float identity holds (``numerically_certified``): its residual within
    ``residual_tol`` and its most negative multiplier or eigenvalue within ``eig_tol``, both
    times :func:`target_scale`."""
    scale = target_scale(target)
    return math.isfinite(resid) and resid <= residual_tol * scale \
        and most_negative >= -eig_tol * scale


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckResult:
    """What the checker concluded about one certificate or refutation."""

    status: Status
    exact: bool
    residual: float | None = None
    min_eig: float | None = None
    check_s: float = 0.0
    message: str = ""
    refutation: dict[str, object] | None = None


def _float_residual(target: Poly, pieces: dict[Monomial, float]) -> float:
    """The largest coefficient of target - pieces; NaN if any is NaN (``max`` would skip a
    NaN that is not first: a NaN multiplier gave a residual of 0)."""
    keys = set(pieces) | {m for m, _ in target.terms}
    diffs = [abs(float(target.coefficient(m)) - pieces.get(m, 0.0)) for m in keys]
    return float(np.max(diffs)) if diffs else 0.0


def _inequality(claim: Claim, kind: str) -> None:
    """An LP or SOS certificate proves target >= 0 only (an SOS target was taken as proof
    that an equality claim's target is identically zero)."""
    if claim.relation != ">=":
        raise MalformedCertificate(f"claim {claim.name} is an identity ({claim.relation}); a "
                                   f"{kind} certificate proves an inequality (>= 0) only")


def _add_float(acc: dict[Monomial, float], poly: Poly, scale: float) -> None:
    for m, c in poly.terms:
        acc[m] = acc.get(m, 0.0) + scale * float(c)


def check_identity(claim: Claim, cert: IdentityCertificate) -> CheckResult:
    """The target must be the zero polynomial (exact expansion)."""
    t0 = time.perf_counter()
    if claim.relation != "==":
        raise MalformedCertificate(f"claim {claim.name} is an inequality; an identity "
                                   "certificate does not apply")
    ok = claim.target.is_zero()
    return CheckResult(status=Status.VERIFIED if ok else Status.INCONCLUSIVE, exact=ok,
                       residual=0.0 if ok else float(max(abs(c) for _, c in claim.target.terms)),
                       check_s=time.perf_counter() - t0,
                       message="identity by exact expansion" if ok
                       else f"not an identity: target = {claim.target}")


def _check_indices(claim: Claim, products: tuple[tuple[int, ...], ...]) -> None:
    n = len(claim.hypotheses)
    for prod in products:
        if any((not isinstance(i, int)) or i < 0 or i >= n for i in prod):
            raise MalformedCertificate(f"certificate for {claim.name} names hypothesis indices "
                                       f"{prod} but the claim has {n} hypotheses")


def check_lp(claim: Claim, cert: LpCertificate, *, residual_tol: float = RESIDUAL_TOL,
             eig_tol: float = EIG_TOL) -> CheckResult:
    """target == sum_j lambda_j prod g_i exactly, with every lambda_j >= 0 exactly."""
    t0 = time.perf_counter()
    _inequality(claim, "Handelman (LP)")
    _check_indices(claim, cert.products)
    if not (len(cert.products) == len(cert.multipliers) == len(cert.float_multipliers)):
        raise MalformedCertificate(f"certificate for {claim.name}: products, multipliers and "
                                   "float_multipliers must have equal lengths")
    hyps = [h.poly for h in claim.hypotheses]
    prods = [product(hyps[i] for i in prod) for prod in cert.products]
    exact_ok = all(isinstance(lam, Fraction) and lam >= 0 for lam in cert.multipliers)
    if exact_ok:
        total = Poly()
        for lam, pr in zip(cert.multipliers, prods, strict=True):
            if lam != 0:
                total = total + pr * lam
        exact_ok = (claim.target - total).is_zero()
    acc: dict[Monomial, float] = {}
    for lam_f, pr in zip(cert.float_multipliers, prods, strict=True):
        _add_float(acc, pr, float(lam_f))
    resid = _float_residual(claim.target, acc)
    min_lam = float(np.min(cert.float_multipliers)) if cert.float_multipliers else 0.0
    if exact_ok:
        status, msg = Status.VERIFIED, (f"exact Handelman identity with "
                                        f"{sum(1 for x in cert.multipliers if x)} products")
    elif _float_holds(claim.target, resid, min_lam, residual_tol, eig_tol):
        status, msg = Status.NUMERICALLY_CERTIFIED, "exact identity failed; float one holds"
    else:
        status, msg = Status.INCONCLUSIVE, (f"certificate does not check: float residual "
                                            f"{resid:.3g}, min multiplier {min_lam:.3g}")
    return CheckResult(status=status, exact=exact_ok, residual=resid, min_eig=None,
                       check_s=time.perf_counter() - t0, message=msg)


def _monomial(m: object) -> bool:
    """A tuple of (variable name, positive int power) pairs, each variable once (the empty
    tuple is 1)."""
    return isinstance(m, tuple) and all(
        isinstance(f, tuple) and len(f) == 2 and isinstance(f[0], str)
        and type(f[1]) is int and f[1] > 0 for f in m) and len({f[0] for f in m}) == len(m)


def _gram_poly(basis: tuple[Monomial, ...], gram: tuple[tuple[Fraction, ...], ...]) -> Poly:
    out: dict[Monomial, Fraction] = {}
    for a, ma in enumerate(basis):
        for b, mb in enumerate(basis):
            qab = gram[a][b]
            if qab:
                m = mono_mul(ma, mb)
                out[m] = out.get(m, Fraction(0)) + qab
    return Poly.from_dict(out)


def check_sos(claim: Claim, cert: SosCertificate, *, residual_tol: float = RESIDUAL_TOL,
              eig_tol: float = EIG_TOL) -> CheckResult:
    """target - sum_i sigma_i g_i == sigma_0 exactly, each Gram matrix PSD by exact LDL^T."""
    from .exact import is_psd

    t0 = time.perf_counter()
    _inequality(claim, "SOS")
    n = len(claim.hypotheses)
    for blk in cert.blocks:
        bad = [m for m in blk.basis if not _monomial(m)]
        if bad:  # (k^(1/2))^2 = k made a false claim "verified" exactly
            raise MalformedCertificate(f"SOS block for {claim.name}: basis monomial {bad[0]!r} "
                                       "is not a product of variables to positive integer "
                                       "powers, or repeats a variable")
        if blk.hypothesis < -1 or blk.hypothesis >= n:
            raise MalformedCertificate(f"SOS block for {claim.name} names hypothesis "
                                       f"{blk.hypothesis}, the claim has {n}")
        size = len(blk.basis)
        if len(blk.gram) != size or any(len(row) != size for row in blk.gram):
            raise MalformedCertificate(f"SOS block for {claim.name}: Gram matrix is not "
                                       f"{size}x{size}")
        if len(blk.float_gram) != size or any(len(row) != size for row in blk.float_gram):
            # () raised IndexError; a 2x1 one was broadcast into a 2x2 by (fg + fg.T) / 2
            raise MalformedCertificate(f"SOS block for {claim.name}: float Gram matrix is not "
                                       f"{size}x{size}")
    exact_ok = all(isinstance(x, Fraction) for blk in cert.blocks for row in blk.gram
                   for x in row)
    if exact_ok:
        total = Poly()
        for blk in cert.blocks:
            sigma = _gram_poly(blk.basis, blk.gram)
            mult = Poly.const(1) if blk.hypothesis < 0 else claim.hypotheses[blk.hypothesis].poly
            total = total + sigma * mult
        exact_ok = (claim.target - total).is_zero() and all(is_psd(blk.gram)
                                                             for blk in cert.blocks)
    acc: dict[Monomial, float] = {}
    min_eig = math.inf
    for blk in cert.blocks:
        mult = Poly.const(1) if blk.hypothesis < 0 else claim.hypotheses[blk.hypothesis].poly
        fg = np.asarray(blk.float_gram, dtype=float)
        if fg.size and not np.isfinite(fg).all():
            min_eig = math.nan  # and it stays NaN: min(nan, x) is nan, never a pass
        elif fg.size and not math.isnan(min_eig):
            min_eig = min(min_eig, float(np.linalg.eigvalsh((fg + fg.T) / 2).min()))
        for a, ma in enumerate(blk.basis):
            for b, mb in enumerate(blk.basis):
                m = mono_mul(ma, mb)
                for mm, c in mult.terms:
                    key = mono_mul(m, mm)
                    acc[key] = acc.get(key, 0.0) + float(fg[a, b]) * float(c)
    resid = _float_residual(claim.target, acc)
    if exact_ok:
        status, msg = Status.VERIFIED, "exact Putinar identity, Gram matrices PSD by exact LDL^T"
    elif _float_holds(claim.target, resid, min_eig, residual_tol, eig_tol):
        status, msg = Status.NUMERICALLY_CERTIFIED, (f"exact check failed; float residual "
                                                     f"{resid:.2g}, min eigenvalue {min_eig:.2g}")
    else:
        status, msg = Status.INCONCLUSIVE, (f"certificate does not check: residual {resid:.3g}, "
                                            f"min eigenvalue {min_eig:.3g}")
    return CheckResult(status=status, exact=exact_ok, residual=resid,
                       min_eig=min_eig if math.isfinite(min_eig) else None,
                       check_s=time.perf_counter() - t0, message=msg)


def check_point_refutation(claim: Claim, ref: PointRefutation, *,
                           digits: int = DIGITS) -> CheckResult:
    """Re-evaluate the point in the claim's ORIGINAL expressions with ``digits`` digits.

    Every original hypothesis margin must exceed the decimal tolerance (so rounding cannot
    have made it hold) and the target margin must be below minus the tolerance.
    """
    t0 = time.perf_counter()
    if claim.original_target is None:
        raise MalformedCertificate(f"claim {claim.name} has no original form to refute")
    names = {v.name for v in claim.original_variables}
    point = ref.as_dict
    if set(point) != names:
        raise MalformedCertificate(f"refutation of {claim.name} gives variables {sorted(point)}; "
                                   f"the claim's original variables are {sorted(names)}")
    if not all(isinstance(x, Fraction) for x in point.values()):
        raise MalformedCertificate("refuting points must have Fraction coordinates")
    m = decimal_backend(digits)
    tol = decimal_tolerance(digits)
    # every + - * / at ``digits`` too: in the default 28-digit context a hypothesis margin of
    # -1e-50 came out +1e-40 and a true claim was "refuted"
    try:
        with decimal.localcontext(decimal_context(digits)):
            x = {k: m.num(val) for k, val in point.items()}
            margins = {h.name: h.margin(x, m) for h in claim.original_hypotheses}
            target = claim.original_target.margin(x, m)
    except (ArithmeticError, ValueError) as exc:
        # sqrt(delta) at delta < 0 (InvalidOperation), exp of a huge number (Overflow): the
        # point is outside the original expressions' domain, so it refutes nothing (the
        # exception reached check()'s caller as an internal error)
        return CheckResult(status=Status.INCONCLUSIVE, exact=False,
                           check_s=time.perf_counter() - t0,
                           message=f"the original expressions cannot be evaluated at the "
                                   f"point ({type(exc).__name__}): it refutes nothing")
    hyps_ok = all(mv > tol for mv in margins.values())
    viol = target < -tol
    detail: dict[str, object] = {
        "point": {k: {"exact": str(val), "float": float(val)} for k, val in point.items()},
        "hypothesis_margins": {k: float(mv) for k, mv in margins.items()},
        "target_margin": float(target),
        "digits": digits,
    }
    ok = hyps_ok and viol
    if ok:
        msg = "original hypotheses hold and the original target fails at the point"
    elif not hyps_ok:
        bad = [k for k, mv in margins.items() if not mv > tol]
        msg = f"point does not satisfy (robustly) the hypotheses {bad}"
    else:
        msg = "point does not violate the target"
    return CheckResult(status=Status.REFUTED if ok else Status.INCONCLUSIVE, exact=ok,
                       check_s=time.perf_counter() - t0, message=msg, refutation=detail)


def _pulse_integral(ref: PulseTrajectoryRefutation, t: Fraction) -> Fraction:
    """Exact int_0^t |eps| for the pulse train, segment by segment (independent of the formula)."""
    p, d, h = ref.period, ref.ramp, ref.height
    k, tau = divmod(t, p)
    full = 2 * h * d  # area of one pulse: two ramps (h d / 2 each) and a plateau (h d)
    a0 = p - 3 * d
    part = Fraction(0)
    if tau > a0:
        x = min(tau - a0, d)
        part += h * x * x / (2 * d)
    if tau > a0 + d:
        part += h * (min(tau, a0 + 2 * d) - (a0 + d))
    if tau > a0 + 2 * d:
        x = tau - (a0 + 2 * d)
        part += h * d / 2 - h * (d - x) ** 2 / (2 * d)
    return Fraction(k) * full + part


def check_pulse_refutation(claim: Claim, ref: PulseTrajectoryRefutation) -> CheckResult:
    """Exact check that the pulse train violates the t1 step at t_k = kP + P - 2d for every k.

    With H the height, rho_hat(t_k) = alpha (2 H d k + H d / 2) and
    x_k = kappa t_k - rho_hat(t_k) affine in k; if eta >= 1, x_0 >= 0 and the slope is > 0
    (one of them strictly), then |eps||gamma| - |eps| exp(rho_hat) = H exp(rho_hat)
    (eta exp(x_k) - 1) > 0 for all k, so no t1 exists. The first periods are also re-evaluated
    from an independent exact integral and 60-digit exponentials.
    """
    t0 = time.perf_counter()
    params = claim.params
    numbers = {f.name: getattr(ref, f.name) for f in dataclasses.fields(ref)
               if f.name not in ("claim", "periods_sampled")}
    floats = [k for k, v in numbers.items() if not isinstance(v, Fraction)]
    if floats or type(ref.periods_sampled) is not int:
        raise MalformedCertificate(f"pulse refutation for {claim.name}: "
                                   f"{', '.join(floats) or 'periods_sampled'} must be "
                                   "Fraction (an int for periods_sampled)")
    problems = []
    # Assumption 1's bounds are the claim's: a refutation that states its own looser ones
    # refutes nothing (eta 50, kappa 3 "refuted" t1_dominance_exists until 2026-12-24)
    eta_bar, kappa_bar = params.get("eta_bar"), params.get("kappa_bar")
    if ref.eta_bar != eta_bar or ref.kappa_bar != kappa_bar:
        problems.append(f"Assumption 1 bounds differ from the claim's (eta_bar {eta_bar}, "
                        f"kappa_bar {kappa_bar})")
    if (eta_bar is None or kappa_bar is None or abs(ref.eta) > eta_bar
            or abs(ref.kappa) > kappa_bar):
        problems.append("Assumption 1 bounds violated by eta or kappa")
    if ref.alpha != params.get("alpha") or ref.alpha <= 0:
        problems.append("alpha differs from the claim's alpha")
    if ref.upsilon_radius != params.get("kappa"):
        problems.append("Upsilon radius differs from the claim's kappa")
    if not (0 < 3 * ref.ramp <= ref.period) or not ref.height > ref.upsilon_radius:
        problems.append("pulse geometry: need 0 < 3 d <= P and height > radius (outside Upsilon)")
    h, d, p, al, kap = ref.height, ref.ramp, ref.period, ref.alpha, ref.kappa
    x0 = kap * (p - 2 * d) - al * h * d / 2
    slope = kap * p - al * 2 * h * d
    if not (ref.eta >= 1 and x0 >= 0 and slope > 0 and (x0 > 0 or ref.eta > 1)):
        problems.append(f"gap argument fails: eta={ref.eta}, x0={x0}, slope={slope}")
    m = decimal_backend()
    tol = decimal_tolerance()
    samples = []
    for kk in range(ref.periods_sampled):
        tk = kk * p + p - 2 * d
        rho = al * _pulse_integral(ref, tk)
        if rho != al * (2 * h * d * kk + h * d / 2):
            problems.append(f"integral mismatch at k={kk}")
        with decimal.localcontext(decimal_context()):  # the arithmetic between m's operations
            viol = m.num(h) * m.num(abs(ref.eta)) * m.exp(m.num(kap * tk)) - m.num(h) * m.exp(
                m.num(rho))
        if not viol > tol:
            problems.append(f"no violation at k={kk}")
        samples.append({"t": float(tk), "eps": float(h), "rho_hat": float(rho),
                        "gamma": float(ref.eta) * math.exp(float(kap * tk)),
                        "violation": float(viol)})
    ok = not problems
    detail: dict[str, object] = {
        "trajectory": {"period_s": str(p), "ramp_s": str(d), "height_mps": str(h),
                       "alpha": str(al), "eta": str(ref.eta), "kappa": str(kap),
                       "upsilon_radius": str(ref.upsilon_radius)},
        "gap_exponent": {"x0": str(x0), "slope_per_period": str(slope)},
        "violations": samples[:4],
        "reason": "for every t1, t_k with k = ceil(t1 / P) is >= t1, outside Upsilon, and "
                  "violates |eps||gamma| - |eps| exp(rho_hat) <= 0",
    }
    return CheckResult(status=Status.REFUTED if ok else Status.INCONCLUSIVE, exact=ok,
                       check_s=time.perf_counter() - t0,
                       message="pulse train refutes the existence of t1" if ok
                       else "; ".join(problems), refutation=detail)


def check_cell_certificate(claim: Claim, cert: CellCertificate) -> CheckResult:
    """A cell certificate (:mod:`verification.cells`, which imports nothing but the standard
    library), re-checked exactly over the claim's own parameters: every cell of a grid that
    tiles the box has an input that meets every row there."""
    t0 = time.perf_counter()
    pb = CellProblem(**claim.params)
    bad = not_fractions(pb, cert)
    if bad:
        raise MalformedCertificate(f"cell certificate for {claim.name}: {bad} is not a "
                                   "fractions.Fraction (the check is exact)")
    holds, message = check_cells(pb, cert)
    return CheckResult(status=Status.VERIFIED if holds else Status.INCONCLUSIVE, exact=True,
                       check_s=time.perf_counter() - t0, message=message)


def check(claim: Claim, item: object) -> CheckResult:
    """Check any certificate or refutation against ``claim``."""
    if getattr(item, "claim", None) != claim.name:
        raise MalformedCertificate(f"certificate is for {getattr(item, 'claim', None)!r}, "
                                   f"not for claim {claim.name!r}")
    if isinstance(item, IdentityCertificate):
        return check_identity(claim, item)
    if isinstance(item, LpCertificate):
        return check_lp(claim, item)
    if isinstance(item, SosCertificate):
        return check_sos(claim, item)
    if isinstance(item, PointRefutation):
        return check_point_refutation(claim, item)
    if isinstance(item, PulseTrajectoryRefutation):
        return check_pulse_refutation(claim, item)
    if isinstance(item, CellCertificate):
        return check_cell_certificate(claim, item)
    raise MalformedCertificate(f"cannot check an object of type {type(item).__name__}")
