"""edsr: the reference model of the EDSR lane-change controller and its closed loop.

>>> from edsr import load_scenario, simulate, summary
>>> traj = simulate(load_scenario("paper"), "edsr", seed=0)
>>> summary(traj)["termination"]
'qp_infeasible'
"""

from .controllers import CONTROLLERS as CONTROLLERS
from .controllers import Controller as Controller
from .controllers import make_controller as make_controller
from .errors import EdsrError as EdsrError
from .errors import InvalidScenario as InvalidScenario
from .errors import RunFileError as RunFileError
from .errors import UnknownName as UnknownName
from .run_margins import safety_margin as safety_margin
from .run_margins import uub_margin as uub_margin
from .scenario import Scenario as Scenario
from .scenario import load_scenario as load_scenario
from .simulator import simulate as simulate
from .simulator import simulate_many as simulate_many
from .trajectory import Trajectory as Trajectory
from .trajectory import summary as summary
