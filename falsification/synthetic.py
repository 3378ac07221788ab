"""Synthetic objectives with known falsifying regions, for tests and optimizer benchmarks.

They ignore the scenario and compute robustness from the point alone, in the space's natural
coordinates, so a campaign over them takes milliseconds. Used through the objective spec
``falsification.synthetic:ball(radius=0.1)``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from .spaces import SearchSpace


def _unit(point: Sequence[float], lows: Sequence[float],
          highs: Sequence[float]) -> list[float]:
    """``point`` in unit coordinates of the box [lows, highs]."""
    return [(x - lo) / (hi - lo) for x, lo, hi in zip(point, lows, highs, strict=True)]


def _default_centre(dim: int) -> tuple[float, ...]:
    """The synthetic objectives' default ball centre: (0.8, 0.2, 0.8, ...), unit coordinates."""
    return tuple(0.8 if i % 2 == 0 else 0.2 for i in range(dim))


@dataclass(frozen=True, slots=True, kw_only=True)
class Ball:
    """Robustness = normalised distance to ``centre`` minus ``radius``: falsified inside the ball.

    A decoy basin (a shallow local minimum at the opposite corner, robustness
    ``decoy_depth``) keeps pure local search honest. ``delay_s`` sleeps per call, and ``log``
    appends each evaluated point to a file (used by the resume tests).
    """

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    lows: tuple[float, ...]
    highs: tuple[float, ...]
    centre: tuple[float, ...]
    radius: float
    decoy_depth: float = 0.05
    delay_s: float = 0.0
    log: str = ""

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        u = _unit(point, self.lows, self.highs)
        d = math.dist(u, self.centre) - self.radius
        decoy = [1.0 - c for c in self.centre]
        d_decoy = self.decoy_depth + math.dist(u, decoy)
        if self.delay_s:
            time.sleep(self.delay_s)
        if self.log:
            with Path(self.log).open("a") as fh:
                fh.write(f"{os.getpid()} {tuple(point)!r}\n")
        return min(d, d_decoy)


@dataclass(frozen=True, slots=True, kw_only=True)
class Safe:
    """Safe by construction: robustness ``1 + |u|^2 > 0`` everywhere."""

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return 1.0 + sum(float(x) ** 2 for x in point)


def ball(*, space: SearchSpace, radius: float = 0.12, centre: float | str = "",
         decoy_depth: float = 0.05, delay_s: float = 0.0, log: str = "", **_: Any) -> Ball:
    """Factory for :class:`Ball`; the default centre is (0.8, 0.2, 0.8, ...) in unit coordinates."""
    c = _default_centre(space.dim)
    if centre not in ("", None):
        c = (float(centre),) * space.dim
    return Ball(lows=space.lows, highs=space.highs, centre=c, radius=float(radius),
                decoy_depth=float(decoy_depth), delay_s=float(delay_s), log=str(log))


def safe(**_: Any) -> Safe:
    """Factory for :class:`Safe`."""
    return Safe()


@dataclass(frozen=True, slots=True, kw_only=True)
class Plateau:
    """A conjunction whose minimum is a plateau: parts ``(cap, distance - radius)``.

    Farther than ``cap + radius`` from ``centre`` (unit coordinates) the robustness is exactly
    ``cap``, as a constant lane margin hides the speed margins on the paper's scenarios, while
    the second part slopes towards the ball everywhere. With ``hide_parts`` it exposes only
    the minimum (the control for optimizers that use the parts).
    """

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    lows: tuple[float, ...]
    highs: tuple[float, ...]
    centre: tuple[float, ...]
    radius: float
    cap: float

    def parts(self, point: Sequence[float], *, seed: int) -> tuple[float, ...]:
        u = _unit(point, self.lows, self.highs)
        return (self.cap, math.dist(u, self.centre) - self.radius)

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return min(self.parts(point, seed=seed))


@dataclass(frozen=True, slots=True, kw_only=True)
class MinOnly:
    """An objective with its parts hidden: only the minimum is seen."""

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    inner: Any

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return float(self.inner(point, seed=seed))


def plateau(*, space: SearchSpace, radius: float = 0.08, cap: float = 0.1,
            hide_parts: bool | float = False, **_: Any) -> Plateau | MinOnly:
    """Factory for :class:`Plateau` (centre as :func:`ball`'s default)."""
    c = _default_centre(space.dim)
    out = Plateau(lows=space.lows, highs=space.highs, centre=c, radius=float(radius),
                  cap=float(cap))
    return MinOnly(inner=out) if hide_parts else out


@dataclass(frozen=True, slots=True, kw_only=True)
class Crash:
    """Kills its worker process (``os._exit``) when the first unit coordinate exceeds
    ``above``: every time, or only the first time when ``once`` names a marker file.
    Otherwise it is :class:`Ball`. Only for executor tests: in a serial campaign it would
    kill the campaign itself."""

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    inner: Ball
    above: float
    once: str = ""

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        u0 = (point[0] - self.inner.lows[0]) / (self.inner.highs[0] - self.inner.lows[0])
        if u0 > self.above:
            if not self.once:
                os._exit(13)
            marker = Path(self.once)
            if not marker.exists():
                marker.write_text("crashed\n")
                os._exit(13)
        return self.inner(point, seed=seed)


def crash(*, space: SearchSpace, above: float = 0.9, once: str = "", **kw: Any) -> Crash:
    """Factory for :class:`Crash` around a default :func:`ball`."""
    return Crash(inner=ball(space=space, **kw), above=float(above), once=str(once))


@dataclass(frozen=True, slots=True, kw_only=True)
class Step:
    """``value`` (any float, -inf, +inf or NaN) where the first unit coordinate is
    >= ``above``, ``1 + u0`` elsewhere: non-finite robustness on demand, for the ordering tests
    (``above=0`` gives ``value`` everywhere)."""

    #: Not a simulation: its counterexamples are JSON records only (it lacked this until
    #: 2026-12-24, and a campaign recorded MCAP "counterexamples" that were safe runs).
    simulated: ClassVar[bool] = False

    low: float
    high: float
    value: float
    above: float

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        u0 = (point[0] - self.low) / (self.high - self.low)
        return self.value if u0 >= self.above else 1.0 + u0


def step(*, space: SearchSpace, value: float = -math.inf, above: float = 0.5,
         **_: Any) -> Step:
    """Factory for :class:`Step` (``step(value=nan,above=0)``: every simulation fails)."""
    return Step(low=space.lows[0], high=space.highs[0], value=float(value), above=float(above))


@dataclass(frozen=True, slots=True, kw_only=True)
class Decoy:
    """A conjunction with a part that stalls: parts ``(floor + |u0 - 0.5|, distance -
    radius)``. The first part looks the more promising (its minimum is near zero relative to
    its spread) but never goes below ``floor``, as a lane margin of the hdv problem draws a
    bandit that never leaves it; only the second part, towards the ball of :func:`ball`'s
    centre, falsifies."""

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    lows: tuple[float, ...]
    highs: tuple[float, ...]
    centre: tuple[float, ...]
    radius: float
    floor: float

    def parts(self, point: Sequence[float], *, seed: int) -> tuple[float, ...]:
        u = _unit(point, self.lows, self.highs)
        return (self.floor + abs(u[0] - 0.5), math.dist(u, self.centre) - self.radius)

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return min(self.parts(point, seed=seed))


def decoy(*, space: SearchSpace, radius: float = 0.1, floor: float = 0.02,
          **_: Any) -> Decoy:
    """Factory for :class:`Decoy` (centre as :func:`ball`'s default)."""
    c = _default_centre(space.dim)
    return Decoy(lows=space.lows, highs=space.highs, centre=c, radius=float(radius),
                 floor=float(floor))


@dataclass(frozen=True, slots=True, kw_only=True)
class Switch:
    """A regime switch with a narrow failing band at it, as on the benchmark's hdv problem:
    parts ``(regime, band)``. ``regime`` is 10 where the first unit coordinate is below ``at``
    and 5.6 from there on (a margin that steps, as the HDV's heading switches B's behaviour);
    ``band`` is -1 on ``[at, at + width)`` and 1 elsewhere: flat, so no slope leads to the
    band and only the step locates it (for the bandit's ``boundary`` plays). With ``gate`` > 0
    the band exists only where the second unit coordinate is at least ``gate`` (as the hdv
    band exists for some settings of the other coordinates only: the bandit's ``switch``
    plays)."""

    #: Not a simulation: its counterexamples are JSON records only.
    simulated: ClassVar[bool] = False

    low: float
    high: float
    at: float
    width: float
    gate: float = 0.0
    low1: float = 0.0
    high1: float = 1.0

    def parts(self, point: Sequence[float], *, seed: int) -> tuple[float, ...]:
        u0 = (point[0] - self.low) / (self.high - self.low)
        gated = self.gate > 0 and (point[1] - self.low1) / (self.high1 - self.low1) < self.gate
        return (10.0 if u0 < self.at else 5.6,
                -1.0 if self.at <= u0 < self.at + self.width and not gated else 1.0)

    def __call__(self, point: Sequence[float], *, seed: int) -> float:
        return min(self.parts(point, seed=seed))


def switch(*, space: SearchSpace, at: float = 0.37, width: float = 0.004, gate: float = 0.0,
           **_: Any) -> Switch:
    """Factory for :class:`Switch` (``gate`` needs a second coordinate)."""
    second = (space.lows[1], space.highs[1]) if space.dim > 1 else (0.0, 1.0)
    return Switch(low=space.lows[0], high=space.highs[0], at=float(at), width=float(width),
                  gate=float(gate), low1=second[0], high1=second[1])
