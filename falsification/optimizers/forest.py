"""A random-forest surrogate: the bandit's ``local="forest"`` arms (``bandit_forest``).

The part is modelled by :data:`TREES` extremely randomised regression trees (Geurts, Ernst,
Wehenkel 2006: at every node one threshold drawn uniformly per coordinate, the split that
most reduces the squared error kept), each grown to :data:`MIN_SPLIT` on a bootstrap sample
of the points seen; the model's mean and spread at a candidate are the mean and the standard
deviation of the trees' predictions there, as in SMAC's random-forest surrogate (Hutter,
Hoos, Leyton-Brown 2011). A tree is piecewise constant along the coordinates, so a part that
jumps (a band of one coordinate where the run lives on, speed margins that differ between
neighbours inside it) is modelled where a squared-exponential GP, which assumes one smooth
length per coordinate, is not; it cannot follow a slope beyond the points seen, which a GP
does. ``docs/FALSIFICATION.md`` has the measurements: on ``baseline_hdv_narrow_drivable``
the forest needs about 0.6 of the GP arms' simulations, on the six other benchmark problems
more. Periodic coordinates are split as intervals of [0, 1). The tree is a compiled loop
(``edsr.jit.njit``); its random numbers are drawn by the caller's generator, so a seed
replays the same picks.
"""

from __future__ import annotations

import numpy as np

from edsr.jit import njit

from .surrogate import choose, standardised

#: Trees per model (30: about 18 ms per play at 300 points on this machine's cores).
TREES = 30
#: A node with fewer points than this is a leaf.
MIN_SPLIT = 3


@njit
def _tree(X: np.ndarray, y: np.ndarray, U: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Grow one tree on ``(X, y)`` and return its prediction at each row of ``C``. Node ``k``
    owns ``order[start[k]:stop[k]]`` and draws its thresholds from ``U[k]`` (a tree of ``n``
    points has at most ``2 n - 1`` nodes)."""
    n, dim = X.shape
    cap = 2 * n + 1
    feat = np.full(cap, -1)
    thr = np.zeros(cap)
    left = np.full(cap, -1)
    right = np.full(cap, -1)
    val = np.zeros(cap)
    order = np.arange(n)
    start = np.zeros(cap, dtype=np.int64)
    stop = np.zeros(cap, dtype=np.int64)
    stack = np.zeros(cap, dtype=np.int64)
    nodes = 1
    stop[0] = n
    top = 1
    stack[0] = 0
    lo = np.empty(dim)
    hi = np.empty(dim)
    t = np.empty(dim)
    while top > 0:
        top -= 1
        k = stack[top]
        a, b = start[k], stop[k]
        cnt = b - a
        s = 0.0
        ymin, ymax = np.inf, -np.inf
        for i in range(a, b):
            v = y[order[i]]
            s += v
            ymin = min(ymin, v)
            ymax = max(ymax, v)
        val[k] = s / cnt
        if cnt < MIN_SPLIT or ymax == ymin:
            continue
        for f in range(dim):
            lo[f] = np.inf
            hi[f] = -np.inf
        for i in range(a, b):
            for f in range(dim):
                x = X[order[i], f]
                lo[f] = min(lo[f], x)
                hi[f] = max(hi[f], x)
        best, bf = -np.inf, -1
        for f in range(dim):
            if hi[f] <= lo[f]:
                continue
            t[f] = lo[f] + U[k, f] * (hi[f] - lo[f])
            nl, sl = 0, 0.0
            for i in range(a, b):
                if X[order[i], f] <= t[f]:
                    nl += 1
                    sl += y[order[i]]
            nr = cnt - nl
            if nl == 0 or nr == 0:
                continue
            sr = s - sl
            g = sl * sl / nl + sr * sr / nr
            if g > best:
                best, bf = g, f
        if bf < 0:
            continue
        # order[a:b], points left of the split first, each side in its old order
        tmp = order[a:b].copy()
        j = a
        for i in range(cnt):
            if X[tmp[i], bf] <= t[bf]:
                order[j] = tmp[i]
                j += 1
        mid = j
        for i in range(cnt):
            if X[tmp[i], bf] > t[bf]:
                order[j] = tmp[i]
                j += 1
        feat[k], thr[k] = bf, t[bf]
        left[k], right[k] = nodes, nodes + 1
        start[nodes], stop[nodes] = a, mid
        start[nodes + 1], stop[nodes + 1] = mid, b
        stack[top] = nodes + 1
        stack[top + 1] = nodes
        top += 2
        nodes += 2
    out = np.empty(C.shape[0])
    for c in range(C.shape[0]):
        k = 0
        while feat[k] >= 0:
            k = left[k] if C[c, feat[k]] <= thr[k] else right[k]
        out[c] = val[k]
    return out


def forest_pick(X: np.ndarray, y: np.ndarray, candidates: np.ndarray,
                rng: np.random.Generator, *, beta: float, acquisition: str) -> np.ndarray:
    """The candidate a forest fit to ``(X, y)`` rates best (:func:`surrogate.choose`: lowest
    ``mean - beta * sd``, or ``"pof"`` most likely below 0), mean and sd over the trees."""
    mean, sd, zero = forest_posterior(X, y, candidates, rng)
    return choose(candidates, mean, sd, zero, beta=beta, acquisition=acquisition)


def forest_posterior(X: np.ndarray, y: np.ndarray, candidates: np.ndarray,
                     rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """The forest's mean and sd at each candidate and where 0 lies, in standardised units of
    ``y`` (:func:`surrogate.standardised`)."""
    z, zero = standardised(np.asarray(y, dtype=float))
    n, dim = X.shape
    C = np.ascontiguousarray(candidates, dtype=float)
    P = np.empty((TREES, len(C)))
    for i in range(TREES):
        boot = rng.integers(0, n, n)
        U = rng.random((2 * n + 1, dim))
        P[i] = _tree(np.ascontiguousarray(X[boot], dtype=float), z[boot], U, C)
    return P.mean(axis=0), P.std(axis=0), zero
