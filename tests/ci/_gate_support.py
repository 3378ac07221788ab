"""Helpers of the gate tests: deliberately broken controllers, config files, the CLI runner."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from click.testing import CliRunner, Result

from ci.cli import gate
from edsr.controllers.event_qp import EdsrController

ROOT = Path(__file__).resolve().parents[2]
COMMITTED_BASELINES = ROOT / "ci" / "baselines.json"


class FlippedCompensator(EdsrController):
    """EDSR with the compensator's sign flipped: u = u^s + gamma_hat (eq23 broken)."""

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        ga, gb, ra, rb = EdsrController.compensation(self, t, eps_a, eps_b, rho_a, rho_b)
        return -ga, -gb, ra, rb


class WeakCompensator(EdsrController):
    """EDSR whose compensation is 1 % short: u = u^s - 0.99 gamma_hat (eq23 a little off). On
    ``safe`` the worst barrier is the constant lane margin (2.0), so no safety check moves."""

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        ga, gb, ra, rb = EdsrController.compensation(self, t, eps_a, eps_b, rho_a, rho_b)
        return 0.99 * ga, 0.99 * gb, ra, rb


class NoEllipseRows(EdsrController):
    """EDSR whose QP silently drops the eq4 ellipse CBF rows (keeps speed and lane rows)."""

    def __init__(self, scenario: Any) -> None:
        super().__init__(scenario)
        self._sc = scenario.replace(cbf=dataclasses.replace(scenario.cbf,
                                                            enabled=("speed", "lane")))


class Crashing(EdsrController):
    """EDSR that raises at the third sample."""

    def on_sample(self, obs: Any, memory: Any) -> Any:
        if obs.k == 2:
            raise RuntimeError("controller bug at k=2")
        return EdsrController.on_sample(self, obs, memory)


def import_path(cls: type) -> str:
    """``module:Class`` for :data:`edsr.controllers.CONTROLLERS`."""
    return f"{cls.__module__}:{cls.__qualname__}"


def _toml(v: Any) -> str:
    return json.dumps(v)  # TOML accepts JSON strings, numbers, booleans and arrays


def write_config(path: Path, cases: list[dict[str, Any]], *, baselines: Path,
                 corpus: list[Path] | None = None, extra: str = "") -> Path:
    """Write a gate config whose root is the repository (scenarios resolve as in ci/)."""
    lines = ["[gate]", f"root = {_toml(str(ROOT))}", f"baselines = {_toml(str(baselines))}",
             "", "[corpus]", f"dirs = {_toml([str(p) for p in corpus or []])}", extra]
    for c in cases:
        lines.append("[[case]]")
        lines.extend(f"{k} = {_toml(v)}" for k, v in c.items())
    path.write_text("\n".join(lines) + "\n")
    return path


def run(*args: str) -> Result:
    """Invoke ``edsr gate`` in-process."""
    return CliRunner().invoke(gate, list(args), catch_exceptions=False)


def run_json(*args: str) -> tuple[int, dict[str, Any]]:
    """Invoke ``edsr gate --json``; return (exit code, the JSON object)."""
    res = run(*args, "--json")
    assert res.stdout.count("\n") == 1, res.stdout  # exactly one JSON object
    return res.exit_code, json.loads(res.stdout)


def by_status(report: dict[str, Any], status: str) -> dict[str, dict[str, Any]]:
    """Checks of one status, by name."""
    return {c["name"]: c for c in report["checks"] if c["status"] == status}
