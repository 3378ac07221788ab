"""QP backends for eq20: one file per solver, all behind :class:`QpBackend`."""

from .problem import BACKENDS as BACKENDS
from .problem import QpBackend as QpBackend
from .problem import QpProblem as QpProblem
from .problem import QpResult as QpResult
from .problem import QpStatus as QpStatus
from .problem import get_backend as get_backend
