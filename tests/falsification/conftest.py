"""Shared fixtures: a small 3-D space on disk and campaign builders over synthetic objectives."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if importlib.util.find_spec("falsification") is None:  # not installed: run from the checkout
    sys.path.insert(0, str(ROOT))

from edsr.scenario import load_scenario  # noqa: E402
from falsification.campaign import Campaign  # noqa: E402
from falsification.spaces import load_space_file  # noqa: E402

BOX_TOML = """
name = "box3"
description = "three coordinates with different scales; synthetic objectives only"

[dims.x]
low = -5.0
high = 5.0

[dims.y]
low = 0.0
high = 100.0

[dims.z]
low = 10.0
high = 20.0
"""

@pytest.fixture(scope="session")
def box_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("spaces") / "box3.toml"
    path.write_text(BOX_TOML)
    return path


@pytest.fixture(scope="session")
def paper():  # type: ignore[no-untyped-def]
    return load_scenario("paper")


@pytest.fixture()
def make_campaign(box_file: Path, paper):  # type: ignore[no-untyped-def]
    def make(objective: str = "falsification.synthetic:ball(radius=0.15)", **kw) -> Campaign:
        space = load_space_file(box_file).bind(paper)
        kw.setdefault("controller", "edsr")
        kw.setdefault("optimizer", "random")
        return Campaign(scenario=paper, space=space, objective=objective, **kw)

    return make
