"""The one place that imports numba (optional extra ``fast``): a lazy, cached ``njit``.

Kernels elsewhere are written as plain Python functions over floats and arrays and decorated
with :func:`njit`. With numba installed they are compiled on first call and cached on disk
(``cache=True``, in a directory named by :func:`sources_digest`, so that an edit of any
compiled module recompiles its compiled callers too), with numpy's error model (x / 0 gives
inf or nan, which the simulator reports as divergence, instead of raising); without it they
stay Python (slow, same results), and :data:`AVAILABLE` says so. ``fastmath`` stays off: the
kernels must round exactly like the reference.

Example
-------
>>> @njit
... def add(a, b):
...     return a + b
>>> add(1.0, 2.0)
3.0
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, overload

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

_PACKAGE = Path(__file__).resolve().parent
#: A cache directory of another source digest unused for this long is removed (s).
STALE_CACHE_S = 86400.0


def sources_digest() -> str:
    """A digest of every module of the package that compiles with :func:`njit`.

    Numba's on-disk cache is keyed by the source file of the compiled function only, so a
    kernel whose callees live in another module (``integrate`` inlines ``compensator``'s eq24)
    would keep running its stale machine code after the callee is edited. The cache lives in
    a directory named by this digest: any edit of a compiled module recompiles everything.
    """
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if b"njit" in text:
            h.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0" + text)
    return h.hexdigest()[:16]


def _use_versioned_cache() -> None:
    """Point numba's cache at ``<base>/<digest>``; drop other digests' unused directories.

    ``<base>`` is ``$NUMBA_CACHE_DIR/edsr`` when that variable is set, else the package's
    ``__pycache__/numba``.
    Numba falls back to its user-wide cache where that is not writable.
    """
    env = os.environ.get("NUMBA_CACHE_DIR")
    base = Path(env) / "edsr" if env else _PACKAGE / "__pycache__" / "numba"
    digest = sources_digest()
    if base.is_dir():  # other digests' caches unused for a day (a running process keeps its)
        stale = time.time() - STALE_CACHE_S
        for old in base.iterdir():
            if (old.is_dir() and old.name != digest and len(old.name) == len(digest)
                    and old.stat().st_mtime < stale):
                shutil.rmtree(old, ignore_errors=True)
    _numba.config.CACHE_DIR = str(base / digest)


if _numba is not None:
    _use_versioned_cache()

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
    code = getattr(fn, "__code__", None)  # a function typed at a prompt has no file to cache by
    cache = code is not None and os.path.isfile(code.co_filename)
    compiled: F = _numba.njit(cache=cache, fastmath=False, nogil=True, error_model="numpy",
                              inline="always" if inline else "never")(fn)
    return compiled
