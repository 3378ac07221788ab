"""Independent checks of a QP backend's verdict, so that no verdict is taken on a solver's word.

:func:`checked_solve` is how the controllers call a backend (both kernels; the compiled
Goldfarb-Idnani path of :mod:`edsr.fast_loop` proves its infeasible verdicts in the loop with
:func:`farkas_float` where it can and has the others checked by :func:`wrongly_infeasible`
after each compiled call; its optimal ones are judged by the run's ``qp_solutions_valid`` and
``tests/qp``). It keeps the backend's result unless an independent
check contradicts it:

* a usable result (``optimal``, ``optimal_inaccurate``) whose z violates a row or a bound by
  more than :data:`PRIMAL_TOL` times 1 + the magnitudes forming it (1 + |h_c| + sum |G_ci
  z_i|: absolute on a row of terms below 1, relative above), or is not finite, becomes
  ``misreported_optimal`` (no solution). This admits more than the property suite does
  (:func:`edsr.properties.qp_solutions_valid`: 1e-6 on an eq19 row, 1e-7 on eq2's box), so
  a solver's last digits past a bound are applied and then reported there;
* an ``infeasible`` (or ``infeasible_inaccurate``) result is first proved, if it can be, by a
  Farkas certificate checked with rounding bounds or in exact rational arithmetic
  (:func:`certify_infeasible`, ~0.1 ms); one that is not proved is refuted by a point that
  satisfies every row and bound in exact rational arithmetic (:func:`refute_infeasible`: a
  phase-1 LP, scipy's HiGHS, for the point deepest inside the feasible set, then
  :func:`exact_feasible`, 2-6 ms); it becomes ``misreported_infeasible``
  (:func:`wrongly_infeasible`). A verdict neither proved nor refuted stays ``infeasible``: a
  feasible set without interior (a row tight against a bound) cannot be refuted this way.

Stationarity and complementarity are not re-checked per solve (they cost an NNLS per solve and
do not bear on safety: the rows do); ``tests/qp`` checks them on every installed backend.

Example
-------
>>> import numpy as np
>>> from edsr.qp.problem import QpProblem, get_backend
>>> p = QpProblem(P=np.eye(1), q=np.array([-1.0]), G=np.zeros((0, 1)), h=np.zeros(0),
...               lb=np.array([-np.inf]), ub=np.array([0.5]))
>>> checked_solve(get_backend("goldfarb_idnani"), p).status.value
'optimal'
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from ..jit import njit
from .problem import QpBackend, QpProblem, QpResult, QpStatus, failed

#: Largest violation of a row or bound a usable solution may have, relative to 1 + the
#: magnitudes forming it (daqp's default primal tolerance is 1e-6 absolute on rows of size
#: ~1-1e3).
PRIMAL_TOL = 1e-6
_U = 2.0 ** -53          # unit roundoff of float64
_TINY = 2.0 ** -1000     # covers underflow of the products (each below 2^-1022 in error)
_SUB = 2.0 ** -1074      # smallest subnormal: a product's absolute error on underflow


def _rows(p: QpProblem) -> tuple[np.ndarray, np.ndarray]:
    """Every constraint as A z <= b: G, then the finite lower and upper bounds."""
    n = p.n
    lo, hi = np.isfinite(p.lb), np.isfinite(p.ub)
    eye = np.eye(n)
    return (np.vstack([p.G.reshape(-1, n), -eye[lo], eye[hi]]),
            np.concatenate([p.h, -p.lb[lo], p.ub[hi]]))


def primal_ok(p: QpProblem, z: np.ndarray, tol: float = PRIMAL_TOL) -> bool:
    """z is finite and every row and bound holds within ``tol`` of its magnitudes."""
    if z.shape != (p.n,) or not np.isfinite(z).all():
        return False
    G = p.G.reshape(-1, p.n)
    az = np.abs(z)
    if not (p.h - G @ z >= -tol * (1.0 + np.abs(p.h) + np.abs(G) @ az)).all():
        return False
    # an infinite bound gives slack inf >= -inf: holds
    return bool((z - p.lb >= -tol * (1.0 + np.abs(p.lb) + az)).all()
                and (p.ub - z >= -tol * (1.0 + np.abs(p.ub) + az)).all())


def exact_feasible(p: QpProblem, z: np.ndarray) -> bool:
    """Every row and finite bound holds at z in exact arithmetic (the floats' values).

    A row whose float slack exceeds the rounding bound of its dot product (Higham's gamma_k
    times the sum of the magnitudes, doubled) holds exactly; only the others are re-evaluated
    in rational arithmetic.
    """
    if z.shape != (p.n,) or not np.isfinite(z).all():
        return False
    A, b = _rows(p)
    terms = A * z
    if not (np.isfinite(terms).all() and np.isfinite(b).all()):
        return False
    slack = b - terms.sum(axis=1)
    k = A.shape[1] + 2
    gamma = k * _U / (1.0 - k * _U)
    bound = 2.0 * gamma * (np.abs(b) + np.abs(terms).sum(axis=1)) + _TINY
    zf = [Fraction(float(v)) for v in z]
    for c in np.flatnonzero(~(slack > bound)):
        lhs = sum((Fraction(float(a_i)) * zf[i] for i, a_i in enumerate(A[c]) if a_i != 0.0),
                  Fraction(0))
        if lhs > Fraction(float(b[c])):
            return False
    return True


#: Gap, relative to the magnitudes forming it, by which a Farkas combination must prove
#: infeasibility in float arithmetic (:func:`certify_infeasible`); below it the check is exact.
#: The rounding error of those sums is below gamma_N * magnitudes (N the rows plus columns,
#: ~1e-13 for N < 1000), so a gap of 1e-9 is a proof with room to spare.
FARKAS_GAP = 1e-9


@njit
def farkas_float(G: np.ndarray, h: np.ndarray, y: np.ndarray, lb: np.ndarray,
                 ub: np.ndarray, gap: float) -> bool:
    """The multipliers y (>= 0, finite) prove in float arithmetic that no z in [lb, ub]
    satisfies G z <= h: min over the box of (G^T y)' z exceeds h' y by more than ``gap``
    times the magnitudes forming them, each column's coefficient c_i taken as the interval
    [c_i - e_i, c_i + e_i] with Higham's bound e_i = gamma_k sum_r y_r |G_ri| plus k 2^-1074
    (a product lost to underflow must not read as an exact 0) on every column a used row
    touches; an untouched column contributes exactly 0. A column whose interval needs an
    infinite bound (a free slack with a non-zero coefficient) fails the check (the exact one,
    :func:`_farkas_exact`, may still hold). Compiled, so that the fast kernel checks its
    in-loop solver's proofs without leaving the loop (:mod:`edsr.fast_loop`)."""
    m, n = G.shape[0], G.shape[1]
    k = 0
    for r in range(m):
        if not (y[r] >= 0.0 and math.isfinite(y[r])):
            return False
        if y[r] > 0.0:
            k += 1
    if k == 0:
        return False
    k += n + 2
    gamma = k * _U / (1.0 - k * _U)
    total, mags, rhs = 0.0, 0.0, 0.0
    for i in range(n):
        c, a, touched = 0.0, 0.0, False
        for r in range(m):
            if y[r] > 0.0 and G[r, i] != 0.0:
                c += y[r] * G[r, i]
                a += y[r] * abs(G[r, i])
                touched = True
        if not touched:
            continue
        err = gamma * a + k * _SUB
        low = math.inf
        for cc in (c - err, c + err):
            for zb in (lb[i], ub[i]):
                t = cc * zb
                if math.isnan(t):          # 0 * inf: the bound is needed
                    return False
                low = min(low, t)
        if not math.isfinite(low):
            return False
        total += low
        mags += abs(low)
    for r in range(m):
        if y[r] > 0.0:
            t = y[r] * h[r]
            rhs += t
            mags += abs(t)
    return total - rhs > gap * mags + _TINY


def _farkas_exact(G: np.ndarray, h: np.ndarray, y: np.ndarray, lb: np.ndarray,
                  ub: np.ndarray) -> bool:
    """sum_r y_r G_r z <= sum_r y_r h_r has no solution in the box, in rational arithmetic,
    for the floats y or for y / max(y) rounded to nearby simple fractions (which cancels a
    free column exactly where the floats miss by an ulp; any y >= 0 is a valid multiplier)."""
    rows = np.flatnonzero(y)
    top = Fraction(float(y.max()))
    return any(_farkas_holds(G, h, rows, yf, lb, ub) for yf in (
        [Fraction(float(y[r])) for r in rows],
        [(Fraction(float(y[r])) / top).limit_denominator(1 << 20) for r in rows]))


def _farkas_holds(G: np.ndarray, h: np.ndarray, rows: np.ndarray, yf: list[Fraction],
                  lb: np.ndarray, ub: np.ndarray) -> bool:
    if any(v < 0 for v in yf) or not any(yf):
        return False
    rhs = sum((yr * Fraction(float(h[r])) for yr, r in zip(yf, rows, strict=True)),
              Fraction(0))
    lower = Fraction(0)
    for i in range(G.shape[1]):
        ci = sum((yr * Fraction(float(G[r, i])) for yr, r in zip(yf, rows, strict=True)
                  if G[r, i] != 0.0), Fraction(0))
        if ci == 0:
            continue
        bound = lb[i] if ci > 0 else ub[i]
        if not math.isfinite(bound):
            return False
        lower += ci * Fraction(float(bound))
    return lower > rhs


def certify_infeasible(p: QpProblem) -> np.ndarray | None:
    """Multipliers y >= 0 on the rows of ``p`` proving that no z in the box satisfies G z <= h
    (a Farkas certificate: min over the box of (G^T y)^T z > h^T y), or None.

    The multipliers come from an NNLS fit of the Farkas system over every row and finite bound
    (scipy's nnls, no QP or LP solver); they are only a candidate: the proof is the inequality,
    checked in float arithmetic with rounding bounds and a gap of :data:`FARKAS_GAP`
    (:func:`farkas_float`), else in exact rational arithmetic. A certified problem cannot be
    refuted, so :func:`checked_solve` skips the phase-1 LP of :func:`refute_infeasible` for
    it (~0.1 ms against 2-6 ms).
    """
    from scipy.optimize import nnls

    if not p.is_finite():
        return None
    A, b = _rows(p)
    m, n = p.G.shape[0], p.n
    scale = np.abs(A).max(axis=1, initial=0.0)
    scale = np.where(scale > 0.0, scale, 1.0)
    M = np.vstack([(A / scale[:, None]).T, (b / scale)[None, :]])
    d = np.zeros(n + 1)
    d[-1] = -1.0
    try:
        w, _ = nnls(M, d)
    except (ValueError, RuntimeError):
        return None
    w = np.where(w > 1e-12 * w.max(initial=0.0), w, 0.0)   # NNLS's round-off weights
    y = w[:m] / scale[:m]
    if not (np.isfinite(y).all() and (y > 0.0).any()):
        return None
    G, h = np.ascontiguousarray(p.G.reshape(-1, n), dtype=float), np.asarray(p.h, dtype=float)
    lb, ub = np.asarray(p.lb, dtype=float), np.asarray(p.ub, dtype=float)
    if farkas_float(G, h, y, lb, ub, FARKAS_GAP):
        return y
    return y if _farkas_exact(G, h, y, p.lb, p.ub) else None


def refute_infeasible(p: QpProblem) -> np.ndarray | None:
    """A point satisfying every constraint of ``p`` exactly, or None if none is found.

    Phase 1: maximise t <= 1 subject to a_c z + t ||a_c|| <= b_c (the centre of the largest ball
    inside the feasible set, capped), an LP solved by HiGHS; its z is then checked exactly
    (:func:`exact_feasible`), so a point returned is a proof that ``p`` is feasible whatever the
    LP solver's own accuracy.
    """
    from scipy.optimize import linprog

    if not p.is_finite():
        return None
    A, b = _rows(p)
    n = p.n
    nrm = np.linalg.norm(A, axis=1)
    c = np.zeros(n + 1)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.hstack([A, nrm[:, None]]), b_ub=b,
                  bounds=[(None, None)] * n + [(None, 1.0)], method="highs")
    if res.status != 0 or res.x is None or not res.x[-1] > -1e-9:
        return None   # no point inside the feasible set, by the LP's own account
    z = np.asarray(res.x[:n], dtype=float)
    return z if exact_feasible(p, z) else None


def wrongly_infeasible(p: QpProblem) -> bool:
    """An ``infeasible`` verdict on ``p`` is contradicted: no Farkas certificate proves it
    (:func:`certify_infeasible`) and a feasible point refutes it (:func:`refute_infeasible`).
    The check of every infeasible verdict, by :func:`checked_solve` and by the fast kernel's
    in-loop solves (:func:`edsr.fast_loop._check_logged`)."""
    return certify_infeasible(p) is None and refute_infeasible(p) is not None


def checked_solve(backend: QpBackend, problem: QpProblem) -> QpResult:
    """``backend.solve(problem)``, its verdict re-checked (module docstring)."""
    r = backend.solve(problem)
    if r.status.usable and not primal_ok(problem, r.z):
        return failed(QpStatus.MISREPORTED_OPTIMAL, problem.n, r.solve_s)
    if r.status.infeasible and wrongly_infeasible(problem):
        return failed(QpStatus.MISREPORTED_INFEASIBLE, problem.n, r.solve_s)
    return r
