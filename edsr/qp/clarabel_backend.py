"""QP backend calling Clarabel through its own Python API (the default)."""

from __future__ import annotations

import time

import numpy as np
from scipy import sparse

from .problem import QpProblem, QpResult, QpStatus, failed

STATUS_MAP = {
    "Solved": QpStatus.OPTIMAL,
    "AlmostSolved": QpStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": QpStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": QpStatus.INFEASIBLE_INACCURATE,
    "DualInfeasible": QpStatus.UNBOUNDED,
    "AlmostDualInfeasible": QpStatus.UNBOUNDED,
    "MaxIterations": QpStatus.MAX_ITER,
    "MaxTime": QpStatus.MAX_ITER,
    "NumericalError": QpStatus.NUMERICAL_ERROR,
    "InsufficientProgress": QpStatus.NUMERICAL_ERROR,
    "CallbackTerminated": QpStatus.NUMERICAL_ERROR,
    "Unsolved": QpStatus.NUMERICAL_ERROR,
}


def stack_inequalities(p: QpProblem) -> tuple[np.ndarray, np.ndarray]:
    """G z <= h together with the finite bounds as rows: (A, b) with A z <= b."""
    n = p.n
    eye = np.eye(n)
    lo = np.isfinite(p.lb)
    hi = np.isfinite(p.ub)
    A = np.vstack([p.G, -eye[lo], eye[hi]])
    b = np.concatenate([p.h, -p.lb[lo], p.ub[hi]])
    return A, b


class ClarabelBackend:
    """Clarabel interior-point solver; statuses mapped by :data:`STATUS_MAP`."""

    name = "clarabel"

    def __init__(self) -> None:
        import clarabel

        self._clarabel = clarabel
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.max_iter = 200
        self._settings = st

    def solve(self, problem: QpProblem) -> QpResult:
        if not problem.is_finite():
            return failed(QpStatus.INVALID_INPUT, problem.n)
        cl = self._clarabel
        A, b = stack_inequalities(problem)
        t0 = time.perf_counter()
        P = sparse.triu(sparse.csc_matrix(problem.P), format="csc")
        solver = cl.DefaultSolver(P, problem.q, sparse.csc_matrix(A), b,
                                  [cl.NonnegativeConeT(A.shape[0])], self._settings)
        sol = solver.solve()
        dt = time.perf_counter() - t0
        status = STATUS_MAP.get(str(sol.status).split(".")[-1], QpStatus.NUMERICAL_ERROR)
        if not status.usable:
            return failed(status, problem.n, dt)
        z = np.asarray(sol.x, dtype=float)
        return QpResult(status=status, z=z, objective=float(sol.obj_val), solve_s=dt,
                        iterations=int(sol.iterations))
