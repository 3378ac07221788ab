"""Constants and helpers shared by the falsification tests (importable: pytest puts this
folder on sys.path, and a test package named ``falsification`` would shadow the real one)."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OPTIMIZER_NAMES = ("random", "cmaes", "de", "dual_annealing", "nelder_mead")


def subprocess_env() -> dict[str, str]:
    """Environment for child interpreters that must import the checkout's packages."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    return env
