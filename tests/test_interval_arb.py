"""edsr.interval against arb ball arithmetic (python-flint), on random boxes: finite, unbounded,
half-unbounded and degenerate, and on the operands numpy and the CBF code hand it (scalars).

Two properties, for every operation the module offers (+, -, unary -, *, /, the reflected
scalar forms, square, x * x of one object, ** 2, ** 3, cos, sin):

- enclosure: at points of the box (its finite endpoints, 0, interior points, huge values on an
  unbounded side), the exact result, enclosed by an arb ball at 300 bits, lies inside the
  interval result. A NaN result encloses nothing, so the 0 * inf NaN fails here.
- tightness (finite boxes, where the module promises one-ulp outward rounding): the interval
  is within a few ulps of the exact range, whose ends arb computes from the endpoint values
  (and, for cos and sin, the multiples of pi inside the box).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest
from flint import arb, ctx
from hypothesis import given, settings
from hypothesis import strategies as st

from edsr.interval import TRIG_EXACT_RAD, Interval

BITS = 300
INF = math.inf
MAXF = 1.7976931348623157e308
MIN_NORMAL = 2.2250738585072014e-308

SPECIAL = [0.0, -0.0, 1.0, -1.0, 0.5, -2.0, math.pi, -math.pi, math.pi / 2, 2 * math.pi, 1e-300,
           -1e-300, 5e-324, -5e-324, 1e300, -1e300, MAXF, -MAXF, 2.0**20, -(2.0**20), 1e16]
endpoint = st.one_of(st.sampled_from([0.0, -0.0, INF, -INF]), st.sampled_from(SPECIAL),
                     st.floats(-1e3, 1e3, allow_nan=False),
                     st.floats(allow_nan=False, allow_infinity=True))
finite_endpoint = st.one_of(st.sampled_from(SPECIAL), st.floats(-1e3, 1e3, allow_nan=False),
                            st.floats(allow_nan=False, allow_infinity=False))


@st.composite
def box(draw: st.DrawFn, ends: st.SearchStrategy[float] = endpoint) -> Interval:
    """[lo, hi] with lo <= hi, never [inf, inf] or [-inf, -inf] (no real point); a third of
    them degenerate (lo == hi)."""
    a = draw(ends)
    b = a if (math.isfinite(a) and draw(st.integers(0, 2)) == 0) else draw(ends)
    lo, hi = min(a, b), max(a, b)
    if lo == hi == INF:
        lo = draw(finite_endpoint)
    if lo == hi == -INF:
        hi = draw(finite_endpoint)
    return Interval(lo, hi)


def points(x: Interval, u: float) -> list[float]:
    """Finite points of the box: the finite endpoints, 0, a relative position u, and huge
    values on an unbounded side."""
    out = [v for v in (x.lo, x.hi) if math.isfinite(v)]
    if x.lo <= 0.0 <= x.hi:
        out.append(0.0)
    lo = x.lo if math.isfinite(x.lo) else -MAXF
    hi = x.hi if math.isfinite(x.hi) else MAXF
    mid = lo + u * (hi - lo) if math.isfinite(hi - lo) else lo * (1 - u) + hi * u
    out.append(min(hi, max(lo, mid)))
    if not math.isfinite(x.hi):
        out += [MAXF, 1e16, max(lo, 1.0)]
    if not math.isfinite(x.lo):
        out += [-MAXF, -1e16, min(hi, -1.0)]
    return [p for p in out if x.lo <= p <= x.hi]


def encloses(iv: Interval, ball: Any, bound: float | None = None) -> bool:
    """Every real number of the arb ball (within [-bound, bound], a known range such as
    |cos| <= 1 that arb's radius may poke past) lies in [iv.lo, iv.hi]; False for NaN."""
    if math.isnan(iv.lo) or math.isnan(iv.hi):
        return False
    assert ball.is_finite(), ball
    lo, hi = ball.lower(), ball.upper()
    if bound is not None:
        lo, hi = max(lo, arb(-bound)), min(hi, arb(bound))
    lo_ok = iv.lo == -INF or (math.isfinite(iv.lo) and arb(iv.lo) <= lo)
    hi_ok = iv.hi == INF or (math.isfinite(iv.hi) and hi <= arb(iv.hi))
    return lo_ok and hi_ok


def _ulps_down(x: float, n: int) -> float:
    for _ in range(n):
        x = math.nextafter(x, -INF)
    return x


def _ulps_up(x: float, n: int) -> float:
    for _ in range(n):
        x = math.nextafter(x, INF)
    return x


def tight(iv: Interval, lo: Any, hi: Any, ulps: int = 4, absolute: float = 0.0) -> bool:
    """iv is no wider than the exact range [lo, hi] (arb balls) plus ``ulps`` per side (or
    ``absolute``, whichever is larger)."""
    e_lo, e_hi = float(lo.lower()), float(hi.upper())
    return (iv.lo >= min(_ulps_down(e_lo, ulps), e_lo - absolute)
            and iv.hi <= max(_ulps_up(e_hi, ulps), e_hi + absolute))


# ---- the operations: (interval form, arb form) ----------------------------------------------

BINARY: dict[str, tuple[Callable[[Interval, Interval], Interval], Callable[[Any, Any], Any]]] = {
    "add": (lambda x, y: x + y, lambda a, b: a + b),
    "sub": (lambda x, y: x - y, lambda a, b: a - b),
    "mul": (lambda x, y: x * y, lambda a, b: a * b),
    "div": (lambda x, y: x / y, lambda a, b: a / b),
}
#: A scalar on the left: Interval's reflected methods (numpy and the CBF code do this).
SCALAR: dict[str, tuple[Callable[[float, Interval], Interval], Callable[[Any, Any], Any]]] = {
    "radd": (lambda c, x: c + x, lambda c, a: c + a),
    "rsub": (lambda c, x: c - x, lambda c, a: c - a),
    "rmul": (lambda c, x: c * x, lambda c, a: c * a),
    "rdiv": (lambda c, x: c / x, lambda c, a: c / a),
    "add_scalar": (lambda c, x: x + c, lambda c, a: a + c),
    "sub_scalar": (lambda c, x: x - c, lambda c, a: a - c),
    "mul_scalar": (lambda c, x: x * c, lambda c, a: a * c),
    "div_scalar": (lambda c, x: x / c, lambda c, a: a / c),
}
UNARY: dict[str, tuple[Callable[[Interval], Interval], Callable[[Any], Any]]] = {
    "neg": (lambda x: -x, lambda a: -a),
    "square": (lambda x: x.square(), lambda a: a * a),
    "self_mul": (lambda x: x * x, lambda a: a * a),
    "pow2": (lambda x: x**2, lambda a: a * a),
    "pow3": (lambda x: x**3, lambda a: a * a * a),
    "cos": (lambda x: x.cos(), lambda a: a.cos()),
    "sin": (lambda x: x.sin(), lambda a: a.sin()),
}


def _defined(name: str, py: float) -> bool:
    return not (name.startswith("div") and py == 0.0)


@settings(max_examples=400, deadline=None)
@given(op=st.sampled_from(sorted(BINARY)), x=box(), y=box(), u=st.floats(0, 1), v=st.floats(0, 1))
def test_binary_operations_enclose_arb(op: str, x: Interval, y: Interval, u: float,
                                       v: float) -> None:
    f_iv, f_arb = BINARY[op]
    res = f_iv(x, y)
    with ctx.workprec(BITS):
        for px in points(x, u):
            for py in points(y, v):
                if _defined(op, py):
                    ball = f_arb(arb(px), arb(py))
                    assert encloses(res, ball), (op, x, y, px, py, res, ball)


@settings(max_examples=300, deadline=None)
@given(op=st.sampled_from(sorted(SCALAR)), c=finite_endpoint, x=box(), u=st.floats(0, 1))
def test_scalar_operations_enclose_arb(op: str, c: float, x: Interval, u: float) -> None:
    f_iv, f_arb = SCALAR[op]
    res = f_iv(c, x)
    with ctx.workprec(BITS):
        for px in points(x, u):
            if (op == "rdiv" and px == 0.0) or (op == "div_scalar" and c == 0.0):
                continue
            ball = f_arb(arb(c), arb(px))
            assert encloses(res, ball), (op, c, x, px, res, ball)


@settings(max_examples=300, deadline=None)
@given(op=st.sampled_from(sorted(UNARY)), x=box(), u=st.floats(0, 1))
def test_unary_operations_enclose_arb(op: str, x: Interval, u: float) -> None:
    f_iv, f_arb = UNARY[op]
    res = f_iv(x)
    with ctx.workprec(BITS):
        for px in points(x, u):
            ball = f_arb(arb(px))
            bound = 1.0 if op in ("cos", "sin") else None
            assert encloses(res, ball, bound), (op, x, px, res, ball)
        if op in ("cos", "sin"):  # the extremum values themselves (exact +-1)
            for val in _extremum_values(op, x):
                assert res.lo <= val <= res.hi, (op, x, res, val)


#: Every box with endpoints from this grid (zeros of both signs, infinities, tiny and huge).
GRID = [-INF, -MAXF, -2.5, -1.0, -0.0, 0.0, 5e-324, 1.0, 3.0, 1e300, INF]
GRID_BOXES = [Interval(a, b) for a in GRID for b in GRID
              if a <= b and not (a == b and math.isinf(a))]


@pytest.mark.parametrize("op", sorted(BINARY))
def test_every_pair_of_grid_boxes_encloses_arb(op: str) -> None:
    """Exhaustive over the grid: the 0 * inf and sign-of-zero cases cannot hide here."""
    f_iv, f_arb = BINARY[op]
    with ctx.workprec(BITS):
        for x in GRID_BOXES:
            px = points(x, 0.5)
            for y0 in GRID_BOXES:
                y = Interval(y0.lo, y0.hi)  # a distinct object: x * x of one object is a square
                res = f_iv(x, y)
                for a in px:
                    for b in points(y, 0.5):
                        if _defined(op, b):
                            assert encloses(res, f_arb(arb(a), arb(b))), (op, x, y, a, b, res)


@pytest.mark.parametrize("op", sorted(UNARY))
def test_every_grid_box_encloses_arb(op: str) -> None:
    f_iv, f_arb = UNARY[op]
    bound = 1.0 if op in ("cos", "sin") else None
    with ctx.workprec(BITS):
        for x in GRID_BOXES:
            res = f_iv(x)
            for a in points(x, 0.5):
                assert encloses(res, f_arb(arb(a)), bound), (op, x, a, res)


# ---- tightness on finite boxes ----------------------------------------------------------------

finite_box = box(finite_endpoint)


def _hull(values: list[Any]) -> tuple[Any, Any]:
    lo = min(values, key=lambda b: float(b.lower()))
    hi = max(values, key=lambda b: float(b.upper()))
    return lo, hi


@settings(max_examples=300, deadline=None)
@given(op=st.sampled_from(sorted(BINARY)), x=finite_box, y=finite_box)
def test_binary_operations_are_tight_on_finite_boxes(op: str, x: Interval, y: Interval) -> None:
    if op == "div" and y.lo <= 0.0 <= y.hi:
        res = x / y
        assert res.lo == -INF and res.hi == INF  # documented: no finite enclosure
        return
    if op == "div" and (min(abs(y.lo), abs(y.hi)) < 1 / MAXF
                        or max(abs(y.lo), abs(y.hi)) > 1 / MIN_NORMAL):
        return  # x / y is x * (1 / y): documented to be loose where 1 / y over/underflows
    f_iv, f_arb = BINARY[op]
    res = f_iv(x, y)
    with ctx.workprec(BITS):
        ends = [f_arb(arb(a), arb(b)) for a in (x.lo, x.hi) for b in (y.lo, y.hi)]
        lo, hi = _hull(ends)
        assert tight(res, lo, hi), (op, x, y, res, lo, hi)


def _multiples(x: Interval, offset: float) -> list[int]:
    """Integers n with (n + offset) pi in [x.lo, x.hi] (arb at BITS; |x| <= TRIG_EXACT_RAD)."""
    pi = arb.pi()
    n_lo = int((arb(x.lo) / pi - offset).ceil().unique_fmpz())
    n_hi = int((arb(x.hi) / pi - offset).floor().unique_fmpz())
    return list(range(n_lo, n_hi + 1))


def _extremum_values(op: str, x: Interval) -> list[float]:
    """cos = (-1)^n at n pi, sin = (-1)^n at (n + 1/2) pi, inside a box of width < 2 pi."""
    if not (math.isfinite(x.lo) and math.isfinite(x.hi)) or x.hi - x.lo >= 7 \
            or max(abs(x.lo), abs(x.hi)) > 2.0**60:  # 300 bits resolve x / pi up to there
        return []
    with ctx.workprec(BITS):
        ns = _multiples(x, 0.0 if op == "cos" else 0.5)
    return sorted({(-1.0) ** (n % 2) for n in ns})


@settings(max_examples=300, deadline=None)
@given(op=st.sampled_from(sorted(UNARY)), x=finite_box)
def test_unary_operations_are_tight_on_finite_boxes(op: str, x: Interval) -> None:
    f_iv, f_arb = UNARY[op]
    res = f_iv(x)
    if op in ("cos", "sin") and (max(abs(x.lo), abs(x.hi)) > TRIG_EXACT_RAD
                                 or x.hi - x.lo >= 2 * math.pi):
        assert res == Interval(-1.0, 1.0)  # documented: no extremum search there
        return
    with ctx.workprec(BITS):
        vals = [f_arb(arb(x.lo)), f_arb(arb(x.hi))]
        if op in ("square", "self_mul", "pow2") and x.lo <= 0.0 <= x.hi:
            vals.append(arb(0))
        trig = op in ("cos", "sin")
        if trig:
            vals += [arb(v) for v in _extremum_values(op, x)]
        lo, hi = _hull(vals)
        # sin x is cos(x - pi/2): the shift costs about ulp(x - pi/2) absolute
        slack = 4 * math.ulp(max(abs(x.lo), abs(x.hi)) + 2.0) if trig else 0.0
        assert tight(res, lo, hi, absolute=slack), (op, x, res, lo, hi)


# ---- the cases that used to go wrong, by name ---------------------------------------------------


@pytest.mark.parametrize(("x", "y", "want"), [
    (Interval(0.0, 1.0), Interval(-INF, INF), (-INF, INF)),     # was NaN
    (Interval(-1.0, 0.0), Interval(-INF, INF), (-INF, INF)),
    (Interval(-INF, INF), Interval(0.0, 1.0), (-INF, INF)),     # was NaN
    (Interval(0.0, 1.0), Interval(1.0, INF), (0.0, INF)),       # was NaN
    (Interval(-INF, 0.0), Interval(0.0, 2.0), (-INF, 0.0)),     # was NaN
    (Interval(2.0, 3.0), Interval(-INF, -1.0), (-INF, -2.0)),
    (Interval(0.0, 0.0), Interval(-INF, INF), (0.0, 0.0)),
])
def test_zero_times_infinity_follows_interval_arithmetic(x: Interval, y: Interval,
                                                         want: tuple[float, float]) -> None:
    for res in (x * y, y * x):
        assert not (math.isnan(res.lo) or math.isnan(res.hi)), res
        assert res.lo <= want[0] and res.hi >= want[1]
        assert res.lo == want[0] or res.lo >= _ulps_down(want[0], 1)
        assert res.hi == want[1] or res.hi <= _ulps_up(want[1], 1)


def test_unbounded_denominators_and_overflow() -> None:
    q = Interval(1.0, INF) / Interval(1.0, INF)  # (0, inf): the reciprocal of inf is exactly 0
    assert q.lo >= _ulps_down(0.0, 1) and q.hi == INF
    assert Interval(1e200, 1e200) ** 3 == Interval(MAXF, INF)    # no OverflowError
    assert Interval(1e200, 2e200).square() == Interval(MAXF, INF)
    assert (Interval(-2e200, -1e200) ** 3).lo == -INF


def test_nan_poisons_wherever_it_is() -> None:
    for x in (Interval(1.0, math.nan), Interval(math.nan, 1.0)):
        res = x * Interval(1.0, 1.0)
        assert math.isnan(res.lo) and math.isnan(res.hi)


#: Every operation of the module on a NaN operand (either endpoint, either side of a binary
#: operation): the module promises a NaN result, never a finite interval or an exception.
NAN_BOXES = [Interval(math.nan, math.nan), Interval(1.0, math.nan), Interval(math.nan, 1.0),
             Interval(-1.0, math.nan), Interval(math.nan, -1.0), Interval(0.0, math.nan),
             Interval(math.nan, 0.0)]
PARTNERS = [Interval(0.0, 0.0), Interval(-1.0, 1.0), Interval(2.0, 3.0), Interval(-INF, INF),
            Interval(0.0, INF), Interval(-0.0, -0.0)]


def _is_nan(res: Interval) -> bool:
    return math.isnan(res.lo) and math.isnan(res.hi)


@pytest.mark.parametrize("nan_box", NAN_BOXES, ids=repr)
def test_a_nan_endpoint_makes_every_result_nan(nan_box: Interval) -> None:
    """These used to give a finite end or raise: the square dropped a NaN end ([1, nan].square()
    was [1, 1], and so x * x and eq4's (a v)^2), [0, 0] * NaN was [0, 0], NaN / [-1, 1] was
    [-inf, inf], -[1, nan] and [1, nan] + 1 kept a finite end, and 1 / [nan, nan].square()
    raised ZeroDivisionError (interval_row at a NaN speed). cos and sin also need their NaN
    check: without it [nan, nan].cos() is [-1, 1] (a plant no test caught)."""
    for op, (f_iv, _) in UNARY.items():
        assert _is_nan(f_iv(nan_box)), (op, nan_box, f_iv(nan_box))
    for y in PARTNERS:
        for op, (f_iv, _) in BINARY.items():
            assert _is_nan(f_iv(nan_box, y)), (op, nan_box, y, f_iv(nan_box, y))
            assert _is_nan(f_iv(y, nan_box)), (op, y, nan_box, f_iv(y, nan_box))
    for c in (0.0, 1.0, -2.0):
        for op, (f_iv, _) in SCALAR.items():
            assert _is_nan(f_iv(c, nan_box)), (op, c, nan_box, f_iv(c, nan_box))
    assert _is_nan(1.0 / nan_box.square())


def _boxes_around_extrema(offset: float) -> list[tuple[Interval, float]]:
    """Boxes ending at one of the two floats around (k + offset) pi, at magnitudes 2^4 .. 2^52,
    50 k each: (box, the extremum value (-1)^k inside it). There a multiple of the float pi
    (or the ceil of lo / pi) one float off misses the extremum, and beyond 2^20 the extremum
    is no longer flat to a few ulps within one ulp of its argument."""
    out = []
    with ctx.workprec(BITS):
        pi = arb.pi()
        for e in (4, 12, 19, 20, 21, 24, 30, 40, 47, 52):
            k0 = int((arb(2.0**e) / pi).floor().unique_fmpz())
            for k in [s * (k0 + j) for j in range(50) for s in (1, -1)]:
                x = (arb(k) + offset) * pi
                below = float(x.mid())
                if not arb(below) < x.lower():
                    below = math.nextafter(below, -INF)
                above = math.nextafter(below, INF)
                assert arb(below) < x.lower() and x.upper() < arb(above)
                val = (-1.0) ** (k % 2)
                for n in (1, 3, 64):
                    out.append((Interval(below, _ulps_up(below, n)), val))
                    out.append((Interval(_ulps_down(above, n), above), val))
    return out


@pytest.mark.parametrize(("op", "offset"), [("cos", 0.0), ("sin", 0.5)])
def test_extrema_at_large_arguments_are_enclosed(op: str, offset: float) -> None:
    """The extremum search on the hardest boxes, 1 to 64 floats wide and ending next to the
    extremum, which the random boxes never are: the multiple of the float pi (and the ceil of
    lo / pi) must land in the box. Beyond TRIG_EXACT_RAD the result is [-1, 1]; the search
    itself was measured to stay exact on these boxes up to 2^52 (a threshold raised to 2^53
    still passes: the 2^20 of the module is conservative, not needed for enclosure)."""
    cases = _boxes_around_extrema(offset)
    assert len(cases) == 6000
    f_iv = UNARY[op][0]
    for box, val in cases:
        res = f_iv(box)
        assert res.lo <= val <= res.hi, (op, box, val, res)
