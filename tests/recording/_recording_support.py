"""Helpers shared by the run-file tests (imported by name: tests/ is not a package)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from edsr.cli import main
from edsr.recording import McapRecorder
from edsr.scenario import Scenario, load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

#: Scenario variants kept short: the literal paper run (ends at 0.05 s on an infeasible QP),
#: and a drivable-HDV run that holds the input when the QP is infeasible.
VARIANTS: dict[str, tuple[str, ...]] = {
    "literal": ("sim.t_final_s=1.0",),
    "drivable_hold": ("sim.t_final_s=1.0", "hdv.policy=drivable", "qp.on_infeasible=hold"),
}
DRIVABLE_FULL = ("hdv.policy=drivable", "qp.on_infeasible=hold")


def scenario(variant: str) -> Scenario:
    return load_scenario("paper", VARIANTS[variant])


def assert_same_trajectory(a: Trajectory, b: Trajectory, *, wall: bool = True) -> None:
    """Every field equal; arrays bit-for-bit, with dtype and shape."""
    for f in dataclasses.fields(a):
        if f.name == "wall_s" and not wall:
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype, f.name
            assert va.shape == vb.shape, f.name
            assert np.ascontiguousarray(va).tobytes() == np.ascontiguousarray(vb).tobytes(), \
                f.name
        else:
            assert va == vb, f.name


def record(path: Path, variant: str, controller: str = "edsr", seed: int = 0,
           **kwargs: object) -> Trajectory:
    return simulate(scenario(variant), controller, seed=seed,
                    recorder=McapRecorder(path, **kwargs))  # type: ignore[arg-type]


def invoke(*args: str) -> tuple[int, dict[str, object] | None, str]:
    """Run ``edsr ARGS`` in-process; (exit code, parsed JSON stdout or None, stderr)."""
    res = CliRunner().invoke(main, list(args))
    out = None
    if "--json" in args and res.stdout.strip():
        out = json.loads(res.stdout)
    return res.exit_code, out, res.stderr
