"""Constants and helpers shared by the falsification tests (importable: pytest puts this
folder on sys.path, and a test package named ``falsification`` would shadow the real one)."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OPTIMIZER_NAMES = ("random", "cmaes", "de", "dual_annealing", "nelder_mead", "bandit",
                   "bandit_gp", "bandit_forest")


def subprocess_env() -> dict[str, str]:
    """Environment for child interpreters that must import the checkout's packages."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    return env


def speed_plugin(*, space, scenario, controller, margin=0.0, **_):  # type: ignore[no-untyped-def]
    """A plug-in objective that simulates: v_max_B's minimum over the run, less ``margin``."""
    from edsr.run_margins import safety_margin
    from edsr.simulator import simulate

    def objective(point, *, seed):  # type: ignore[no-untyped-def]
        traj = simulate(space.scenario_at(point, scenario), controller, seed=seed)
        return safety_margin(traj, names=("v_max_B",)) - margin

    return objective


def exiting_plugin(*, space, scenario, controller, code=0, **_):  # type: ignore[no-untyped-def]
    """A plug-in objective that calls sys.exit(code) instead of returning."""
    import sys

    def objective(point, *, seed):  # type: ignore[no-untyped-def]
        sys.exit(int(code))

    return objective


def returning_plugin(*, space, scenario, controller, value="-1", **_):  # type: ignore[no-untyped-def]
    """A plug-in objective that returns ``value`` as it is (a string, a bool: not numbers)."""
    got = {"true": True, "false": False}.get(value, value)
    return lambda point, *, seed: got


class _FlakyParts:
    """Two parts, and a failure (an exception) wherever the first coordinate's unit value is
    in (0.3, 0.7): a solver that fails on part of the box."""

    simulated = False

    def __init__(self, space):  # type: ignore[no-untyped-def]
        self.space = space

    def parts(self, point, *, seed):  # type: ignore[no-untyped-def]
        u = [(x - lo) / (hi - lo) for x, lo, hi in zip(point, self.space.lows,
                                                       self.space.highs, strict=False)]
        if 0.3 < u[0] < 0.7:
            raise RuntimeError("the solver failed here")
        return (0.05 + abs(u[0] - 0.9) + abs(u[1] - 0.1), 1.0 + u[1])

    def __call__(self, point, *, seed):  # type: ignore[no-untyped-def]
        return min(self.parts(point, seed=seed))


def flaky_parts_plugin(*, space, scenario, controller, **_):  # type: ignore[no-untyped-def]
    """A plug-in objective with two parts that fails on a slab of the box."""
    return _FlakyParts(space)


def broken_factory(*, space, scenario, controller, **_):  # type: ignore[no-untyped-def]
    """A plug-in objective whose builder raises (not a TypeError)."""
    raise ValueError("the factory is broken")


class IdleOptimizer:
    """A plug-in optimizer that evaluates no point at all."""

    def minimize(self, evaluate, dim, *, budget, seed):  # type: ignore[no-untyped-def]
        return None


def closure_plugin(**_):  # type: ignore[no-untyped-def]
    """A plug-in objective that is a local function: it cannot be pickled to a worker."""
    def objective(point, *, seed):  # type: ignore[no-untyped-def]
        return 1.0 + float(point[0]) ** 2

    return objective
