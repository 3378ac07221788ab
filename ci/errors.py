"""The gate's error types (each an :class:`edsr.errors.EdsrError`, so ``edsr gate`` exits 2)."""

from __future__ import annotations

from edsr.errors import EdsrError


class GateConfigError(EdsrError, ValueError):
    """``ci/gate.toml`` (or ``--config``) has a missing, unknown or malformed field."""


class BaselineError(EdsrError, ValueError):
    """``ci/baselines.json`` is missing or unreadable; the message says how to regenerate it."""
