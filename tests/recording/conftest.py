"""Fixtures for the run-file tests: a short run recorded once per session."""

from __future__ import annotations

from pathlib import Path

import pytest
from _recording_support import record

from edsr.trajectory import Trajectory


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Trajectory]:
    """A 1 s drivable-HDV EDSR run on file, and the in-memory trajectory."""
    path = tmp_path_factory.mktemp("runs") / "drivable.mcap"
    return path, record(path, "drivable_hold", extra_metadata={"point": {"kappa": 0.5},
                                                                "robustness": -0.25})
