"""The two kernels' eq19 rows agree along the pinned runs: an equation changed on one
kernel only is caught whichever kernel the suite runs on.

The fast kernel computes eq19's rows with :func:`edsr.eq19_bounds.robust_arrays` (the x/y
split), the reference kernel with :func:`edsr.robust_set.robust_rows` (every corner of R(t_k),
:mod:`edsr.cbf`'s terms). At every sample of a pinned run both are evaluated on the same
state, estimate and adaptive terms (b at the centre, c, gmin, gmax); they must agree to
rounding (the split is never looser, ~1e-14 relatively: docs of :mod:`edsr.eq19_bounds`).
Planted in one kernel only, a min taken as a max in a lane row, a lane constant or a class-K
sign differs by O(1)
(property_tests/mutants.py: eq19-lane-min-as-max, eq3-lane-constant-fast,
eq15-alpha-sign-reference).
"""

from __future__ import annotations

import numpy as np
import pytest

from edsr.eq19_bounds import robust_arrays
from edsr.robust_set import robust_box, robust_rows
from edsr.scenario import Scenario
from property_tests import examples as E
from property_tests.runs import trajectory

#: Every 10th sample of the run (10 states per run; the reference enumerates 2^10 corners).
STRIDE = 10


def _disagreement(name: str, controller: str) -> float:
    traj = trajectory(E.ALL[name], controller)
    sc = traj.scenario
    worst = 0.0
    for k in range(0, traj.steps, STRIDE):
        n = k * sc.sim.inner_steps
        x, xbar, h = traj.x[n], traj.xbar_h[n], traj.h[k]
        centre, half = robust_box(x, xbar, sc)
        b, c, gmin, gmax = robust_arrays(centre, half, h, sc)
        ref = robust_rows(x, xbar, h, sc)
        for fast, slow in ((b, [r.b for r in ref]), (c, [r.c for r in ref]),
                           (gmin, [r.gmin for r in ref]), (gmax, [r.gmax for r in ref])):
            got, want = np.asarray(fast, float), np.asarray(slow, float)
            scale = 1.0 + np.abs(want)
            worst = max(worst, float(np.nanmax(np.abs(got - want) / scale)))
    return worst


@pytest.mark.parametrize(("name", "controller"), [("MINIMAL", "edsr"),
                                                  ("BASELINE_UNSAFE", "baseline")])
def test_fast_rows_equal_the_reference_rows_along_a_run(name: str, controller: str) -> None:
    assert _disagreement(name, controller) <= 1e-9


def test_a_row_changed_on_one_kernel_is_noticed(monkeypatch: pytest.MonkeyPatch) -> None:
    """Negative control: the reference's lane rows with the class-K term doubled (a Python
    plant, the fast kernel is compiled) disagree by O(1)."""
    import edsr.cbf as cbf

    real = cbf.constraint_terms

    def planted(name: str, r: np.ndarray, h: np.ndarray,
                scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        b, lf, lg = real(name, r, h, scenario)
        if name.startswith("lane_"):
            lf = lf + scenario.cbf.alpha_gain * b
        return b, lf, lg

    monkeypatch.setattr(cbf, "constraint_terms", planted)
    assert _disagreement("MINIMAL", "edsr") > 1e-3
