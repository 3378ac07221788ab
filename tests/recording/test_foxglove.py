"""Foxglove channels validate against Foxglove's OFFICIAL JSON schemas, every message of them.

The schemas are the ones published in the npm package ``@foxglove/schemas`` (vendored in
``edsr/runfile/foxglove_schemas/``); every edsr.* channel is also validated against the schema
the file itself carries.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from mcap.reader import make_reader

from edsr.runfile import McapRecorder, official_schema
from edsr.runfile.layout import FOXGLOVE_TOPICS, ns
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory, min_barrier

ROOT = Path(__file__).resolve().parents[2]
#: A falsification counterexample (the CI gate's corpus) and a pinned property counterexample.
COUNTEREXAMPLES = [*sorted((ROOT / "ci" / "corpus").glob("*.mcap"))[:1],
                   ROOT / "property_tests" / "corpus" / "BASELINE_UNSAFE-baseline.mcap"]


def _edsr_validator(cls: Any) -> Any:
    """edsr.* channels write NaN/inf as null in number fields (docs/RUN_FILES.md; Foxglove's
    parser takes one type per field, so the schema says "number")."""
    checker = cls.TYPE_CHECKER.redefine(
        "number", lambda chk, x: x is None or cls.TYPE_CHECKER.is_type(x, "number"))
    return jsonschema.validators.extend(cls, type_checker=checker)


def validate_file(path: Path) -> Counter[str]:
    """Validate every message of every channel; returns messages checked per topic."""
    checked: Counter[str] = Counter()
    validators: dict[int, Any] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema is not None and schema.encoding == "jsonschema", channel.topic
            if channel.id not in validators:
                written = json.loads(schema.data)
                if channel.topic in FOXGLOVE_TOPICS:
                    # the file carries Foxglove's official schema verbatim
                    official = official_schema(schema.name.removeprefix("foxglove."))
                    assert written == official, channel.topic
                cls = jsonschema.validators.validator_for(written)
                cls.check_schema(written)
                if channel.topic not in FOXGLOVE_TOPICS:
                    cls = _edsr_validator(cls)
                validators[channel.id] = cls(written)
            validators[channel.id].validate(json.loads(message.data))
            checked[channel.topic] += 1
    return checked


@pytest.fixture(scope="module")
def paper_drivable(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("fox") / "paper_drivable.mcap"
    simulate(load_scenario("paper_drivable"), "edsr", seed=0, recorder=McapRecorder(path))
    return path


def test_every_message_of_a_paper_drivable_run_validates(paper_drivable: Path) -> None:
    checked = validate_file(paper_drivable)
    print("messages checked per channel:", dict(sorted(checked.items())))
    for topic in FOXGLOVE_TOPICS:
        assert checked[topic] > 0, topic
    # one scene and one transform message per 20 ms (plus the end point), one log per event
    assert checked["/scene"] == checked["/tf"]
    assert checked["/log"] == checked["/events"] + 1  # + the outcome line


@pytest.mark.parametrize("path", COUNTEREXAMPLES, ids=lambda p: p.name)
def test_every_message_of_a_counterexample_validates(path: Path) -> None:
    checked = validate_file(path)
    print(path.name, "messages checked per channel:", dict(sorted(checked.items())))
    for topic in FOXGLOVE_TOPICS:
        assert checked[topic] > 0, topic


def _first(path: Path, topic: str) -> dict[str, Any]:
    with open(path, "rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=[topic]):
            out: dict[str, Any] = json.loads(message.data)
            return out
    raise AssertionError(topic)


@pytest.mark.parametrize("plant", ["no_arrows", "no_models", "negative_sec", "frame_as_int",
                                   "no_cylinder_scale"])
def test_official_schema_catches_the_old_scene_defects(paper_drivable: Path,
                                                       plant: str) -> None:
    """Negative control: the defects of edsr-run/1's /scene (entities without the required
    arrays, ...) fail the official schema."""
    scene = copy.deepcopy(_first(paper_drivable, "/scene"))
    validator = jsonschema.Draft202012Validator(official_schema("SceneUpdate"))
    validator.validate(scene)  # positive control
    ent = scene["entities"][1]
    if plant == "no_arrows":
        del ent["arrows"]
    elif plant == "no_models":
        del ent["models"]
    elif plant == "negative_sec":
        ent["timestamp"]["sec"] = -1
    elif plant == "frame_as_int":
        ent["frame_id"] = 0
    else:
        del ent["cylinders"][0]["bottom_scale"]
    with pytest.raises(jsonschema.ValidationError):
        validator.validate(scene)


def test_tf_and_log_are_what_the_panels_need(paper_drivable: Path) -> None:
    tf = _first(paper_drivable, "/tf")
    assert [t["child_frame_id"] for t in tf["transforms"]] == [
        "vehicle_A", "vehicle_B", "vehicle_H", "vehicle_U"]
    assert {t["parent_frame_id"] for t in tf["transforms"]} == {"world"}
    log = _first(paper_drivable, "/log")
    assert log["name"] == "edsr.trigger" and "QP" in log["message"]
    eps = _first(paper_drivable, "/eps")
    sc = load_scenario("paper_drivable")
    assert eps["eps_A"] == sc.vehicles.A[3] - sc.cav.v_desired_mps


def _last(path: Path, topic: str) -> dict[str, Any]:
    with open(path, "rb") as f:
        messages = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(
            topics=[topic])]
    out: dict[str, Any] = messages[-1]
    return out


def test_the_log_never_calls_a_diverged_or_unsafe_run_safe(tmp_path: Path) -> None:
    diverged = tmp_path / "diverged.mcap"
    sc = load_scenario("paper_drivable", ["attack.eta=[1e300,1e300]", "attack.eta_bar=1e300"])
    traj = simulate(sc, "edsr", recorder=McapRecorder(diverged))
    assert traj.termination == "diverged" and min(b.min() for b in traj.barriers().values()) > 0
    line = _last(diverged, "/log")
    assert "diverged, not safe" in line["message"] and line["level"] == 4  # ERROR
    line = _last(COUNTEREXAMPLES[-1], "/log")  # BASELINE_UNSAFE: a barrier goes negative
    assert "UNSAFE" in line["message"] and line["level"] == 4


def test_tf_rotation_is_the_heading_of_the_grid(recorded: tuple[Path, Trajectory]) -> None:
    """Plant: /tf's rotation built from heading 0 (``_quat_z(0.0)``): every transform is the
    quaternion of its vehicle's theta at the grid point, z = sin(theta/2), w = cos(theta/2)."""
    path, traj = recorded
    index = {ns(float(t)): n for n, t in enumerate(traj.t)}
    turned = 0
    with open(path, "rb") as f:
        for _, _, m in make_reader(f).iter_messages(topics=["/tf"]):
            n = index[m.log_time]
            for i, tf in enumerate(json.loads(m.data)["transforms"]):
                theta = float(traj.x[n, i, 2])
                assert tf["rotation"] == {"x": 0.0, "y": 0.0,
                                          "z": round(math.sin(0.5 * theta), 6),
                                          "w": round(math.cos(0.5 * theta), 6)}, (n, i)
                turned += tf["rotation"]["z"] != 0.0
    assert turned > 10  # the vehicles do turn in this run


def test_the_log_calls_a_slightly_negative_barrier_unsafe(recorded: tuple[Path, Trajectory],
                                                          tmp_path: Path) -> None:
    """Plant: the outcome line said UNSAFE only below -1 (``min_barrier < -1``): a run whose
    barrier dips to -0.01 (here A's speed 0.01 m/s under v_min at one grid point) was "safe"."""
    traj = recorded[1]
    x = traj.x.copy()
    x[300, 0, 3] = traj.scenario.cav.v_min - 0.01
    run = dataclasses.replace(traj, x=x)
    assert -1.0 <= min_barrier(run.barriers()) < 0.0 <= min_barrier(traj.barriers())
    path = tmp_path / "dip.mcap"
    McapRecorder(path).write(run)
    line = _last(path, "/log")
    assert "(UNSAFE)" in line["message"] and line["level"] == 4, line
    McapRecorder(tmp_path / "safe.mcap").write(traj)   # the positive control
    line = _last(tmp_path / "safe.mcap", "/log")
    assert "(safe)" in line["message"] and line["level"] == 2, line


def _messages(path: Path, *topics: str) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {t: [] for t in topics}
    with open(path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(topics=list(topics)):
            out[ch.topic].append(json.loads(m.data))
    return out


def test_events_log_and_outcome_show_misreports_and_the_backup_level(
        recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    """Until 2026-12-25 /events and /log had no backup level (a sample whose eq20 was
    infeasible and whose soft_H solution was applied, or whose backup levels a solver
    misreported, ``held_misreported``, read "QP infeasible" and nothing more), and /outcome
    counted only ``infeasible*`` statuses (a run stopped by a ``misreported_infeasible`` said
    ``qp_infeasible: 0`` and nothing else). Each message now carries what replay's record has;
    a file written before (no ``events`` key in edsr.run) is re-rendered as it was written."""
    from edsr.runfile.layout import EVENTS_VERSION, events_version
    from edsr.runfile.reader import load_run

    traj = recorded[1]
    status, backup = list(traj.qp_status), list(traj.qp_backup)
    fired = [k for k, t in enumerate(traj.triggered) if t]
    plan = {fired[1]: ("misreported_infeasible", "held_misreported"),
            fired[2]: ("infeasible", "soft_H"), fired[3]: ("misreported_optimal", "held")}
    for k, (s, b) in plan.items():
        status[k], backup[k] = s, b
    run = dataclasses.replace(traj, qp_status=tuple(status), qp_backup=tuple(backup))
    path = tmp_path / "misreported.mcap"
    McapRecorder(path).write(run)
    validate_file(path)  # the new fields are in each channel's schema
    msgs = _messages(path, "/events", "/log", "/outcome")
    events = {e["k"]: e for e in msgs["/events"]}
    logs = [m["message"] for m in msgs["/log"] if m["name"] == "edsr.trigger"]
    for k, e in events.items():
        assert e["qp_status"] == status[k] and e["qp_backup"] == backup[k], (k, e)
    for k, (s, b) in plan.items():
        line = next(t for t in logs if t.startswith(f"t={traj.sample_t[k]:.2f} s k={k}:"))
        assert f"QP {s}; backup {b};" in line, line
    assert all("backup" not in t for t in logs if "QP optimal;" in t)
    outcome = msgs["/outcome"][-1]
    assert outcome["qp_infeasible"] == run.qp_infeasible
    assert outcome["qp_failures"] == run.qp_failures >= traj.qp_failures + 2
    rf = load_run(path)
    assert events_version(rf.metadata) == EVENTS_VERSION == 2
    # the earlier rendering, as files written before 2026-12-25 have it
    old = tmp_path / "v1.mcap"
    McapRecorder(old, events_version=1).write(run)
    validate_file(old)
    msgs = _messages(old, "/events", "/outcome")
    assert all("qp_backup" not in e for e in msgs["/events"])
    assert "qp_failures" not in msgs["/outcome"][-1]
    assert "events" not in load_run(old).metadata


def test_derived_messages_of_older_files_are_re_rendered_as_written(tmp_path: Path) -> None:
    """The rendering version is read from the file: a corpus file (written before the backup
    level was in /events) re-renders bit for bit; the same file stamped ``events = 2``
    (checksum resealed) does not, and an unknown version is refused by name."""
    from _recording_support import rewrite

    from edsr.errors import RunFileError
    from edsr.replay import derived_mismatches
    from edsr.runfile.reader import load_run

    src = COUNTEREXAMPLES[-1]
    assert "events" not in load_run(src).metadata
    assert derived_mismatches(load_run(src)) == []
    stamped = tmp_path / "stamped.mcap"
    rewrite(src, stamped, events="2")
    assert {"/events", "/outcome"} <= set(derived_mismatches(load_run(stamped)) or [])
    bad = tmp_path / "bad.mcap"
    rewrite(src, bad, events="7")
    with pytest.raises(RunFileError, match="events"):
        derived_mismatches(load_run(bad))


def test_every_reader_refuses_an_unknown_events_version(
        recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    """Until 2026-12-25 only replay's re-rendering of a complete file read ``events``:
    ``edsr audit`` gave a verdict (exit 1) on a file stamped ``events = 99`` with its checksum
    resealed (as a newer edsr-suite would write it), and ``edsr replay`` of a salvaged prefix
    so stamped said ``reproduced`` (exit 0). The reader parses /outcome by that version, so
    every reader now refuses it, exit 2 naming ``events`` and the fix."""
    from _recording_support import invoke, rewrite

    from edsr.errors import RunFileError
    from edsr.runfile import salvage
    from edsr.runfile.reader import load_run

    whole = tmp_path / "v99.mcap"
    rewrite(recorded[0], whole, events="99")
    data = recorded[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    fixed = tmp_path / "fixed.mcap"
    assert salvage(cut, fixed).written
    prefix = tmp_path / "prefix_v99.mcap"
    rewrite(fixed, prefix, events="99")
    assert load_run(fixed, allow_partial=True).complete is False  # a prefix before stamping
    for path in (whole, prefix):
        with pytest.raises(RunFileError, match="events must be one of 1, 2, got '99'"):
            load_run(path, allow_partial=True)
        for args in (("audit", "--partial"), ("replay",)):
            code, out, err = invoke(*args, str(path), "--json")
            assert code == 2, (args, path.name, out)
            assert out is not None and "error" in out, out
            msg = out["error"]["message"]
            assert "edsr.run events" in msg and "re-record the run" in msg, msg
            assert "Traceback" not in err
