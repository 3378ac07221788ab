"""``solve_sos`` called from several threads of one process (a library caller's thread pool,
or beside the cvxpy QP backend on a dask worker of several threads).

Until 2026-12-25 it silenced cvxpy's "Solution may be inaccurate" with
``warnings.catch_warnings()`` + ``simplefilter("ignore", UserWarning)``, which swaps the process's
one filter list: two threads inside at once restored each other's lists, and "ignore
UserWarning" stayed at the head of the process's filters (helper 100: 2 threads x 5 solves of
eq16_speed_clf left it there in each run measured; this test's 2 x 20 solves, 10 of 10).
"""

from __future__ import annotations

import threading
import warnings

from verification.poly import Poly
from verification.sos import solve_sos
from verification.spec import Claim, Variable

_x = Poly.var("x")
#: x^2 + 1 >= 0: an SOS certificate of order 1, a small SDP.
CLAIM = Claim(name="x2_plus_1", equation="-", statement="x^2 + 1 >= 0",
              variables=(Variable(name="x", meaning="x", domain="real"),), hypotheses=(),
              target=_x * _x + 1, polynomialization="already polynomial")


def test_solves_in_two_threads_leave_the_warning_filters_as_they_were() -> None:
    alone = solve_sos(CLAIM, order=1)
    assert alone.status == "found"
    errors: list[BaseException] = []
    statuses: list[str] = []
    start = threading.Barrier(2)

    def solve() -> None:
        try:
            start.wait()
            statuses.extend(solve_sos(CLAIM, order=1).status for _ in range(20))
        except BaseException as exc:   # an exception in a thread would be lost
            errors.append(exc)

    before = list(warnings.filters)
    threads = [threading.Thread(target=solve) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, repr(errors[0])
    assert statuses == ["found"] * 40
    assert list(warnings.filters) == before, "the solves left the warning filters changed"
