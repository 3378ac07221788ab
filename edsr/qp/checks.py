"""Independent checks of a QP backend's verdict, so that no verdict is taken on a solver's word.

:func:`checked_solve` is how the controllers call a backend (both kernels; the compiled
Goldfarb-Idnani path of :mod:`edsr.fast_loop` is checked by ``tests/qp`` instead). It keeps the
backend's result unless an independent check contradicts it:

* a usable result (``optimal``, ``optimal_inaccurate``) whose z violates a row or a bound by
  more than :data:`PRIMAL_TOL` times 1 + the magnitudes forming it (1 + |h_c| + sum |G_ci
  z_i|: absolute on a row of terms below 1, relative above), or is not finite, becomes
  ``misreported_optimal`` (no solution). This admits more than the property suite does
  (:func:`edsr.properties.qp_solutions_valid`: 1e-6 on an eq19 row, 1e-7 on eq2's box), so
  a solver's last digits past a bound are applied and then reported there;
* an ``infeasible`` (or ``infeasible_inaccurate``) result is refuted by a point that satisfies
  every row and bound in exact rational arithmetic (:func:`refute_infeasible`: a phase-1 LP,
  scipy's HiGHS, for the point deepest inside the feasible set, then :func:`exact_feasible`);
  it becomes ``misreported_infeasible``. An unrefuted ``infeasible`` is not thereby certified:
  a feasible set without interior (a row tight against a bound) cannot be refuted this way.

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

from fractions import Fraction

import numpy as np

from .problem import QpBackend, QpProblem, QpResult, QpStatus, failed

#: Largest violation of a row or bound a usable solution may have, relative to 1 + the
#: magnitudes forming it (daqp's default primal tolerance is 1e-6 absolute on rows of size
#: ~1-1e3).
PRIMAL_TOL = 1e-6
_U = 2.0 ** -53          # unit roundoff of float64
_TINY = 2.0 ** -1000     # covers underflow of the products (each below 2^-1022 in error)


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


def checked_solve(backend: QpBackend, problem: QpProblem) -> QpResult:
    """``backend.solve(problem)``, its verdict re-checked (module docstring)."""
    r = backend.solve(problem)
    if r.status.usable and not primal_ok(problem, r.z):
        return failed(QpStatus.MISREPORTED_OPTIMAL, problem.n, r.solve_s)
    if r.status.infeasible and refute_infeasible(problem) is not None:
        return failed(QpStatus.MISREPORTED_INFEASIBLE, problem.n, r.solve_s)
    return r
