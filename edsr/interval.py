"""Outward-rounded interval arithmetic, for a rigorous eq19 bound (``cbf.robust_min = "interval"``).

An :class:`Interval` encloses every real value an expression can take when its inputs range
over their intervals (the natural interval extension), with each operation's result widened
outward by one ulp per endpoint (two for cos/sin, whose libm results are within 1 ulp), so that
rounding can never make the enclosure too narrow. The CBF terms of :mod:`edsr.cbf` are written
with arithmetic operators and ``np.cos``/``np.sin`` only, so the same code evaluates them on
object arrays of intervals: numpy calls :meth:`Interval.cos` and :meth:`Interval.sin`
elementwise.

The enclosure is rigorous but not tight: an expression that uses a variable twice (dx * v
and dx / v) is bounded as if the uses were independent. ``x * x`` of the *same* interval object
is a square (never negative).

Infinite endpoints mean "unbounded": an interval is the set of reals between its endpoints. A
product's bounds are therefore the min and max of the endpoint products with 0 * inf taken as 0
(``[0, 1] * [-inf, inf]`` is ``[-inf, inf]``, ``[0, 1] * [1, inf]`` is ``[0, inf]``), a
reciprocal of an unbounded endpoint is exactly 0, and an overflow is an infinite bound, never an
exception. A NaN endpoint makes the interval [nan, nan] and every result computed from it
NaN (never a finite end, never an exception); lo > hi is refused (ValueError). cos and sin of
an interval reaching beyond :data:`TRIG_EXACT_RAD` in magnitude give [-1, 1]: there, multiples
of the float pi no longer locate the extrema. Division is x * (1 / y), so it is loose (still
enclosing) where 1 / y overflows or is subnormal, and sin, as cos(x - pi/2), is
wider than the exact range by about ulp(x - pi/2) absolute.

Example
-------
>>> x = Interval(-1.0, 2.0)
>>> y = x * x - 2.0 * x
>>> y.lo <= -1.0 and y.hi >= 4.0     # x^2 - 2x is in [-1, 3]; the extension is wider
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

_TWO_PI = 2.0 * math.pi
#: Largest |x| (rad) at which cos/sin locate their extrema with k * math.pi: the float multiple
#: is within 1e-10 of k pi there (also after sin's pi/2 shift), and cos is flat to 1e-20 that
#: close to an extremum, far inside the two-ulp widening.
TRIG_EXACT_RAD = 2.0**20


def _mul(a: float, b: float) -> float:
    """a * b with 0 * (+-inf) = 0: an infinite endpoint is a missing bound, not a number."""
    if (a == 0.0 and math.isinf(b)) or (b == 0.0 and math.isinf(a)):
        return 0.0
    return a * b


def _pow(x: float, n: int) -> float:
    """x ** n, an overflow giving the infinity of x ** n's sign instead of OverflowError."""
    try:
        return x ** n
    except OverflowError:
        return math.copysign(math.inf, x) if n % 2 else math.inf


def _recip(x: float, up: bool) -> float:
    """1 / x rounded outward (down unless ``up``); exactly 0 for an infinite x."""
    if math.isinf(x):
        return 0.0
    return _up(1.0 / x) if up else _down(1.0 / x)


def _down(x: float, ulps: int = 1) -> float:
    for _ in range(ulps):
        x = math.nextafter(x, -math.inf)
    return x


def _up(x: float, ulps: int = 1) -> float:
    for _ in range(ulps):
        x = math.nextafter(x, math.inf)
    return x


@dataclass(frozen=True, slots=True)
class Interval:
    """The closed interval [lo, hi] (lo <= hi, else ValueError; a NaN end makes both NaN,
    which poisons every result)."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        if self.lo != self.lo or self.hi != self.hi:  # one NaN end: the whole interval
            object.__setattr__(self, "lo", math.nan)
            object.__setattr__(self, "hi", math.nan)
        elif not self.lo <= self.hi:
            raise ValueError(f"Interval needs lo <= hi, got lo={self.lo!r}, hi={self.hi!r}")

    @property
    def is_nan(self) -> bool:
        return self.lo != self.lo

    @staticmethod
    def of(v: Any) -> Interval:
        """An interval from an interval or a number (a point)."""
        if isinstance(v, Interval):
            return v
        f = float(v)
        return Interval(f, f)

    @property
    def width(self) -> float:
        return self.hi - self.lo

    def contains(self, v: float) -> bool:
        return self.lo <= v <= self.hi

    # --- arithmetic -------------------------------------------------------------------------

    def __add__(self, other: Any) -> Interval:
        o = Interval.of(other)
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __sub__(self, other: Any) -> Interval:
        o = Interval.of(other)
        return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __rsub__(self, other: Any) -> Interval:
        return Interval.of(other) - self

    def __mul__(self, other: Any) -> Interval:
        if other is self:
            return self.square()
        o = Interval.of(other)
        if self.is_nan or o.is_nan:
            return _NAN
        if (self.lo == self.hi == 0.0) or (o.lo == o.hi == 0.0):
            return Interval(0.0, 0.0)  # 0 * [-inf, inf] is 0 here, not NaN
        # no NaN among them: the operands have none, and _mul takes 0 * inf as 0
        p = (_mul(self.lo, o.lo), _mul(self.lo, o.hi), _mul(self.hi, o.lo), _mul(self.hi, o.hi))
        return Interval(_down(min(p)), _up(max(p)))

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Interval:
        o = Interval.of(other)
        if self.is_nan or o.is_nan:
            return _NAN
        if o.lo <= 0.0 <= o.hi:
            return Interval(-math.inf, math.inf)
        return self * Interval(_recip(o.hi, up=False), _recip(o.lo, up=True))

    def __rtruediv__(self, other: Any) -> Interval:
        return Interval.of(other) / self

    def square(self) -> Interval:
        if self.is_nan:
            return _NAN
        a, b = abs(self.lo), abs(self.hi)
        lo = 0.0 if self.lo <= 0.0 <= self.hi else _pow(min(a, b), 2)
        return Interval(_down(lo) if lo > 0 else 0.0, _up(_pow(max(a, b), 2)))

    def __pow__(self, n: int) -> Interval:
        if n == 2:
            return self.square()
        if n == 3:
            return Interval(_down(_pow(self.lo, 3)), _up(_pow(self.hi, 3)))  # monotone
        raise ValueError(f"Interval ** {n}: only squares and cubes are needed here")

    # --- the functions numpy calls on object arrays -------------------------------------------

    def cos(self) -> Interval:
        return self._trig() or _cos(self.lo, self.hi)

    def sin(self) -> Interval:
        # sin x = cos(x - pi/2); the shift is itself widened
        return self._trig() or _cos(_down(self.lo - math.pi / 2), _up(self.hi - math.pi / 2))

    def _trig(self) -> Interval | None:
        """The result of cos and sin when no extremum search is done (NaN, or too large)."""
        if self.is_nan:
            return _NAN
        if not (-TRIG_EXACT_RAD <= self.lo and self.hi <= TRIG_EXACT_RAD):
            return Interval(-1.0, 1.0)
        return None


#: The result of every operation on a NaN operand (intervals are immutable: one object will do).
_NAN = Interval(math.nan, math.nan)


def _cos(lo: float, hi: float) -> Interval:
    if hi - lo >= _TWO_PI:
        return Interval(-1.0, 1.0)
    c_lo, c_hi = math.cos(lo), math.cos(hi)
    out_lo, out_hi = min(c_lo, c_hi), max(c_lo, c_hi)
    # a maximum (x = 2k pi) or a minimum (x = (2k + 1) pi) inside [lo, hi]?
    k = math.ceil(lo / math.pi)
    while k * math.pi <= hi:
        if k % 2 == 0:
            out_hi = 1.0
        else:
            out_lo = -1.0
        k += 1
    return Interval(max(-1.0, _down(out_lo, 2)), min(1.0, _up(out_hi, 2)))
