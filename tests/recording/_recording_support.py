"""Helpers shared by the run-file tests (imported by name: tests/ is not a package)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from click.testing import CliRunner
from mcap.reader import make_reader
from mcap.writer import Writer

from edsr.cli import main
from edsr.recording import McapRecorder
from edsr.runfile.layout import metadata_checksum
from edsr.scenario import Scenario, load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

#: Scenario variants kept short: the literal paper run (ends at 0.05 s on an infeasible QP),
#: and a drivable-HDV run that holds the input when the QP is infeasible.
VARIANTS: dict[str, tuple[str, ...]] = {
    "literal": ("sim.t_final_s=1.0",),
    "drivable_hold": ("sim.t_final_s=1.0", "hdv.policy=drivable", "qp.on_infeasible=hold"),
}
DRIVABLE_FULL = ("hdv.policy=drivable", "qp.on_infeasible=hold")


def scenario(variant: str) -> Scenario:
    return load_scenario("paper", VARIANTS[variant])


def assert_same_trajectory(a: Trajectory, b: Trajectory, *, wall: bool = True) -> None:
    """Every field equal; arrays bit-for-bit, with dtype and shape."""
    for f in dataclasses.fields(a):
        if f.name == "wall_s" and not wall:
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype, f.name
            assert va.shape == vb.shape, f.name
            assert np.ascontiguousarray(va).tobytes() == np.ascontiguousarray(vb).tobytes(), \
                f.name
        else:
            assert va == vb, f.name


def record(path: Path, variant: str, controller: str = "edsr", seed: int = 0,
           **kwargs: object) -> Trajectory:
    return simulate(scenario(variant), controller, seed=seed,
                    recorder=McapRecorder(path, **kwargs))  # type: ignore[arg-type]


def invoke(*args: str) -> tuple[int, dict[str, object] | None, str]:
    """Run ``edsr ARGS`` in-process; (exit code, parsed JSON stdout or None, stderr)."""
    res = CliRunner().invoke(main, list(args))
    out = None
    if "--json" in args and res.stdout.strip():
        out = json.loads(res.stdout)
    return res.exit_code, out, res.stderr


def rewrite(src: Path, dst: Path, *, reseal: bool = True, attachment: str | None = None,
            edit: Callable[[str, dict[str, Any]], dict[str, Any] | None] | None = None,
            **run_meta: str) -> None:
    """Copy a run file record by record, overriding fields of its edsr.run metadata (and the
    text of its scenario.toml attachment when ``attachment`` is given).

    ``reseal``: recompute the metadata checksum and write every CRC, as a writer that meant
    to record those values would (replay must then find the runs differ, exit 1); without
    it the file is an altered one (integrity check fails, exit 2). ``edit(topic, message)``
    returns a message's new JSON body, or None to drop it (every CRC still valid).
    """
    with open(src, "rb") as f, open(dst, "wb") as g:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(g, enable_data_crcs=reseal)
        w.start()
        metas = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        metas["edsr.run"].update(run_meta)
        if reseal:
            metas["edsr.run"]["checksum"] = metadata_checksum(metas["edsr.run"],
                                                              metas.get("edsr.extra"))
        for name, data in metas.items():
            w.add_metadata(name, data)
        for a in reader.iter_attachments():
            data = a.data if attachment is None or a.name != "scenario.toml" else \
                attachment.encode()
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, data)
        sids = {sid: w.register_schema(s.name, s.encoding, s.data)
                for sid, s in summary.schemas.items()}
        cids = {cid: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id])
                for cid, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            data = message.data
            if edit is not None:
                body = edit(channel.topic, json.loads(data))
                if body is None:
                    continue
                data = json.dumps(body, separators=(",", ":")).encode()
            w.add_message(cids[channel.id], message.log_time, data, message.publish_time)
        w.finish()
