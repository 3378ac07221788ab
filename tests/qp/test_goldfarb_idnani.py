"""The compiled Goldfarb-Idnani solver on its own: degenerate inputs, dense P, the factor.

Its agreement with cvxpy on random and logged controller QPs is in test_conformance.py; here
the cases an active-set method can get wrong: repeated and dependent rows, fixed variables
(lb = ub), constraints added and dropped many times, rows with a zero normal, and a dense P.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edsr.qp.goldfarb_idnani import GI_NOT_PD, GI_OPTIMAL, GoldfarbIdnaniBackend, gi_factor
from edsr.qp.problem import QpProblem, QpResult, QpStatus, get_backend

from .test_conformance import kkt_residuals

INF = np.inf


def _qp(P: np.ndarray, q: np.ndarray, G: np.ndarray, h: np.ndarray,
        lb: np.ndarray | None = None, ub: np.ndarray | None = None) -> QpProblem:
    n = q.shape[0]
    return QpProblem(P=P, q=q, G=G.reshape(-1, n), h=h,
                     lb=np.full(n, -INF) if lb is None else lb,
                     ub=np.full(n, INF) if ub is None else ub)


def _solve(p: QpProblem) -> QpResult:
    return GoldfarbIdnaniBackend().solve(p)


def test_factor_inverts_P() -> None:
    rng = np.random.default_rng(0)
    A = rng.normal(size=(6, 6))
    P = A @ A.T + 6 * np.eye(6)
    q = rng.normal(size=6)
    J0, z0 = np.empty((6, 6)), np.empty(6)
    assert gi_factor(P, q, J0, z0) == GI_OPTIMAL
    np.testing.assert_allclose(J0 @ J0.T, np.linalg.inv(P), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(z0, -np.linalg.solve(P, q), rtol=1e-12)


def test_not_positive_definite_is_a_numerical_error() -> None:
    P = np.diag([1.0, 0.0])
    J0, z0 = np.empty((2, 2)), np.empty(2)
    assert gi_factor(P, np.zeros(2), J0, z0) == GI_NOT_PD
    r = _solve(_qp(P, np.zeros(2), np.zeros((0, 2)), np.zeros(0)))
    assert r.status is QpStatus.NUMERICAL_ERROR and np.isnan(r.z).all()


def test_repeated_rows_and_fixed_variable() -> None:
    # min (z0 - 3)^2 + (z1 - 3)^2, z0 + z1 <= 2 written three times, z1 fixed at 0.5
    row = np.array([1.0, 1.0])
    p = _qp(2 * np.eye(2), np.array([-6.0, -6.0]), np.vstack([row, row, 2 * row]),
            np.array([2.0, 2.0, 4.0]), lb=np.array([-INF, 0.5]), ub=np.array([INF, 0.5]))
    r = _solve(p)
    assert r.status is QpStatus.OPTIMAL
    np.testing.assert_allclose(r.z, [1.5, 0.5], atol=1e-12)


def test_zero_normal_row() -> None:
    P, q = np.eye(2), np.zeros(2)
    inert = _qp(P, q, np.zeros((1, 2)), np.array([1.0]))          # 0 <= 1: no constraint
    assert _solve(inert).status is QpStatus.OPTIMAL
    impossible = _qp(P, q, np.zeros((1, 2)), np.array([-1.0]))    # 0 <= -1
    assert _solve(impossible).status is QpStatus.INFEASIBLE


def test_dependent_rows_then_infeasible() -> None:
    # z0 >= 1 and z0 <= 0 (as rows, not bounds): the second is dependent and contradicts
    p = _qp(np.eye(2), np.zeros(2), np.array([[-1.0, 0.0], [1.0, 0.0]]), np.array([-1.0, 0.0]))
    assert _solve(p).status is QpStatus.INFEASIBLE


def test_many_adds_and_drops() -> None:
    """A polygon approximating a disc, target far outside: the active set changes a lot."""
    k = 64
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    G = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    p = _qp(np.eye(2), -np.array([30.0, 7.0]), G, np.ones(k))
    r = _solve(p)
    assert r.status is QpStatus.OPTIMAL
    viol, stat = kkt_residuals(p, r)
    assert viol <= 1e-12 and stat <= 1e-10


@st.composite
def dense_qps(draw: st.DrawFn) -> QpProblem:
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, 8))
    m = draw(st.integers(0, 40))
    A = rng.normal(size=(n, n))
    P = A @ A.T + 10.0 ** rng.uniform(-3, 1) * np.eye(n)
    G = rng.normal(size=(m, n))
    z0 = rng.normal(size=n)
    tight = rng.random(m) < 0.5
    # tight rows all face away from a direction w, so that z0 - t w is strictly inside: the
    # feasible set has an interior (rows tight from opposite sides would leave only z0, which
    # rounding may or may not keep)
    w = rng.normal(size=n)
    G[tight] *= np.sign(G[tight] @ w)[:, None] + (G[tight] @ w == 0)[:, None]
    h = G @ z0 + np.where(tight, 0.0, rng.exponential(1.0, size=m))
    lb = np.where(rng.random(n) < 0.5, z0 - rng.exponential(1.0, n), -INF)
    ub = np.where(rng.random(n) < 0.5, z0 + rng.exponential(1.0, n), INF)
    return QpProblem(P=P, q=rng.normal(size=n) * 10, G=G, h=h, lb=lb, ub=ub)


@settings(max_examples=60, deadline=None)
@given(p=dense_qps())
def test_dense_qps_agree_with_quadprog(p: QpProblem) -> None:
    """Feasible with an interior by construction, often degenerate (rows tight at z0): same
    vertex as quadprog, the same algorithm in independent code."""
    pytest.importorskip("quadprog")
    r = _solve(p)
    assert r.status is QpStatus.OPTIMAL, r.status
    viol, stat = kkt_residuals(p, r)
    assert viol <= 1e-9 and stat <= 1e-7
    if not p.G.shape[0] and not np.isfinite(np.concatenate([p.lb, p.ub])).any():
        # unconstrained (quadprog refuses a problem without constraints)
        np.testing.assert_allclose(r.z, -np.linalg.solve(p.P, p.q), rtol=1e-9, atol=1e-9)
        return
    ref = get_backend("quadprog").solve(p)
    if ref.status.usable:
        d = r.z - ref.z
        assert 0.5 * d @ p.P @ d <= 1e-9 * (1 + abs(ref.objective))


def test_iteration_limit_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    """The limit path, run as plain Python (the compiled kernel freezes MAX_ITER_FACTOR)."""
    from edsr.qp import goldfarb_idnani as gi

    k = 64
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    G = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    P, q, h = np.eye(2), -np.array([30.0, 7.0]), np.ones(k)
    J0, z0 = np.empty((2, 2)), np.empty(2)
    gi.gi_factor(P, q, J0, z0)
    lb, ub = np.full(2, -np.inf), np.full(2, np.inf)
    work, active, aux = gi.gi_workspace(2, k)
    z = np.empty(2)
    core = getattr(gi.gi_solve, "py_func", gi.gi_solve)
    assert core(J0, z0, G, h, lb, ub, z, work, active, aux) == gi.GI_OPTIMAL
    monkeypatch.setattr(gi, "MAX_ITER_FACTOR", 0)   # max_iter = n = 2: fewer than needed
    assert core(J0, z0, G, h, lb, ub, z, work, active, aux) == gi.GI_MAX_ITER
    assert gi.STATUS_MAP[gi.GI_MAX_ITER] is QpStatus.MAX_ITER
