"""QP data, solver statuses and the backend interface shared by every QP backend.

A problem is  min 1/2 z'Pz + q'z  s.t.  G z <= h,  lb <= z <= ub  (bounds may be +-inf).
A backend is any object with ``name`` and ``solve(problem) -> QpResult``; backends are listed
as import-path strings in :data:`BACKENDS` and loaded only when asked for.

Example
-------
>>> import numpy as np
>>> p = QpProblem(P=np.eye(1), q=np.array([-1.0]), G=np.zeros((0, 1)), h=np.zeros(0),
...               lb=np.array([-np.inf]), ub=np.array([0.5]))
>>> get_backend("clarabel").solve(p).status
<QpStatus.OPTIMAL: 'optimal'>
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import UnknownName
from ..plugins import load_object


class QpStatus(enum.Enum):
    """Outcome of one QP solve; ``usable`` ones give a solution the controller may apply."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    INFEASIBLE_INACCURATE = "infeasible_inaccurate"
    UNBOUNDED = "unbounded"
    MAX_ITER = "max_iter"
    NUMERICAL_ERROR = "numerical_error"
    INVALID_INPUT = "invalid_input"
    # verdicts an independent check contradicted (edsr.qp.checks; appended last: the fast
    # loop records a status by its index in this enum)
    MISREPORTED_INFEASIBLE = "misreported_infeasible"
    MISREPORTED_OPTIMAL = "misreported_optimal"

    @property
    def usable(self) -> bool:
        return self in (QpStatus.OPTIMAL, QpStatus.OPTIMAL_INACCURATE)

    @property
    def infeasible(self) -> bool:
        return self in (QpStatus.INFEASIBLE, QpStatus.INFEASIBLE_INACCURATE)

    @property
    def misreported(self) -> bool:
        """The backend's verdict was contradicted by an independent check (edsr.qp.checks)."""
        return self in (QpStatus.MISREPORTED_INFEASIBLE, QpStatus.MISREPORTED_OPTIMAL)

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    QpStatus.OPTIMAL: "solved to tolerance",
    QpStatus.OPTIMAL_INACCURATE: "solved to reduced accuracy; the solution is applied",
    QpStatus.INFEASIBLE: "no input satisfies every CBF row; see [qp] on_infeasible for the "
                         "fallback, or relax the robust set (trigger s, w, nu)",
    QpStatus.INFEASIBLE_INACCURATE: "probably infeasible (reduced accuracy); treated as "
                                    "infeasible",
    QpStatus.UNBOUNDED: "the QP is unbounded: a weight in [qp] is zero where it must not be",
    QpStatus.MAX_ITER: "the solver hit its iteration limit; the problem is likely "
                       "ill-conditioned (huge barrier gradients near v = 0)",
    QpStatus.NUMERICAL_ERROR: "the solver failed numerically; check the state for huge values",
    QpStatus.INVALID_INPUT: "the QP data contain NaN or inf (the state has diverged, or with "
                            "cbf.robust_min='interval' a speed's interval reaches 0 and eq4's "
                            "enclosure is unbounded)",
    QpStatus.MISREPORTED_INFEASIBLE: "the solver said infeasible, but a point satisfying every "
                                     "row exactly (rational arithmetic) exists: a solver "
                                     "defect; pick another [qp] backend",
    QpStatus.MISREPORTED_OPTIMAL: "the solver said optimal, but its solution violates a row "
                                  "or bound beyond edsr.qp.checks.PRIMAL_TOL: a solver "
                                  "defect; pick another [qp] backend",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class QpProblem:
    """Dense QP data; P symmetric positive semidefinite."""

    P: np.ndarray
    q: np.ndarray
    G: np.ndarray
    h: np.ndarray
    lb: np.ndarray
    ub: np.ndarray

    @property
    def n(self) -> int:
        return self.q.shape[0]

    def is_finite(self) -> bool:
        """No NaN anywhere and no inf outside the bounds."""
        # ndarray methods, not np.all(...): this runs before every solve of a campaign.
        return bool(np.isfinite(self.P).all() and np.isfinite(self.q).all()
                    and np.isfinite(self.G).all() and np.isfinite(self.h).all()
                    and not np.isnan(self.lb).any() and not np.isnan(self.ub).any())


@dataclass(frozen=True, slots=True, kw_only=True)
class QpResult:
    """A solve's status, solution (NaN when not usable), objective and wall time."""

    status: QpStatus
    z: np.ndarray
    objective: float
    solve_s: float
    iterations: int = 0


class QpBackend(Protocol):
    name: str

    def solve(self, problem: QpProblem) -> QpResult: ...


#: Registered backends, loaded lazily: name -> "module:Class".
BACKENDS: dict[str, str] = {
    "clarabel": "edsr.qp.clarabel_backend:ClarabelBackend",
    "cvxpy": "edsr.qp.cvxpy_backend:CvxpyBackend",
    "daqp": "edsr.qp.daqp_backend:DaqpBackend",
    "goldfarb_idnani": "edsr.qp.goldfarb_idnani:GoldfarbIdnaniBackend",
    "quadprog": "edsr.qp.quadprog_backend:QuadprogBackend",
}

_CACHE: dict[str, QpBackend] = {}


def get_backend(name: str) -> QpBackend:
    """The backend registered under ``name`` (created once per process)."""
    if name not in _CACHE:
        if name not in BACKENDS:
            raise UnknownName(
                f"unknown QP backend {name!r}; set [qp] backend to one of {', '.join(BACKENDS)}"
            )
        try:
            _CACHE[name] = load_object(BACKENDS[name])()
        except ImportError as exc:
            raise UnknownName(
                f"QP backend {name!r} needs a module that is not installed ({exc.name}); "
                f"install it or pick another backend"
            ) from None
    return _CACHE[name]


def failed(status: QpStatus, n: int, solve_s: float = 0.0) -> QpResult:
    """A result carrying no solution."""
    return QpResult(status=status, z=np.full(n, np.nan), objective=np.nan, solve_s=solve_s)
