"""QP backend calling Clarabel through its own Python API, with in-place data updates."""

from __future__ import annotations

import threading
import time
from typing import Any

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


#: Interior-point tolerances tight enough to pin eq20's steering inputs. Their cost weight
#: (``qp.steer_weight`` = 1e-4) makes them worth ~1e-9 of an objective of ~1e4, so at
#: Clarabel's default gap tolerance (1e-8 relative) phi was only determined to ~1e-2 rad and
#: the closed loop followed solver noise. At 1e-12 phi agrees with an exact active-set
#: solution to ~1e-5 rad (tests/qp/test_conformance.py states the tolerances).
ACCURATE_TOLERANCES = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12,
                       "tol_ktratio": 1e-10, "max_iter": 400}


def accurate_settings(clarabel: Any) -> Any:
    """A ``clarabel.DefaultSettings`` with :data:`ACCURATE_TOLERANCES`, quiet."""
    st = clarabel.DefaultSettings()
    st.verbose = False
    for key, value in ACCURATE_TOLERANCES.items():
        setattr(st, key, value)
    return st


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
    """Clarabel interior-point solver, built once per problem structure and updated in place.

    The first solve of a structure (n, number of rows, which bounds are finite) builds a
    ``clarabel.DefaultSolver`` whose P (upper triangle) and A carry *every* entry of their dense
    pattern as an explicit nonzero (``input_sparse_dropzeros = False``, presolve off, so that
    Clarabel allows updates). Later solves of the same structure only write the new values
    through ``solver.update(P=..., q=..., A=..., b=...)``; no sparsity analysis or allocation.
    Equilibration is off: Clarabel would keep the scaling of the problem a solver was built
    with, making a result depend on the solver's history; without it a solve depends on its
    problem only, so runs stay reproducible whatever ran before them in the process.
    The solvers are kept per thread: one instance serves every simulation of a process
    (:func:`edsr.qp.problem.get_backend`), and a dask worker of several threads runs
    simulations side by side; with one solver for all, clarabel refused the second thread's
    update (``RuntimeError: Already borrowed``), or a thread solved the data another had just
    written (until 2026-12-25, ``tests/qp/test_threads.py``).
    Statuses are mapped by :data:`STATUS_MAP`.
    """

    name = "clarabel"

    def __init__(self) -> None:
        import clarabel

        self._clarabel = clarabel
        self._settings = accurate_settings(clarabel)
        self._settings.presolve_enable = False
        self._settings.input_sparse_dropzeros = False
        self._settings.equilibrate_enable = False
        self._local = threading.local()   # .solvers: this thread's, by problem structure

    def thread_solvers(self) -> dict[tuple[Any, ...], Any]:
        """This thread's solvers, by problem structure (n, rows, finite bounds)."""
        solvers: dict[tuple[Any, ...], Any] | None = getattr(self._local, "solvers", None)
        if solvers is None:
            solvers = self._local.solvers = {}
        return solvers

    def solve(self, problem: QpProblem) -> QpResult:
        if not problem.is_finite():
            return failed(QpStatus.INVALID_INPUT, problem.n)
        A, b = stack_inequalities(problem)
        n = problem.n
        key = (n, A.shape[0], np.isfinite(problem.lb).tobytes(),
               np.isfinite(problem.ub).tobytes())
        t0 = time.perf_counter()
        solvers = self.thread_solvers()
        solver = solvers.get(key)
        # dense patterns in CSC order: P's upper triangle column by column, A column-major
        p_data = problem.P.T[np.tril_indices(n)] if n else np.zeros(0)
        a_data = A.T.ravel()
        if solver is None:
            cols_p = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
            rows_p = np.concatenate([np.arange(j + 1) for j in range(n)]) if n else \
                np.zeros(0, dtype=int)
            P = sparse.csc_matrix((p_data, rows_p, cols_p), shape=(n, n))
            m = A.shape[0]
            Ac = sparse.csc_matrix((a_data, np.tile(np.arange(m), n),
                                    np.arange(0, m * n + 1, m)), shape=(m, n))
            cl = self._clarabel
            solver = cl.DefaultSolver(P, problem.q, Ac, b, [cl.NonnegativeConeT(m)],
                                      self._settings)
            solvers[key] = solver
        else:
            solver.update(P=p_data, q=problem.q, A=a_data, b=b)
        sol = solver.solve()
        dt = time.perf_counter() - t0
        status = STATUS_MAP.get(str(sol.status).split(".")[-1], QpStatus.NUMERICAL_ERROR)
        if not status.usable:
            return failed(status, problem.n, dt)
        z = np.asarray(sol.x, dtype=float)
        return QpResult(status=status, z=z, objective=float(sol.obj_val), solve_s=dt,
                        iterations=int(sol.iterations))
