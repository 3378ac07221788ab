"""Exact rational linear algebra (no solver): linear systems, projections and the LDL^T PSD test.

Used by the independent checker (the PSD test) and by the certificate producers (turning a
floating-point solver answer into an exact rational one). Everything is plain
:class:`fractions.Fraction` arithmetic.

Example
-------
>>> from fractions import Fraction as F
>>> is_psd([[F(1), F(1)], [F(1), F(1)]])
True
>>> is_psd([[F(0), F(1)], [F(1), F(0)]])
False
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

Matrix = list[list[Fraction]]


def rationalize(x: float, max_denominator: int = 10**8) -> Fraction:
    """Nearest fraction with a bounded denominator to a finite float."""
    if not math.isfinite(x):
        raise ValueError(f"cannot rationalize a non-finite number, got x={x!r}")
    return Fraction(x).limit_denominator(max_denominator)


def solve_consistent(a: Sequence[Sequence[Fraction]],
                     b: Sequence[Fraction]) -> list[Fraction] | None:
    """One exact solution of ``a @ x = b`` (free variables set to 0), or None if inconsistent."""
    n_rows = len(a)
    n_cols = len(a[0]) if n_rows else 0
    m = [[Fraction(v) for v in row] + [Fraction(bi)] for row, bi in zip(a, b, strict=True)]
    pivots: list[int] = []
    row = 0
    for col in range(n_cols):
        piv = next((i for i in range(row, n_rows) if m[i][col] != 0), None)
        if piv is None:
            continue
        m[row], m[piv] = m[piv], m[row]
        inv = 1 / m[row][col]
        m[row] = [v * inv for v in m[row]]
        for i in range(n_rows):
            if i != row and m[i][col] != 0:
                f = m[i][col]
                m[i] = [vi - f * vr for vi, vr in zip(m[i], m[row], strict=True)]
        pivots.append(col)
        row += 1
        if row == n_rows:
            break
    for i in range(row, n_rows):
        if m[i][n_cols] != 0:
            return None
    x = [Fraction(0)] * n_cols
    for i, col in enumerate(pivots):
        x[col] = m[i][n_cols]
    return x


def project_affine(a: Sequence[Sequence[Fraction]], b: Sequence[Fraction],
                   x0: Sequence[Fraction]) -> list[Fraction] | None:
    """Exact orthogonal projection of ``x0`` onto ``{x : a @ x = b}`` (None if that set is empty).

    ``x = x0 - a^T y`` with ``(a a^T) y = a x0 - b``; any solution ``y`` gives the same ``x``.
    """
    resid = [sum((aij * xj for aij, xj in zip(row, x0, strict=True)), Fraction(0)) - bi
             for row, bi in zip(a, b, strict=True)]
    if all(r == 0 for r in resid):
        return list(x0)
    n = len(a)
    gram = [[sum((p * q for p, q in zip(a[i], a[j], strict=True)), Fraction(0))
             for j in range(n)] for i in range(n)]
    y = solve_consistent(gram, resid)
    if y is None:
        return None
    out = list(x0)
    for i, yi in enumerate(y):
        if yi != 0:
            for j, aij in enumerate(a[i]):
                if aij != 0:
                    out[j] -= aij * yi
    return out


def is_psd(matrix: Sequence[Sequence[Fraction]]) -> bool:
    """Exact positive-semidefiniteness of a symmetric rational matrix by LDL^T with zero pivots.

    A zero pivot is allowed only when its whole remaining column is zero; any negative pivot,
    or asymmetry, means not PSD.
    """
    n = len(matrix)
    m = [[Fraction(v) for v in row] for row in matrix]
    if any(len(row) != n for row in m):
        return False
    if any(m[i][j] != m[j][i] for i in range(n) for j in range(i)):
        return False
    for k in range(n):
        d = m[k][k]
        if d < 0:
            return False
        if d == 0:
            if any(m[i][k] != 0 for i in range(k + 1, n)):
                return False
            continue
        for i in range(k + 1, n):
            if m[i][k] == 0:
                continue
            f = m[i][k] / d
            for j in range(k + 1, i + 1):
                m[i][j] -= f * m[j][k]
                m[j][i] = m[i][j]
    return True
