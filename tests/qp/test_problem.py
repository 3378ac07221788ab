"""The QP data class both kernels hand their backends (``edsr.qp.problem.QpProblem``).

``is_finite`` refuses NaN anywhere and inf outside the box. (``QpProblem.violation``, which no
code called, is gone: solutions are judged by ``edsr.qp.checks``.)
"""

from __future__ import annotations

import numpy as np

from edsr.qp.problem import QpProblem


def _problem(**kw: np.ndarray) -> QpProblem:
    base = dict(P=np.eye(2), q=np.zeros(2), G=np.array([[1.0, 1.0]]), h=np.array([1.0]),
                lb=np.array([-1.0, -np.inf]), ub=np.array([0.5, np.inf]))
    base.update(kw)
    return QpProblem(**base)


def test_is_finite_refuses_nan_anywhere_and_inf_outside_the_box() -> None:
    assert _problem().is_finite()
    assert not _problem(h=np.array([np.inf])).is_finite()
    assert not _problem(q=np.array([0.0, np.nan])).is_finite()
    assert not _problem(G=np.array([[np.nan, 1.0]])).is_finite()
    assert not _problem(P=np.diag([1.0, np.inf])).is_finite()
    assert not _problem(ub=np.array([np.nan, 1.0])).is_finite()
