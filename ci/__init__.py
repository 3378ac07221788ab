"""ci: the safety regression gate (``edsr gate``): pinned cases, stored baselines, MCAP corpus.

Imports :mod:`edsr` (and may import the other packages); nothing imports ``ci``.
See docs/GATE.md.
"""

from .baselines import outcome as outcome
from .baselines import read_baselines as read_baselines
from .baselines import write_baselines as write_baselines
from .config import Case as Case
from .config import GateConfig as GateConfig
from .config import Tolerances as Tolerances
from .config import load_config as load_config
from .errors import BaselineError as BaselineError
from .errors import GateConfigError as GateConfigError
from .gate import Check as Check
from .gate import GateReport as GateReport
from .gate import replay_check as replay_check
from .gate import run_gate as run_gate
