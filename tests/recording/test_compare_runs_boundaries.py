"""``edsr.replay.compare_runs`` in its tolerance mode (``edsr replay --backend``) at its
boundaries, on a short run and edited copies of it (no MCAP file).

docs/RUN_FILES.md: reproduced within ``--tolerance`` means "every state within --tolerance,
same length and termination": a difference of exactly the tolerance is within it (so
``--tolerance 0`` accepts an identical re-run), a NaN state is never within any tolerance,
and a different termination is not reproduced however close the states are.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from edsr.replay import compare_runs
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Termination, Trajectory


@pytest.fixture(scope="module")
def run() -> Trajectory:
    return simulate(load_scenario("safe", ["sim.t_final_s=0.3"]), "edsr", seed=0)


def _moved(traj: Trajectory, by: float) -> Trajectory:
    """``traj`` with one state (B's x at the last grid point) moved by ``by`` exactly."""
    x = traj.x.copy()
    x[-1, 1, 0] += by
    return dataclasses.replace(traj, x=x)


def test_an_identical_run_is_reproduced_at_tolerance_0(run: Trajectory) -> None:
    cmp = compare_runs(run, run, prefix=False, tolerance=0.0)
    assert cmp["reproduced"] and cmp["bit_exact"] and cmp["max_abs_state_diff"] == 0.0


def test_a_difference_of_exactly_the_tolerance_is_within_it(run: Trajectory) -> None:
    moved = _moved(run, 0.25)   # exact in binary: the difference is 0.25, not 0.25 +- 1 ulp
    diff = compare_runs(run, moved, prefix=False, tolerance=1.0)["max_abs_state_diff"]
    assert diff == 0.25
    assert compare_runs(run, moved, prefix=False, tolerance=diff)["reproduced"]
    below = math.nextafter(diff, 0.0)
    cmp = compare_runs(run, moved, prefix=False, tolerance=below)
    assert not cmp["reproduced"] and not cmp["bit_exact"]
    assert not compare_runs(run, moved, prefix=False, tolerance=None)["reproduced"]


def test_a_nan_state_is_within_no_tolerance(run: Trajectory) -> None:
    """np.nanmax skips a NaN; the comparison must not: the difference is inf."""
    x = run.x.copy()
    x[-1, 1, 0] = math.nan
    cmp = compare_runs(run, dataclasses.replace(run, x=x), prefix=False, tolerance=1e300)
    assert cmp["max_abs_state_diff"] == math.inf and not cmp["reproduced"]


def test_another_termination_is_not_reproduced_within_any_tolerance(run: Trajectory) -> None:
    other = next(t for t in Termination if t != run.termination)
    cmp = compare_runs(run, dataclasses.replace(run, termination=other), prefix=False,
                       tolerance=1e300)
    assert not cmp["reproduced"] and "termination" in cmp["mismatched"]
    assert cmp["max_abs_state_diff"] == 0.0


def test_one_last_bit_of_one_state_is_no_bit_exact_replay(run: Trajectory) -> None:
    """rho_hat's last bit moved on one row: not reproduced bit-exactly, reproduced within
    1e-6 (the tolerance mode is for another QP backend, docs/RUN_FILES.md)."""
    rho = run.rho_hat.copy()
    rho[-1, 0] = np.nextafter(rho[-1, 0], np.inf)
    moved = dataclasses.replace(run, rho_hat=rho)
    cmp = compare_runs(run, moved, prefix=False, tolerance=None)
    assert not cmp["bit_exact"] and not cmp["reproduced"]
    assert compare_runs(run, moved, prefix=False, tolerance=1e-6)["reproduced"]
