"""Output directories named on the command line, and the files written into them.

Every command that writes a directory (``edsr figures --out``, ``edsr report --out``,
``edsr falsify --out``, ``edsr gate --report``) makes it here first, so that a path that cannot
be written is a bad input (exit 2, the message naming the option and the fix), found before the
simulations rather than after them, and never an internal error. A file in it is written under
a temporary name and renamed into place (:func:`replaced_atomically`), so that a command killed
mid-write leaves the previous file or none, never a truncated one.
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

from .errors import OutputPathError


def named_dir(path: str | os.PathLike[str], option: str) -> str | os.PathLike[str]:
    """``path``, unless it is empty: ``Path("")`` is the current directory, so a ``--report ""``
    or ``--out ""`` turned into a Path before :func:`output_dir` wrote into the cwd.

    Raises
    ------
    OutputPathError
        ``path`` is ``""``; ``field`` is ``option``.
    """
    if not os.fspath(path):
        raise OutputPathError(f"{option} '' is empty; give a directory (it is created if "
                              "missing)", field=option)
    return path


def output_dir(path: str | os.PathLike[str], option: str) -> Path:
    """Create directory ``path`` (with its parents) for ``option``'s output and return it.

    Raises
    ------
    OutputPathError
        ``path`` is a file, cannot be created (a parent is a file, no permission, a read-only
        file system) or is not writable; ``field`` is ``option``.
    """
    out = Path(named_dir(path, option))
    if path_kind(out, option) not in ("missing", "dir"):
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


def output_file(path: str | os.PathLike[str], option: str) -> Path:
    """Check, before any work, that ``option`` names a file that can be written: a file name
    (not empty, ``.``, ``..`` or ending in a separator), not a directory, in an existing,
    writable directory. Returns ``path``; the file itself is written later, atomically.

    Raises
    ------
    OutputPathError
        The message names ``option``, the path and the fix; ``field`` is ``option``.
    """
    text = os.fspath(path)
    out = Path(text)
    parent = out.parent
    if _no_file_name(text):
        why = "has no file name; give the path of a file to write"
    elif (parent_kind := path_kind(parent, option, shown=text)) == "missing":
        why = (f"the directory {str(parent)!r} does not exist; create it or give a path in an "
               "existing directory")
    elif parent_kind != "dir":
        why = f"{str(parent)!r} is a file, not a directory; give a path in an existing directory"
    elif too_long := _name_too_long(out):
        why = too_long
    elif (kind := path_kind(out, option, shown=text)) == "dir":
        why = "is a directory; give the path of a file to write"
    elif kind == "other":  # /dev/null: the rename would replace the device
        why = "is not a regular file (a device, a pipe); give the path of a file to write"
    elif not os.access(parent, os.W_OK | os.X_OK):
        why = f"the directory {str(parent)!r} is not writable; give a directory you can write to"
    else:
        return out
    raise OutputPathError(f"{option} {text!r}: {why}", field=option)


#: The errors that make ``Path.exists`` false (pathlib's ``_IGNORED_ERRNOS``): no such file, a
#: file where a directory was expected, a loop of links. Any other (ENAMETOOLONG: a name over
#: NAME_MAX, EACCES: a directory that cannot be searched) it raises.
_MISSING_ERRNOS = (errno.ENOENT, errno.ENOTDIR, errno.EBADF, errno.ELOOP)


def path_kind(path: str | os.PathLike[str], option: str, *,
              shown: str | None = None) -> Literal["missing", "dir", "file", "other"]:
    """What ``path`` is, following links: nothing, a directory, a regular file, or another
    kind (a device, a pipe). Unlike ``Path.exists`` and ``Path.is_dir``, which raise for a
    name over the file system's NAME_MAX (it was exit 3), any error is bad input.

    Raises
    ------
    OutputPathError
        ``path`` cannot be examined (too long, no permission); the message names ``option``
        and ``shown`` (default: ``path``); ``field`` is ``option``.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        if exc.errno in _MISSING_ERRNOS:
            return "missing"
        fix = ("give a shorter path" if exc.errno == errno.ENAMETOOLONG else
               "give a path you can write to")
        raise OutputPathError(f"{option} {shown or os.fspath(path)!r}: cannot be examined "
                              f"({exc.strerror or exc}); {fix}", field=option) from None
    return "dir" if stat.S_ISDIR(mode) else "file" if stat.S_ISREG(mode) else "other"


def _name_too_long(out: Path) -> str | None:
    """Why the temporary for ``out`` (:func:`_temporary_name`, longer than ``out``'s name)
    cannot be created in ``out``'s existing directory, if its name is over that file
    system's NAME_MAX: the write would fail after the work."""
    pathconf = getattr(os, "pathconf", None)  # not on Windows
    try:
        name_max = pathconf(out.parent, "PC_NAME_MAX") if pathconf else -1
    except (OSError, ValueError):
        name_max = -1
    longest = len(os.fsencode(_temporary_name(out.name)))
    if 0 < name_max < longest:
        return (f"the file name is {len(os.fsencode(out.name))} bytes and its temporary "
                f"(NAME.XXXXXXXX.tmp) {longest}, over this file system's limit of {name_max} "
                "bytes; give a shorter name")
    return None


def output_files(out_dir: Path, names: Iterable[str], option: str,
                 subdirs: Iterable[str] = ()) -> Path:
    """:func:`output_file` for each of the fixed ``names`` a command writes into ``out_dir``
    (its figures, its page), and for each of its fixed ``subdirs`` that it is not a file: one
    in the way is bad input found before the work, not an ``IsADirectoryError`` or
    ``FileExistsError`` after it. Returns ``out_dir``.

    Raises
    ------
    OutputPathError
        The message names ``option`` and the path; ``field`` is ``option``.
    """
    for name in names:
        output_file(out_dir / name, option)
    for name in subdirs:
        sub = out_dir / name
        if path_kind(sub, option) not in ("missing", "dir"):
            raise OutputPathError(f"{option} {str(out_dir)!r}: {str(sub)!r} is a file, where "
                                  "the command writes a directory; remove it or give another "
                                  "directory", field=option)
    return out_dir


def _temporary_name(name: str) -> str:
    """The name of a new temporary for file ``name``: ``NAME.XXXXXXXX.tmp`` (8 random hex
    digits)."""
    return f"{name}.{secrets.token_hex(4)}.tmp"


def _no_file_name(text: str) -> bool:
    """``text`` names no file: empty, ``.``, ``..``, or ending in a separator."""
    return Path(text).name in ("", ".", "..") or text.endswith((os.sep, "/"))


def temporary_beside(path: str | os.PathLike[str]) -> tuple[int, Path]:
    """A new, empty file beside ``path`` to write ``path``'s content to: ``(descriptor, its
    path)``, named ``NAME.XXXXXXXX.tmp`` (8 random hex digits), created exclusively and
    without following a symbolic link (``O_EXCL``), with the permissions of any new file
    (the umask's). Two commands writing the same ``path`` get two temporaries, and a link left
    at a temporary's name is never written through.

    Raises
    ------
    OutputPathError
        ``path`` names no file (empty, ``.``, ``..``, or ends in a separator).
    OSError
        The file cannot be created (no such directory, no permission): the caller's message
        names its option.
    """
    text = os.fspath(path)
    target = Path(text)
    if _no_file_name(text):
        raise OutputPathError(f"{text!r} has no file name; give the path of a file to write")
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(
        os, "O_CLOEXEC", 0)
    for _ in range(16):
        tmp = target.with_name(_temporary_name(target.name))
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise OutputPathError(f"cannot create a temporary file beside {text!r}: 16 random names "
                          "were taken")


@contextmanager
def replaced_atomically(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to (:func:`temporary_beside`, created empty),
    renamed onto ``path`` (``os.replace``, atomic on one file system) when the block ends
    normally; on an exception it is removed and ``path`` keeps its old content. The
    temporary name ends in ``.tmp``: a writer that infers the format from the suffix
    (matplotlib's ``savefig``) must be told the format."""
    fd, tmp = temporary_beside(path)
    os.close(fd)
    try:
        yield tmp
        try:
            os.replace(tmp, path)
        except OSError as exc:   # a directory took the name after the checks (exit 3 before)
            raise OutputPathError(f"cannot write {os.fspath(path)!r} "
                                  f"({exc.strerror or exc}); give a path that is a file you "
                                  "can write, or remove what is in the way",
                                  field=os.fspath(path)) from None
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomically(path: str | os.PathLike[str], text: str) -> None:
    """``path.write_text(text)`` (UTF-8) through :func:`replaced_atomically`."""
    with replaced_atomically(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def json_safe(obj: Any) -> Any:
    """``obj`` with every NaN and +-inf float replaced by None (JSON has neither), through
    dicts (keys as strings), lists and tuples: what every ``--json`` object and the
    benchmark's output are written from."""
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj
