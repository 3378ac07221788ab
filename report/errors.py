"""The report's error type: bad input to ``edsr report`` (exit 2, the message names the field)."""

from __future__ import annotations

from edsr.errors import EdsrError


class InvalidReport(EdsrError, ValueError):
    """An option of ``edsr report`` or ``edsr gate --report`` is wrong; ``field`` names it."""

    def __init__(self, message: str, *, field: str) -> None:
        super().__init__(message)
        self.field = field
