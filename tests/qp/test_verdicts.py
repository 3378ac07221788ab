"""A backend's verdict is not taken on its word: every solve goes through
:func:`edsr.qp.checks.checked_solve`, which re-checks it independently of the solver.

* ``infeasible``: a phase-1 LP (scipy's HiGHS) looks for a point deep inside the feasible set,
  and that point is checked against every row and bound in exact rational arithmetic. A point
  that passes refutes the verdict, which is then recorded as ``misreported_infeasible``
  (daqp 0.11 says ``infeasible`` on feasible eq20 and backup QPs of real runs).
* ``optimal``: the solution must satisfy every row and bound within
  :data:`edsr.qp.checks.PRIMAL_TOL` of the magnitudes forming it, else
  ``misreported_optimal``.

Run over every installed backend; none of these tests needs the cvxpy reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from benchmarks.qp_log import load_fixture
from edsr.qp.checks import PRIMAL_TOL, checked_solve, exact_feasible, refute_infeasible
from edsr.qp.problem import QpProblem, QpResult, QpStatus, failed, get_backend

from .test_conformance import ILL_POSED, INSTALLED, _named, controller_qps, kkt_residuals

HERE = Path(__file__).resolve().parent
#: QPs that daqp 0.11 calls infeasible and goldfarb_idnani / quadprog / Clarabel solve: eq20
#: (paper, edsr, seed 8, k = 3) and four backup QPs (9 variables, ``soft_problem``; paper,
#: baseline, ``qp.on_infeasible = backup``, seed 0: 28 such solves in one run).
DAQP_MISREPORTS = [*load_fixture(HERE / "daqp_false_infeasible.npz"),
                   *load_fixture(HERE / "daqp_false_infeasible_backup.npz")]
LOGGED = load_fixture()


def _daqp_xfail(backend: str) -> list[pytest.MarkDecorator]:
    return [pytest.mark.xfail(strict=True, reason="daqp 0.11 calls these feasible QPs "
                              "infeasible")] if backend == "daqp" else []


BACKENDS_DAQP_XFAIL = [pytest.param(b, marks=_daqp_xfail(b)) for b in INSTALLED]


@dataclass
class Lying:
    """A backend that reports a fixed status (with the real solver's z when usable)."""

    status: QpStatus
    z: np.ndarray | None = None
    name: str = "lying"

    def solve(self, problem: QpProblem) -> QpResult:
        if self.status.usable:
            z = self.z if self.z is not None else get_backend("goldfarb_idnani").solve(problem).z
            return QpResult(status=self.status, z=z, objective=0.0, solve_s=0.0)
        return failed(self.status, problem.n)


# --- the checks themselves: positive and negative controls --------------------------------

def test_exact_feasible_is_exact() -> None:
    # z = 0.1 + 0.2 (a float a hair above 0.3) against z <= 0.3: a float comparison with any
    # tolerance passes it, the rational check does not
    p = QpProblem(P=np.eye(1), q=np.zeros(1), G=np.array([[1.0]]), h=np.array([0.3]),
                  lb=np.array([-np.inf]), ub=np.array([np.inf]))
    assert not exact_feasible(p, np.array([0.1 + 0.2]))
    assert exact_feasible(p, np.array([0.3]))
    assert not exact_feasible(p, np.array([np.nan]))


@pytest.mark.parametrize("case", ["infeasible"])
def test_truly_infeasible_is_not_refuted(case: str) -> None:
    p, _ = _named()[case]
    assert refute_infeasible(p) is None
    for name in ("empty_box", "empty_rows"):
        assert refute_infeasible(ILL_POSED[name][0]()) is None


def _slab(lo: float, hi: float) -> QpProblem:
    """lo <= z <= hi as two rows."""
    return QpProblem(P=np.eye(1), q=np.zeros(1), G=np.array([[1.0], [-1.0]]),
                     h=np.array([hi, -lo]), lb=np.array([-np.inf]), ub=np.array([np.inf]))


def test_thin_sets_are_judged_exactly() -> None:
    """Empty by 1e-12 (the LP's point is within its own tolerance of both rows): not refuted,
    since that point fails the exact check; 1e-7 wide: refuted, however thin."""
    assert refute_infeasible(_slab(0.3 + 1e-12, 0.3)) is None
    z = refute_infeasible(_slab(0.3, 0.3 + 1e-7))
    assert z is not None and 0.3 <= z[0] <= 0.3 + 1e-7


def test_feasible_is_refuted_with_an_exactly_feasible_point() -> None:
    for p in DAQP_MISREPORTS:
        z = refute_infeasible(p)
        assert z is not None and exact_feasible(p, z)


def test_a_false_infeasible_is_recorded_as_misreported() -> None:
    p = DAQP_MISREPORTS[0]
    for st in (QpStatus.INFEASIBLE, QpStatus.INFEASIBLE_INACCURATE):
        r = checked_solve(Lying(st), p)
        assert r.status is QpStatus.MISREPORTED_INFEASIBLE
        assert not r.status.usable and not r.status.infeasible
        assert np.isnan(r.z).all()
    # the negative control: a true infeasible stays infeasible
    assert checked_solve(Lying(QpStatus.INFEASIBLE), _named()["infeasible"][0]).status is \
        QpStatus.INFEASIBLE


def test_a_false_optimal_is_recorded_as_misreported() -> None:
    p, z_star = _named()["tri"]
    assert z_star is not None
    assert checked_solve(Lying(QpStatus.OPTIMAL, z_star), p).status is QpStatus.OPTIMAL
    bad = z_star + np.array([0.0, 1e-3])   # violates x1 + 2 x2 <= 6 by 2e-3
    r = checked_solve(Lying(QpStatus.OPTIMAL, bad), p)
    assert r.status is QpStatus.MISREPORTED_OPTIMAL and np.isnan(r.z).all()
    r = checked_solve(Lying(QpStatus.OPTIMAL_INACCURATE, np.array([np.nan, 0.0])), p)
    assert r.status is QpStatus.MISREPORTED_OPTIMAL
    # within the tolerance: kept
    ok = z_star + np.array([0.0, 0.1 * PRIMAL_TOL])
    assert checked_solve(Lying(QpStatus.OPTIMAL, ok), p).status is QpStatus.OPTIMAL


def test_misreport_values_are_not_counted_as_infeasible() -> None:
    # Trajectory.qp_infeasible counts statuses starting with "infeasible"
    for st in (QpStatus.MISREPORTED_INFEASIBLE, QpStatus.MISREPORTED_OPTIMAL):
        assert not st.value.startswith("infeasible") and st.message


# --- every installed backend, through the check ------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS_DAQP_XFAIL)
def test_backend_infeasible_verdicts_are_not_refuted(backend: str) -> None:
    """The raw backend on QPs of real runs: no 'infeasible' that a phase-1 point refutes."""
    be = get_backend(backend)
    refuted = [i for i, p in enumerate([*LOGGED, *DAQP_MISREPORTS])
               if be.solve(p).status.infeasible and refute_infeasible(p) is not None]
    assert not refuted, f"{backend} calls feasible QPs infeasible: {refuted}"


@pytest.mark.skipif("daqp" not in INSTALLED, reason="daqp is not installed")
def test_daqp_misreport_is_visible_through_the_check() -> None:
    be = get_backend("daqp")
    for p in DAQP_MISREPORTS:
        assert be.solve(p).status is QpStatus.INFEASIBLE           # the solver's word
        assert checked_solve(be, p).status is QpStatus.MISREPORTED_INFEASIBLE


def backup_shaped_qp(seed: int) -> QpProblem:
    """A random QP of the backup law's shape (``safety_qp.soft_problem``: 9 variables, the
    slack t >= 0 costing 1e4 t^2 on a -1 column of about half the rows), feasible by
    construction: every row holds with slack at a point z0 inside the box."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(5, 53))
    w = np.array([1.0, 1e-4, 1.0, 1e-4, 1.0, 1.0, 100.0, 1.0, 1e4])
    lb = np.array([-7.0, -np.pi / 4, -7.0, -np.pi / 4, -np.inf, -np.inf, -np.inf, -np.inf, 0.0])
    ub = np.array([3.3, np.pi / 4, 3.3, np.pi / 4, np.inf, np.inf, np.inf, np.inf, np.inf])
    G = np.zeros((m, 9))
    G[:, :4] = rng.normal(size=(m, 4)) * 10.0 ** rng.uniform(-1, 3, size=(m, 1))
    G[:, 8] = np.where(rng.random(m) < 0.5, -1.0, 0.0)
    z0 = np.concatenate([rng.uniform(lb[:4], ub[:4]), np.zeros(4), [rng.exponential(5.0)]])
    h = G @ z0 + rng.exponential(1.0, size=m) * rng.choice([1e-3, 1.0, 1e2], size=m)
    return QpProblem(P=np.diag(2 * w), q=np.zeros(9), G=G, h=h, lb=lb, ub=ub)


@pytest.mark.parametrize("backend", BACKENDS_DAQP_XFAIL)
def test_random_backup_shaped_qps_are_not_called_infeasible(backend: str) -> None:
    """200 feasible backup-shaped QPs (daqp 0.11 calls 5 of them infeasible: seeds 84, 88,
    98, 176, 191); every 'infeasible' here is refuted, and so is seen as a misreport."""
    be = get_backend(backend)
    wrong = []
    for seed in range(200):
        p = backup_shaped_qp(seed)
        if be.solve(p).status.infeasible:
            assert refute_infeasible(p) is not None   # the check sees what the test knows
            wrong.append(seed)
    assert not wrong, f"{backend} calls feasible QPs infeasible: seeds {wrong}"


@pytest.mark.parametrize("backend", INSTALLED)
@settings(max_examples=25, deadline=None)
@given(p=controller_qps())
def test_random_controller_qps_verdicts_hold(backend: str, p: QpProblem) -> None:
    """Random QPs of the controller's shape: an 'infeasible' is not refuted, an 'optimal'
    satisfies KKT (primal, dual with complementarity over the near-active rows, stationarity)
    and its objective is the cost at its z."""
    r = get_backend(backend).solve(p)
    if r.status.infeasible:
        assert refute_infeasible(p) is None, "infeasible, but a feasible point exists"
    if r.status.usable:
        assert checked_solve(Lying(r.status, r.z), p).status is r.status
        viol, stat = kkt_residuals(p, r)
        assert viol <= 1e-6 and stat <= 1e-5, (viol, stat)
        f = float(0.5 * r.z @ p.P @ r.z + p.q @ r.z)
        assert abs(r.objective - f) <= 1e-6 * (1 + abs(f)), (r.objective, f)
    else:
        assert np.isnan(r.z).all()


@pytest.mark.parametrize("backend", INSTALLED)
def test_logged_qps_kkt_and_objective(backend: str) -> None:
    be = get_backend(backend)
    for p in LOGGED:
        r = be.solve(p)
        if not r.status.usable:
            continue
        viol, stat = kkt_residuals(p, r)
        assert viol <= 1e-6 and stat <= 1e-5, (viol, stat)
        f = float(0.5 * r.z @ p.P @ r.z + p.q @ r.z)
        assert abs(r.objective - f) <= 1e-6 * (1 + abs(f)), (r.objective, f)


# --- the controllers solve through the check (both kernels) -------------------------------

class AlwaysInfeasible:
    """Says 'infeasible' on every QP (the paper's first QPs are feasible)."""

    name = "always-infeasible"

    def solve(self, problem: QpProblem) -> QpResult:
        return failed(QpStatus.INFEASIBLE, problem.n)


class OffByOne:
    """Says 'optimal' with goldfarb_idnani's z moved by 1 in u_A (outside a bound or a row)."""

    name = "off-by-one"

    def solve(self, problem: QpProblem) -> QpResult:
        r = get_backend("goldfarb_idnani").solve(problem)
        if not r.status.usable:
            return r
        z = r.z.copy()
        z[0] = problem.ub[0] + 1.0
        return QpResult(status=r.status, z=z, objective=r.objective, solve_s=r.solve_s)


@pytest.mark.parametrize("kernel", ["fast", "reference"])
@pytest.mark.parametrize(("cls", "expected"), [
    (AlwaysInfeasible, "misreported_infeasible"), (OffByOne, "misreported_optimal")])
@pytest.mark.parametrize("fallback", ["hold", "backup"])
def test_runs_record_a_misreport(monkeypatch: pytest.MonkeyPatch, kernel: str, cls: type,
                                 expected: str, fallback: str) -> None:
    from edsr.qp import problem as qp_problem
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    name = cls.name
    monkeypatch.setitem(qp_problem.BACKENDS, name, f"{__name__}:{cls.__name__}")
    monkeypatch.delitem(qp_problem._CACHE, name, raising=False)
    sc = load_scenario("paper", [f"qp.backend={name}", f"sim.kernel={kernel}",
                                 "sim.t_final_s=0.1", "hdv.policy=constant",
                                 f"qp.on_infeasible={fallback}"])
    traj = simulate(sc, "edsr")
    assert traj.qp_status[0] == expected, traj.qp_status
    assert traj.qp_infeasible == 0
    # the backup QPs are checked too: both levels' verdicts were contradicted
    assert traj.qp_backup[0] == ("held_misreported" if fallback == "backup" else ""), \
        traj.qp_backup


class OneSecond:
    """goldfarb_idnani's result, timed as 1 s per solve (a wall time a test can count)."""

    name = "one-second"

    def solve(self, problem: QpProblem) -> QpResult:
        r = get_backend("goldfarb_idnani").solve(problem)
        return QpResult(status=r.status, z=r.z, objective=r.objective, solve_s=1.0)


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_a_backup_sample_times_every_solve(monkeypatch: pytest.MonkeyPatch,
                                           kernel: str) -> None:
    """A sample's solve_s is the wall time of every QP it solved: eq20 and each backup level
    (the reference kernel recorded eq20's alone, the fast kernel's Python path the sum)."""
    from edsr.qp import problem as qp_problem
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    monkeypatch.setitem(qp_problem.BACKENDS, OneSecond.name, f"{__name__}:OneSecond")
    monkeypatch.delitem(qp_problem._CACHE, OneSecond.name, raising=False)
    sc = load_scenario("paper", [f"qp.backend={OneSecond.name}", f"sim.kernel={kernel}",
                                 "sim.t_final_s=0.3", "sim.stop_on_completion=false",
                                 "qp.on_infeasible=backup"])
    traj = simulate(sc, "edsr")
    assert "soft_H" in traj.qp_backup, traj.qp_backup   # eq20 infeasible at 0.05 s
    solves = [{"": 1.0, "soft_H": 2.0, "soft_pairs": 3.0}[b] for b in traj.qp_backup]
    np.testing.assert_array_equal(traj.solve_s, solves)


def _misreporting(monkeypatch: pytest.MonkeyPatch, cls: type) -> str:
    from edsr.qp import problem as qp_problem

    monkeypatch.setitem(qp_problem.BACKENDS, cls.name, f"{__name__}:{cls.__name__}")
    monkeypatch.delitem(qp_problem._CACHE, cls.name, raising=False)
    return str(cls.name)


@pytest.mark.parametrize(("cls", "expected"), [
    (AlwaysInfeasible, "misreported_infeasible"), (OffByOne, "misreported_optimal")])
def test_a_run_stopped_by_a_misreport_says_so(monkeypatch: pytest.MonkeyPatch, cls: type,
                                              expected: str) -> None:
    """Until 2026-12-25 ``edsr simulate`` of a run that a misreported verdict stopped said
    "qp_infeasible at t=0.00 s, ..., 1 QP solves, 0 infeasible" and "Theorem 1's feasibility
    hypothesis failed", naming no misreport (a misreported_infeasible QP is feasible), and
    the JSON counted statuses only as qp_infeasible and qp_failures."""
    import json

    from click.testing import CliRunner

    from edsr.cli import main

    name = _misreporting(monkeypatch, cls)
    args = ["simulate", "paper", "--set", f"qp.backend={name}", "--set", "sim.t_final_s=0.1",
            "--set", "hdv.policy=constant"]
    res = CliRunner().invoke(main, args)
    text = " ".join(res.stderr.split())
    assert res.exit_code == 0, res.output
    assert "1 QP solves, 0 infeasible, 1 unusable (1 " + expected + ")" in text, text
    assert f"1 {expected}: a solver verdict edsr.qp.checks contradicted" in text, text
    res = CliRunner().invoke(main, [*args, "--json"])
    out = json.loads(res.stdout)
    assert out["termination"] == "qp_infeasible" and out["qp_failures"] == 1
    assert out["qp_status_counts"] == {expected: 1}


def test_a_true_infeasible_stop_names_no_misreport() -> None:
    """The paper scenario's stop (goldfarb_idnani's infeasible, which edsr.qp.checks did not
    refute) says the feasibility hypothesis failed, with no misreport caveat (until
    2026-12-25 the termination's message carried one on every stop)."""
    from click.testing import CliRunner

    from edsr.cli import main

    res = CliRunner().invoke(main, ["simulate", "paper", "--set", "sim.t_final_s=0.1"])
    text = " ".join(res.stderr.split())
    assert res.exit_code == 0 and "Theorem 1's feasibility hypothesis failed" in text, text
    assert "misreported_" not in text and "contradicted" not in text, text


def test_the_feasibility_row_counts_each_status(monkeypatch: pytest.MonkeyPatch) -> None:
    """Until 2026-12-25 qp_feasibility (the audit's qp_feasible row) named only the first
    unusable solve's status: 14 infeasible solves and a misreported one read "15 of 41 solves
    unusable, first at t=0.050s (infeasible)", and nothing said that at one of them eq20 was
    feasible and the solver wrong."""
    import dataclasses

    from edsr.properties import qp_feasibility
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    traj = simulate(load_scenario("safe", ["sim.t_final_s=0.5"]), "edsr")
    fired = [k for k, t in enumerate(traj.triggered) if t]
    st = list(traj.qp_status)
    st[fired[1]], st[fired[2]], st[fired[3]] = ("infeasible", "misreported_infeasible",
                                                "infeasible")
    res = qp_feasibility(dataclasses.replace(traj, qp_status=tuple(st)))
    assert not res.held and res.margin == -3.0
    assert res.detail.startswith(f"3 of {traj.qp_solves} solves unusable, first at"), res.detail
    assert "(infeasible); 2 infeasible, 1 misreported_infeasible" in res.detail, res.detail
    assert "eq20 was feasible" in res.detail, res.detail
    st[fired[2]] = "infeasible"   # the control: no misreport, no word of one
    res = qp_feasibility(dataclasses.replace(traj, qp_status=tuple(st)))
    assert res.detail.endswith("(infeasible); 3 infeasible"), res.detail


def _spy_check(monkeypatch: pytest.MonkeyPatch, module: object, refuted: bool) -> list:
    """Replace ``module.wrongly_infeasible`` (the check of an infeasible verdict) by a spy
    that records each problem it is asked about and answers ``refuted``."""
    seen: list[QpProblem] = []

    def spy(p: QpProblem) -> bool:
        seen.append(p)
        return refuted

    monkeypatch.setattr(module, "wrongly_infeasible", spy, raising=False)
    return seen


#: (qp.on_infeasible, extra overrides): the backup's runs reach level 1, level 2 and neither
#: (tests/test_kernel_parity.py's BACKUP_RUNS).
IN_LOOP_RUNS = (("terminate", ()), ("hold", ()), ("backup", ()),
                ("backup", ("vehicles.U=[56.0, 4.0, 0.0, 15.0]",)),
                ("backup", ("vehicles.B=[20.0, 0.0, -1.2, 25.0]",)))


@pytest.mark.parametrize(("fallback", "extra"), IN_LOOP_RUNS,
                         ids=["terminate", "hold", "soft_H", "soft_pairs", "held"])
def test_in_loop_infeasible_verdicts_are_checked(monkeypatch: pytest.MonkeyPatch,
                                                 fallback: str, extra: tuple[str, ...]) -> None:
    """The fast kernel's in-loop goldfarb_idnani verdicts go through the same check as every
    Python-level solve: each unusable eq20 (and, with the backup, each infeasible level) is
    handed to wrongly_infeasible, and a refuted one is recorded as misreported_infeasible.
    Until 2026-12-25 they were taken on the solver's word (the headline "qp_infeasible at
    t=0.05 s" of ``edsr simulate paper`` included). More than VERDICT_LOG unusable samples
    (hold: every sample from 0.05 s) exercise the early return of a full log."""
    from edsr import fast_loop
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    sc = load_scenario("paper", ["sim.kernel=fast", "sim.t_final_s=1.0",
                                 "sim.stop_on_completion=false",
                                 f"qp.on_infeasible={fallback}", *extra])
    plain = simulate(sc, "edsr")
    unusable = [k for k, st in enumerate(plain.qp_status) if st == "infeasible"]
    assert unusable and (fallback == "terminate" or len(unusable) > fast_loop.VERDICT_LOG)
    monkeypatch.setattr(fast_loop, "PROVE_IN_LOOP", False)   # every verdict to Python
    seen = _spy_check(monkeypatch, fast_loop, refuted=True)
    traj = simulate(sc, "edsr")
    levels = sum(b == "soft_pairs" for b in plain.qp_backup) + 2 * sum(
        b == "held" for b in plain.qp_backup)
    assert len(seen) == len(unusable) + levels
    assert [traj.qp_status[k] for k in unusable] == ["misreported_infeasible"] * len(unusable)
    assert traj.qp_infeasible == 0
    assert [b if b != "held" else "held_misreported" for b in plain.qp_backup] \
        == list(traj.qp_backup)
    # the trajectory is the same: a misreported verdict is as unusable as an infeasible one
    np.testing.assert_array_equal(traj.x, plain.x)


def test_in_loop_check_sees_the_reference_kernels_problem(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """The problem the fast kernel's check refutes is eq20 at that sample: the same feasible
    set as the one the reference kernel's checked_solve hands to wrongly_infeasible (rows as
    G z <= h, box lb..ub), here the paper's stop at 0.05 s."""
    from edsr import fast_loop
    from edsr.qp import checks
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate

    over = ["sim.t_final_s=0.2"]
    monkeypatch.setattr(fast_loop, "PROVE_IN_LOOP", False)
    fast = _spy_check(monkeypatch, fast_loop, refuted=False)
    simulate(load_scenario("paper", [*over, "sim.kernel=fast"]), "edsr")
    ref = _spy_check(monkeypatch, checks, refuted=False)
    simulate(load_scenario("paper", [*over, "sim.kernel=reference"]), "edsr")
    assert len(fast) == len(ref) == 1
    a, b = fast[0], ref[0]
    np.testing.assert_array_equal(a.lb, b.lb)
    np.testing.assert_array_equal(a.ub, b.ub)
    ra = {tuple(np.round(np.append(g, h), 9)) for g, h in zip(a.G, a.h, strict=True)}
    rb = {tuple(np.round(np.append(g, h), 9)) for g, h in zip(b.G, b.h, strict=True)}
    assert ra - {tuple([0.0] * a.n + [1.0])} == rb - {tuple([0.0] * b.n + [1.0])}


def test_the_summary_says_which_backup_level_ran() -> None:
    """``edsr simulate`` of a backup run names the levels and their counts, in the JSON
    (``qp_backup_counts``, the run's per-sample ``qp_backup`` counted) and in the human
    summary; a run without the backup has ``{}`` and no such words. Until 2026-12-25 only the
    run file and the report said which level ran."""
    import json
    from collections import Counter

    from click.testing import CliRunner

    from edsr.cli import main
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate
    from edsr.trajectory import BACKUP_LABELS

    over = ["sim.t_final_s=1.0", "sim.stop_on_completion=false", "qp.on_infeasible=backup",
            "vehicles.B=[20.0, 0.0, -1.2, 25.0]"]   # held (test_kernel_parity)
    traj = simulate(load_scenario("paper", over), "edsr")
    ran = Counter(b for b in traj.qp_backup if b)
    assert ran, ran
    args = ["simulate", "paper", *(a for o in over for a in ("--set", o))]
    out = json.loads(CliRunner().invoke(main, [*args, "--json"]).stdout)
    assert out["qp_backup_counts"] == dict(ran)
    assert list(out["qp_backup_counts"]) == [b for b in BACKUP_LABELS if b in ran]
    text = " ".join(CliRunner().invoke(main, args).stderr.split())
    levels = ", ".join(f"{n} {b}" for b, n in out["qp_backup_counts"].items())
    assert f"backup at {sum(ran.values())} samples ({levels})" in text, text
    plain = CliRunner().invoke(main, ["simulate", "paper", "--json"])
    assert json.loads(plain.stdout)["qp_backup_counts"] == {}
    assert "backup at" not in CliRunner().invoke(main, ["simulate", "paper"]).stderr
