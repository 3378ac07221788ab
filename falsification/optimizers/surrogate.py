"""A small Gaussian-process surrogate: the next point by lower confidence bound.

Used by the bandit's ``local="gp"`` arms: the arm's part (one conjunct's robustness) is
modelled over the unit cube by a GP with a squared-exponential kernel (a periodic coordinate
embedded on a circle of circumference 1, so the distance wraps), its length scale picked from a
short grid by marginal likelihood, or one length per dimension (ARD, :func:`fit_lengths`:
the inputs are divided by the lengths, then the same kernel of length 1), and the next point
is the candidate with the lowest ``mean - beta * sd``: where the part is predicted lowest, or
uncertain enough that it might be lower (or, ``acquisition="pof"``, the one most likely to be
below 0). The linear algebra is a compiled loop
(``edsr.jit.njit``): numpy's LAPACK calls run multi-threaded BLAS, which on a shared machine
made one 300-point Cholesky take ~1 s.
"""

from __future__ import annotations

import math

import numpy as np

from edsr.jit import njit

#: Length scales tried (unit-cube coordinates, times sqrt(dim)).
LENGTH_SCALES = (0.1, 0.2, 0.4)
#: Observation noise of the standardised part (ties on plateaus stay solvable).
NUGGET = 1e-6
#: At most this many points are modelled (the lowest of the part, then the most recent).
MAX_POINTS = 150
#: The per-dimension length scales are fit on at most this many of the modelled points (the
#: lowest half, then the most recent): the sweep's 2 d + 1 factorisations are the cost of a
#: play, and (80 / 150)^3 of it is ~0.15; the model that picks the point uses them all.
ARD_FIT_POINTS = 80
#: Per-dimension length scales are kept within this range (unit coordinates).
ARD_RANGE = (0.01, 20.0)
#: Standard deviation of the log-normal prior on each per-dimension length scale, centred on
#: the middle isotropic length ``0.2 sqrt(dim)``: with few distinct values a part does not
#: pull a length to the ends of :data:`ARD_RANGE` unless the data insist.
ARD_PRIOR_SD = math.log(4.0)


@njit
def _chol(X: np.ndarray, ell2: float, nugget: float) -> np.ndarray:
    n = X.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            d2 = 0.0
            for t in range(X.shape[1]):
                d = X[i, t] - X[j, t]
                d2 += d * d
            s = math.exp(-0.5 * d2 / ell2) + (nugget if i == j else 0.0)
            for t in range(j):
                s -= L[i, t] * L[j, t]
            if i == j:
                if s <= 0.0:
                    return np.zeros((0, 0))
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return L


@njit
def _forward(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = L.shape[0]
    x = np.zeros(n)
    for i in range(n):
        s = b[i]
        for t in range(i):
            s -= L[i, t] * x[t]
        x[i] = s / L[i, i]
    return x


@njit
def _backward(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = L.shape[0]
    x = np.zeros(n)
    for i in range(n - 1, -1, -1):
        s = b[i]
        for t in range(i + 1, n):
            s -= L[t, i] * x[t]
        x[i] = s / L[i, i]
    return x


@njit
def _posterior(X: np.ndarray, L: np.ndarray, alpha: np.ndarray, C: np.ndarray,
               ell2: float) -> tuple[np.ndarray, np.ndarray]:
    """The GP's mean and standard deviation (standardised units) at each candidate."""
    n, m = X.shape[0], C.shape[0]
    mean = np.empty(m)
    sd = np.empty(m)
    ks = np.empty(n)
    for c in range(m):
        mu = 0.0
        for i in range(n):
            d2 = 0.0
            for t in range(X.shape[1]):
                d = C[c, t] - X[i, t]
                d2 += d * d
            ks[i] = math.exp(-0.5 * d2 / ell2)
            mu += ks[i] * alpha[i]
        v = _forward(L, ks)
        mean[c] = mu
        sd[c] = math.sqrt(max(1.0 - float(np.dot(v, v)), 0.0))
    return mean, sd


def _embed(U: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Periodic coordinates on a circle of circumference 1 (chord ~ wrapped distance)."""
    if not periodic.any():
        return np.ascontiguousarray(U, dtype=float)
    ang = 2.0 * math.pi * U[:, periodic]
    return np.ascontiguousarray(np.hstack([U[:, ~periodic], np.cos(ang) / (2 * math.pi),
                                           np.sin(ang) / (2 * math.pi)]), dtype=float)


def _columns(periodic: np.ndarray) -> np.ndarray:
    """The dimension each column of :func:`_embed`'s output belongs to."""
    dims = np.arange(len(periodic))
    return np.concatenate([dims[~periodic], dims[periodic], dims[periodic]])


def _nll(Xe: np.ndarray, z: np.ndarray, ell2: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Negative log marginal likelihood (up to a constant), the Cholesky factor and alpha;
    +inf when the kernel matrix is not positive definite."""
    L = _chol(Xe, ell2, NUGGET)
    if L.size == 0:
        return math.inf, L, L
    a = _forward(L, z)
    return 0.5 * float(a @ a) + float(np.log(np.diag(L)).sum()), L, a


def fit_lengths(X: np.ndarray, z: np.ndarray, periodic: np.ndarray,
                start: np.ndarray | None) -> np.ndarray:
    """Per-dimension length scales (unit coordinates) by marginal likelihood: from ``start``
    (or the best isotropic length of :data:`LENGTH_SCALES`), one sweep that tries each
    dimension's length halved and doubled (within :data:`ARD_RANGE`) and keeps what lowers
    the negative log posterior (likelihood and the :data:`ARD_PRIOR_SD` prior). Called once
    per play, a sweep continues the last play's."""
    dim = X.shape[1]
    Xe, cols = _embed(X, periodic), _columns(periodic)
    centre = math.log(LENGTH_SCALES[1] * math.sqrt(dim))

    def nll(lengths: np.ndarray) -> float:
        prior = 0.5 * float((((np.log(lengths) - centre) / ARD_PRIOR_SD) ** 2).sum())
        return _nll(np.ascontiguousarray(Xe / lengths[cols]), z, 1.0)[0] + prior

    if start is None:
        tries = [np.full(dim, ls * math.sqrt(dim)) for ls in LENGTH_SCALES]
        values = [nll(t) for t in tries]
        lengths, best = tries[int(np.argmin(values))], min(values)
    else:
        lengths, best = start.copy(), nll(start)
    lo, hi = ARD_RANGE
    for t in range(dim):
        for factor in (0.5, 2.0):
            trial = lengths.copy()
            trial[t] = min(max(trial[t] * factor, lo), hi)
            if trial[t] == lengths[t]:
                continue
            v = nll(trial)
            if v < best:
                lengths, best = trial, v
                break
    return lengths


def lcb_pick(X: np.ndarray, y: np.ndarray, candidates: np.ndarray, *, periodic: np.ndarray,
             beta: float, lengths: np.ndarray | None = None,
             acquisition: str = "lcb") -> np.ndarray:
    """The candidate minimising the GP's ``mean - beta * sd`` for data ``(X, y)``, or with
    ``acquisition="pof"`` the one most likely to be below 0 (the largest ``(0 - mean) / sd``
    in the part's own units; ``beta`` is then unused).

    ``lengths``: per-dimension length scales (:func:`fit_lengths`); without them one
    isotropic length of :data:`LENGTH_SCALES` is picked by marginal likelihood."""
    X, y = _kept(X, y, MAX_POINTS)
    z, zero = standardised(y)
    Xe, Ce = _embed(X, periodic), _embed(candidates, periodic)
    if lengths is not None:
        cols = _columns(periodic)
        Xe = np.ascontiguousarray(Xe / lengths[cols])
        Ce = np.ascontiguousarray(Ce / lengths[cols])
        fits = [(*_nll(Xe, z, 1.0), 1.0)]
    else:
        fits = [(*_nll(Xe, z, (ls * math.sqrt(X.shape[1])) ** 2),
                 (ls * math.sqrt(X.shape[1])) ** 2) for ls in LENGTH_SCALES]
    nll, L, a, ell2 = min(fits, key=lambda f: f[0])
    if not math.isfinite(nll):
        return candidates[0]
    mean, sd = _posterior(Xe, L, _backward(L, a), Ce, ell2)
    return choose(candidates, mean, sd, zero, beta=beta, acquisition=acquisition)


def choose(candidates: np.ndarray, mean: np.ndarray, sd: np.ndarray, zero: float, *,
           beta: float, acquisition: str) -> np.ndarray:
    """The candidate of lowest ``mean - beta * sd`` (``"lcb"``) or, ``"pof"``, the one most
    likely below ``zero`` (the largest ``(zero - mean) / sd``; a candidate with ``sd == 0`` is
    certain: first if its mean is below ``zero``, last otherwise). ``mean``, ``sd`` and ``zero``
    are in one unit (a surrogate's standardised part)."""
    if acquisition == "pof":
        with np.errstate(divide="ignore", invalid="ignore"):
            score = np.where(sd > 0, (zero - mean) / sd, np.where(mean < zero, np.inf, -np.inf))
        return candidates[int(np.argmax(score))]
    return candidates[int(np.argmin(mean - beta * sd))]


def modelled(X: np.ndarray, y: np.ndarray,
             limit: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most ``limit`` points (:func:`_kept`) and their standardised values."""
    X, y = _kept(X, y, limit)
    return X, standardised(y)[0]


def standardised(y: np.ndarray) -> tuple[np.ndarray, float]:
    """``(y - mean) / sd`` (sd 1 when the values are all equal) and where 0 maps to."""
    mu, scale = float(y.mean()), float(y.std()) or 1.0
    return (y - mu) / scale, -mu / scale


def _kept(X: np.ndarray, y: np.ndarray, limit: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``limit`` points: the lowest half, then the most recent."""
    if len(X) > limit:
        low = np.argsort(y, kind="stable")[:limit // 2]
        recent = np.setdiff1d(np.arange(len(X) - limit, len(X)), low)
        keep = np.concatenate([low, recent[-(limit - len(low)):]])
        X, y = X[keep], y[keep]
    return X, y
