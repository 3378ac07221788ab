"""Output directories named on the command line, and the files written into them.

Every command that writes a directory (``edsr figures --out``, ``edsr report --out``,
``edsr falsify --out``, ``edsr gate --report``) makes it here first, so that a path that cannot
be written is a bad input (exit 2, the message naming the option and the fix), found before the
simulations rather than after them, and never an internal error. A file in it is written under
a temporary name and renamed into place (:func:`replaced_atomically`), so that a command killed
mid-write leaves the previous file or none, never a truncated one.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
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


@contextmanager
def replaced_atomically(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to, renamed onto ``path`` (``os.replace``,
    atomic on one file system) when the block ends normally; on an exception it is removed and
    ``path`` keeps its old content. The temporary name ends in ``.tmp``: a writer that infers
    the format from the suffix (matplotlib's ``savefig``) must be told the format."""
    target = Path(path)
    tmp = target.with_name(target.name + ".tmp")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomically(path: str | os.PathLike[str], text: str) -> None:
    """``path.write_text(text)`` (UTF-8) through :func:`replaced_atomically`."""
    with replaced_atomically(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
