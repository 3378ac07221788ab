"""The one place that imports numba (optional extra ``fast``): a lazy, cached ``njit``.

Kernels elsewhere are written as plain Python functions over floats and arrays and decorated
with :func:`njit`. With numba installed they are compiled on first call and cached on disk
(``cache=True``), with numpy's error model (x / 0 gives inf or nan, which the
simulator reports as divergence, instead of raising); without it they stay Python (slow, same
results), and :data:`AVAILABLE` says so. ``fastmath`` stays off: the kernels must round
exactly like the reference.

Example
-------
>>> @njit
... def add(a, b):
...     return a + b
>>> add(1.0, 2.0)
3.0
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, overload

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

#: True when numba is importable (kernels are compiled).
AVAILABLE: bool = _numba is not None


@overload
def njit(fn: F, *, inline: bool = ...) -> F: ...


@overload
def njit(fn: None = ..., *, inline: bool = ...) -> Callable[[F], F]: ...


def njit(fn: F | None = None, *, inline: bool = False) -> F | Callable[[F], F]:
    """Compile ``fn`` with numba (nopython, cached, no fastmath) when available.

    ``@njit(inline=True)`` marks a small helper to be inlined into its compiled callers at
    numba's IR level (``inline="always"``). Numba otherwise compiles every function apart and
    calls it through its own calling convention, which costs more than the body of a
    right-hand side or a Givens rotation: inlining the plant's right-hand side alone makes an
    RK4 step 3x faster, with bit-identical results.
    """
    if fn is None:
        return lambda f: njit(f, inline=inline)
    if _numba is None:  # pragma: no cover
        return fn
    compiled: F = _numba.njit(cache=True, fastmath=False, nogil=True, error_model="numpy",
                              inline="always" if inline else "never")(fn)
    return compiled
