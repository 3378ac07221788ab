"""CMA-ES (the ``cma`` package) in unit coordinates with [0, 1] bounds and IPOP restarts.

``cma`` draws from numpy's global generator unless given ``randn``; we pass our own
generator's ``standard_normal`` and a NaN seed so it never touches global state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import MAX_POINTS_AT_ONCE, SIGMA0_MAX, BatchEvaluate, option


@dataclass(frozen=True, slots=True, kw_only=True)
class CmaEs:
    """CMA-ES from a random start; on convergence restart with twice the population (IPOP).

    ``tolx`` is in unit coordinates: finer steps than 1e-2 of a dimension's range do not help a
    falsifier, and stopping there leaves budget for restarts out of a local minimum.
    """

    sigma0: float = option(0.3, above=0.0, high=SIGMA0_MAX)
    # 0: cma's default 4 + floor(3 ln dim)
    popsize: int = option(0, low=2, high=MAX_POINTS_AT_ONCE, or_zero=True)
    tolx: float = option(1e-2, above=0.0)
    tolfun: float = option(1e-4, above=0.0)

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        import cma

        rng = np.random.default_rng(seed)
        popsize = self.popsize or 4 + int(3 * math.log(max(dim, 1)))
        while True:
            opts = cma.CMAOptions()
            opts.set({"bounds": [0.0, 1.0], "popsize": popsize, "seed": math.nan,
                      "randn": lambda *shape: rng.standard_normal(shape),
                      "verbose": -9, "verb_log": 0, "verb_disp": 0, "verb_filenameprefix": "",
                      "maxfevals": budget, "tolfun": self.tolfun, "tolx": self.tolx})
            x0 = rng.random(dim)
            es = cma.CMAEvolutionStrategy(x0, self.sigma0, opts)
            while not es.stop():
                xs = es.ask()
                batch = np.clip(np.asarray(xs, dtype=float), 0.0, 1.0)
                values = evaluate(batch)
                es.tell(xs, [float(v) for v in values])
            popsize *= 2
