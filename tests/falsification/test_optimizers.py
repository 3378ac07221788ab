"""Each optimizer finds a known falsifying region, is deterministic and leaves global RNG alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _falsification_support import OPTIMIZER_NAMES

from falsification.campaign import run_campaign
from falsification.errors import InvalidCampaign
from falsification.optimizers import OPTIMIZERS, StopSearch, get_optimizer


def test_registry_lists_every_optimizer() -> None:
    assert set(OPTIMIZER_NAMES) <= set(OPTIMIZERS)


@pytest.mark.parametrize("name", OPTIMIZER_NAMES)
def test_optimizer_finds_the_falsifying_ball(name: str, make_campaign) -> None:
    # A ball of radius 0.15 (1.4% of the box) beside a decoy basin of half the box: FR >= 0.8
    # over 10 runs of 300 simulations (uniform random alone has P(miss a run) = 1.4%).
    c = make_campaign(optimizer=name, budget=300, runs=10, seed=11)
    result = run_campaign(c)
    assert result.falsified_runs >= 8, result
    centre = np.array([0.8, 0.2, 0.8])
    for run in result.run_results:
        if not run.falsified:
            continue
        u = np.array(c.space.to_unit(list(run.best_point.values())))
        assert np.linalg.norm(u - centre) < 0.15  # the counterexample is in the known region
        assert run.best_robustness < 0
        assert run.sims_to_falsify is not None and run.sims_to_falsify <= 300


@pytest.mark.parametrize("name", OPTIMIZER_NAMES)
def test_optimizer_is_deterministic_and_ignores_global_state(name: str) -> None:
    def trace(global_seed: int) -> list[list[float]]:
        np.random.seed(global_seed)  # noqa: NPY002 - the legacy global state is under test
        asked: list[list[float]] = []

        def evaluate(batch: np.ndarray) -> np.ndarray:
            asked.extend(np.asarray(batch).tolist())
            if len(asked) >= 60:
                raise StopSearch
            return np.linalg.norm(np.asarray(batch) - 0.3, axis=1)

        state = np.random.get_state()[1].copy()  # noqa: NPY002
        with pytest.raises(StopSearch):
            get_optimizer(name).minimize(evaluate, 4, budget=60,
                                         seed=np.random.SeedSequence(5))
        assert np.array_equal(np.random.get_state()[1], state), "touched global RNG"  # noqa: NPY002
        return asked

    first = trace(1)
    assert first == trace(2)
    assert all(0.0 <= x <= 1.0 for p in first for x in p)


def test_unknown_optimizer_is_named() -> None:
    with pytest.raises(InvalidCampaign, match="'simplex'"):
        get_optimizer("simplex")


def test_a_third_party_optimizer_by_import_path(make_campaign) -> None:
    c = make_campaign(optimizer="falsification.optimizers.random_search:UniformRandom",
                      budget=50, runs=1)
    assert run_campaign(c).sims_total >= 1
    assert math.isfinite(run_campaign(c).best_robustness)
