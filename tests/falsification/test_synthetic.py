"""The synthetic objectives are not closed-loop runs: each declares ``simulated = False``, so a
campaign over one writes JSON counterexamples, never an MCAP "counterexample" that re-simulates
the space's scenario (a safe run: ``step`` lacked the flag until 2026-12-24)."""

from __future__ import annotations

import dataclasses
import inspect
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from falsification import synthetic
from falsification.cli import falsify
from falsification.objectives import is_simulated

#: Every objective class the module defines (a callable class of its own), so that a new one
#: is covered without a change here.
OBJECTIVE_CLASSES = sorted(
    (cls for _, cls in inspect.getmembers(synthetic, inspect.isclass)
     if cls.__module__ == synthetic.__name__ and "__call__" in vars(cls)),
    key=lambda cls: cls.__name__)


def test_the_module_defines_objective_classes() -> None:
    assert {"Ball", "Safe", "Step"} <= {cls.__name__ for cls in OBJECTIVE_CLASSES}


@pytest.mark.parametrize("cls", OBJECTIVE_CLASSES, ids=lambda cls: cls.__name__)
def test_every_synthetic_objective_declares_it_is_not_simulated(cls: type) -> None:
    assert vars(cls).get("simulated") is False, (
        f"{cls.__name__} must declare simulated: ClassVar[bool] = False")
    if dataclasses.is_dataclass(cls):  # a ClassVar, not a field a spec could set
        assert "simulated" not in {f.name for f in dataclasses.fields(cls)}
    assert not is_simulated(cls)


def test_a_step_campaign_writes_json_counterexamples(box_file: Path, tmp_path: Path) -> None:
    res = CliRunner().invoke(falsify, [
        "--controller", "baseline", "--space", str(box_file), "--objective",
        "falsification.synthetic:step(value=-inf,above=0.3)", "--optimizer", "random",
        "--budget", "20", "--out", str(tmp_path / "c"), "--json"], catch_exceptions=False)
    assert res.exit_code == 1, res.stderr
    [path] = json.loads(res.stdout)["counterexamples"]
    assert Path(path).suffix == ".json"
    assert not list((tmp_path / "c").glob("*.mcap"))
