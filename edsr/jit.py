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
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

#: True when numba is importable (kernels are compiled).
AVAILABLE: bool = _numba is not None


def njit(fn: F) -> F:
    """Compile ``fn`` with numba (nopython, cached, no fastmath) when available."""
    if _numba is None:  # pragma: no cover
        return fn
    compiled: F = _numba.njit(cache=True, fastmath=False, nogil=True,
                              error_model="numpy")(fn)
    return compiled
