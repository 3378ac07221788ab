"""Conformance of every installed QP backend against the cvxpy reference.

Tolerances (stated once, used everywhere):

* status: same class (usable / infeasible / invalid input) as the reference;
* solution: 1/2 (z - z_ref)' P (z - z_ref) <= SOL_TOL (1 + |f_ref|). For a strictly convex QP
  this is the natural distance: f(z) - f(z*) >= 1/2 ||z - z*||_P^2, so it is what an objective
  tolerance can certify. It pins the accelerations to ~3e-3 and, through eq20's tiny steering
  weight 1e-4, the steering angles only to ~1e-1 rad, which is the honest precision of an
  interior-point reference; active-set backends are checked much tighter against each other;
* objective: |f - f_ref| <= OBJ_TOL (1 + |f_ref|);
* KKT: primal violation <= 1e-6 (1 + max |h|) and the stationarity residual
  min_{lam >= 0} ||P z + q + A_act' lam|| over the near-active rows <= 1e-5 (1 + ||P z + q||).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from benchmarks.qp_log import load_fixture
from edsr.errors import UnknownName
from edsr.qp.problem import BACKENDS, QpProblem, QpResult, QpStatus, get_backend

SOL_TOL = 1e-5
OBJ_TOL = 1e-5
EXACT_TOL = 1e-9    # active-set backends against each other
ACTIVE_SET = ("quadprog", "daqp", "goldfarb_idnani")


def _installed() -> list[str]:
    names = []
    for name in BACKENDS:
        try:
            get_backend(name)
        except UnknownName:
            continue
        names.append(name)
    return names


INSTALLED = _installed()
FAST = [n for n in INSTALLED if n != "cvxpy"]


def status_class(s: QpStatus) -> str:
    if s.usable:
        return "usable"
    if s.infeasible:
        return "infeasible"
    if s is QpStatus.INVALID_INPUT:
        return "invalid"
    return "failed"


def kkt_residuals(p: QpProblem, r: QpResult) -> tuple[float, float]:
    """(primal violation, stationarity residual) of a usable result."""
    z = r.z
    n = p.n
    A = np.vstack([p.G, -np.eye(n)[np.isfinite(p.lb)], np.eye(n)[np.isfinite(p.ub)]])
    b = np.concatenate([p.h, -p.lb[np.isfinite(p.lb)], p.ub[np.isfinite(p.ub)]])
    slack = b - A @ z
    scale = 1.0 + np.abs(b).max(initial=0.0)
    viol = max(0.0, float(-slack.min(initial=0.0)))
    act = slack <= 1e-6 * scale
    grad = p.P @ z + p.q
    if act.any():
        _, res = nnls(A[act].T, -grad)
    else:
        res = float(np.linalg.norm(grad))
    return viol / scale, res / (1.0 + float(np.linalg.norm(grad)))


def check_against(p: QpProblem, r: QpResult, ref: QpResult, tol: float = SOL_TOL) -> None:
    if status_class(ref.status) == "failed":
        # The reference itself gave up (cvxpy's Clarabel at its tight tolerance hits its
        # iteration limit on a few random QPs): there is nothing to agree with, so a usable
        # answer must stand on its own KKT residuals.
        if r.status.usable:
            viol, stat = kkt_residuals(p, r)
            assert viol <= 1e-6 and stat <= 1e-5, (viol, stat)
        return
    assert status_class(r.status) == status_class(ref.status), (r.status, ref.status)
    if not ref.status.usable:
        assert np.all(np.isnan(r.z))
        return
    d = r.z[:8] - ref.z[:8]
    P8 = p.P[:8, :8]
    f_ref = float(0.5 * ref.z @ p.P @ ref.z + p.q @ ref.z)
    f = float(0.5 * r.z @ p.P @ r.z + p.q @ r.z)
    assert 0.5 * d @ P8 @ d <= tol * (1 + abs(f_ref)), (0.5 * d @ P8 @ d, f_ref)
    assert abs(f - f_ref) <= max(tol, OBJ_TOL) * (1 + abs(f_ref))
    viol, stat = kkt_residuals(p, r)
    assert viol <= 1e-6
    assert stat <= 1e-5


# --- named problems with a known optimum ---------------------------------------------------

def _named() -> dict[str, tuple[QpProblem, np.ndarray | None]]:
    inf = np.inf
    box = QpProblem(P=np.eye(1), q=np.array([-1.0]), G=np.zeros((0, 1)), h=np.zeros(0),
                    lb=np.array([-inf]), ub=np.array([0.5]))
    tri = QpProblem(P=np.diag([2.0, 2.0]), q=np.array([-2.0, -5.0]),
                    G=np.array([[1.0, 2.0], [-1.0, 2.0], [1.0, -2.0]]), h=np.array([6.0, 2.0, 2.0]),
                    lb=np.array([0.0, 0.0]), ub=np.array([inf, inf]))
    infeasible = QpProblem(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, 0.0], [-1.0, 0.0]]),
                           h=np.array([-1.0, -1.0]), lb=np.full(2, -inf), ub=np.full(2, inf))
    return {"box": (box, np.array([0.5])), "tri": (tri, np.array([1.4, 1.7])),
            "infeasible": (infeasible, None)}


@pytest.mark.parametrize("backend", INSTALLED)
@pytest.mark.parametrize("case", sorted(_named()))
def test_named_problems(backend: str, case: str) -> None:
    p, z_star = _named()[case]
    r = get_backend(backend).solve(p)
    if z_star is None:
        assert r.status.infeasible
        return
    assert r.status.usable
    np.testing.assert_allclose(r.z, z_star, atol=1e-6)
    viol, stat = kkt_residuals(p, r)
    assert viol <= 1e-8 and stat <= 1e-6


# --- ill-posed input: same status class everywhere -----------------------------------------

def _base() -> QpProblem:
    return _named()["tri"][0]


def _with(**kw: object) -> QpProblem:
    b = _base()
    d = {k: getattr(b, k).copy() for k in ("P", "q", "G", "h", "lb", "ub")}
    d.update(kw)  # type: ignore[arg-type]
    return QpProblem(**d)  # type: ignore[arg-type]


ILL_POSED = {
    "nan_in_G": (lambda: _with(G=np.array([[np.nan, 2.0], [-1.0, 2.0], [1.0, -2.0]])),
                 "invalid"),
    "inf_in_h": (lambda: _with(h=np.array([np.inf, 2.0, 2.0])), "invalid"),
    "nan_in_q": (lambda: _with(q=np.array([np.nan, 0.0])), "invalid"),
    "nan_bound": (lambda: _with(lb=np.array([np.nan, 0.0])), "invalid"),
    "empty_box": (lambda: _with(lb=np.array([1.0, 0.0]), ub=np.array([0.0, np.inf])),
                  "infeasible"),
    "empty_rows": (lambda: _with(G=np.array([[1.0, 1.0], [-1.0, -1.0], [1.0, -2.0]]),
                                 h=np.array([1.0, -2.0, 2.0])), "infeasible"),
}


@pytest.mark.parametrize("backend", INSTALLED)
@pytest.mark.parametrize("case", sorted(ILL_POSED))
def test_ill_posed_same_status_class(backend: str, case: str) -> None:
    make, expected = ILL_POSED[case]
    r = get_backend(backend).solve(make())
    assert status_class(r.status) == expected
    assert np.all(np.isnan(r.z))


# --- random QPs of the controller's shape (vertex-form eq20: 8 variables) ------------------

@st.composite
def controller_qps(draw: st.DrawFn) -> QpProblem:
    """Vertex-form eq20: diag P with eq20's weights (steering 1e-4), input box, random rows.

    Feasible by construction (the rows hold with slack at a point z0 inside the box) unless
    ``infeasible`` is drawn, which adds a row contradicting the box.
    """
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    m = draw(st.integers(1, 52))
    w = np.array([1.0, 1e-4, 1.0, 1e-4, 1.0, 1.0, 100.0, 1.0]) * rng.uniform(0.5, 2.0, 8)
    P = np.diag(2 * w)
    lb = np.array([-7.0, -np.pi / 4, -7.0, -np.pi / 4, -np.inf, -np.inf, -np.inf, -np.inf])
    ub = np.array([3.3, np.pi / 4, 3.3, np.pi / 4, np.inf, np.inf, np.inf, np.inf])
    G = rng.normal(size=(m, 8)) * rng.choice([0.0, 1.0], size=(m, 8), p=[0.3, 0.7])
    G[:, :4] *= 10.0 ** rng.uniform(-1, 2, size=(m, 1))
    z0 = np.concatenate([rng.uniform(lb[:4], ub[:4]), rng.normal(size=4) * 10])
    h = G @ z0 + rng.exponential(1.0, size=m)
    if draw(st.booleans()) and draw(st.booleans()):  # about 1 in 4: empty feasible set
        row = np.zeros(8)
        row[0] = -1.0
        G = np.vstack([G, row])
        h = np.append(h, -10.0)  # u_A >= 10 > u_max
    return QpProblem(P=P, q=rng.normal(size=8) * rng.uniform(0, 50), G=G, h=h, lb=lb, ub=ub)


@pytest.mark.skipif("cvxpy" not in INSTALLED, reason="the reference backend is not installed")
@settings(max_examples=40, deadline=None)
@given(p=controller_qps())
def test_random_controller_qps_agree_with_reference(p: QpProblem) -> None:
    ref = get_backend("cvxpy").solve(p)
    exact = [get_backend(b).solve(p) for b in FAST if b in ACTIVE_SET]
    for name in FAST:
        check_against(p, get_backend(name).solve(p), ref)
    for a, b in itertools.pairwise(exact):  # active set vs active set: exact
        assert status_class(a.status) == status_class(b.status)
        if a.status.usable:
            d = a.z - b.z
            assert 0.5 * d @ p.P @ d <= EXACT_TOL * (1 + abs(a.objective))


# --- QPs logged from real runs ---------------------------------------------------------------

LOGGED = load_fixture()
LOGGED_DIR = Path(__file__).resolve().parent


@pytest.mark.skipif("cvxpy" not in INSTALLED, reason="the reference backend is not installed")
@pytest.mark.parametrize("backend", FAST)
def test_logged_qps_agree_with_reference(backend: str) -> None:
    ref = get_backend("cvxpy")
    be = get_backend(backend)
    classes = set()
    for p in LOGGED:
        r_ref = ref.solve(p)
        classes.add(status_class(r_ref.status))
        check_against(p, be.solve(p), r_ref)
    assert classes == {"usable", "infeasible"}  # the fixture exercises both


def test_fixture_has_the_controller_shape() -> None:
    assert len(LOGGED) >= 100
    assert all(p.n == 8 and p.G.shape[1] == 8 for p in LOGGED)


# --- a known solver defect, kept visible --------------------------------------------------

KNOWN_HARD = load_fixture(LOGGED_DIR / "daqp_false_infeasible.npz")[0]


@pytest.mark.parametrize("backend", [
    pytest.param(b, marks=pytest.mark.xfail(strict=True, reason="daqp 0.11 reports this "
                                            "feasible QP (paper, edsr, seed 8, k=3) infeasible"))
    if b == "daqp" else b for b in FAST])
def test_logged_near_degenerate_qp(backend: str) -> None:
    """The QP on which daqp wrongly says 'infeasible' (why quadprog is the default)."""
    if "cvxpy" not in INSTALLED:
        pytest.skip("the reference backend is not installed")
    check_against(KNOWN_HARD, get_backend(backend).solve(KNOWN_HARD),
                  get_backend("cvxpy").solve(KNOWN_HARD))
