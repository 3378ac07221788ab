"""Falsification: search spaces, objectives, optimizers, campaigns and executors for EDSR."""

from .campaign import Campaign as Campaign
from .campaign import CampaignResult as CampaignResult
from .campaign import RunResult as RunResult
from .campaign import run_campaign as run_campaign
from .errors import InvalidCampaign as InvalidCampaign
from .errors import InvalidSpace as InvalidSpace
from .errors import ObjectiveUnavailable as ObjectiveUnavailable
from .executors import open_executor as open_executor
from .ledger import Ledger as Ledger
from .objectives import make_objective as make_objective
from .optimizers import OPTIMIZERS as OPTIMIZERS
from .optimizers import get_optimizer as get_optimizer
from .sinks import CounterexampleSink as CounterexampleSink
from .sinks import JsonSink as JsonSink
from .sinks import default_sink as default_sink
from .spaces import BUILTIN_SPACES as BUILTIN_SPACES
from .spaces import SearchSpace as SearchSpace
from .spaces import get_space as get_space
from .spaces import load_space_file as load_space_file
