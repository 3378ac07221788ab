"""Differential evolution (scipy), vectorised so each generation is one parallel batch."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import MAX_POINTS_AT_ONCE, BatchEvaluate, option, restarts


@dataclass(frozen=True, slots=True, kw_only=True)
class DifferentialEvolution:
    """``scipy.optimize.differential_evolution`` with ``updating='deferred'``; restarts when it
    converges. ``population`` is the total population (scipy's ``popsize`` times dim)."""

    population: int = option(20, low=5, high=MAX_POINTS_AT_ONCE)
    # scipy's differential_evolution takes a mutation in [0, 2) only (it raised at the first
    # generation, after the ledger was written: exit 3, and the corrected command refused)
    mutation: tuple[float, float] = option((0.5, 1.0), low=0.0, below=2.0)
    recombination: float = option(0.7, low=0.0, high=1.0)

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        from scipy.optimize import differential_evolution

        def vec(x: np.ndarray) -> np.ndarray:  # scipy passes (dim, S)
            return np.asarray(evaluate(np.ascontiguousarray(np.asarray(x).T)), dtype=float)

        popsize = max(1, math.ceil(self.population / dim))
        for child in restarts(seed):  # one child per restart; the budget ends the loop
            differential_evolution(vec, [(0.0, 1.0)] * dim, popsize=popsize,
                                   mutation=self.mutation, recombination=self.recombination,
                                   maxiter=budget, tol=0.0, atol=0.0, polish=False,
                                   init="latinhypercube", updating="deferred", vectorized=True,
                                   rng=np.random.default_rng(child))
