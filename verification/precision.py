"""High-precision evaluation of the paper's original (non-polynomial) expressions.

A claim's original hypotheses and target are written once, generically over a :class:`Num`
backend: :data:`FLOAT` for fast searches, :func:`decimal_backend` (60 significant digits by
default, :mod:`decimal`, no extra dependency) for the checker's verdict.
"""

from __future__ import annotations

import decimal
import math
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

#: Significant digits the checker uses when it re-evaluates a refuting point.
DIGITS = 60


@dataclass(frozen=True, slots=True, kw_only=True)
class Num:
    """Arithmetic backend for original expressions: number constructor, exp, sqrt, abs."""

    name: str
    num: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    abs: Callable[[Any], Any]
    log: Callable[[Any], Any]


FLOAT = Num(name="float", num=float, exp=math.exp, sqrt=math.sqrt, abs=abs, log=math.log)


def decimal_context(digits: int = DIGITS) -> decimal.Context:
    """The context of :func:`decimal_backend`: a verdict computed with it must also do its
    ``+ - * /`` in it (``with decimal.localcontext(decimal_context(d))``): the backend rounds
    only its own operations, and the thread's default context has 28 digits."""
    return decimal.Context(prec=digits, Emax=10**6, Emin=-(10**6))


def decimal_backend(digits: int = DIGITS) -> Num:
    """A :class:`Num` over :class:`decimal.Decimal` with ``digits`` significant digits (see
    :func:`decimal_context` for the arithmetic between its operations)."""
    ctx = decimal_context(digits)

    def num(x: Any) -> decimal.Decimal:
        if isinstance(x, decimal.Decimal):
            return ctx.plus(x)
        q = Fraction(x)
        return ctx.divide(decimal.Decimal(q.numerator), decimal.Decimal(q.denominator))

    return Num(name=f"decimal{digits}", num=num, exp=ctx.exp, sqrt=ctx.sqrt, abs=ctx.abs,
               log=ctx.ln)


def decimal_tolerance(digits: int = DIGITS) -> decimal.Decimal:
    """Margin below which a decimal verdict is not trusted: 10^-(digits - 15)."""
    return decimal.Decimal(10) ** (-(digits - 15))
