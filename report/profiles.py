"""How much evidence a report gathers: the ``quick`` and ``full`` profiles of ``edsr report``.

A profile fixes the size of every sample the page shows, so that two reports with the same
profile, scenario, controller and seed show the same numbers (every part is deterministic).

=========  ======================  ====================================================
profile    property sample         falsification campaign (space eq30, random search)
=========  ======================  ====================================================
quick      24 generated cases      4 runs x budget 16
full       the ``ci`` profile's    10 runs x budget 300 (the campaigns of
           count (100)             docs/FALSIFICATION.md)
=========  ======================  ====================================================
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import InvalidReport


@dataclass(frozen=True, slots=True, kw_only=True)
class Profile:
    """The sample sizes of one report.

    Attributes
    ----------
    name
        ``quick`` or ``full``.
    property_cases
        Cases drawn from :func:`property_tests.strategies.cases` (derandomized).
    space, optimizer, objective
        The falsification campaign's search space, optimizer and objective.
    campaign_runs, campaign_budget
        Independent runs and simulations per run.
    """

    name: str
    property_cases: int
    space: str = "eq30"
    optimizer: str = "random"
    objective: str = "safety"
    campaign_runs: int
    campaign_budget: int

    def __post_init__(self) -> None:
        for field in ("property_cases", "campaign_runs", "campaign_budget"):
            v = getattr(self, field)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidReport(f"profile {self.name!r}: {field} must be an integer >= 1, "
                                    f"got {field}={v!r}", field=field)


def _ci_examples() -> int:
    """The ``ci`` hypothesis profile's example count (property_tests/conftest.py)."""
    from property_tests.conftest import CI_EXAMPLES

    return CI_EXAMPLES


def get_profile(name: str) -> Profile:
    """The profile called ``name`` (``quick`` or ``full``)."""
    if name == "quick":
        return Profile(name="quick", property_cases=24, campaign_runs=4, campaign_budget=16)
    if name == "full":
        return Profile(name="full", property_cases=_ci_examples(), campaign_runs=10,
                       campaign_budget=300)
    raise InvalidReport(f"--profile must be quick or full, got --profile={name!r}",
                        field="--profile")


PROFILES = ("quick", "full")
