"""Error types of the verification package, each an :class:`edsr.errors.EdsrError`."""

from __future__ import annotations

from edsr.errors import EdsrError


class MalformedClaim(EdsrError, ValueError):
    """A claim's polynomials, variables or parameters are inconsistent; the message names them."""


class MalformedCertificate(EdsrError, ValueError):
    """A certificate does not fit the claim it names (wrong sizes, indices or number types)."""


class InvalidTrajectory(EdsrError, ValueError):
    """Arrays given to a condition predicate have wrong shapes, non-finite or unsorted times."""


class MissingDependency(EdsrError, ImportError):
    """An optional package a command needs is not installed; the message says how to install it."""
