"""QP backend calling quadprog (Goldfarb-Idnani dual active set) for small dense convex QPs.

An active-set method ends on an exact vertex of its working set, so on eq20's vertex-form QP
(8 variables, ~50 rows; :mod:`edsr.fast_loop`) it is fast and exact: the steering inputs, whose
weight ``qp.steer_weight`` is 1e-4, come out to ~1e-9 where an interior-point method stops at
its gap tolerance. quadprog needs P positive definite: a semidefinite P (eq20 with
``qp.steer_weight = 0``) gives ``NUMERICAL_ERROR``; the scenario refuses that combination.

Example
-------
>>> import numpy as np
>>> from edsr.qp.problem import QpProblem
>>> p = QpProblem(P=np.eye(1), q=np.array([-1.0]), G=np.zeros((0, 1)), h=np.zeros(0),
...               lb=np.array([-np.inf]), ub=np.array([0.5]))
>>> r = QuadprogBackend().solve(p)
>>> r.status.value, float(r.z[0])
('optimal', 0.5)
"""

from __future__ import annotations

import time

import numpy as np

from .problem import QpProblem, QpResult, QpStatus, failed

#: quadprog signals its outcomes by ValueError messages; the solved case returns normally.
STATUS_MAP = {
    "solved": QpStatus.OPTIMAL,
    "constraints are inconsistent, no solution": QpStatus.INFEASIBLE,
    "matrix G is not positive definite": QpStatus.NUMERICAL_ERROR,
}


class QuadprogBackend:
    """quadprog's ``solve_qp``; statuses mapped by :data:`STATUS_MAP` (others: numerical)."""

    name = "quadprog"

    def __init__(self) -> None:
        import quadprog

        self._solve_qp = quadprog.solve_qp
        self._eye: dict[int, np.ndarray] = {}

    def solve(self, problem: QpProblem) -> QpResult:
        if not problem.is_finite():
            return failed(QpStatus.INVALID_INPUT, problem.n)
        n = problem.n
        eye = self._eye.get(n)
        if eye is None:
            eye = self._eye.setdefault(n, np.eye(n))
        lo, hi = np.isfinite(problem.lb), np.isfinite(problem.ub)
        # C^T z >= b with C = [-G; I_lo; -I_hi]^T
        C = np.concatenate([-problem.G, eye[lo], -eye[hi]]).T
        b = np.concatenate([-problem.h, problem.lb[lo], -problem.ub[hi]])
        t0 = time.perf_counter()
        try:
            z, obj, *_ = self._solve_qp(np.array(problem.P, dtype=float, order="F"),
                                        -np.asarray(problem.q, dtype=float),
                                        np.asfortranarray(C), b, 0)
        except ValueError as exc:
            status = STATUS_MAP.get(str(exc).strip(), QpStatus.NUMERICAL_ERROR)
            return failed(status, n, time.perf_counter() - t0)
        dt = time.perf_counter() - t0
        return QpResult(status=STATUS_MAP["solved"], z=np.asarray(z, dtype=float),
                        objective=float(obj), solve_s=dt)
