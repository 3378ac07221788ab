"""Compatibility name of :mod:`edsr.runfile` (the MCAP run-file package): same public names."""

from .runfile import FORMAT as FORMAT
from .runfile import GRID_COLUMNS as GRID_COLUMNS
from .runfile import GRID_WIDTH as GRID_WIDTH
from .runfile import SAMPLE_COLUMNS as SAMPLE_COLUMNS
from .runfile import SAMPLE_WIDTH as SAMPLE_WIDTH
from .runfile import McapRecorder as McapRecorder
from .runfile import RunFile as RunFile
from .runfile import SalvageReport as SalvageReport
from .runfile import barrier_field as barrier_field
from .runfile import channel_schemas as channel_schemas
from .runfile import load_run as load_run
from .runfile import package_version as package_version
from .runfile import salvage as salvage
from .runfile import scenario_toml as scenario_toml
