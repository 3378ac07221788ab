"""Plug-in controllers on the fast kernel (issue 12 item 5): subclasses of the built-in
controllers that redefine nothing the kernel compiles run on it; any other controller runs on
the reference kernel with a warning, never silently."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from edsr import simulator
from edsr.controllers.event_qp import BaselineController, EdsrController
from edsr.scenario import load_scenario
from edsr.simulator import ReferenceKernelWarning, compiled_form, kernel_for, simulate

SHORT = ["sim.t_final_s=0.3", "sim.stop_on_completion=false"]


class RenamedEdsr(EdsrController):
    name = "my_edsr"


class RenamedBaseline(BaselineController):
    name = "my_baseline"


class OwnCompensator(EdsrController):
    """Redefines eq24: the compiled kernel cannot run it."""

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        return 0.0, 0.0, 0.0, 0.0


class Compensating(BaselineController):
    compensates = True


@pytest.mark.parametrize(("cls", "base"), [(EdsrController, EdsrController),
                                           (RenamedEdsr, EdsrController),
                                           (RenamedBaseline, BaselineController),
                                           (OwnCompensator, None), (Compensating, None)])
def test_compiled_form(cls: type, base: type | None) -> None:
    assert compiled_form(cls) is base


@pytest.mark.parametrize(("cls", "name"), [(RenamedEdsr, "edsr"),
                                           (RenamedBaseline, "baseline")])
def test_a_renamed_subclass_runs_on_the_fast_kernel(cls: type, name: str) -> None:
    sc = load_scenario("paper", SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReferenceKernelWarning)
        mine = simulate(sc, cls(sc), seed=1)
    assert kernel_for(sc, cls(sc)) == "fast" and mine.controller == cls.name
    builtin = simulate(sc, name, seed=1)
    np.testing.assert_array_equal(mine.x, builtin.x)
    np.testing.assert_array_equal(mine.solve_s, builtin.solve_s)  # NaN: solved in the loop


def test_a_controller_without_compiled_form_warns_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(simulator, "_WARNED", set())
    sc = load_scenario("paper", SHORT)
    with pytest.warns(ReferenceKernelWarning, match="OwnCompensator"):
        assert kernel_for(sc, OwnCompensator(sc)) == "reference"
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReferenceKernelWarning)
        traj = simulate(sc, OwnCompensator(sc), seed=1)  # already said: no second warning
    assert np.all(traj.gamma_hat == 0.0)
    # asking for the reference kernel is not a fallback: no warning
    ref = load_scenario("paper", [*SHORT, "sim.kernel=reference"])
    monkeypatch.setattr(simulator, "_WARNED", set())
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReferenceKernelWarning)
        assert kernel_for(ref, OwnCompensator(ref)) == "reference"


def test_simulate_json_names_the_kernel() -> None:
    import json

    from click.testing import CliRunner

    from edsr.cli import main

    for extra, kernel in (([], "fast"), (["--set", "sim.kernel=reference"], "reference")):
        res = CliRunner().invoke(main, ["simulate", "--set", "sim.t_final_s=0.1", *extra,
                                        "--json"])
        assert json.loads(res.stdout)["kernel"] == kernel
