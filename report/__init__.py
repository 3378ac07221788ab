"""Verification reports a person can read: ``edsr report`` and ``edsr gate --report``.

The page is built from the suite's own functions (simulation and recording, the properties,
a falsification campaign, the certificates and the audit); see :mod:`report.evidence`.
"""

from .errors import InvalidReport as InvalidReport
from .evidence import Evidence as Evidence
from .evidence import gather as gather
from .page import write_report as write_report
from .profiles import Profile as Profile
from .profiles import get_profile as get_profile
from .verdict import overall as overall
from .verdict import verdicts as verdicts
