"""The cvxpy QP backend and ``verification.sos`` silence cvxpy's "Solution may be inaccurate"
(the status says so) and no other warning.

Until 2026-12-25 (helper 104) their :func:`edsr.warning_filters.ignoring` named the module
only, so every UserWarning cvxpy attributes to the caller's frame was dropped while a solve
ran (cvxpy.utilities.warn points each of its warnings there): "too many subexpressions", the
"infeasible or unbounded" note, a DPP note, not only the inaccurate one the comments named.
Each test stands in for ``Problem.solve`` with one that warns both, as cvxpy does.
"""

from __future__ import annotations

import warnings
from typing import Any

import cvxpy as cp
import numpy as np
import pytest

from edsr.qp.cvxpy_backend import CvxpyBackend
from edsr.qp.problem import QpProblem
from verification.poly import Poly
from verification.sos import solve_sos
from verification.spec import Claim, Variable

INACCURATE = ("Solution may be inaccurate. Try another solver, adjusting the solver settings, "
              "or solve with verbose=True for more information.")
OTHER = "Constraint #0 contains too many subexpressions. Consider vectorizing your CVXPY code."


def _warns_both(self: Any, *args: Any, **kwargs: Any) -> None:
    """As cvxpy.utilities.warn does from inside cvxpy: attributed to solve's caller."""
    warnings.warn(INACCURATE, UserWarning, stacklevel=2)
    warnings.warn(OTHER, UserWarning, stacklevel=2)


def _caught(call: Any) -> list[str]:
    with warnings.catch_warnings(record=True) as log:
        warnings.simplefilter("always")   # the blocks' own filter goes in front of it
        call()
    return [str(w.message) for w in log if issubclass(w.category, UserWarning)]


def test_the_qp_backend_silences_only_the_inaccurate_warning(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cp.Problem, "solve", _warns_both)
    p = QpProblem(P=np.eye(1), q=np.zeros(1), G=np.zeros((0, 1)), h=np.zeros(0),
                  lb=np.array([-1.0]), ub=np.array([1.0]))
    assert _caught(lambda: CvxpyBackend().solve(p)) == [OTHER]


def test_the_sos_solve_silences_only_the_inaccurate_warning(
        monkeypatch: pytest.MonkeyPatch) -> None:
    x = Poly.var("x")
    claim = Claim(name="x2_plus_1", equation="-", statement="x^2 + 1 >= 0",
                  variables=(Variable(name="x", meaning="x", domain="real"),), hypotheses=(),
                  target=x * x + 1, polynomialization="already polynomial")
    monkeypatch.setattr(cp.Problem, "solve", _warns_both)
    assert _caught(lambda: solve_sos(claim, order=1)) == [OTHER]
