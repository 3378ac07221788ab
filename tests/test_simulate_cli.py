"""The ``edsr`` CLI: JSON contract and exit codes (0 ok, 1 violated, 2 bad input)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from edsr.trajectory import CONTRACT_KEYS as CONTRACT


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "edsr", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_simulate_json_prints_every_contract_key(controller):
    proc = run("simulate", "--controller", controller, "--json")
    assert proc.returncode in (0, 1), proc.stderr
    out = json.loads(proc.stdout)  # exactly one JSON object on stdout
    for key in CONTRACT:
        assert key in out, key
    assert out["controller"] == controller
    assert (proc.returncode == 0) == (out["min_barrier"] >= 0)


def test_unsafe_run_exits_1():
    proc = run("simulate", "--controller", "baseline", "--json", "--set",
               "qp.on_infeasible='hold'")
    out = json.loads(proc.stdout)
    assert out["min_barrier"] < 0
    assert proc.returncode == 1


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("simulate", "no-such-scenario"), "no-such-scenario"),
        (("simulate", "--set", "vehicles.B=[20, 0, 0, nan]"), "B"),
        (("simulate", "--set", "vehicles.A=[50, 4, 0, -29]"), "A"),
        (("simulate", "--set", "cav.v_min=0"), "v_min"),
        (("simulate", "--set", "cav.v_min=-5"), "v_min"),
        (("simulate", "--controller", "mpc"), "controller"),
        (("simulate", "--set", "attack.kappa"), "KEY=VALUE"),
        (("simulate", "--set", "=3"), "empty key"),
        (("simulate", "--set", "attack.nope=3"), "nope"),
        (("simulate", "--seed", "abc"), "seed"),
    ],
)
def test_bad_input_exits_2_naming_the_field(args, needle):
    proc = run(*args)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_scenario_file_path(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[cav]\nv_min = 'fast'\n")
    proc = run("simulate", str(bad))
    assert proc.returncode == 2
    assert "v_min" in proc.stderr and "broken.toml" in proc.stderr


def test_a_nan_barrier_is_never_safe():
    """A barrier that is NaN somewhere is not >= 0 there: the run is UNSAFE (exit 1), its
    minimum is NaN (null in JSON), and the interval is listed. Python's ``min`` skipped a NaN
    that was not first, so this run (A starts on H, at a speed of 1e-200 m/s: b_A-H is 0/0)
    was called safe with exit 0."""
    proc = run("simulate", "paper", "--json", "--set", "vehicles.A=[10.0, 4.0, 0.0, 1e-200]",
               "--set", "cav.v_min=1e-300")
    out = json.loads(proc.stdout)
    assert out["min_barrier_by_pair"]["A-H"] is None
    assert out["min_barrier"] is None
    assert "A-H" in out["unsafe_intervals"]
    assert proc.returncode == 1, proc.stderr


def test_a_nan_barrier_is_unsafe_for_every_consumer():
    """The same NaN barrier through the other doors: ``safety_margin`` (the gate's
    ``safety_robustness``, forward invariance's margin) returned 2.0, and the falsifier's
    ``safety`` objective, called directly, the minimum over the other parts (Python's ``min``
    skips a NaN that is not first). Both are -inf now: never safe, as ``edsr simulate`` says."""
    import math

    from edsr.run_margins import safety_margin
    from edsr.scenario import load_scenario
    from edsr.simulator import simulate
    from falsification.objectives import make_objective
    from falsification.spaces import get_space

    sets = ["vehicles.A=[10.0, 4.0, 0.0, 1e-200]", "cav.v_min=1e-300"]
    sc = load_scenario("paper", sets)
    traj = simulate(sc, "edsr", seed=0)
    assert safety_margin(traj) == -math.inf
    from edsr.properties import forward_invariance

    assert "A-H=nan" in forward_invariance(traj).detail  # it named A-B=inf, a pair far apart
    space = get_space("eq30").bind(sc, controller="edsr")
    objective = make_objective("safety", space=space, scenario=sc, controller="edsr")
    parts = objective.parts_of(traj)
    assert -math.inf in parts and not any(math.isnan(p) for p in parts)
    from falsification.stl import parse_stl  # its STL form agrees (it was NaN: a failed sim)

    assert parse_stl("always(b_A_H >= 0)").parts(traj) == (-math.inf,)
    assert safety_margin(simulate(load_scenario("paper"), "edsr", seed=0)) > 0  # the control


@pytest.mark.parametrize(("kernel", "sets", "code"), [
    # positions at +-1.7e308 m: their difference overflows (with_crossings' subtraction)
    ("fast", ("vehicles.A=[1.7e308, 4.0, 0.0, 29.0]", "vehicles.H=[-1.7e308, 4.0, 0.0, 28.0]"),
     1),
    ("reference", ("vehicles.A=[1.7e308, 4.0, 0.0, 29.0]",
                   "vehicles.H=[-1.7e308, 4.0, 0.0, 28.0]"), 1),
    # H hurled ~1e298 m: eq19's ellipse rows of the reference kernel overflow
    ("reference", ("hdv.disturbance_bound=1e300",), 1),
    # eq16's rate 1e300: the reference kernel's Goldfarb-Idnani objective overflows
    ("reference", ("clf.c3=1e300",), 0),   # (from the sixth sample on)
])
def test_an_overflow_is_a_value_not_numpy_noise_on_stderr(kernel, sets, code):
    """An accepted extreme input whose barriers or eq19 rows overflow to inf or NaN: the
    verdict judges those values (a NaN barrier is unsafe), and stderr carries no numpy
    RuntimeWarning with its source line, on either kernel (the fast kernel computes the same
    values in compiled code, silently). Until 2026-12-25 ``simulate`` printed 'RuntimeWarning:
    overflow encountered in multiply' and the line of code, up to 30 such lines a run (a probe
    by helper 101)."""
    args = ["simulate", "--json", "--set", "sim.t_final_s=0.3", "--set",
            "qp.on_infeasible=hold", "--set", f"sim.kernel={kernel}"]
    for s in sets:
        args += ["--set", s]
    proc = run(*args)
    assert proc.returncode == code, proc.stderr
    assert "Warning" not in proc.stderr, proc.stderr
    json.loads(proc.stdout)
