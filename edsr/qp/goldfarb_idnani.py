"""A compiled Goldfarb-Idnani dual active-set QP solver, callable from inside the fast loop.

Goldfarb & Idnani (1983), "A numerically stable dual method for solving strictly convex
quadratic programs", Math. Programming 27: start from the unconstrained minimiser of
1/2 z'Pz + q'z and add violated constraints one at a time, each added with a step that keeps
the multipliers dual feasible, dropping active constraints whose multiplier would turn negative.
The method ends on the exact vertex of its active set, so on eq20's tiny QPs (8 variables,
~50 rows) it has the accuracy of quadprog (the same algorithm) and needs no tolerance tuning.

Written here, over plain arrays and compiled by numba (:mod:`edsr.jit`), because the fast
loop (:mod:`edsr.fast_loop`) calls it once per triggered sample *inside* its compiled kernel:
no Python call, no conversion and no allocation per solve (a Python-level quadprog call costs
~80 us of wrapper for a ~25 us solve). :class:`GoldfarbIdnaniBackend` wraps the same kernel
behind the ordinary backend interface, so the conformance suite (``tests/qp``) checks exactly
the code the fast loop runs.

Problem form (:class:`edsr.qp.problem.QpProblem`):
min 1/2 z'Pz + q'z  s.t.  G z <= h,  lb <= z <= ub, P positive definite. Constraint c is
row c of G for c < m, the lower bound of z_(c-m) for m <= c < m+n and the upper bound of
z_(c-m-n) after that (infinite bounds are never violated). Internally each is n_c'z >= b_c.

Numerical choices (each a named constant):

* a constraint is violated when its slack is below -VIOLATION_ULPS ulps of the magnitudes
  that formed it (|b_c| + sum |n_ci z_i|), i.e. only beyond rounding; the most violated one,
  scaled by ||n_c||, is added first;
* a new constraint is linearly dependent on the active ones when the part of J'n_c outside
  the active span is below DEPENDENT_REL of ||J'n_c||; then only a dual step is possible, and
  if no active multiplier limits it the QP is infeasible;
* at most MAX_ITER_FACTOR (n + m) + n additions and drops: beyond that, MAX_ITER.

Example
-------
>>> import numpy as np
>>> from edsr.qp.problem import QpProblem
>>> p = QpProblem(P=np.eye(1), q=np.array([-1.0]), G=np.zeros((0, 1)), h=np.zeros(0),
...               lb=np.array([-np.inf]), ub=np.array([0.5]))
>>> r = GoldfarbIdnaniBackend().solve(p)
>>> r.status.value, float(r.z[0])
('optimal', 0.5)
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..jit import njit
from .problem import QpProblem, QpResult, QpStatus, failed

VIOLATION_ULPS = 64.0
DEPENDENT_REL = 1e-10
MAX_ITER_FACTOR = 3
EPS = 2.220446049250313e-16

#: Return codes of :func:`gi_solve` -> QpStatus.
GI_OPTIMAL, GI_INFEASIBLE, GI_MAX_ITER, GI_NOT_PD = 0, 1, 2, 3
STATUS_MAP = {
    GI_OPTIMAL: QpStatus.OPTIMAL,
    GI_INFEASIBLE: QpStatus.INFEASIBLE,
    GI_MAX_ITER: QpStatus.MAX_ITER,
    GI_NOT_PD: QpStatus.NUMERICAL_ERROR,
}


@njit
def gi_factor(P: np.ndarray, q: np.ndarray, J0: np.ndarray, z0: np.ndarray) -> int:
    """J0 = L^-T (P = L L') and the unconstrained minimiser z0 = -P^-1 q; GI_NOT_PD if P isn't.

    Done once per P: the fast loop's P and q do not change during a run.
    """
    n = P.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = P[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return GI_NOT_PD
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = P[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    # Linv (lower triangular) by forward substitution; J0 = Linv'
    Linv = np.zeros((n, n))
    for c in range(n):
        for i in range(c, n):
            s = 1.0 if i == c else 0.0
            for k in range(c, i):
                s -= L[i, k] * Linv[k, c]
            Linv[i, c] = s / L[i, i]
    for i in range(n):
        for j in range(n):
            J0[i, j] = Linv[j, i]
    # z0 = -J0 J0' q
    w = np.zeros(n)
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += J0[k, i] * q[k]
        w[i] = s
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += J0[i, k] * w[k]
        z0[i] = -s
    return GI_OPTIMAL


@njit(inline=True)
def _jt_normal(c: int, J: np.ndarray, G: np.ndarray, d: np.ndarray) -> None:
    """d = J' n_c."""
    m, n = G.shape[0], J.shape[0]
    if c < m:
        for j in range(n):
            s = 0.0
            for i in range(n):
                s -= J[i, j] * G[c, i]
            d[j] = s
    elif c < m + n:
        for j in range(n):
            d[j] = J[c - m, j]
    else:
        for j in range(n):
            d[j] = -J[c - m - n, j]


@njit(inline=True)
def _givens(a: float, b: float) -> tuple[float, float, float]:
    """(cos, sin, r) with [c s; -s c] [a; b] = [r; 0]."""
    if b == 0.0:
        return 1.0, 0.0, a
    r = math.hypot(a, b)
    return a / r, b / r, r


@njit(inline=True)
def _rotate_columns(J: np.ndarray, i: int, k: int, c: float, s: float) -> None:
    for r in range(J.shape[0]):
        a, b = J[r, i], J[r, k]
        J[r, i] = c * a + s * b
        J[r, k] = -s * a + c * b


@njit
def gi_solve(J0: np.ndarray, z0: np.ndarray, G: np.ndarray, h: np.ndarray, lb: np.ndarray,
             ub: np.ndarray, z: np.ndarray, work: np.ndarray, active: np.ndarray,
             aux: np.ndarray) -> int:
    """Solve with the factor of :func:`gi_factor`; z gets the solution. Returns a GI_ code.

    ``work``, ``active`` and ``aux`` come from :func:`gi_workspace` (reused; every solve
    starts from the unconstrained minimiser and an empty active set, so it depends on its
    problem only).
    """
    n, m = z0.shape[0], G.shape[0]
    n_con = m + 2 * n
    J = work[0:n]
    R = work[n:2 * n]
    d = work[2 * n]
    step = work[2 * n + 1]
    r = work[2 * n + 2]
    u = work[2 * n + 3]   # multipliers of the active constraints, u[nact] the new one's
    for i in range(n):
        z[i] = z0[i]
        for j in range(n):
            J[i, j] = J0[i, j]
            R[i, j] = 0.0
        J[i, n] = 0.0
    inv_norm = aux[0:n_con]
    is_active = aux[n_con:2 * n_con]
    for c in range(n_con):
        is_active[c] = 0.0
        inv_norm[c] = 1.0
    for c in range(m):
        nrm = 0.0
        for i in range(n):
            nrm += G[c, i] * G[c, i]
        inv_norm[c] = 1.0 / math.sqrt(nrm)   # inf for a zero row: 0 <= h_c < 0 comes first
    nact = 0
    tol_ulps = VIOLATION_ULPS * EPS
    max_iter = MAX_ITER_FACTOR * (n + m) + n
    it = 0
    while True:
        # step 1: the most violated constraint (scaled by ||n_c||), beyond rounding
        p = -1
        worst = 0.0
        s_p = 0.0
        # (the slack of each constraint written out here, not called: numba compiles a
        # call with array arguments into this loop ~10x slower than the plain loop)
        for c in range(m):
            if is_active[c] != 0.0:
                continue
            s = h[c]
            mag = abs(s)
            for i in range(n):
                t = G[c, i] * z[i]
                s -= t
                mag += abs(t)
            if s < -tol_ulps * mag:
                v = s * inv_norm[c]
                if v < worst:
                    worst, p, s_p = v, c, s
        for i in range(n):
            for c, s, mag in ((m + i, z[i] - lb[i], abs(z[i]) + abs(lb[i])),
                              (m + n + i, ub[i] - z[i], abs(z[i]) + abs(ub[i]))):
                if is_active[c] != 0.0 or not s < -tol_ulps * mag:
                    continue   # an infinite bound gives s = inf
                if s < worst:
                    worst, p, s_p = s, c, s
        if p < 0:
            return GI_OPTIMAL
        u[nact] = 0.0
        # step 2: add p, dropping blocking constraints on the way
        while True:
            it += 1
            if it > max_iter:
                return GI_MAX_ITER
            _jt_normal(p, J, G, d)
            dnorm, d2norm = 0.0, 0.0
            for j in range(n):
                dnorm += d[j] * d[j]
                if j >= nact:
                    d2norm += d[j] * d[j]
            # primal step direction z = J2 d2, dual step direction r = R^-1 d1
            for i in range(n):
                s = 0.0
                for j in range(nact, n):
                    s += J[i, j] * d[j]
                step[i] = s
            for a in range(nact - 1, -1, -1):
                s = d[a]
                for b in range(a + 1, nact):
                    s -= R[a, b] * r[b]
                r[a] = s / R[a, a]
            t1, l_drop = math.inf, -1
            for a in range(nact):
                if r[a] > 0.0:
                    t = u[a] / r[a]
                    if t < t1:
                        t1, l_drop = t, a
            dependent = d2norm <= (DEPENDENT_REL * DEPENDENT_REL) * dnorm
            if dependent:
                if l_drop < 0:
                    # n_p = N r with every r <= 0: (gi_farkas_rows) reads p and nact here
                    aux[2 * n_con], aux[2 * n_con + 1] = p, nact
                    return GI_INFEASIBLE
                t = t1
                full = False
            else:
                t2 = -s_p / d2norm   # n_p' step = ||d2||^2
                full = t2 <= t1
                t = t2 if full else t1
                for i in range(n):
                    z[i] += t * step[i]
                s_p += t * d2norm
            for a in range(nact):
                u[a] -= t * r[a]
            u[nact] += t
            if full:
                # add p: d2 -> (gamma, 0, ...) by rotations of J's columns nact..n-1
                for j in range(n - 1, nact, -1):
                    c_, s_, rr = _givens(d[j - 1], d[j])
                    if s_ != 0.0:
                        _rotate_columns(J, j - 1, j, c_, s_)
                        d[j - 1], d[j] = rr, 0.0
                for a in range(nact + 1):
                    R[a, nact] = d[a]
                active[nact] = p
                is_active[p] = 1.0
                nact += 1
                break
            # drop active constraint l_drop, then restore R's triangle
            u_new = u[nact]
            is_active[active[l_drop]] = 0.0
            for a in range(l_drop, nact - 1):
                active[a] = active[a + 1]
                u[a] = u[a + 1]
                for b in range(nact):
                    R[b, a] = R[b, a + 1]
            nact -= 1
            u[nact] = u_new
            for b in range(n):
                R[b, nact] = 0.0
            for a in range(l_drop, nact):
                c_, s_, rr = _givens(R[a, a], R[a + 1, a])
                if s_ != 0.0:
                    for b in range(a, nact):
                        x1, x2 = R[a, b], R[a + 1, b]
                        R[a, b] = c_ * x1 + s_ * x2
                        R[a + 1, b] = -s_ * x1 + c_ * x2
                    _rotate_columns(J, a, a + 1, c_, s_)
                R[a, a] = rr
                R[a + 1, a] = 0.0
            for b in range(n):
                R[nact, b] = 0.0


def gi_workspace(n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(work, active, aux) scratch arrays for :func:`gi_solve` on n variables and m rows.

    ``work`` (2n + 4, n + 1): J (rows 0:n), R (rows n:2n, upper triangular, nact x nact), then
    d = J'n_p, the primal step, the dual step and the multipliers (n + 1: the active ones and
    the constraint being added). ``active``: indices of the active constraints. ``aux``
    (2 (m + 2n) + 2): 1 / ||n_c|| of every constraint, then an is-active flag per constraint,
    then, after a GI_INFEASIBLE, the constraint p that could not be added and nact.
    """
    return (np.zeros((2 * n + 4, n + 1)), np.zeros(n + 1, dtype=np.int64),
            np.zeros(2 * (m + 2 * n) + 2))


@njit
def gi_farkas_rows(m: int, work: np.ndarray, active: np.ndarray, aux: np.ndarray,
                   y: np.ndarray) -> None:
    """After :func:`gi_solve` returned GI_INFEASIBLE on m rows: the multipliers y (length m,
    >= 0) of the rows G z <= h in the solver's proof, or zeros where it used none.

    At that exit the constraint p is linearly dependent on the active ones, n_p = sum_a r_a
    n_(active a), with no r_a > 0, so 1 * (n_p' z >= b_p) plus -r_a * each active one is a
    Farkas combination; its bound constraints are left out (the box absorbs them when the
    certificate is checked, :func:`edsr.qp.checks.farkas_float`), and so are multipliers below
    1e-12 of the largest (round-off, which would leave a free column a non-zero coefficient;
    any y >= 0 is a valid combination to test). Only a candidate: nothing is taken on the
    solver's word until that check holds.
    """
    n = work.shape[1] - 1
    n_con = m + 2 * n
    p, nact = int(aux[2 * n_con]), int(aux[2 * n_con + 1])
    r = work[2 * n + 2]
    for c in range(m):
        y[c] = 0.0
    if p < m:
        y[p] = 1.0
    top = 1.0 if p < m else 0.0
    for a in range(nact):
        c = active[a]
        if c < m:
            y[c] = -r[a]
            top = max(top, y[c])
    for c in range(m):   # round-off multipliers (a free column's row at 1e-17) dropped
        if y[c] <= 1e-12 * top:
            y[c] = 0.0


class GoldfarbIdnaniBackend:
    """:func:`gi_solve` behind the backend interface; statuses by :data:`STATUS_MAP`."""

    name = "goldfarb_idnani"

    def solve(self, problem: QpProblem) -> QpResult:
        if not problem.is_finite():
            return failed(QpStatus.INVALID_INPUT, problem.n)
        n = problem.n
        t0 = time.perf_counter()
        P = np.ascontiguousarray(problem.P, dtype=float)
        J0, z0 = np.empty((n, n)), np.empty(n)
        code = gi_factor(P, np.ascontiguousarray(problem.q, dtype=float), J0, z0)
        z = np.empty(n)
        if code == GI_OPTIMAL:
            G = np.ascontiguousarray(problem.G, dtype=float).reshape(-1, n)
            work, active, aux = gi_workspace(n, G.shape[0])
            code = gi_solve(J0, z0, G, np.ascontiguousarray(problem.h, dtype=float),
                            np.ascontiguousarray(problem.lb, dtype=float),
                            np.ascontiguousarray(problem.ub, dtype=float), z, work, active,
                            aux)
        dt = time.perf_counter() - t0
        status = STATUS_MAP[code]
        if not status.usable:
            return failed(status, n, dt)
        with np.errstate(over="ignore", invalid="ignore"):  # clf.c3 = 1e300: an inf objective
            objective = float(0.5 * z @ P @ z + problem.q @ z)
        return QpResult(status=status, z=z, objective=objective, solve_s=dt)
