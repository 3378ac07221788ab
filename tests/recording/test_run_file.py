"""Round trip, metadata, attachment and the mcap library's own view of a run file."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _recording_support import VARIANTS, assert_same_trajectory, record
from mcap.reader import make_reader

from edsr.errors import RunFileError
from edsr.recording import (
    McapRecorder,
    barrier_field,
    channel_schemas,
    load_run,
    scenario_toml,
)
from edsr.runfile.layout import VEHICLES, ns
from edsr.runfile.writer import part_of
from edsr.scenario import load_scenario, scenario_from_dict
from edsr.simulator import simulate
from edsr.trajectory import Trajectory


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_round_trip_is_exact(tmp_path: Path, controller: str, variant: str) -> None:
    path = tmp_path / "run.mcap"
    traj = record(path, variant, controller, seed=3)
    run = load_run(path)
    assert run.complete
    assert_same_trajectory(traj, run.trajectory)
    assert not list(tmp_path.glob("*.tmp"))


def test_round_trip_stopped_at_first_sample(tmp_path: Path) -> None:
    class StopNow(McapRecorder):
        def stop_requested(self) -> bool:
            return True

    path = tmp_path / "stopped.mcap"
    traj = simulate(load_scenario("paper"), "edsr", recorder=StopNow(path))
    assert traj.termination == "stopped" and traj.steps == 0
    assert_same_trajectory(traj, load_run(path).trajectory)


def test_metadata_and_attachment(recorded: tuple[Path, Trajectory]) -> None:
    path, traj = recorded
    run = load_run(path)
    assert run.metadata["controller"] == "edsr"
    assert run.metadata["seed"] == "0"
    assert run.metadata["package_version"]
    assert scenario_from_dict(json.loads(run.metadata["scenario"])) == traj.scenario
    assert run.extra == {"point": {"kappa": 0.5}, "robustness": -0.25}
    assert run.scenario_toml is not None
    assert scenario_from_dict(tomllib.loads(run.scenario_toml)) == traj.scenario


def test_scenario_toml_round_trips_odd_values() -> None:
    sc = load_scenario("paper", ["description=\"quote \\\" and ünïcode\\n\"",
                                 "qp.steer_weight=1e-12", "cbf.enabled=['lane']"])
    assert scenario_from_dict(tomllib.loads(scenario_toml(sc))) == sc


@pytest.mark.parametrize("char", ["\x7f", "\x00", "\x1f", "\u2028", "\U0001f697"])
def test_scenario_toml_round_trips_every_character(char: str) -> None:
    """TOML forbids DEL (U+007F) in a basic string, which JSON's string syntax allows: a name
    with it made a run file that failed its own integrity check."""
    sc = load_scenario("paper", [f"name={json.dumps('a' + char + 'b')}"])
    assert scenario_from_dict(tomllib.loads(scenario_toml(sc))) == sc


def test_mcap_reader_lists_channels_schemas_and_counts(
        recorded: tuple[Path, Trajectory]) -> None:
    path, traj = recorded
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {ch.topic: cid for cid, ch in summary.channels.items()}
        expected = set(channel_schemas(tuple(traj.barriers())))
        assert set(topics) == expected
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "json" and schema.encoding == "jsonschema"
            json.loads(schema.data)
        assert summary.schemas[summary.channels[topics["/scene"]].schema_id].name == \
            "foxglove.SceneUpdate"
        counts = summary.statistics.channel_message_counts
        assert counts[topics["/replay/record"]] == traj.steps
        assert counts[topics["/outcome"]] == 1
        n_events = sum(1 for trig, st in zip(traj.triggered, traj.qp_status, strict=True)
                       if trig or st != "held")
        assert counts[topics["/events"]] == n_events
        assert counts[topics["/vehicle/A"]] == counts[topics["/barriers"]] > 0
        assert summary.chunk_indexes
        # counts in the summary agree with the messages actually present
        seen: dict[int, int] = {}
        for _, channel, message in reader.iter_messages():
            seen[channel.id] = seen.get(channel.id, 0) + 1
            if channel.topic == "/barriers":
                msg = json.loads(message.data)
                assert set(msg) == {"t_s", "min", *map(barrier_field, traj.barriers())}
        assert seen == dict(counts)


def test_log_time_is_simulation_time(recorded: tuple[Path, Trajectory]) -> None:
    path, traj = recorded
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_start_time == 0
    assert summary.statistics.message_end_time == round(traj.t_end * 1e9)


def test_json_messages_are_strict_json(recorded: tuple[Path, Trajectory]) -> None:
    path, _ = recorded
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            json.loads(message.data, parse_constant=_reject)   # no NaN/Infinity literals
            assert channel.topic


def _reject(name: str) -> None:
    raise AssertionError(f"non-JSON constant {name}")


def test_load_run_rejects_missing_foreign_and_non_mcap(tmp_path: Path) -> None:
    with pytest.raises(RunFileError, match="does not exist"):
        load_run(tmp_path / "nope.mcap")
    (tmp_path / "text.mcap").write_text("hello")
    with pytest.raises(RunFileError, match="not an MCAP file"):
        load_run(tmp_path / "text.mcap")
    from mcap.writer import Writer

    with open(tmp_path / "foreign.mcap", "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()
    with pytest.raises(RunFileError, match="not an edsr run file"):
        load_run(tmp_path / "foreign.mcap")


def test_unwritable_destination_is_a_run_file_error(tmp_path: Path) -> None:
    with pytest.raises(RunFileError, match="cannot create"):
        McapRecorder(tmp_path / "no" / "such" / "dir.mcap")


def test_close_abandons_the_temporary_file(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    with McapRecorder(path) as rec:
        assert Path(rec.tmp_path).exists()
    assert not Path(rec.tmp_path).exists() and not path.exists()


@pytest.mark.parametrize("kernel", ["fast", "reference"])
def test_written_as_the_run_goes_is_the_same_run(tmp_path: Path, kernel: str) -> None:
    """Chunks written during the run (windows built from each kernel's buffers) and the
    final write make the exact Trajectory, on both kernels."""
    from edsr.runfile import McapRecorder

    sc = load_scenario("paper", (*VARIANTS["drivable_hold"], f"sim.kernel={kernel}"))
    rec = McapRecorder(tmp_path / "run.mcap", flush_every_s=0.1)
    traj = simulate(sc, "edsr", seed=1, recorder=rec)
    assert rec.chunks_streamed >= 8
    assert_same_trajectory(load_run(tmp_path / "run.mcap").trajectory, traj)


def test_a_run_written_whole_is_chunked_the_same(tmp_path: Path) -> None:
    """write() of a finished run (no progress calls: `edsr replay --rerecord`) writes the
    same chunks, so its file salvages as finely as one recorded as the run went."""
    from edsr.runfile import McapRecorder, salvage

    sc = load_scenario("paper", VARIANTS["drivable_hold"])
    traj = simulate(sc, "edsr", seed=2)
    streamed, whole = tmp_path / "streamed.mcap", tmp_path / "whole.mcap"
    simulate(sc, "edsr", seed=2, recorder=McapRecorder(streamed))
    McapRecorder(whole).write(traj)
    assert_same_trajectory(load_run(whole).trajectory, traj)
    chunks = [salvage(p, tmp_path / f"{p.stem}.copy.mcap").chunks for p in (streamed, whole)]
    assert chunks[0] == chunks[1] >= 4


def test_barriers_channel_shows_a_crossing_at_a_window_boundary(tmp_path: Path) -> None:
    """The recorder writes the run in windows as it goes, and /barriers took each window's
    barriers alone: a crossing in the step into a window's first row (here row 50, t=0.05 s)
    was lost, and the plot showed 1.66 where the run had -1 (/outcome said UNSAFE)."""
    from edsr.simulator import simulate
    from edsr.trajectory import summary

    sc = load_scenario("safe", [
        "cav.ellipse_a=[0.00005,0.00005]", "cav.ellipse_b=[0.1,0.1]", "attack.kind='none'",
        "hdv.policy='constant'", "hdv.disturbance_hold='zero'", "qp.on_infeasible='hold'",
        "vehicles.A=[50.0,4.0,0.0,29.0]", "vehicles.H=[49.703,4.0,0.0,35.0]"])
    path = tmp_path / "x.mcap"
    traj = simulate(sc, "edsr", seed=0, recorder=McapRecorder(path))
    assert summary(traj)["unsafe_intervals"] == {"A-H": [[0.05, 0.05]]}
    with open(path, "rb") as f:
        shown = [json.loads(m.data) for _, ch, m in make_reader(f).iter_messages()
                 if ch.topic == "/barriers"]
    at = min(shown, key=lambda r: abs(r["t_s"] - 0.05))
    assert abs(at["t_s"] - 0.05) < 1e-9 and at["min"] < 0 and at["b_A_H"] < 0, at


# -- negative controls of the writer (a probe by helper 60: each plant passed every test, and
# replay's derived check cannot see them: its re-render uses the same writer) --
def _messages(path: Path, prefix: str) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log_time, body) of every message on a topic starting with ``prefix``."""
    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, json.loads(m.data))
                for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
                if ch.topic.startswith(prefix)]


def _grid_index(traj: Trajectory) -> dict[int, int]:
    """Log time (ns) -> grid index of every grid point of a run."""
    index = {ns(float(t)): n for n, t in enumerate(traj.t)}
    assert len(index) == traj.t.shape[0]
    return index


def test_the_last_grid_point_is_shown(recorded: tuple[Path, Trajectory],
                                      tmp_path: Path) -> None:
    """Plant: the run's end point no longer forced into the display (``if False and N``); at a
    spacing the end is not a multiple of, the plots and the 3D scene stopped short of it."""
    traj = recorded[1]
    path = tmp_path / "spaced.mcap"
    McapRecorder(path, display_dt_s=0.007).write(traj)  # strides of 7 and 21 grid points
    assert (traj.t.shape[0] - 1) % 7 and (traj.t.shape[0] - 1) % 21
    end = ns(float(traj.t[-1]))
    for topic in ("/barriers", "/scene", "/tf", "/vehicle/A"):
        assert _messages(path, topic)[-1][1] == end, topic


def test_vehicle_channels_are_the_grid_states_bit_for_bit(
        recorded: tuple[Path, Trajectory]) -> None:
    """Plant: ``x_m`` rounded to 3 digits on /vehicle/*: the plotted states are the exact
    grid values, every field of every vehicle."""
    path, traj = recorded
    index = _grid_index(traj)
    shown = _messages(path, "/vehicle/")
    assert len(shown) > 4 * 50
    for topic, log_time, body in shown:
        n, i = index[log_time], VEHICLES.index(topic.removeprefix("/vehicle/"))
        assert body.pop("t_s") == float(traj.t[n])
        assert list(body) == ["x_m", "y_m", "theta_rad", "v_mps"], topic
        got = np.array(list(body.values()), dtype=np.float64)
        assert got.tobytes() == traj.x[n, i].tobytes(), (topic, n, body)


def test_events_are_the_triggered_or_not_held_samples(recorded: tuple[Path, Trajectory],
                                                      tmp_path: Path) -> None:
    """Plant: /events written only for triggered samples (``if K and part.triggered[j]``).
    The built-in controllers report every untriggered sample "held" (SampleRecord's
    default), so the run is edited as a plug-in controller could report it: sample 4
    untriggered and held (no event), sample 6 untriggered with an infeasible QP (an event)."""
    traj = recorded[1]
    trig = traj.triggered.copy()
    status = list(traj.qp_status)
    trig[4], status[4] = False, "held"
    trig[6], status[6] = False, "infeasible"
    run = dataclasses.replace(traj, triggered=trig, qp_status=tuple(status))
    assert any(t and s != "held" for t, s in zip(trig, status, strict=True))
    path = tmp_path / "events.mcap"
    McapRecorder(path).write(run)
    expected = {k for k in range(run.sample_t.shape[0]) if trig[k] or status[k] != "held"}
    assert 6 in expected and 4 not in expected
    assert {body["k"] for _, _, body in _messages(path, "/events")} == expected
    assert_same_trajectory(load_run(path).trajectory, run)


def test_rows_streamed_during_the_run_are_checked_at_write(recorded: tuple[Path, Trajectory],
                                                           tmp_path: Path) -> None:
    """Plant: ``_check_streamed`` returning at once: a kernel whose ``window()`` disagreed with
    its Trajectory in one row left a file whose chunks are not the run that was written."""
    traj = recorded[1]

    def stream(path: Path, alter: bool) -> McapRecorder:
        def window(k0: int, k1: int) -> Trajectory:
            part = part_of(traj, k0, k1)
            if alter and k0 == 0:
                x = part.x.copy()
                x[3, 0, 0] = np.nextafter(x[3, 0, 0], np.inf)
                part = dataclasses.replace(part, x=x)
            return part

        rec = McapRecorder(path)
        for k_done in range(traj.sample_t.shape[0] + 1):
            rec.progress(k_done, window)
        assert rec.chunks_streamed >= 2
        return rec

    stream(tmp_path / "good.mcap", alter=False).write(traj)   # the positive control
    assert_same_trajectory(load_run(tmp_path / "good.mcap").trajectory, traj)
    rec = stream(tmp_path / "bad.mcap", alter=True)
    with pytest.raises(RuntimeError, match="differ from the finished run"):
        rec.write(traj)
    assert not (tmp_path / "bad.mcap").exists()
