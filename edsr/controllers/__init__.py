"""Controllers: the paper's EDSR, its baseline, and the interface for your own."""

from .base import CONTROLLERS as CONTROLLERS
from .base import Command as Command
from .base import Controller as Controller
from .base import Observation as Observation
from .base import SampleRecord as SampleRecord
from .base import declared_theorem as declared_theorem
from .base import make_controller as make_controller
from .base import scenario_for as scenario_for
from .base import without_forced as without_forced
