"""The four verdicts a claim can get, each with the message that says what it means."""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """Outcome of certifying one claim."""

    VERIFIED = "verified"
    NUMERICALLY_CERTIFIED = "numerically_certified"
    REFUTED = "refuted"
    INCONCLUSIVE = "inconclusive"

    @property
    def message(self) -> str:
        """What the status means and what to do about it."""
        return _MESSAGES[self]


_MESSAGES = {
    Status.VERIFIED: "exact rational identity and exact PSD / non-negativity: a proof",
    Status.NUMERICALLY_CERTIFIED: "the solver's numbers satisfy the identity within tolerance, "
                                  "but the exact check failed; raise the degree or tighten the "
                                  "solver to get an exact certificate",
    Status.REFUTED: "a concrete point (or trajectory) in the original variables satisfies every "
                    "hypothesis and violates the target, re-checked at high precision",
    Status.INCONCLUSIVE: "no certificate at the tried degrees and no checked counterexample; "
                         "this is NOT a refutation",
}
