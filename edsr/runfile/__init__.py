"""MCAP run files: record a :class:`~edsr.trajectory.Trajectory` as the run goes, read it back
exactly, salvage a damaged one.

This is the one package of ``edsr`` that imports ``mcap``; one concern per module:
:mod:`.layout` (format, lossless columns, metadata, channel schemas), :mod:`.foxglove` (the
``/scene``, ``/tf`` and ``/log`` channels, Foxglove's official schemas vendored), :mod:`.writer`
(:class:`McapRecorder`), :mod:`.reader` (:func:`load_run`, every CRC checked), :mod:`.salvage`.
A run file holds

* display channels (JSON encoding, JSON-schema schemas) that Foxglove plots and plays,
  decimated (plots every 10 ms, the 3D scene and frame transforms every 20 ms);
* the lossless channel ``/replay/record``: one message per sampling instant t_k with the raw
  float64 grid rows of that sample interval and the sample's own record, from which
  :func:`load_run` rebuilds the Trajectory bit for bit;
* metadata ``edsr.run`` (scenario JSON, controller, seed, versions, a checksum) and
  ``edsr.extra`` (e.g. a falsifier's search point and robustness), and the scenario as the
  attachment ``scenario.toml``.

Log time is simulation time in nanoseconds from 0. See docs/RUN_FILES.md.

Example
-------
>>> import tempfile, os
>>> from edsr.scenario import load_scenario
>>> from edsr.simulator import simulate
>>> path = os.path.join(tempfile.mkdtemp(), "run.mcap")
>>> traj = simulate(load_scenario("paper", ["sim.t_final_s=0.1"]), "edsr",
...                 recorder=McapRecorder(path))
>>> run = load_run(path)
>>> bool((run.trajectory.x == traj.x).all()), run.metadata["controller"]
(True, 'edsr')
"""

from .foxglove import official_schema as official_schema
from .layout import FORMAT as FORMAT
from .layout import GRID_COLUMNS as GRID_COLUMNS
from .layout import GRID_WIDTH as GRID_WIDTH
from .layout import SAMPLE_COLUMNS as SAMPLE_COLUMNS
from .layout import SAMPLE_WIDTH as SAMPLE_WIDTH
from .layout import barrier_field as barrier_field
from .layout import channel_schemas as channel_schemas
from .layout import package_version as package_version
from .layout import scenario_toml as scenario_toml
from .reader import RunFile as RunFile
from .reader import load_run as load_run
from .salvage import SalvageReport as SalvageReport
from .salvage import salvage as salvage
from .writer import McapRecorder as McapRecorder
