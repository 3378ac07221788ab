"""The suite's error types: one base class, each subclass also the builtin it refines."""

from __future__ import annotations


class EdsrError(Exception):
    """Base class of every error the suite raises on purpose.

    ``field`` names the input that was wrong (``attack.kappa``, ``--optimizer``, a file), for
    the ``"field"`` of the CLI's JSON error object; ``None`` lets the CLI read it off the
    message.
    """

    def __init__(self, *args: object, field: str | None = None) -> None:
        super().__init__(*args)
        self.field = field


class InvalidScenario(EdsrError, ValueError):
    """A scenario field is missing, unknown or out of range; the message names it and the fix."""


class UnknownName(EdsrError, KeyError):
    """A controller, backend, scenario or other registered name does not exist."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class PluginError(EdsrError, TypeError):
    """A ``pkg.mod:attr`` reference names something of the wrong kind (a function where a
    class was expected, a callable of the wrong signature, a factory returning a wrong type)."""


class RunFileError(EdsrError, OSError):
    """A run file (MCAP) is missing, truncated or inconsistent."""


class FigureError(EdsrError, ValueError):
    """A valid run whose values matplotlib cannot draw (limits that overflow to inf near the
    float limit); the message names the figure and the values."""


class OutputPathError(EdsrError, OSError):
    """An output directory or file given on the command line cannot be created or written; the
    message names the option, the path and the fix."""
