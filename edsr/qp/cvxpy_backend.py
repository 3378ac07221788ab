"""The readable reference QP backend: eq20 written in cvxpy, solved by Clarabel through it.

Clarabel runs with :data:`edsr.qp.clarabel_backend.ACCURATE_TOLERANCES` (gap 1e-12): at its
default tolerance the steering inputs, whose weight is 1e-4, are solver noise (~1e-2 rad).
"""

from __future__ import annotations

import time

import numpy as np

from ..warning_filters import CVXPY_INACCURATE, ignoring
from .clarabel_backend import ACCURATE_TOLERANCES
from .problem import QpProblem, QpResult, QpStatus, failed

STATUS_MAP = {
    "optimal": QpStatus.OPTIMAL,
    "optimal_inaccurate": QpStatus.OPTIMAL_INACCURATE,
    "infeasible": QpStatus.INFEASIBLE,
    "infeasible_inaccurate": QpStatus.INFEASIBLE_INACCURATE,
    "unbounded": QpStatus.UNBOUNDED,
    "unbounded_inaccurate": QpStatus.UNBOUNDED,
    # eq20 cannot be unbounded (strictly convex in delta, u^s and phi boxed), so "probably
    # infeasible"; edsr.qp.checks.checked_solve refutes it if a feasible point exists
    "infeasible_or_unbounded": QpStatus.INFEASIBLE_INACCURATE,
    "user_limit": QpStatus.MAX_ITER,
    "solver_error": QpStatus.NUMERICAL_ERROR,
}


class CvxpyBackend:
    """cvxpy modelling layer over Clarabel; slow but obviously the problem as written."""

    name = "cvxpy"

    def __init__(self, solver: str = "CLARABEL") -> None:
        import cvxpy

        self._cp = cvxpy
        self._solver = solver

    def solve(self, problem: QpProblem) -> QpResult:
        if not problem.is_finite():
            return failed(QpStatus.INVALID_INPUT, problem.n)
        cp = self._cp
        z = cp.Variable(problem.n)
        cost = 0.5 * cp.quad_form(z, cp.psd_wrap(problem.P)) + problem.q @ z
        cons = []
        if problem.G.shape[0]:
            cons.append(problem.G @ z <= problem.h)
        lo, hi = np.isfinite(problem.lb), np.isfinite(problem.ub)
        if lo.any():
            cons.append(z[np.flatnonzero(lo)] >= problem.lb[lo])
        if hi.any():
            cons.append(z[np.flatnonzero(hi)] <= problem.ub[hi])
        prob = cp.Problem(cp.Minimize(cost), cons)
        t0 = time.perf_counter()
        try:
            opts = ACCURATE_TOLERANCES if self._solver == "CLARABEL" else {}
            # cvxpy's "Solution may be inaccurate" (attributed to this module), that warning
            # only: the status says so. Not catch_warnings(), which threads solving side by
            # side corrupt
            with ignoring(UserWarning, module=__name__, message=CVXPY_INACCURATE):
                prob.solve(solver=self._solver, **opts)
        except cp.error.SolverError:
            return failed(QpStatus.NUMERICAL_ERROR, problem.n, time.perf_counter() - t0)
        dt = time.perf_counter() - t0
        status = STATUS_MAP.get(prob.status, QpStatus.NUMERICAL_ERROR)
        if not status.usable or z.value is None:
            return failed(status if not status.usable else QpStatus.NUMERICAL_ERROR,
                          problem.n, dt)
        return QpResult(status=status, z=np.asarray(z.value, dtype=float),
                        objective=float(prob.value), solve_s=dt)
