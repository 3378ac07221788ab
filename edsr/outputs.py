"""Output directories named on the command line, created before any work is done.

Every command that writes a directory (``edsr figures --out``, ``edsr report --out``,
``edsr falsify --out``, ``edsr gate --report``) makes it here first, so that a path that cannot
be written is a bad input (exit 2, the message naming the option and the fix), found before the
simulations rather than after them, and never an internal error.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import OutputPathError


def output_dir(path: str | os.PathLike[str], option: str) -> Path:
    """Create directory ``path`` (with its parents) for ``option``'s output and return it.

    Raises
    ------
    OutputPathError
        ``path`` is a file, cannot be created (a parent is a file, no permission, a read-only
        file system) or is not writable; ``field`` is ``option``.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutputPathError(f"{option} {str(out)!r} is a file; give a directory (it is "
                              "created if missing)", field=option)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"{option} {str(out)!r}: cannot create the directory "
                              f"({exc.strerror or exc}); give a directory you can write to",
                              field=option) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {str(out)!r}: the directory is not writable; give a "
                              "directory you can write to", field=option)
    return out
