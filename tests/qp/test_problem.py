"""The QP data class both kernels hand their backends (``edsr.qp.problem.QpProblem``).

``violation`` is the largest excess over the rows G z <= h and the box lb <= z <= ub, each side
counted (plant: the upper bound's part dropped); ``is_finite`` refuses NaN anywhere and inf
outside the box.
"""

from __future__ import annotations

import numpy as np

from edsr.qp.problem import QpProblem


def _problem(**kw: np.ndarray) -> QpProblem:
    base = dict(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, 1.0]]), h=np.array([1.0]),
                lb=np.array([-1.0, -np.inf]), ub=np.array([0.5, np.inf]))
    base.update(kw)
    return QpProblem(**base)


def test_violation_counts_the_rows_and_both_sides_of_the_box() -> None:
    p = _problem()
    assert p.violation(np.array([0.25, 0.5])) == 0.0
    assert p.violation(np.array([0.75, -2.0])) == 0.25     # above ub[0]
    assert p.violation(np.array([-1.5, 0.0])) == 0.5       # below lb[0]
    assert p.violation(np.array([0.5, 1.5])) == 1.0        # the row: 2 > 1
    assert p.violation(np.array([0.0, 1e300])) == 1e300    # an unbounded column's row
    assert p.violation(np.array([np.nan, 0.0])) == np.inf  # NaN is no solution


def test_is_finite_refuses_nan_anywhere_and_inf_outside_the_box() -> None:
    assert _problem().is_finite()
    assert not _problem(h=np.array([np.inf])).is_finite()
    assert not _problem(q=np.array([0.0, np.nan])).is_finite()
    assert not _problem(G=np.array([[np.nan, 1.0]])).is_finite()
    assert not _problem(P=np.diag([1.0, np.inf])).is_finite()
    assert not _problem(ub=np.array([np.nan, 1.0])).is_finite()
