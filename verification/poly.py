"""Exact sparse multivariate polynomials over the rationals, the language every claim is written in.

A :class:`Poly` maps monomials to :class:`fractions.Fraction` coefficients. Floats are refused on
purpose: a claim and the independent checker must never depend on rounding.

Example
-------
>>> r, s = Poly.var("r"), Poly.var("s")
>>> p = (r + s) ** 2 - r * r
>>> str(p)
'2*r*s + s^2'
>>> p.evaluate({"r": 1, "s": 2})
Fraction(8, 1)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from numbers import Rational

#: A monomial: sorted ``(variable, exponent)`` pairs with exponents >= 1; ``()`` is the constant 1.
Monomial = tuple[tuple[str, int], ...]


def mono_mul(a: Monomial, b: Monomial) -> Monomial:
    """Product of two monomials."""
    if not a:
        return b
    if not b:
        return a
    exps = dict(a)
    for v, e in b:
        exps[v] = exps.get(v, 0) + e
    return tuple(sorted(exps.items()))


def mono_degree(m: Monomial) -> int:
    """Total degree of a monomial."""
    return sum(e for _, e in m)


def mono_str(m: Monomial) -> str:
    """Readable form, ``r^2*s``; the constant monomial is ``1``."""
    if not m:
        return "1"
    return "*".join(v if e == 1 else f"{v}^{e}" for v, e in m)


def monomials_up_to(variables: Iterable[str], degree: int) -> tuple[Monomial, ...]:
    """All monomials in ``variables`` of total degree <= ``degree``, graded then lexicographic."""
    names = sorted(set(variables))
    out: list[Monomial] = [()]
    layer: list[Monomial] = [()]
    for _ in range(degree):
        nxt: set[Monomial] = set()
        for m in layer:
            for v in names:
                nxt.add(mono_mul(m, ((v, 1),)))
        layer = sorted(nxt)
        out.extend(layer)
    return tuple(out)


def _coerce_scalar(x: object) -> Fraction:
    if isinstance(x, bool) or not isinstance(x, Rational):
        raise TypeError(f"polynomial coefficients must be int or Fraction, got {x!r} "
                        f"({type(x).__name__}); write Fraction('0.05') instead of 0.05")
    return Fraction(x)


@dataclass(frozen=True, slots=True)
class Poly:
    """An immutable polynomial with exact rational coefficients.

    Parameters
    ----------
    terms : tuple of (Monomial, Fraction)
        Sorted, without zero coefficients. Build with :meth:`var`, :meth:`const` or
        :meth:`from_dict` rather than by hand.
    """

    terms: tuple[tuple[Monomial, Fraction], ...] = ()

    @staticmethod
    def from_dict(coeffs: Mapping[Monomial, object]) -> Poly:
        """Polynomial from a ``{monomial: coefficient}`` mapping (zeros dropped)."""
        items = []
        for m, c in coeffs.items():
            q = _coerce_scalar(c)
            if q != 0:
                items.append((m, q))
        return Poly(tuple(sorted(items, key=lambda mc: (mono_degree(mc[0]), mc[0]))))

    @staticmethod
    def var(name: str) -> Poly:
        """The polynomial ``name``."""
        return Poly(((((name, 1),), Fraction(1)),))

    @staticmethod
    def const(value: object) -> Poly:
        """The constant polynomial ``value`` (int or Fraction)."""
        return Poly.from_dict({(): value})

    def as_dict(self) -> dict[Monomial, Fraction]:
        """A fresh ``{monomial: coefficient}`` dict."""
        return dict(self.terms)

    def coefficient(self, m: Monomial) -> Fraction:
        """Coefficient of monomial ``m`` (0 if absent)."""
        for mm, c in self.terms:
            if mm == m:
                return c
        return Fraction(0)

    def is_zero(self) -> bool:
        """True for the zero polynomial."""
        return not self.terms

    def degree(self) -> int:
        """Total degree (0 for constants and for the zero polynomial)."""
        return max((mono_degree(m) for m, _ in self.terms), default=0)

    def variables(self) -> frozenset[str]:
        """Names of the variables that occur."""
        return frozenset(v for m, _ in self.terms for v, _ in m)

    def evaluate(self, point: Mapping[str, object]) -> Fraction:
        """Exact value at a point whose coordinates are ints or Fractions."""
        vals = {k: _coerce_scalar(v) for k, v in point.items()}
        total = Fraction(0)
        for m, c in self.terms:
            term = c
            for v, e in m:
                if v not in vals:
                    raise KeyError(f"no value for variable {v!r}")
                term *= vals[v] ** e
            total += term
        return total

    def evaluate_float(self, point: Mapping[str, float]) -> float:
        """Float value, for searches and diagnostics only (never for a verdict)."""
        total = 0.0
        for m, c in self.terms:
            term = float(c)
            for v, e in m:
                term *= float(point[v]) ** e
            total += term
        return total

    def diff(self, name: str) -> Poly:
        """Formal partial derivative with respect to ``name``."""
        out: dict[Monomial, Fraction] = {}
        for m, c in self.terms:
            exps = dict(m)
            e = exps.get(name, 0)
            if e == 0:
                continue
            if e == 1:
                del exps[name]
            else:
                exps[name] = e - 1
            mm = tuple(sorted(exps.items()))
            out[mm] = out.get(mm, Fraction(0)) + c * e
        return Poly.from_dict(out)

    def _combine(self, other: object, sign: int) -> Poly:
        o = other if isinstance(other, Poly) else Poly.const(other)
        out = self.as_dict()
        for m, c in o.terms:
            out[m] = out.get(m, Fraction(0)) + sign * c
        return Poly.from_dict(out)

    def __add__(self, other: object) -> Poly:
        return self._combine(other, 1)

    def __radd__(self, other: object) -> Poly:
        return self._combine(other, 1)

    def __sub__(self, other: object) -> Poly:
        return self._combine(other, -1)

    def __rsub__(self, other: object) -> Poly:
        return (-self)._combine(other, 1)

    def __neg__(self) -> Poly:
        return Poly(tuple((m, -c) for m, c in self.terms))

    def __mul__(self, other: object) -> Poly:
        o = other if isinstance(other, Poly) else Poly.const(other)
        out: dict[Monomial, Fraction] = {}
        for m1, c1 in self.terms:
            for m2, c2 in o.terms:
                m = mono_mul(m1, m2)
                out[m] = out.get(m, Fraction(0)) + c1 * c2
        return Poly.from_dict(out)

    def __rmul__(self, other: object) -> Poly:
        return self.__mul__(other)

    def __pow__(self, n: int) -> Poly:
        if not isinstance(n, int) or n < 0:
            raise ValueError(f"exponent must be a non-negative int, got n={n!r}")
        out = Poly.const(1)
        for _ in range(n):
            out = out * self
        return out

    def __str__(self) -> str:
        if not self.terms:
            return "0"
        parts = []
        for m, c in self.terms:
            if not m:
                parts.append(str(c))
            elif c == 1:
                parts.append(mono_str(m))
            elif c == -1:
                parts.append("-" + mono_str(m))
            else:
                parts.append(f"{c}*{mono_str(m)}")
        return " + ".join(parts).replace("+ -", "- ")


def var(*names: str) -> tuple[Poly, ...]:
    """Several variables at once: ``r, s = var("r", "s")``."""
    return tuple(Poly.var(n) for n in names)


def product(factors: Iterable[Poly]) -> Poly:
    """Product of polynomials (1 for none)."""
    out = Poly.const(1)
    for f in factors:
        out = out * f
    return out
