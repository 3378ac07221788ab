"""The suite's error types: one base class, each subclass also the builtin it refines."""

from __future__ import annotations


class EdsrError(Exception):
    """Base class of every error the suite raises on purpose."""


class InvalidScenario(EdsrError, ValueError):
    """A scenario field is missing, unknown or out of range; the message names it and the fix."""


class UnknownName(EdsrError, KeyError):
    """A controller, backend, scenario or other registered name does not exist."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class RunFileError(EdsrError, OSError):
    """A run file (MCAP) is missing, truncated or inconsistent."""
