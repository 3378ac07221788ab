"""Farkas certificates of infeasible QPs (:func:`edsr.qp.checks.certify_infeasible`).

A certificate is a proof: it must never be given for a feasible problem (negative controls:
random feasible QPs, thin sets, the daqp misreports), and it is given for the QPs that
really are infeasible (positive controls: a row against the box, two rows against each
other, the paper's eq20 at 0.05 s and every infeasible QP of a 15 s ``hold`` run).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from scipy.optimize import linprog

from edsr.qp import checks
from edsr.qp.checks import certify_infeasible, refute_infeasible, wrongly_infeasible
from edsr.qp.problem import QpProblem

from .test_conformance import ILL_POSED, _named, controller_qps
from .test_verdicts import DAQP_MISREPORTS, _slab


def _highs_infeasible(p: QpProblem) -> bool:
    res = linprog(np.zeros(p.n), A_ub=p.G, b_ub=p.h, bounds=list(zip(p.lb, p.ub, strict=True)),
                  method="highs")
    return bool(res.status == 2)


def _proves(p: QpProblem, y: np.ndarray) -> bool:
    """The certificate's inequality in rational arithmetic (the exact path, whatever path
    certify_infeasible took)."""
    return bool((y >= 0).all() and checks._farkas_exact(p.G, p.h, y, p.lb, p.ub))


def test_an_infeasible_row_against_the_box_is_certified() -> None:
    p, _ = _named()["infeasible"]
    y = certify_infeasible(p)
    assert y is not None and _proves(p, y)
    p = ILL_POSED["empty_rows"][0]()
    y = certify_infeasible(p)
    assert y is not None and _proves(p, y)


def test_thin_sets_are_not_certified() -> None:
    """A slab of width 0 and one of width 1e-12 the other way round: the first is feasible
    (z = 0.3 exactly: lower == rhs, not >), the second is empty by 1e-12 and certified."""
    assert certify_infeasible(_slab(0.3, 0.3)) is None
    assert certify_infeasible(_slab(0.3, 0.3 + 1e-15)) is None
    y = certify_infeasible(_slab(0.3 + 1e-12, 0.3))
    assert y is not None and _proves(_slab(0.3 + 1e-12, 0.3), y)


def test_feasible_misreports_are_not_certified() -> None:
    for p in DAQP_MISREPORTS:
        assert certify_infeasible(p) is None
        assert wrongly_infeasible(p)


@settings(max_examples=150, deadline=None)
@given(p=controller_qps())
def test_a_certificate_is_given_only_for_infeasible_qps(p: QpProblem) -> None:
    """Random vertex-form eq20s, about 1 in 4 infeasible: every certified one is infeasible
    by HiGHS and cannot be refuted; an uncertified one is left to the phase-1 LP, which
    refutes exactly the feasible ones (an infeasible QP whose NNLS multipliers miss a free
    column by an ulp is not certified: slower, never wrong)."""
    y = certify_infeasible(p)
    if y is not None:
        assert _proves(p, y)
        assert _highs_infeasible(p)
        assert refute_infeasible(p) is None
    else:
        assert wrongly_infeasible(p) == (not _highs_infeasible(p))



def test_every_infeasible_qp_of_a_hold_run_is_certified(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """The paper scenario with ``qp.on_infeasible = hold`` for 15 s: 230 in-loop infeasible
    verdicts, each certified from scratch (NNLS multipliers, not the solver's), each
    certificate exact."""
    seen = _hold_run_problems(monkeypatch)
    assert len(seen) > 100
    for p in seen:
        y = certify_infeasible(p)
        assert y is not None and _proves(p, y)


def test_the_float_path_agrees_with_the_exact_one() -> None:
    """The float path (a gap of FARKAS_GAP over rounding bounds) certifies nothing that the
    exact check rejects: with the float path disabled the same problems are certified."""
    problems = [_named()["infeasible"][0], ILL_POSED["empty_rows"][0](),
                _slab(0.3 + 1e-12, 0.3), _slab(1.0, 0.0)]
    fast = [certify_infeasible(p) is not None for p in problems]
    gap = checks.FARKAS_GAP
    try:
        checks.FARKAS_GAP = np.inf
        exact = [certify_infeasible(p) is not None for p in problems]
    finally:
        checks.FARKAS_GAP = gap
    assert fast == exact == [True] * 4


def test_the_exact_check_rejects_a_combination_that_only_touches() -> None:
    """The inequality must be strict: on the slab 0.3 <= z <= 0.3 (feasible at z = 0.3) the
    multipliers (1, 1) give 0 z <= 0, which every z satisfies; and a free column left with a
    non-zero coefficient (multipliers (1, 0.5)) proves nothing."""
    p = _slab(0.3, 0.3)
    assert not checks._farkas_exact(p.G, p.h, np.array([1.0, 1.0]), p.lb, p.ub)
    assert not checks._farkas_exact(p.G, p.h, np.array([1.0, 0.5]), p.lb, p.ub)
    q = _slab(0.3 + 2.0 ** -50, 0.3)     # empty by one ulp: (1, 1) gives 0 z <= -ulp
    assert checks._farkas_exact(q.G, q.h, np.array([1.0, 1.0]), q.lb, q.ub)


def test_a_coefficient_lost_to_underflow_is_not_taken_for_zero() -> None:
    """z1 + 2^-1074 z2 <= -3 with z1 >= 0 and z2 free is feasible (z = (0, -2^1076) in
    rationals: -4 <= -3). The NNLS multiplier 1/3 makes the float product (1/3) 2^-1074
    round to 0 and its rounding bound gamma * that underflow to 0 too: the float path must
    not read that column as exactly cancelled (a min of 0 over a free column), since the true
    coefficient 2^-1074 / 3 leaves it unbounded below."""
    from fractions import Fraction

    tiny = 2.0 ** -1074
    p = QpProblem(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, tiny]]), h=np.array([-3.0]),
                  lb=np.array([0.0, -np.inf]), ub=np.array([np.inf, np.inf]))
    z = (Fraction(0), Fraction(-(2 ** 1076)))
    assert z[0] + Fraction(tiny) * z[1] <= -3 and z[0] >= 0    # feasible, exactly
    assert certify_infeasible(p) is None


def _hold_run_problems(monkeypatch: pytest.MonkeyPatch) -> list[QpProblem]:
    """The eq20 QPs of the 15 s hold run whose in-loop verdict was infeasible (every one
    handed to Python: PROVE_IN_LOOP off)."""
    from edsr import fast_loop
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    seen: list[QpProblem] = []
    with monkeypatch.context() as mp:
        mp.setattr(fast_loop, "PROVE_IN_LOOP", False)
        mp.setattr(fast_loop, "wrongly_infeasible", lambda p: seen.append(p) or False)
        simulate(load_scenario("paper", ["qp.on_infeasible=hold",
                                         "sim.stop_on_completion=false"]), "edsr")
    return seen


def test_the_solvers_own_farkas_rows_are_exact_certificates(monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    """What the fast kernel proves in its loop: goldfarb_idnani's infeasible exit leaves a
    Farkas combination (gi_farkas_rows) that passes the float check (farkas_float) on every
    infeasible QP of the hold run, and each is an exact certificate too (_farkas_exact)."""
    from edsr.qp.goldfarb_idnani import gi_factor, gi_farkas_rows, gi_solve, gi_workspace

    problems = _hold_run_problems(monkeypatch)
    assert len(problems) > 100
    for p in problems:
        J0, z0 = np.empty((p.n, p.n)), np.empty(p.n)
        assert gi_factor(p.P, p.q, J0, z0) == 0
        work, active, aux = gi_workspace(p.n, p.G.shape[0])
        G, h = np.ascontiguousarray(p.G), np.ascontiguousarray(p.h)
        assert gi_solve(J0, z0, G, h, p.lb, p.ub, np.empty(p.n), work, active, aux) == 1
        y = np.empty(p.G.shape[0])
        gi_farkas_rows(p.G.shape[0], work, active, aux, y)
        assert checks.farkas_float(G, h, y, p.lb, p.ub, checks.FARKAS_GAP)
        assert _proves(p, y)


@pytest.mark.parametrize("extra", [("qp.on_infeasible=hold",),
                                   ("qp.on_infeasible=backup",
                                    "vehicles.U=[56.0, 4.0, 0.0, 15.0]"),
                                   ("qp.on_infeasible=backup",
                                    "vehicles.B=[20.0, 0.0, -1.2, 25.0]")],
                         ids=["hold", "soft_pairs", "held"])
def test_in_loop_proofs_give_the_statuses_python_gives(monkeypatch: pytest.MonkeyPatch,
                                                       extra: tuple[str, ...]) -> None:
    """The loop proving its infeasible verdicts itself changes nothing but where the check
    runs: the same statuses, backup labels and states as with every verdict checked by
    Python; on the hold run the loop proves all of them (Python is asked about none)."""
    from edsr import fast_loop
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    sc = load_scenario("paper", ["sim.t_final_s=1.0", "sim.stop_on_completion=false", *extra])
    asked: list[QpProblem] = []
    real = fast_loop.wrongly_infeasible
    monkeypatch.setattr(fast_loop, "wrongly_infeasible", lambda p: asked.append(p) or real(p))
    proved = simulate(sc, "edsr")
    n_proved = len(asked)
    monkeypatch.setattr(fast_loop, "PROVE_IN_LOOP", False)
    python = simulate(sc, "edsr")
    assert proved.qp_status == python.qp_status and proved.qp_backup == python.qp_backup
    np.testing.assert_array_equal(proved.x, python.x)
    assert len(asked) - n_proved > n_proved    # Python checked more with the loop's off
    if extra == ("qp.on_infeasible=hold",):
        assert n_proved == 0


def _loop_solver(p: QpProblem) -> tuple[object, object]:
    """The fast kernel's in-loop solver bundle and verdict log for ``p``."""
    from edsr import fast_loop
    from edsr.qp.goldfarb_idnani import gi_factor, gi_workspace

    J0, z0 = np.empty((p.n, p.n)), np.empty(p.n)
    assert gi_factor(p.P, p.q, J0, z0) == 0
    gi = fast_loop.Solver(J0, z0, *gi_workspace(p.n, p.G.shape[0]), np.empty(p.n),
                          np.ascontiguousarray(p.lb), np.ascontiguousarray(p.ub))
    m = p.G.shape[0]
    log = fast_loop.VerdictLog(np.zeros(2, dtype=np.int64), np.zeros((2, 3), dtype=np.int64),
                               np.zeros((1, m, p.n)), np.zeros((1, m)),
                               np.zeros(1, dtype=np.int64), np.zeros(m),
                               np.ones(1, dtype=np.int64))
    return gi, log


@pytest.mark.parametrize("case", ["infeasible", "feasible"])
def test_the_loop_proves_only_what_is_infeasible(case: str) -> None:
    """_proved_in_loop marks PROVED an infeasible verdict on an infeasible QP (two rows
    against each other, solved by the in-loop solver), and never one on a feasible QP, even
    when handed the status 'infeasible' (a misreport) with whatever the solver's workspace
    then holds: the proof is the check, not the status. (Two rows cancelling on a free
    column, ``_named()["infeasible"]``, are proved by Python's exact check, not the loop's
    float one.)"""
    from edsr import fast_loop

    # u >= 10 against u <= 3.3, the shape of eq20's rows against its input box
    p = QpProblem(P=np.eye(2), q=np.zeros(2), G=np.array([[-1.0, 0.0], [0.0, 1.0]]),
                  h=np.array([-10.0 if case == "infeasible" else -1.0, 5.0]),
                  lb=np.array([-7.0, -np.inf]), ub=np.array([3.3, np.inf]))
    gi, log = _loop_solver(p)
    G, h = np.ascontiguousarray(p.G), np.ascontiguousarray(p.h)
    st = fast_loop._gi_status(gi, G, h)
    if case == "infeasible":
        assert st == fast_loop.S_INFEASIBLE
        assert fast_loop._proved_in_loop(st, gi, G, h, log) == fast_loop.PROVED
    else:
        assert st == fast_loop.S_OPTIMAL
        lie = fast_loop.S_INFEASIBLE
        assert fast_loop._proved_in_loop(lie, gi, G, h, log) == lie
