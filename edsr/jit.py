"""The one place that imports numba (optional extra ``fast``): a lazy, cached ``njit``.

Kernels elsewhere are written as plain Python functions over floats and arrays and decorated
with :func:`njit`. With numba installed they are compiled on first call and cached on disk
(``cache=True``, in a directory named by :func:`sources_digest`, so that an edit of any
compiled module, or of a module whose values the kernels compile in as constants, recompiles
its compiled callers too), with numpy's error model (x / 0 gives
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

import ast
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


def _package_imports(path: Path) -> set[Path]:
    """The package's modules that ``path`` imports at module level (relative imports)."""
    out: set[Path] = set()
    for node in ast.parse(path.read_bytes()).body:
        if not isinstance(node, ast.ImportFrom) or node.level == 0:
            continue
        base = path.parent
        for _ in range(node.level - 1):
            base = base.parent
        parts = node.module.split(".") if node.module else []
        targets = [parts] if parts else [[alias.name] for alias in node.names]
        if parts:  # ``from .a.b import c``: c may be a module too
            targets += [[*parts, alias.name] for alias in node.names]
        for t in targets:
            stem = base.joinpath(*t)
            for cand in (stem.with_suffix(".py"), stem / "__init__.py"):
                if cand.is_file():
                    out.add(cand)
    return out


def compiled_sources() -> list[Path]:
    """The modules whose text a compiled kernel depends on, sorted.

    Every module that compiles with :func:`njit`, and every package module those import at
    module level, transitively: numba freezes the module-level values a kernel reads (the
    record layout :mod:`edsr.fast_loop` derives from :mod:`edsr.trajectory`'s declaration, the
    QP status codes of :mod:`edsr.qp.problem`) into the machine code, so an edit of the module
    that defines them must recompile too.
    """
    todo = [p for p in _PACKAGE.rglob("*.py") if b"njit" in p.read_bytes()]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path not in seen:
            seen.add(path)
            todo.extend(_package_imports(path) - seen)
    return sorted(seen)


def sources_digest() -> str:
    """A digest of every module of :func:`compiled_sources`.

    Numba's on-disk cache is keyed by the source file of the compiled function only, so a
    kernel whose callees live in another module (``integrate`` inlines ``compensator``'s eq24)
    or whose compile-time constants come from another module would keep running its stale
    machine code after that module is edited. The cache lives in a directory named by this
    digest: any edit of such a module recompiles everything.
    """
    h = hashlib.sha256()
    for path in compiled_sources():
        h.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0" + path.read_bytes())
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
