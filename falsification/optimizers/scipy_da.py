"""Dual annealing (scipy): generalized simulated annealing with local search, one point a call."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import BatchEvaluate, restarts


@dataclass(frozen=True, slots=True, kw_only=True)
class DualAnnealing:
    """``scipy.optimize.dual_annealing`` over the unit cube; restarted while budget remains."""

    no_local_search: bool = False

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        from scipy.optimize import dual_annealing

        def f(x: np.ndarray) -> float:
            return float(evaluate(np.asarray(x, dtype=float)[None, :])[0])

        for child in restarts(seed):
            dual_annealing(f, [(0.0, 1.0)] * dim, maxfun=budget, rng=np.random.default_rng(child),
                           no_local_search=self.no_local_search)
