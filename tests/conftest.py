"""Shared fixtures for the fast unit tests."""

from __future__ import annotations

import numpy as np
import pytest

from edsr.scenario import Scenario, load_scenario


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return load_scenario("paper")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
