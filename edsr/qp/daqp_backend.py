"""QP backend calling DAQP, a dual active-set solver for small dense QPs (optional extra ``fast``).

An active-set method ends on an exact vertex of the working set, so on eq20's tiny problems
(8 variables, ~50 rows) it is both faster and more accurate than an interior-point method:
the steering variables, whose weight ``qp.steer_weight`` is 1e-4, come out to ~1e-9 instead of
to the interior-point gap tolerance. DAQP wants a positive definite Hessian; for a semidefinite
one (a QP from outside eq20) it switches on its proximal-point iteration (``eps_prox < 0``:
automatic).

Example
-------
>>> import numpy as np
>>> from edsr.qp.problem import QpProblem
>>> p = QpProblem(P=np.eye(1), q=np.array([-1.0]), G=np.zeros((0, 1)), h=np.zeros(0),
...               lb=np.array([-np.inf]), ub=np.array([0.5]))
>>> r = DaqpBackend().solve(p)
>>> r.status.value, float(r.z[0])
('optimal', 0.5)
"""

from __future__ import annotations

import time

import numpy as np

from .problem import QpProblem, QpResult, QpStatus, failed

#: DAQP exit flags (``daqp/include/constants.h``) -> QpStatus.
STATUS_MAP = {
    2: QpStatus.OPTIMAL_INACCURATE,   # EXIT_SOFT_OPTIMAL: only soft constraints relaxed
    1: QpStatus.OPTIMAL,              # EXIT_OPTIMAL
    -1: QpStatus.INFEASIBLE,          # EXIT_INFEASIBLE
    -2: QpStatus.NUMERICAL_ERROR,     # EXIT_CYCLE
    -3: QpStatus.UNBOUNDED,           # EXIT_UNBOUNDED
    -4: QpStatus.MAX_ITER,            # EXIT_ITERLIMIT
    -5: QpStatus.NUMERICAL_ERROR,     # EXIT_NONCONVEX (P not positive semidefinite)
    -6: QpStatus.NUMERICAL_ERROR,     # EXIT_OVERDETERMINED_INITIAL
    -7: QpStatus.MAX_ITER,            # EXIT_TIMELIMIT (newer daqp; a limit, not a failure)
    -8: QpStatus.NUMERICAL_ERROR,     # EXIT_UNSUPPORTED (newer daqp)
}

#: DAQP reads bounds at or beyond this magnitude as infinite.
DAQP_INF = 1e30


class DaqpBackend:
    """DAQP through its Python API; statuses mapped by :data:`STATUS_MAP`.

    Every solve starts from an empty working set (no warm start), so that a solve depends on
    its problem only and a run is bit-identical whatever ran before it in the process.
    """

    name = "daqp"

    def __init__(self) -> None:
        import daqp

        self._daqp = daqp
        self._sense: dict[int, np.ndarray] = {}

    def solve(self, problem: QpProblem) -> QpResult:
        if not problem.is_finite():
            return failed(QpStatus.INVALID_INPUT, problem.n)
        n, m = problem.n, problem.G.shape[0]
        sense = self._sense.get(n + m)
        if sense is None:
            sense = self._sense.setdefault(n + m, np.zeros(n + m, dtype=np.int32))
        bu = np.empty(n + m)
        bl = np.empty(n + m)
        np.clip(problem.ub, -DAQP_INF, DAQP_INF, out=bu[:n])
        np.clip(problem.lb, -DAQP_INF, DAQP_INF, out=bl[:n])
        bu[n:] = problem.h
        bl[n:] = -DAQP_INF
        H = np.ascontiguousarray(problem.P, dtype=float)
        A = np.ascontiguousarray(problem.G, dtype=float).reshape(m, n)
        t0 = time.perf_counter()
        x, fval, flag, info = self._daqp.solve(H, np.ascontiguousarray(problem.q, dtype=float),
                                               A, bu, bl, sense, eps_prox=-1)
        dt = time.perf_counter() - t0
        status = STATUS_MAP.get(int(flag), QpStatus.NUMERICAL_ERROR)
        if not status.usable:
            return failed(status, n, dt)
        z = np.array(x, dtype=float)
        return QpResult(status=status, z=z, objective=float(fval), solve_s=dt,
                        iterations=int(info.get("iterations", 0)))
