"""Every native status of every backend maps to the QpStatus its solver documents.

The statuses real problems rarely reach (an iteration limit, a soft-constraint optimum, an
almost-infeasible interior point) are driven through each backend's post-processing with its
native call stubbed, so that a wrong entry in a ``STATUS_MAP`` (an iteration limit called
optimal) is caught although no test problem ends there. Sources of the native statuses:
daqp ``include/constants.h`` (DAQP_EXIT_*), quadprog ``quadprog.pyx`` (ierr 1 and 2 raise
ValueError), ``clarabel.SolverStatus`` and ``cvxpy.settings`` (read from the installed module).
"""

from __future__ import annotations

import importlib.util
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from edsr.qp.problem import QpProblem, QpStatus, get_backend

from .test_conformance import _named

S = QpStatus
TRI = _named()["tri"][0]


def _has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def _check(status: QpStatus, r: Any, z_native: np.ndarray) -> None:
    assert r.status is status
    if status.usable:
        np.testing.assert_array_equal(r.z, z_native)
    else:
        assert np.isnan(r.z).all()


#: DAQP_EXIT_* of daqp's include/constants.h -> what each means for eq20.
DAQP_FLAGS = {
    2: S.OPTIMAL_INACCURATE,  # SOFT_OPTIMAL (no row is soft here; checked_solve checks z)
    1: S.OPTIMAL,
    -1: S.INFEASIBLE,
    -2: S.NUMERICAL_ERROR,    # CYCLE
    -3: S.UNBOUNDED,
    -4: S.MAX_ITER,           # ITERLIMIT
    -5: S.NUMERICAL_ERROR,    # NONCONVEX
    -6: S.NUMERICAL_ERROR,    # OVERDETERMINED_INITIAL
    -7: S.MAX_ITER,           # TIMELIMIT
    -8: S.NUMERICAL_ERROR,    # UNSUPPORTED
    99: S.NUMERICAL_ERROR,    # a flag this table does not know
}


@pytest.mark.skipif(not _has("daqp"), reason="daqp is not installed")
@pytest.mark.parametrize("flag", sorted(DAQP_FLAGS))
def test_daqp_exit_flags(monkeypatch: pytest.MonkeyPatch, flag: int) -> None:
    from edsr.qp.daqp_backend import STATUS_MAP, DaqpBackend

    be = DaqpBackend()
    z = np.array([1.25, 1.5])
    monkeypatch.setattr(be, "_daqp", SimpleNamespace(
        solve=lambda *a, **k: (z, -1.0, flag, {"iterations": 3})))
    _check(DAQP_FLAGS[flag], be.solve(TRI), z)
    assert set(STATUS_MAP) <= set(DAQP_FLAGS)


QUADPROG_ERRORS = {
    "constraints are inconsistent, no solution": S.INFEASIBLE,   # ierr 1
    "matrix G is not positive definite": S.NUMERICAL_ERROR,      # ierr 2
    "G and a must have the same dimension.": S.NUMERICAL_ERROR,  # any other ValueError
}


@pytest.mark.skipif(not _has("quadprog"), reason="quadprog is not installed")
@pytest.mark.parametrize("message", sorted(QUADPROG_ERRORS))
def test_quadprog_errors(monkeypatch: pytest.MonkeyPatch, message: str) -> None:
    from edsr.qp.quadprog_backend import QuadprogBackend

    be = QuadprogBackend()

    def raising(*a: object) -> None:
        raise ValueError(message)

    monkeypatch.setattr(be, "_solve_qp", raising)
    _check(QUADPROG_ERRORS[message], be.solve(TRI), np.zeros(2))


#: clarabel.SolverStatus member -> QpStatus.
CLARABEL = {
    "Solved": S.OPTIMAL, "AlmostSolved": S.OPTIMAL_INACCURATE,
    "PrimalInfeasible": S.INFEASIBLE, "AlmostPrimalInfeasible": S.INFEASIBLE_INACCURATE,
    "DualInfeasible": S.UNBOUNDED, "AlmostDualInfeasible": S.UNBOUNDED,
    "MaxIterations": S.MAX_ITER, "MaxTime": S.MAX_ITER,
    "NumericalError": S.NUMERICAL_ERROR, "InsufficientProgress": S.NUMERICAL_ERROR,
    "CallbackTerminated": S.NUMERICAL_ERROR, "Unsolved": S.NUMERICAL_ERROR,
}


@pytest.mark.skipif(not _has("clarabel"), reason="clarabel is not installed")
def test_clarabel_knows_every_installed_status() -> None:
    import clarabel

    installed = {m for m in dir(clarabel.SolverStatus) if not m.startswith("_")}
    assert installed <= set(CLARABEL), installed - set(CLARABEL)


@pytest.mark.skipif(not _has("clarabel"), reason="clarabel is not installed")
@pytest.mark.parametrize("native", sorted(CLARABEL))
def test_clarabel_statuses(native: str) -> None:
    import clarabel

    from edsr.qp.clarabel_backend import ClarabelBackend

    be = ClarabelBackend()
    z = np.array([1.25, 1.5])
    sol = SimpleNamespace(status=getattr(clarabel.SolverStatus, native), x=z, obj_val=-1.0,
                          iterations=3)
    be.thread_solvers()[(2, 5, np.isfinite(TRI.lb).tobytes(), np.isfinite(TRI.ub).tobytes())] = \
        SimpleNamespace(update=lambda **k: None, solve=lambda: sol)
    _check(CLARABEL[native], be.solve(TRI), z)


@pytest.mark.skipif(not _has("cvxpy"), reason="cvxpy is not installed")
def test_cvxpy_map_names_every_cvxpy_status() -> None:
    import cvxpy.settings as s

    from edsr.qp.cvxpy_backend import STATUS_MAP

    statuses = {*s.SOLUTION_PRESENT, *s.INF_OR_UNB, *s.ERROR}
    assert statuses <= set(STATUS_MAP), statuses - set(STATUS_MAP)
    for st in statuses:   # cvxpy's own classes
        assert STATUS_MAP[st].usable == (st in (s.OPTIMAL, s.OPTIMAL_INACCURATE))
        if st in (s.INFEASIBLE, s.INFEASIBLE_INACCURATE):
            assert STATUS_MAP[st].infeasible


def test_goldfarb_idnani_codes() -> None:
    from edsr.qp import goldfarb_idnani as gi

    assert gi.STATUS_MAP == {gi.GI_OPTIMAL: S.OPTIMAL, gi.GI_INFEASIBLE: S.INFEASIBLE,
                             gi.GI_MAX_ITER: S.MAX_ITER, gi.GI_NOT_PD: S.NUMERICAL_ERROR}


def test_every_registered_backend_solves_tri_or_is_missing() -> None:
    """A sanity anchor for the stubs above: the real solvers still say optimal on TRI."""
    from edsr.errors import UnknownName
    from edsr.qp.problem import BACKENDS

    for name in BACKENDS:
        try:
            be = get_backend(name)
        except UnknownName:
            continue
        p = QpProblem(P=TRI.P, q=TRI.q, G=TRI.G, h=TRI.h, lb=TRI.lb, ub=TRI.ub)
        assert be.solve(p).status is S.OPTIMAL, name
