"""A backend instance is shared by every simulation of a process (``get_backend`` caches one per
name), and a dask worker with more than one thread, or ``simulate_many(executor=
ThreadPoolExecutor(...))``, runs simulations in threads of one process: every solve must give
the answer it gives alone, bit for bit, whatever another thread solves meanwhile.

Until 2026-12-25 the clarabel backend kept one ``clarabel.DefaultSolver`` per problem shape and
fed it each problem with ``update`` then ``solve``: two threads used the same solver, and
clarabel refused the second (``RuntimeError: Already borrowed``, from its Rust borrow check), or
one thread solved the data another had just written. A falsification campaign on a dask
cluster of 2-thread workers with ``--set qp.backend=clarabel`` recorded 33 of 34 simulations
failed where the serial campaign had none (helper 92).
"""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest

from benchmarks.qp_log import load_fixture
from edsr.qp.problem import BACKENDS, QpProblem, QpResult, load_object

from .test_conformance import FAST

#: Problems from the committed fixture (the paper scenario's logged QPs, one shape).
PROBLEMS = load_fixture()[::8]
ROUNDS = 6


def _fresh(name: str) -> object:
    """A new instance of the backend ``name``: what a process's first solve uses."""
    return load_object(BACKENDS[name])()


def _same(a: QpResult, b: QpResult) -> bool:
    return a.status == b.status and np.array_equal(a.z, b.z, equal_nan=True)


@pytest.mark.parametrize("name", FAST)   # cvxpy: a new problem per solve, ~100x slower
def test_concurrent_solves_on_a_shared_backend_give_each_problem_its_own_answer(
        name: str) -> None:
    alone = [_fresh(name).solve(p) for p in PROBLEMS]   # type: ignore[attr-defined]
    shared = _fresh(name)
    errors: list[BaseException] = []
    wrong: list[tuple[int, int]] = []
    start = threading.Barrier(2)

    def solve_all(order: list[int], who: int) -> None:
        try:
            start.wait()
            for _ in range(ROUNDS):
                for i in order:
                    problem: QpProblem = PROBLEMS[i]
                    if not _same(shared.solve(problem), alone[i]):   # type: ignore[attr-defined]
                        wrong.append((who, i))
        except BaseException as exc:   # an exception in a thread would be lost
            errors.append(exc)

    n = len(PROBLEMS)
    threads = [threading.Thread(target=solve_all, args=(list(range(n)), 0)),
               threading.Thread(target=solve_all, args=(list(reversed(range(n))), 1))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, f"{name}: {errors[0]!r}"
    assert not wrong, f"{name}: {len(wrong)} solves gave another answer than alone, {wrong[:5]}"


def test_cvxpy_solves_in_threads_leave_the_warning_filters_and_other_threads_warnings_alone(
        ) -> None:
    """cvxpy warns "Solution may be inaccurate" on many of the fixture's problems (its status,
    optimal_inaccurate, says so) and the backend silences that warning. Until 2026-12-25 it did
    so with ``warnings.catch_warnings()``, which swaps the process's one filter list: two
    threads inside at once restored each other's lists, so one thread's warning escaped (an
    error under ``-W error``, a line on stderr otherwise), an "ignore UserWarning" filter stayed
    installed for the rest of the process, and while a thread solved, every UserWarning of
    every other thread (a ``ReferenceKernelWarning``, say) was dropped."""
    alone = [_fresh("cvxpy").solve(p) for p in PROBLEMS]   # type: ignore[attr-defined]
    assert any(r.status.name == "OPTIMAL_INACCURATE" for r in alone)   # cvxpy warns on these
    shared = _fresh("cvxpy")
    errors: list[BaseException] = []
    wrong: list[int] = []
    solving = threading.Event()
    start = threading.Barrier(3)
    raised = 0

    def solve_all(order: list[int]) -> None:
        try:
            start.wait()
            for _ in range(3):
                for i in order:
                    solving.set()
                    if not _same(shared.solve(PROBLEMS[i]), alone[i]):   # type: ignore[attr-defined]
                        wrong.append(i)
        except BaseException as exc:
            errors.append(exc)

    def warn_meanwhile(threads: list[threading.Thread]) -> None:
        nonlocal raised
        start.wait()
        solving.wait()
        while any(t.is_alive() for t in threads):
            try:
                warnings.warn("another thread's warning", UserWarning, stacklevel=1)
            except UserWarning:
                raised += 1
            else:
                errors.append(AssertionError("another thread's UserWarning was not raised"))
                return

    n = len(PROBLEMS)
    with warnings.catch_warnings():   # entered before the threads start, left after they end
        warnings.simplefilter("error", UserWarning)
        before = list(warnings.filters)
        solvers = [threading.Thread(target=solve_all, args=(list(range(n)),)),
                   threading.Thread(target=solve_all, args=(list(reversed(range(n))),))]
        other = threading.Thread(target=warn_meanwhile, args=(solvers,))
        for t in [*solvers, other]:
            t.start()
        for t in [*solvers, other]:
            t.join()
        after = list(warnings.filters)
    assert not errors, f"{errors[0]!r}"
    assert not wrong, f"{len(wrong)} solves gave another answer than alone, {wrong[:5]}"
    assert after == before, "the solves left the process's warning filters changed"
    assert raised > 0
