"""Error types of the falsification package; each refines :class:`edsr.errors.EdsrError`."""

from __future__ import annotations

from edsr.errors import EdsrError


class InvalidSpace(EdsrError, ValueError):
    """A search-space definition is malformed; the message names the field and the fix."""


class InvalidCampaign(EdsrError, ValueError):
    """Campaign parameters are inconsistent (bad budget, objective spec, resume mismatch)."""


class ObjectiveUnavailable(EdsrError, RuntimeError):
    """The objective needs a module that is not installed or not written yet."""


class ClusterLost(RuntimeError):
    """The dask cluster has had no worker for the grace period
    (:data:`falsification.executors.NO_WORKER_GRACE_S`): the campaign stops instead of waiting
    for ever, keeping its finished simulations. Not an :class:`EdsrError`, which is bad
    input (exit 2): the input was fine, the cluster is gone (``edsr falsify`` exits 3).
    ``seconds``: how long it has had no worker."""

    def __init__(self, message: str, *, seconds: float) -> None:
        super().__init__(message)
        self.seconds = seconds
