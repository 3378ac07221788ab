"""Random restarts + Nelder-Mead: a batch of random probes, then a simplex from the best one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import MAX_POINTS_AT_ONCE, BatchEvaluate, option


@dataclass(frozen=True, slots=True, kw_only=True)
class RestartNelderMead:
    """Each restart evaluates ``probes`` uniform points as one batch, then runs bounded
    Nelder-Mead from the best for at most ``local_fevals`` (default ``30 * dim``) evaluations
    with an initial simplex of size ``simplex``."""

    probes: int = option(8, low=1, high=MAX_POINTS_AT_ONCE)
    local_fevals: int = option(0, low=0)
    simplex: float = option(0.15, above=0.0, high=1.0)

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        from scipy.optimize import minimize

        rng = np.random.default_rng(seed)
        fevals = self.local_fevals or 30 * dim

        def f(x: np.ndarray) -> float:
            return float(evaluate(np.clip(np.asarray(x, dtype=float), 0.0, 1.0)[None, :])[0])

        while True:
            probes = rng.random((self.probes, dim))
            x0 = probes[int(np.argmin(evaluate(probes)))]
            simplex = np.vstack([x0] + [np.clip(x0 + self.simplex * e * (1 - 2 * (x0[i] > 0.5)),
                                                0.0, 1.0)
                                        for i, e in enumerate(np.eye(dim))])
            minimize(f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * dim,
                     options={"maxfev": fevals, "initial_simplex": simplex,
                              "xatol": 1e-6, "fatol": 1e-9})
