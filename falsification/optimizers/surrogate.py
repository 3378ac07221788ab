"""A small Gaussian-process surrogate: the next point by lower confidence bound.

Used by the bandit's ``local="gp"`` arms: the arm's part (one conjunct's robustness) is
modelled over the unit cube by a GP with a squared-exponential kernel (a periodic coordinate
embedded on a circle of circumference 1, so the distance wraps), its length scale picked from a
short grid by marginal likelihood, and the next point is the candidate with the lowest
``mean - beta * sd``: where the part is predicted lowest, or uncertain enough that it might be
lower. The linear algebra is a compiled loop (``edsr.jit.njit``): numpy's LAPACK calls run
multi-threaded BLAS, which on a shared machine made one 300-point Cholesky take ~1 s.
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
def _lcb(X: np.ndarray, L: np.ndarray, alpha: np.ndarray, C: np.ndarray, ell2: float,
         beta: float) -> np.ndarray:
    n, m = X.shape[0], C.shape[0]
    out = np.empty(m)
    ks = np.empty(n)
    for c in range(m):
        mean = 0.0
        for i in range(n):
            d2 = 0.0
            for t in range(X.shape[1]):
                d = C[c, t] - X[i, t]
                d2 += d * d
            ks[i] = math.exp(-0.5 * d2 / ell2)
            mean += ks[i] * alpha[i]
        v = _forward(L, ks)
        var = 1.0 - float(np.dot(v, v))
        out[c] = mean - beta * math.sqrt(max(var, 0.0))
    return out


def _embed(U: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Periodic coordinates on a circle of circumference 1 (chord ~ wrapped distance)."""
    if not periodic.any():
        return np.ascontiguousarray(U, dtype=float)
    ang = 2.0 * math.pi * U[:, periodic]
    return np.ascontiguousarray(np.hstack([U[:, ~periodic], np.cos(ang) / (2 * math.pi),
                                           np.sin(ang) / (2 * math.pi)]), dtype=float)


def lcb_pick(X: np.ndarray, y: np.ndarray, candidates: np.ndarray, *, periodic: np.ndarray,
             beta: float) -> np.ndarray:
    """The candidate minimising the GP's ``mean - beta * sd`` for data ``(X, y)``."""
    if len(X) > MAX_POINTS:
        low = np.argsort(y, kind="stable")[:MAX_POINTS // 2]
        recent = np.setdiff1d(np.arange(len(X) - MAX_POINTS, len(X)), low)
        keep = np.concatenate([low, recent[-(MAX_POINTS - len(low)):]])
        X, y = X[keep], y[keep]
    scale = float(y.std()) or 1.0
    z = (y - y.mean()) / scale
    Xe, Ce = _embed(X, periodic), _embed(candidates, periodic)
    best: tuple[float, np.ndarray, np.ndarray, float] | None = None
    for ls in LENGTH_SCALES:
        ell2 = (ls * math.sqrt(X.shape[1])) ** 2
        L = _chol(Xe, ell2, NUGGET)
        if L.size == 0:
            continue
        a = _forward(L, z)
        nll = 0.5 * float(a @ a) + float(np.log(np.diag(L)).sum())
        if best is None or nll < best[0]:
            best = (nll, L, _backward(L, a), ell2)
    if best is None:
        return candidates[0]
    _, L, alpha, ell2 = best
    return candidates[int(np.argmin(_lcb(Xe, L, alpha, Ce, ell2, beta)))]
