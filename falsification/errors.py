"""Error types of the falsification package; each refines :class:`edsr.errors.EdsrError`."""

from __future__ import annotations

from edsr.errors import EdsrError


class InvalidSpace(EdsrError, ValueError):
    """A search-space definition is malformed; the message names the field and the fix."""


class InvalidCampaign(EdsrError, ValueError):
    """Campaign parameters are inconsistent (bad budget, objective spec, resume mismatch)."""


class ObjectiveUnavailable(EdsrError, RuntimeError):
    """The objective needs a module that is not installed or not written yet."""
