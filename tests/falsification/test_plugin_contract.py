"""What a plug-in (objective or optimizer) can do wrong never sets the verdict: an unknown
controller is bad input whatever the objective, a plug-in that exits or returns a non-number
is a failed simulation, a builder that raises is bad input, and a campaign that simulated
nothing is not "nothing falsified"."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from falsification.cli import falsify

SUPPORT = "_falsification_support"


def _cli(box_file: Path, out: Path, *args: str) -> object:
    return CliRunner().invoke(falsify, ["--space", str(box_file), "--optimizer", "random",
                                        "--budget", "4", "--out", str(out), "--json", *args])


def test_an_unknown_controller_is_bad_input_with_a_plugin_objective(box_file: Path,
                                                                    tmp_path: Path) -> None:
    """It was checked only for the built-in objectives: a plug-in's campaign ran on 'nope'
    and exited 0 (or 2 after writing a ledger)."""
    out = tmp_path / "o"
    res = _cli(box_file, out, "--controller", "nope", "--objective",
               "falsification.synthetic:ball(radius=0.15)")
    assert res.exit_code == 2, res.stdout
    assert json.loads(res.stdout)["error"]["field"] == "--controller"
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("code", [0, 1])
def test_a_plugin_that_exits_is_a_failed_simulation(box_file: Path, tmp_path: Path,
                                                    code: int) -> None:
    """sys.exit in a plug-in ended the command with the plug-in's code and no JSON."""
    res = _cli(box_file, tmp_path / "o", "--controller", "edsr", "--objective",
               f"{SUPPORT}:exiting_plugin(code={code})")
    assert res.exit_code == 3, res.stdout
    data = json.loads(res.stdout)
    assert data["failed_sims"] == data["sims_total"] == 4
    assert "SystemExit" in res.stderr


@pytest.mark.parametrize("joined", ["", "safety+"])
@pytest.mark.parametrize("value", ["-1", "true", "false"])
def test_a_plugin_that_returns_no_number_is_a_failed_simulation(box_file: Path,
                                                                tmp_path: Path,
                                                                value: str, joined: str) -> None:
    """"-1" (a string) counted as a counterexample, and False as 0.0 (not falsified); joined
    to a built-in term with ``+`` it still did (the joined objective took float() of it)."""
    space = ["--space", "eq30"] if joined else []  # box_file maps nothing to a scenario
    res = _cli(box_file, tmp_path / "o", "--controller", "edsr", *space, "--objective",
               f"{joined}{SUPPORT}:returning_plugin(value='{value}')")
    assert res.exit_code == 3, res.stdout
    data = json.loads(res.stdout)
    assert data["failed_sims"] == data["sims_total"] == 4 and data["falsified_runs"] == 0
    assert "not a number" in res.stderr


def test_a_builder_that_raises_is_bad_input(box_file: Path, tmp_path: Path) -> None:
    res = _cli(box_file, tmp_path / "o", "--controller", "edsr", "--objective",
               f"{SUPPORT}:broken_factory")
    assert res.exit_code == 2, res.stdout
    assert "the factory is broken" in json.loads(res.stdout)["error"]["message"]


def test_an_optimizer_that_evaluates_nothing_is_an_internal_error(box_file: Path,
                                                                  tmp_path: Path) -> None:
    """sims_total 0 was reported as "no counterexample found", exit 0."""
    res = CliRunner().invoke(falsify, ["--space", str(box_file), "--controller", "edsr",
                                       "--optimizer", f"{SUPPORT}:IdleOptimizer", "--objective",
                                       "falsification.synthetic:ball(radius=0.15)", "--budget",
                                       "4", "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 3, res.stdout
    assert json.loads(res.stdout)["sims_total"] == 0
    assert "no simulation" in res.stderr


def test_a_space_that_maps_nothing_is_bad_input_for_a_simulated_objective(
        box_file: Path, tmp_path: Path) -> None:
    """A space with dims but no overrides and no builder simulated the base scenario at every
    point and reported "no counterexample found", exit 0. (Synthetic objectives read the
    point itself, so for them such a space is fine.)"""
    res = _cli(box_file, tmp_path / "o", "--controller", "baseline", "--objective", "safety")
    assert res.exit_code == 2, res.stdout
    err = json.loads(res.stdout)["error"]
    assert err["field"] == "overrides" and "maps none of its dims" in err["message"]
    ok = _cli(box_file, tmp_path / "p", "--controller", "baseline", "--objective",
              "falsification.synthetic:ball(radius=0.15)")
    assert ok.exit_code in (0, 1), ok.stdout


@pytest.mark.parametrize("optimizer", ["bandit_gp", "bandit", "bandit_forest"])
def test_failed_simulations_do_not_stop_the_bandits(box_file: Path, tmp_path: Path,
                                                    optimizer: str) -> None:
    """A batch of failures has no parts; its rows of width 1 among rows of width 2 made the
    bandits' parts matrix ragged (exit 3, IndexError or "inhomogeneous shape") at the first
    failed simulation, where random search counted it in failed_sims and went on."""
    res = CliRunner().invoke(falsify, [
        "--space", str(box_file), "--optimizer", optimizer, "--budget", "30", "--runs", "2",
        "--controller", "edsr", "--objective", f"{SUPPORT}:flaky_parts_plugin",
        "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code in (0, 1), res.stderr
    data = json.loads(res.stdout)
    assert 0 < data["failed_sims"] < data["sims_total"]


@pytest.mark.parametrize("option", ["--optimizer", "--objective"])
@pytest.mark.parametrize(("source", "why"), [
    ("def f(:\n", "raised SyntaxError"),
    ("raise RuntimeError('boom at import')\n", "raised RuntimeError: boom at import"),
])
def test_a_plugin_module_that_does_not_import_is_bad_input(box_file: Path, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch,
                                                           option: str, source: str,
                                                           why: str) -> None:
    """An exception other than ImportError while importing the plug-in's module was an
    internal error, exit 3, "internal error: SyntaxError: ...", naming no reference."""
    (tmp_path / "pl_broken_mod.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    res = CliRunner().invoke(falsify, ["--space", str(box_file), "--controller", "edsr",
                                       "--budget", "4", "--out", str(tmp_path / "o"), "--json",
                                       option, "pl_broken_mod:f"]
                             + (["--optimizer", "random"] if option == "--objective" else []))
    assert res.exit_code == 2, res.stdout
    err = json.loads(res.stdout)["error"]
    assert f"{option} 'pl_broken_mod:f'" in err["message"] and why in err["message"], err
    assert "fault of the plug-in" in err["message"] and err["field"] == option


def test_an_optimizer_whose_constructor_raises_is_bad_input(box_file: Path, tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    """It was exit 3, "internal error: ValueError: init boom", naming no reference (a
    builder or objective factory that raises was already bad input)."""
    (tmp_path / "pl_init_raises.py").write_text(
        "class Opt:\n    def __init__(self):\n        raise ValueError('init boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    res = CliRunner().invoke(falsify, ["--space", str(box_file), "--controller", "edsr",
                                       "--objective", "falsification.synthetic:ball(radius=0.15)",
                                       "--budget", "4", "--out", str(tmp_path / "o"), "--json",
                                       "--optimizer", "pl_init_raises:Opt"])
    assert res.exit_code == 2, res.stdout
    err = json.loads(res.stdout)["error"]
    assert "--optimizer 'pl_init_raises:Opt' raised ValueError: init boom" in err["message"], err
    assert err["field"] == "--optimizer"
