"""Dual annealing (scipy): generalized simulated annealing with local search, one point a call."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import BatchEvaluate, option, restarts


@dataclass(frozen=True, slots=True, kw_only=True)
class DualAnnealing:
    """``scipy.optimize.dual_annealing`` over the unit cube; restarted while budget remains.

    The local search (L-BFGS-B) takes finite differences with step ``fd_step`` in unit
    coordinates: scipy's default (~1.5e-8) is below the campaign's cache grid
    (``CACHE_QUANTUM`` = 1e-6), where every probe would come back from the cache with a zero
    gradient, and a robustness a simulation computes is not differentiable at that scale
    anyway.
    """

    no_local_search: bool = False
    fd_step: float = option(1e-3, above=0.0, high=1.0)

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        from scipy.optimize import dual_annealing

        def f(x: np.ndarray) -> float:
            # L-BFGS-B's finite differences may step past a bound by fd_step
            return float(evaluate(np.clip(np.asarray(x, dtype=float), 0.0, 1.0)[None, :])[0])

        for child in restarts(seed):
            dual_annealing(f, [(0.0, 1.0)] * dim, maxfun=budget, rng=np.random.default_rng(child),
                           no_local_search=self.no_local_search,
                           minimizer_kwargs={"method": "L-BFGS-B",
                                             "options": {"eps": self.fd_step}})
