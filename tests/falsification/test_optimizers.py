"""Each optimizer finds a known falsifying region, is deterministic and leaves global RNG alone."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from _falsification_support import OPTIMIZER_NAMES

from falsification.campaign import run_campaign
from falsification.errors import InvalidCampaign
from falsification.optimizers import OPTIMIZERS, StopSearch, get_optimizer


def test_registry_lists_every_optimizer() -> None:
    assert set(OPTIMIZER_NAMES) == set(OPTIMIZERS)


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


def _option_fields() -> list[tuple[str, Any]]:
    """(optimizer, dataclass field) of every built-in's options."""
    from edsr.plugins import load_callable

    return [(name, f) for name, path in OPTIMIZERS.items()
            for f in dataclasses.fields(load_callable(path, role="--optimizer", expected="class"))]


def _ranged_options() -> list[tuple[str, str, tuple, object]]:
    """(optimizer, option, its accepted range, default) of every built-in's ranged option."""
    return [(name, f.name, f.metadata["range"], f.default) for name, f in _option_fields()
            if "range" in f.metadata]


def _outside(bounds: tuple, default: object) -> list[str]:
    """Values just outside the accepted range, as option text (a tuple's first element)."""
    low, high, above, or_zero, below = bounds
    bad = []
    if low is not None:
        bad.append(low - 1 if not (or_zero and low - 1 == 0) else -1)
    if high is not None:
        bad.append(high + 1)
    if above is not None:
        bad.append(above)
    if below is not None:  # de's mutation: scipy takes [0, 2) and raised at 2 (exit 3)
        bad.append(below)
    # 1e400 is a Python literal for inf: beta=1e400 or sigma0=1e400 ran, exit 0, with
    # mean - inf * sd (nan where sd = 0) choosing the points
    infinite = ["1e400", "-1e400"]
    if isinstance(default, tuple):
        rest = ", ".join(map(repr, default[1:]))
        return [repr((b, *default[1:])) for b in bad] + (
            [f"({t}, {rest})" for t in infinite] if isinstance(default[0], float) else [])
    texts = [repr(type(default)(b)) for b in bad]
    return texts + (infinite if isinstance(default, float) else [])


@pytest.mark.parametrize(("name", "key", "bounds", "default"), _ranged_options(),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_an_option_outside_its_range_is_refused_naming_it(name: str, key: str, bounds: tuple,
                                                          default: object) -> None:
    """Each was an internal error (batch=0, sigma0=0, initial=-2: exit 3) or a silent nonsense
    search (beta=-3, patience=-5) before the ranges were declared; the default is accepted."""
    get_optimizer(name, [(key, repr(default))])
    low, high = bounds[0], bounds[1]
    for edge in [b for b in (low, high) if b is not None]:  # the bounds themselves are accepted
        value = (edge, *default[1:]) if isinstance(default, tuple) else type(default)(edge)
        get_optimizer(name, [(key, repr(value))])
    texts = _outside(bounds, default)
    assert texts, (name, key)
    for text in texts:
        with pytest.raises(InvalidCampaign, match=f"{name}'s {key} must be") as info:
            get_optimizer(name, [(key, text)])
        assert info.value.field == "--optimizer-option"


def test_every_numeric_option_of_a_built_in_has_a_range() -> None:
    missing = [f"{name}.{f.name}" for name, f in _option_fields()
               if isinstance(f.default, int | float | tuple) and not isinstance(f.default, bool)
               and "range" not in f.metadata]
    assert missing == []


@pytest.mark.parametrize("text", ["(0.5, 'a')", "()", "(0.5, 1.0, 1.5)", "(0.5, True)",
                                  "(0.5, 1" + "0" * 400 + ")"])
def test_a_tuple_option_needs_the_defaults_length_and_numbers(text: str) -> None:
    """de's mutation=(0.5, 'a') and () ended in exit 3 (the second after 20 simulations, with
    a ledger left behind); (0.5, 1.0, 1.5) was taken and its third entry ignored."""
    with pytest.raises(InvalidCampaign, match="de's mutation is a tuple") as info:
        get_optimizer("de", [("mutation", text)])
    assert info.value.field == "--optimizer-option"
    assert get_optimizer("de", [("mutation", "(0, 1.5)")]).mutation == (0.0, 1.5)


def test_an_integer_too_large_for_a_float_option_is_refused() -> None:
    """beta=1 followed by 400 zeros: float() raised OverflowError, exit 3."""
    with pytest.raises(InvalidCampaign, match="bandit_gp's beta is a float"):
        get_optimizer("bandit_gp", [("beta", "1" + "0" * 400)])
