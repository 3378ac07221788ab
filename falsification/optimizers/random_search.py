"""Uniform random search: the baseline every falsifier must beat."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import MAX_POINTS_AT_ONCE, BatchEvaluate, option


@dataclass(frozen=True, slots=True, kw_only=True)
class UniformRandom:
    """Sample the unit cube uniformly in batches of ``batch`` (fixed, so results never depend
    on the number of workers)."""

    batch: int = option(16, low=1, high=MAX_POINTS_AT_ONCE)

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        rng = np.random.default_rng(seed)
        while True:
            evaluate(rng.random((self.batch, dim)))
