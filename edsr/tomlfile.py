"""Reading a TOML input file (scenario, search space, gate config) with errors a user can act on.

A file that is not UTF-8 is named with the byte offset of the first undecodable byte, a file
that is not TOML with the parser's line and column, both as the caller's error type (so the
CLI exits 2, never 3).

Example
-------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "bad.toml"
>>> _ = p.write_bytes(b"name = 'caf\\xe9'")
>>> try:
...     read_toml(p, what="scenario file")
... except ValueError as exc:
...     print(exc)  # doctest: +ELLIPSIS
scenario file ...bad.toml is not UTF-8: byte 0xe9 at offset 11 cannot be decoded ...
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import EdsrError, InvalidScenario


def read_toml(path: str | Path, *, what: str,
              error: type[EdsrError] = InvalidScenario) -> dict[str, Any]:
    """The TOML table in ``path``; ``what`` names the file's role in messages ("space file").

    Raises
    ------
    error
        The file cannot be read, is not UTF-8 (the message gives the byte offset) or is not
        valid TOML. ``field`` of the error is the file's path.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise error(f"{what} {str(p)!r} does not exist; check the path", field=str(p)) from None
    except OSError as exc:
        raise error(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}",
                    field=str(p)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = raw[exc.start:exc.end]
        raise error(f"{what} {p} is not UTF-8: byte 0x{bad.hex()} at offset {exc.start} cannot "
                    f"be decoded ({exc.reason}); save the file as UTF-8", field=str(p)) from None
    if text.startswith("\ufeff"):  # TOML has no byte-order mark: say so, not "line 1, col 1"
        raise error(f"{what} {p} starts with a UTF-8 byte-order mark (BOM), which TOML does not "
                    "allow; save the file as UTF-8 without a BOM", field=str(p))
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} {p} is not valid TOML: {exc}", field=str(p)) from None
