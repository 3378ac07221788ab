"""Certificates for the proof of Theorem 1, their solver-free re-check, and run conditions.

The solver-free public surface is re-exported here; the solver-backed modules
(:mod:`verification.lp`, :mod:`verification.sos`, :mod:`verification.refute`,
:mod:`verification.certify`) are imported only when used, so that importing the package (and
the checker) never loads cvxpy or scipy.optimize.
"""

from .audit import AuditReport as AuditReport
from .audit import audit_trajectory as audit_trajectory
from .checker import CheckResult as CheckResult
from .checker import check as check
from .claims import CLAIMS as CLAIMS
from .claims import claim_named as claim_named
from .conditions import CONDITIONS as CONDITIONS
from .conditions import ConditionResult as ConditionResult
from .expected import EXPECTED as EXPECTED
from .spec import Claim as Claim
from .status import Status as Status
