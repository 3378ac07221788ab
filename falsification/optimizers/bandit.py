"""A multi-armed bandit over the requirement's conjuncts, each arm a CMA-ES on its own part.

The robustness of a conjunction is the minimum of its parts, and that minimum hides structure:
on the paper's scenarios a constant lane margin (2.0) is the minimum over most of a search box
while the speed margins underneath vary. Following "multi-armed bandits for Boolean connectives
in hybrid system falsification" (Zhang, Hasuo, Arcaini, CAV 2019), each conjunct is an arm, and
falsifying any one conjunct falsifies the conjunction. An arm is a CMA-ES minimising that part
alone; a play is one generation. The bandit plays the arm whose best value is fewest of its own
standard deviations above zero (``best_k / std_k``, the most promising), minus a UCB-style
exploration bonus ``c sqrt(ln N / n_k)``. Parts that were constant over every point seen so
far are not played (nothing to climb); when all are, the minimum itself is the only arm. An arm
whose CMA-ES stops restarts from the best point seen for its part (shared across arms).

With ``local="gp"`` (the ``bandit_gp`` optimizer, the default of ``edsr falsify``) an arm is a
Gaussian-process model of its part instead (:mod:`falsification.optimizers.surrogate`), refit
on every point seen, and a play adds the one point of lowest lower confidence bound
``mean - beta * sd`` among uniform candidates, perturbations of the part's best points and
(``faces``) those points with one coordinate at a bound; ``bandit_gp`` fits one length scale
per dimension (``kernel="ard"``) and rests an arm whose part has stalled (``patience``).
``bandit_forest`` is the same with a random-forest model of each part
(:mod:`falsification.optimizers.forest`) in place of the GP. With ``boundary`` > 0 some plays
bisect between two points across which a part jumps (:func:`boundary_midpoint`) instead, and
with ``switch`` > 0 some of those sample beside a located jump at fresh values of the
coordinates it does not depend on (:func:`switch_point`).

The optimizer reads the per-conjunct robustness through ``evaluate.evaluate_parts`` (the
campaign's evaluator provides it); given a plain ``evaluate`` it has one arm, the minimum.
Periodic dimensions (``evaluate.periodic``) are searched without bounds and wrap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidCampaign
from . import MAX_POINTS_AT_ONCE, SIGMA0_MAX, BatchEvaluate, option


@dataclass(frozen=True, slots=True, kw_only=True)
class ConjunctBandit:
    """Bandit over the conjuncts; each arm a CMA-ES.

    Parameters
    ----------
    initial : int
        Uniform points evaluated first (0: ``max(6, dim)``).
    popsize : int
        CMA-ES population of every arm (0: ``4 + floor(3 ln dim)``, halved, at least 4).
    sigma0 : float
        Initial step size of an arm, in unit coordinates.
    explore : float
        Weight ``c`` of the exploration bonus.
    patience : int
        An arm that has not improved its part for this many of its plays restarts (0: only
        when its CMA-ES stops); a ``gp`` arm is rested instead: not played while another arm
        is not stale (when every arm is, all start afresh).
    uniform : int
        Uniform points added to every play (global exploration beside the arms' local search;
        they inform every arm's restarts).
    design : str
        The initial points: ``"uniform"`` or ``"lhs"`` (a Latin hypercube, one point per
        stratum of every coordinate).
    local : str
        What an arm is: ``"cmaes"`` (one CMA-ES generation per play), ``"gp"`` (one point per
        play, the lowest lower confidence bound of a Gaussian-process model of the arm's part,
        :mod:`falsification.optimizers.surrogate`, over uniform candidates and perturbations of
        the part's best points) or ``"forest"`` (the same with a random-forest model,
        :mod:`falsification.optimizers.forest`). ``patience``, ``beta``, ``faces`` and
        ``acquisition`` apply to ``gp`` and ``forest`` arms, ``kernel`` to ``gp`` arms.
    beta : float
        The ``gp`` arms' confidence weight (``mean - beta * sd``).
    kernel : str
        The ``gp`` arms' length scales: ``"iso"`` (one for every dimension, picked from a short
        grid at every play) or ``"ard"`` (one per dimension, by marginal likelihood, each play
        continuing the arm's last fit: a dimension the part does not depend on gets a long
        one).
    faces : int
        The ``gp`` arms' candidates also include the projections of the part's ``faces`` best
        points (at most 3, the points the perturbations start from) onto every face of the box
        (one coordinate, not a periodic one, set to its low or its high bound): an attack's
        amplitude, growth rate or onset often pushes a part furthest at a bound. ``popsize``
        and ``sigma0`` apply to ``cmaes`` arms only.
    acquisition : str
        How a ``gp`` arm picks its point among the candidates (never one already evaluated):
        ``"lcb"`` (the lowest ``mean - beta sd``) or ``"pof"`` (the most likely to be below 0,
        the largest ``(0 - mean) / sd`` in the part's units: a candidate the GP is sure lies
        above 0 is worth nothing, however low its mean). Measured in docs/FALSIFICATION.md;
        ``lcb`` is the default.
    boundary : float
        The probability that a play is a boundary play instead of the arm's (0, the default:
        never): the midpoint of the pair of points seen across which a part jumps most per
        unit distance, relative to its margin (:func:`boundary_midpoint`). Consecutive boundary
        plays bisect toward a discontinuity, where a hybrid system's failures often sit (a
        mode switch; on the benchmark's hdv problem the failing band lies where the HDV's
        heading switches B's behaviour) and where a smooth model sees no slope.
    boundary_min : float
        A boundary play bisects no pair closer than this (unit coordinates), and asks no
        midpoint within half of it of a point already evaluated.
    switch : float
        The probability that a boundary play, once it has bisected some pair to within
        :data:`SWITCH_NEAR`, is a switch play instead (0, the default: never): a point beside
        that jump with the coordinates it does not depend on drawn afresh
        (:func:`switch_point`), because a failure at a switch may exist for some settings of
        the other coordinates only (on the hdv problem, for ~80 % of them).
    switch_width : float
        How far past the jump, toward its lower side, a switch play goes (unit coordinates;
        the hdv problem's band is 0.01-0.07 wide).
    """

    initial: int = option(0, low=0, high=MAX_POINTS_AT_ONCE)
    popsize: int = option(0, low=2, high=MAX_POINTS_AT_ONCE, or_zero=True)
    sigma0: float = option(0.25, above=0.0, high=SIGMA0_MAX)
    explore: float = option(0.5, low=0.0)
    patience: int = option(0, low=0)
    uniform: int = option(0, low=0, high=MAX_POINTS_AT_ONCE)
    design: str = "uniform"
    local: str = "cmaes"
    beta: float = option(2.0, low=0.0)
    kernel: str = "iso"
    faces: int = option(0, low=0, high=3)
    acquisition: str = "lcb"
    boundary: float = option(0.0, low=0.0, high=1.0)
    boundary_min: float = option(0.002, above=0.0, high=1.0)
    switch: float = option(0.0, low=0.0, high=1.0)
    switch_width: float = option(0.02, above=0.0, high=1.0)

    def __post_init__(self) -> None:
        if self.design not in ("uniform", "lhs"):
            raise InvalidCampaign(f"--optimizer-option design={self.design!r}: the bandit's "
                                  "design is 'uniform' or 'lhs'")
        if self.local not in ("cmaes", "gp", "forest"):
            raise InvalidCampaign(f"--optimizer-option local={self.local!r}: the bandit's "
                                  "arms are 'cmaes', 'gp' or 'forest'")
        if self.acquisition not in ("lcb", "pof"):
            raise InvalidCampaign(f"--optimizer-option acquisition={self.acquisition!r}: the "
                                  "gp arms' acquisition is 'lcb' or 'pof'")
        if self.kernel not in ("iso", "ard"):
            raise InvalidCampaign(f"--optimizer-option kernel={self.kernel!r}: the gp arms' "
                                  "kernel is 'iso' or 'ard'")

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        import cma

        rng = np.random.default_rng(seed)
        parts_of = getattr(evaluate, "evaluate_parts", None)

        def ask(batch: np.ndarray) -> np.ndarray:
            if parts_of is None:
                return np.asarray(evaluate(batch), dtype=float)[:, None]
            return np.asarray(parts_of(batch)[1], dtype=float)

        periodic = np.asarray(getattr(evaluate, "periodic", (False,) * dim), dtype=bool)
        lower: list[float | None] = [None if p else 0.0 for p in periodic]
        upper: list[float | None] = [None if p else 1.0 for p in periodic]
        popsize = self.popsize or max(4, (4 + int(3 * math.log(max(dim, 1)))) // 2)

        n0 = self.initial or max(6, dim)
        if self.design == "lhs":
            xs = (np.argsort(rng.random((dim, n0)), axis=1).T + rng.random((n0, dim))) / n0
        else:
            xs = rng.random((n0, dim))
        X = list(xs)
        P = list(ask(xs))
        m = len(P[0])
        plays = np.zeros(m + 1)
        arms: dict[int, Any] = {}
        stale = np.zeros(m + 1)
        lengths: dict[int, np.ndarray] = {}  # a gp arm's last per-dimension fit
        bisected: set[tuple[int, int]] = set()  # pairs whose midpoint was asked
        resolved: list[tuple[int, int]] = []  # bisected pairs closer than SWITCH_NEAR

        def parts_matrix() -> np.ndarray:
            return np.asarray(P, dtype=float)

        def new_arm(k: int) -> Any:
            A = parts_matrix()
            col = _part(A, k, m)
            x0 = X[int(np.argmin(col))]
            if k in arms:  # a restart: from the best point, with a fresh step size
                x0 = np.where(rng.random(dim) < 0.5, x0, rng.random(dim))
            opts = cma.CMAOptions()
            opts.set({"bounds": [lower, upper], "popsize": popsize, "seed": math.nan,
                      "randn": lambda *shape: rng.standard_normal(shape),
                      "verbose": -9, "verb_log": 0, "verb_disp": 0, "verb_filenameprefix": "",
                      "maxfevals": budget, "tolx": 1e-3, "tolfun": 1e-6})
            return cma.CMAEvolutionStrategy(np.clip(x0, 0.0, 1.0), self.sigma0, opts)

        while True:
            A = parts_matrix()
            spread = A.std(axis=0)
            live = [k for k in range(m) if spread[k] > 1e-12]
            candidates = live or [m]
            if self.local != "cmaes" and self.patience:
                fresh = [k for k in candidates if stale[k] < self.patience]
                if not fresh:
                    stale[:] = 0
                candidates = fresh or candidates
            total = plays.sum() + 1
            scores = []
            for k in candidates:
                col = _part(A, k, m)
                sd = float(col.std()) or 1.0
                bonus = self.explore * math.sqrt(math.log(total + 1) / (plays[k] + 1))
                scores.append(float(col.min()) / sd - bonus)
            k = candidates[int(np.argmin(scores))]
            if self.boundary and rng.random() < self.boundary:
                if resolved and self.switch and rng.random() < self.switch:
                    pt = switch_point(np.asarray(X), A, live, resolved, periodic, lengths, rng,
                                      self.switch_width)
                    X.append(pt)
                    P += list(ask(pt[None, :]))
                    continue
                mid = boundary_midpoint(np.asarray(X), A, live, periodic,
                                        self.boundary_min, bisected, resolved)
                if mid is not None:
                    X.append(mid)
                    P += list(ask(mid[None, :]))
                    continue
            if self.local != "cmaes":
                col = _part(A, k, m)
                batch = np.vstack([self._model_point(np.asarray(X), col, periodic, rng,
                                                     lengths, k),
                                   rng.random((self.uniform, dim))])
                parts = ask(batch)
                X += list(batch)
                P += list(parts)
                plays[k] += 1
                new = _part(parts, k, m)
                stale[k] = 0 if new.min() < col.min() else stale[k] + 1
                continue
            es = arms.get(k)
            if es is None or es.stop() or (self.patience and stale[k] >= self.patience):
                es = arms[k] = new_arm(k)
                stale[k] = 0
            before = float(_part(A, k, m).min())
            cand = es.ask()
            batch = np.asarray(cand, dtype=float)
            batch = np.where(periodic, np.mod(batch, 1.0), np.clip(batch, 0.0, 1.0))
            batch = np.vstack([batch, rng.random((self.uniform, dim))])
            parts = ask(batch)
            X += list(batch)
            P += list(parts)
            values = _part(parts, k, m)[:len(cand)]
            es.tell(cand, [float(v) for v in values])
            plays[k] += 1
            stale[k] = 0 if values.min() < before else stale[k] + 1

    def _model_point(self, X: np.ndarray, col: np.ndarray, periodic: np.ndarray,
                     rng: np.random.Generator, lengths: dict[int, np.ndarray],
                     arm: int) -> np.ndarray:
        """The next point of a ``gp`` or ``forest`` arm: the model's pick (``acquisition``)
        among 128 uniform candidates, Gaussian perturbations (0.03, 0.1, 0.3) of the part's 3
        best points and (``faces``) their projections onto the box's faces. ``lengths[arm]``:
        a ``gp`` arm's per-dimension length scales (``kernel="ard"``), refit."""
        from .surrogate import ARD_FIT_POINTS, fit_lengths, lcb_pick, modelled

        dim = X.shape[1]
        best = X[np.argsort(col, kind="stable")[:3]]
        local = [b + s * rng.standard_normal((21, dim)) for b in best for s in (0.03, 0.1, 0.3)]
        cand = np.vstack([rng.random((128, dim)), *local])
        cand = np.where(periodic, np.mod(cand, 1.0), np.clip(cand, 0.0, 1.0))
        if self.faces:
            cand = np.vstack([cand, _faces(best[:self.faces], periodic)])
        cand = _unseen(cand, X, periodic)
        if not len(cand):
            return rng.random((1, dim))
        if self.local == "forest":
            from .forest import forest_pick
            return forest_pick(X, col, cand, rng, beta=self.beta,
                               acquisition=self.acquisition)[None, :]
        if self.kernel == "ard":
            lengths[arm] = fit_lengths(*modelled(X, col, ARD_FIT_POINTS), periodic,
                                       lengths.get(arm))
        return lcb_pick(X, col, cand, periodic=periodic, beta=self.beta,
                        lengths=lengths.get(arm), acquisition=self.acquisition)[None, :]


#: A part's jump between two points counts when it is at least this fraction of the smaller
#: of its two values (its margin to falsification there).
BOUNDARY_JUMP = 0.2
#: Pairs are sought among at most this many points (the lowest half by robustness, then the
#: most recent): the pair matrix is quadratic in it.
BOUNDARY_POINTS = 200
#: A bisected pair closer than this (unit coordinates) has located its jump well enough for a
#: switch play to start from it.
SWITCH_NEAR = 0.2
#: A switch play keeps the coordinates whose length scale (the jumping part's ARD fit) is
#: below this, and draws the others afresh.
SWITCH_LENGTH = 0.25


def boundary_midpoint(X: np.ndarray, A: np.ndarray, live: list[int], periodic: np.ndarray,
                      dmin: float, bisected: set[tuple[int, int]],
                      resolved: list[tuple[int, int]] | None = None) -> np.ndarray | None:
    """The next point of a boundary play: the midpoint of the pair of evaluated points (rows
    of ``X``, parts ``A``) across which a live part jumps most per unit distance, or None.

    A part's jump between two points is measured against the smaller of its two values
    (``|a - b| / min(a, b)``, unitless: a drop from 10 to 5.6 m/s of margin counts, a wobble
    of 1 % of a lane margin does not); pairs whose largest jump is below
    :data:`BOUNDARY_JUMP`, pairs closer than ``dmin`` (unit coordinates) and pairs already
    bisected (``bisected``, updated here) are skipped, and so is a midpoint within
    ``dmin / 2`` of a point already evaluated. Halving the pair that holds a jump doubles its
    score, so consecutive boundary plays bisect toward the discontinuity; a failed simulation
    (its penalty) is no boundary and is left out. A bisected pair closer than
    :data:`SWITCH_NEAR` is appended to ``resolved`` (for :func:`switch_point`)."""
    from ..campaign import FAILED_PENALTY

    rows = np.flatnonzero((A < FAILED_PENALTY).all(axis=1)) if live else np.arange(0)
    if len(rows) > BOUNDARY_POINTS:
        low = rows[np.argsort(A[rows].min(axis=1), kind="stable")[:BOUNDARY_POINTS // 2]]
        recent = np.setdiff1d(rows, low)[-(BOUNDARY_POINTS - len(low)):]
        rows = np.concatenate([low, recent])
    if len(rows) < 2:
        return None
    Xr, Z = X[rows], A[np.ix_(rows, np.asarray(live, dtype=np.intp))]
    dist = np.sqrt((_gaps(Xr, Xr, periodic) ** 2).sum(axis=2))
    jump = _relative_jump(Z[:, None, :], Z[None, :, :]).max(axis=2)
    score = np.where((dist > dmin) & (jump >= BOUNDARY_JUMP),
                     jump / np.maximum(dist, 1e-300), -1.0)
    index = {int(r): t for t, r in enumerate(rows)}
    for i, j in bisected:
        if i in index and j in index:
            score[index[i], index[j]] = score[index[j], index[i]] = -1.0
    for flat in np.argsort(-score, axis=None, kind="stable")[:64]:
        a, b = np.unravel_index(int(flat), score.shape)
        if score[a, b] <= 0:
            return None
        bisected.add((int(rows[a]), int(rows[b])))
        step = _step(Xr[a], Xr[b], periodic)
        mid = np.where(periodic, np.mod(Xr[a] + 0.5 * step, 1.0), Xr[a] + 0.5 * step)
        if len(_unseen(mid[None, :], X, periodic, tolerance=dmin / 2)):
            if resolved is not None and dist[a, b] < SWITCH_NEAR:
                resolved.append((int(rows[a]), int(rows[b])))
            return mid
    return None


def switch_point(X: np.ndarray, A: np.ndarray, live: list[int],
                 resolved: list[tuple[int, int]], periodic: np.ndarray,
                 lengths: dict[int, np.ndarray], rng: np.random.Generator,
                 width: float) -> np.ndarray:
    """The next point of a switch play: just past the best-located jump, toward its lower
    side, with the coordinates the jump does not depend on drawn afresh.

    Of the ``resolved`` pairs (rows of ``X``, bisected to within :data:`SWITCH_NEAR`) the
    closest is taken, and the live part that jumps most across it. The coordinates whose
    length scale in that part's ARD fit (refit here, from ``lengths[k]``) is below
    :data:`SWITCH_LENGTH` are the jump's: there the point is the pair's midpoint moved
    U(0, ``width``) along the pair's direction toward its lower end (the side of the lower
    minimum over the parts); every other coordinate is uniform. The bisections that follow
    locate the jump again at the new coordinates, and a failing band beside it is found where
    it exists."""
    from .surrogate import ARD_FIT_POINTS, fit_lengths, modelled

    ends = np.asarray(resolved, dtype=np.intp)
    d = _wrap(np.abs(X[ends[:, 0]] - X[ends[:, 1]]), periodic)
    i, j = resolved[int(np.argmin((d ** 2).sum(axis=1)))]  # the best-located jump (first of ties)
    lo, hi = (i, j) if A[i].min() <= A[j].min() else (j, i)
    cols = np.asarray(live, dtype=np.intp)
    k = int(cols[np.argmax(_relative_jump(A[i, cols], A[j, cols]))])
    lengths[k] = fit_lengths(*modelled(X, A[:, k], ARD_FIT_POINTS), periodic, lengths.get(k))
    keep = lengths[k] < SWITCH_LENGTH
    if not keep.any():
        keep = lengths[k] == lengths[k].min()
    step = np.where(keep, _step(X[hi], X[lo], periodic), 0.0)
    norm = float(np.linalg.norm(step))
    point = rng.random((X.shape[1],))
    moved = X[lo] - step / 2 + (step / norm if norm > 0 else step) * width * rng.random()
    point[keep] = moved[keep]
    return np.where(periodic, np.mod(point, 1.0), np.clip(point, 0.0, 1.0))


def _part(parts: np.ndarray, k: int, m: int) -> np.ndarray:
    """Column k of a (points, m) matrix of part robustness; arm ``k == m`` is the whole
    requirement, the minimum over the parts."""
    return parts.min(axis=1) if k == m else parts[:, k]


def _wrap(d: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Per-coordinate distances ``d`` (in [0, 1]) the short way round where periodic."""
    return np.where(periodic, np.minimum(d, 1.0 - d), d)


def _gaps(P: np.ndarray, Q: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """``|P_i - Q_j|`` per coordinate, ``(len(P), len(Q), dim)``, the short way round where
    periodic."""
    return _wrap(np.abs(P[:, None, :] - Q[None, :, :]), periodic)


def _step(a: np.ndarray, b: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """``b - a``, the short way round where periodic."""
    step = b - a
    return np.where(periodic & (np.abs(step) > 0.5), step - np.sign(step), step)


def _relative_jump(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A part's jump between two points against the smaller of its two values (its margin to
    falsification there, at least 1e-3): ``|a - b| / min(a, b)``, unitless."""
    return np.abs(a - b) / np.maximum(np.minimum(a, b), 1e-3)


def _unseen(cand: np.ndarray, X: np.ndarray, periodic: np.ndarray, *,
            tolerance: float | None = None) -> np.ndarray:
    """The candidates that are not a point already evaluated (within ``tolerance``, default
    :data:`SEEN_TOLERANCE`, in every coordinate, wrapped where periodic). A simulation is
    deterministic, so asking a known point again is a play that learns nothing: with
    noise-free data the GP's sd is ~0 there, and its lower confidence bound at the best point
    seen is the best value itself, so the incumbent (or its projection onto a face it already
    lies on) would be asked again and again. Empty only when every candidate was seen (the
    caller then draws a uniform point)."""
    tol = SEEN_TOLERANCE if tolerance is None else tolerance
    return cand[(_gaps(cand, X, periodic).max(axis=2) > tol).all(axis=1)]


#: Two unit points this close in every coordinate are one point (the campaign's evaluation
#: cache snaps to a 1e-6 grid, ``falsification.campaign.CACHE_QUANTUM``).
SEEN_TOLERANCE = 1e-6


def _faces(points: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Each point with one non-periodic coordinate at 0, then at 1 (``2 d`` per point)."""
    out = []
    for x in points:
        for t in np.flatnonzero(~periodic):
            for bound in (0.0, 1.0):
                y = x.copy()
                y[t] = bound
                out.append(y)
    return np.asarray(out, dtype=float).reshape(-1, points.shape[1])


@dataclass(frozen=True, slots=True, kw_only=True)
class GpBandit(ConjunctBandit):
    """The bandit with Gaussian-process arms (``local="gp"``, ``beta=4``), per-dimension length
    scales (``kernel="ard"``), the box's faces among the candidates (``faces=3``), a Latin
    hypercube of 6 points first (``design="lhs"``, ``initial=6``) and stale arms rested
    (``patience=20``): each play adds
    the point of lowest ``mean - 4 sd`` of a GP model of the played part. Chosen on the tuning
    seeds 7 and 11 of ``python -m benchmarks.falsification``, beta then re-chosen on seeds 1-6
    and checked on the held-out seeds 20-25 (docs/FALSIFICATION.md)."""

    local: str = "gp"
    beta: float = option(4.0, low=0.0)
    initial: int = option(6, low=0, high=MAX_POINTS_AT_ONCE)
    kernel: str = "ard"
    faces: int = option(3, low=0, high=3)
    design: str = "lhs"
    patience: int = option(20, low=0)


@dataclass(frozen=True, slots=True, kw_only=True)
class ForestBandit(GpBandit):
    """:class:`GpBandit` with random-forest arms (``local="forest"``,
    :mod:`falsification.optimizers.forest`) in place of the GPs, everything else the same
    (``kernel`` is unused): for parts that jump rather than slope. Not the default: on the
    benchmark it is better than ``bandit_gp`` on ``baseline_hdv_narrow_drivable`` only
    (docs/FALSIFICATION.md)."""

    local: str = "forest"
