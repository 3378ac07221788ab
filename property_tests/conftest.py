"""Hypothesis profiles for the property suite, chosen with ``HYPOTHESIS_PROFILE``.

``dev`` (default on a workstation): few examples, the example database on, shrinking on, so a
failure is replayed first next time. ``ci`` (default when ``CI`` is set): derandomized, bounded
example counts, no shrinking (a shrunk counterexample of every known finding is pinned as an
explicit ``@example``; an unexpected failure is reported unshrunk with its ``edsr simulate``
command), no database. ``deep``: thousands of examples with shrinking, for campaigns.

Budget (ci; one closed-loop run costs ~10-70 ms on the fast kernel, ~0.3-2 s for the
broken subclass controllers, which run on the reference kernel): every item of the main
suite draws its own CI_EXAMPLES cases (Hypothesis seeds each parametrization by its node id;
only the explicit examples' runs are shared, ``property_tests/runs.py``), so
``test_properties.py`` costs about 7 items x CI_EXAMPLES runs of 5 s horizon (~90 s on one
core, 2026-12-25); each quality test at most ``QUALITY_EXAMPLES`` runs of 3 s.
``HYPOTHESIS_PROFILE=ci pytest property_tests`` stays well under 10 minutes on 2 cores.

Derandomized is not fixed forever: besides the test's source and node id, Hypothesis (6.155.2
here; ``hypothesis>=6.100`` is not pinned) mixes constants of every imported local module that
is not a test file (``edsr``, ``property_tests/strategies.py`` ...) into its draws, so the ci
cases change with a literal edited in those modules and with which modules the process has
imported (a ``-k`` run of one module draws other cases than the full suite, measured
2026-12-25). The findings' explicit examples do not depend on it; numbers of "the 100 ci
cases" in the docs are of one such state.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, Phase, settings
from hypothesis.database import DirectoryBasedExampleDatabase

#: Examples per property test item under ci (each item draws its own: see runs.py).
CI_EXAMPLES = 100
#: Budget of each quality test's search for a falsifying example under ci.
QUALITY_EXAMPLES = 15

_SLOW = [HealthCheck.too_slow, HealthCheck.data_too_large]

settings.register_profile(
    "dev", max_examples=10, deadline=None, suppress_health_check=_SLOW,
    database=DirectoryBasedExampleDatabase(".hypothesis/examples"),
)
settings.register_profile(
    "ci", max_examples=CI_EXAMPLES, deadline=None, derandomize=True, database=None,
    suppress_health_check=_SLOW, print_blob=True,
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
)
settings.register_profile(
    "deep", max_examples=2000, deadline=None, database=None, suppress_health_check=_SLOW,
)

settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI")
                                     else "dev"))
