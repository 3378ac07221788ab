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
