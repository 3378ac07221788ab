"""``edsr replay``: bit-exact reproduction, tampered metadata, bad input, backend override."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _recording_support import VARIANTS, invoke, record, rewrite, scenario

from edsr.replay import compare_runs
from edsr.runfile import McapRecorder
from edsr.runfile.writer import part_of
from edsr.simulator import simulate
from edsr.trajectory import Termination, Trajectory


@pytest.mark.parametrize("seed", [0, 1, 7])
@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("controller", ["edsr", "baseline"])
def test_replay_reproduces(tmp_path: Path, controller: str, variant: str, seed: int) -> None:
    path = tmp_path / "run.mcap"
    traj = record(path, variant, controller, seed=seed)
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 0, err
    assert out is not None
    assert out["reproduced"] is True and out["bit_exact"] is True
    assert out["max_abs_state_diff"] == 0.0
    assert out["controller"] == controller and out["seed"] == seed
    assert out["compared_points"] == traj.t.shape[0]
    assert out["min_barrier"] == out["min_barrier_recorded"]


def test_tampered_seed_fails_replay(recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    src, _ = recorded
    same, tampered = tmp_path / "same.mcap", tmp_path / "tampered.mcap"
    rewrite(src, same)
    rewrite(src, tampered, seed="1")
    assert invoke("replay", str(same), "--json")[0] == 0
    code, out, _ = invoke("replay", str(tampered), "--json")
    assert code == 1
    assert out is not None and out["reproduced"] is False and out["seed"] == 1
    assert out["max_abs_state_diff"] > 0 and "x" in out["mismatched"]


def test_altered_seed_fails_the_integrity_check(recorded: tuple[Path, Trajectory],
                                                tmp_path: Path) -> None:
    """Not resealed: the metadata checksum no longer holds -> exit 2, never reproduced."""
    tampered = tmp_path / "altered.mcap"
    rewrite(recorded[0], tampered, reseal=False, seed="1")
    code, out, err = invoke("replay", str(tampered), "--json")
    assert code == 2 and "integrity" in err and "checksum" in err
    assert out is not None and out["error"]["code"] == 2  # with --json, one error object


@pytest.mark.parametrize("value", ["nan", "-1", "inf", "-inf"])
def test_replay_rejects_a_bad_tolerance(recorded: tuple[Path, Trajectory], value: str) -> None:
    code, out, err = invoke("replay", str(recorded[0]), "--tolerance", value, "--json")
    assert code == 2 and "--tolerance" in err and "Traceback" not in err
    assert out is not None and out["error"]["field"] == "--tolerance"


def test_tampered_controller_fails_replay(recorded: tuple[Path, Trajectory],
                                          tmp_path: Path) -> None:
    tampered = tmp_path / "baseline.mcap"
    rewrite(recorded[0], tampered, controller="baseline")
    code, out, _ = invoke("replay", str(tampered), "--json")
    assert code == 1 and out is not None and out["reproduced"] is False


def test_replay_bad_input_exits_2(tmp_path: Path) -> None:
    code, out, err = invoke("replay", str(tmp_path / "missing.mcap"), "--json")
    assert code == 2 and "does not exist" in err
    assert out is not None and out["error"]["code"] == 2  # with --json, one error object
    (tmp_path / "junk.mcap").write_bytes(b"\x00" * 100)
    code, _, err = invoke("replay", str(tmp_path / "junk.mcap"), "--json")
    assert code == 2 and "not an MCAP file" in err and "Traceback" not in err


def test_replay_unknown_controller_exits_2(recorded: tuple[Path, Trajectory],
                                           tmp_path: Path) -> None:
    tampered = tmp_path / "mine.mcap"
    rewrite(recorded[0], tampered, controller="my_controller")
    code, _, err = invoke("replay", str(tampered), "--json")
    assert code == 2 and "my_controller" in err


def test_replay_with_other_backend_states_backend_and_tolerance(tmp_path: Path) -> None:
    path = tmp_path / "short.mcap"
    recorded_backend = record(path, "literal").scenario.qp.backend
    other = "cvxpy" if recorded_backend != "cvxpy" else "clarabel"
    code, out, _ = invoke("replay", str(path), "--backend", other, "--tolerance", "1e-6",
                          "--json")
    assert out is not None
    assert out["backend"] == other and out["recorded_backend"] == recorded_backend
    assert out["comparison"] == "tolerance" and out["tolerance"] == 1e-6
    assert code == (0 if out["max_abs_state_diff"] <= 1e-6 else 1)


def test_replay_human_output(recorded: tuple[Path, Trajectory]) -> None:
    code, _, _ = invoke("replay", str(recorded[0]))
    assert code == 0


def test_rerecord_writes_a_file_that_reproduces(recorded: tuple[Path, Trajectory],
                                               tmp_path: Path) -> None:
    """After an intended change a file no longer reproduces; --rerecord refreshes it."""
    tampered, fresh = tmp_path / "tampered.mcap", tmp_path / "fresh.mcap"
    rewrite(recorded[0], tampered, seed="1")
    code, out, _ = invoke("replay", str(tampered), "--rerecord", str(fresh), "--json")
    assert code == 0
    assert out is not None and out["reproduced"] is False and out["rerecorded"] == str(fresh)
    code, again, _ = invoke("replay", str(fresh), "--json")
    assert code == 0
    assert again is not None and again["reproduced"] is True and again["bit_exact"] is True
    assert again["seed"] == 1 and again["extra"] == out["extra"]


def test_rerecord_refuses_a_prefix(recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    """A truncated file holds only a prefix of its run: re-recording it would invent the rest."""
    data = recorded[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    code, _, err = invoke("replay", str(cut), "--rerecord", str(tmp_path / "new.mcap"))
    assert code == 2 and "prefix" in err and "Traceback" not in err
    assert not (tmp_path / "new.mcap").exists()


def test_the_json_error_names_the_file_or_flag_that_was_wrong(
        recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    """The field was read off the message by a pattern for ``*.mcap``: a leftover
    ``x.mcap.1a2b3c4d.tmp`` was field "t" (from "t=10.79"), a scenario TOML given by mistake
    "--mcap" (from the hint), and --backend "qp.backend" with a hint to edit the scenario."""
    toml = tmp_path / "paper.toml"
    toml.write_text("name = 'x'\n")
    cut = tmp_path / "k.mcap.1a2b3c4d.tmp"
    cut.write_bytes(recorded[0].read_bytes()[:5000])
    for args, field in (((str(toml),), str(toml)), ((str(cut),), str(cut)),
                        ((str(recorded[0]), "--backend", "nosuch"), "--backend")):
        code, out, err = invoke("replay", *args, "--json")
        assert code == 2 and out is not None, err
        assert out["error"]["field"] == field, (args, out)


def _unchanged(topic: str, body: dict[str, Any]) -> dict[str, Any] | None:
    return body


@pytest.mark.parametrize("what", ["outcome_t_end", "outcome_min_barrier", "outcome_solves"])
def test_an_outcome_the_records_contradict_is_refused(recorded: tuple[Path, Trajectory],
                                                       tmp_path: Path, what: str) -> None:
    """/outcome's t_end, min_barrier and QP counts were taken as written (a probe by helper
    34 set t_end 99 and min_barrier positive on an unsafe corpus file: reproduced, and load_run
    returned t_end 99); each is now checked against the records: altered, exit 2."""
    def edit(topic: str, body: dict[str, Any]) -> dict[str, Any]:
        if topic == "/outcome":
            key = {"outcome_t_end": "t_end", "outcome_min_barrier": "min_barrier",
                   "outcome_solves": "qp_solves"}[what]
            body[key] = 99.0 if key == "t_end" else (abs(body[key]) + 1.0 if key ==
                                                     "min_barrier" else body[key] + 1)
        return body

    same, bad = tmp_path / "same.mcap", tmp_path / "bad.mcap"
    rewrite(recorded[0], same, edit=_unchanged)   # the positive control: every record kept
    code, out, _ = invoke("replay", str(same), "--json")
    assert code == 0 and out is not None and out["reproduced"] and out["derived_checked"]
    rewrite(recorded[0], bad, edit=edit)
    code, out, err = invoke("replay", str(bad), "--json")
    assert code == 2 and "/outcome record does not describe its records" in err


def test_a_finished_file_cut_to_a_prefix_is_refused(recorded: tuple[Path, Trajectory],
                                                     tmp_path: Path) -> None:
    """Records after t = 0.5 s and /outcome dropped, the file sealed again: it replayed as a
    bit-exact prefix (and a corpus counterexample cut before its unsafe instant passed the
    strict gate). Only edsr salvage writes a finished file without /outcome, and marks it."""
    def edit(topic: str, body: dict[str, Any]) -> dict[str, Any] | None:
        if topic == "/outcome" or body.get("t_s", 0.0) > 0.5:
            return None
        return body

    cut = tmp_path / "cut.mcap"
    rewrite(recorded[0], cut, edit=edit)
    code, _, err = invoke("replay", str(cut), "--json")
    assert code == 2 and "no edsr.salvage record" in err


@pytest.mark.parametrize("topic", ["/barriers", "/log", "/scene", "/events"])
def test_an_edited_display_channel_is_not_reproduced(recorded: tuple[Path, Trajectory],
                                                      tmp_path: Path, topic: str) -> None:
    """Replay compared only the lossless records: a barrier plotted positive, a "safe" log
    line or a dropped Foxglove scene message over the same records replayed as reproduced."""
    seen = [0]

    def edit(t: str, body: dict[str, Any]) -> dict[str, Any] | None:
        if t != topic:
            return body
        seen[0] += 1
        if seen[0] != 3:
            return body
        if topic == "/barriers":
            body["min"] = abs(body["min"]) + 1.0
        elif topic == "/log":
            body["message"] = body["message"] + " (safe)"
        elif topic == "/scene":
            return None
        else:
            body["reasons"] = []
        return body

    bad = tmp_path / "display.mcap"
    rewrite(recorded[0], bad, edit=edit)
    assert seen[0] >= 3
    code, out, _ = invoke("replay", str(bad), "--json")
    assert code == 1 and out is not None and not out["reproduced"]
    assert out["mismatched"] == [f"derived:{topic}"]


@pytest.mark.parametrize("option", [{"display_dt_s": 0.02}, {"scene_dt_s": 0.05},
                                    {"display_dt_s": 0.005, "scene_dt_s": 0.03}])
def test_a_file_recorded_at_other_display_spacings_reproduces(tmp_path: Path,
                                                               option: dict[str, float]) -> None:
    """Replay re-renders the display channels to compare them; it rendered them at the default
    spacings, so an honest file recorded with ``display_dt_s`` or ``scene_dt_s`` (both offered by
    McapRecorder, docs/RUN_FILES.md) was "not reproduced" (exit 1, derived:/barriers ...)."""
    path = tmp_path / "spaced.mcap"
    record(path, "drivable_hold", **option)
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 0, err
    assert out is not None and out["reproduced"] is True and out["derived_checked"] is True
    assert out["mismatched"] == []


def test_a_recorded_display_spacing_that_is_not_a_number_is_exit_2(
        recorded: tuple[Path, Trajectory], tmp_path: Path) -> None:
    bad = tmp_path / "bad_spacing.mcap"
    rewrite(recorded[0], bad, display_dt_s="zero")
    code, _, err = invoke("replay", str(bad))
    assert code == 2 and "display_dt_s" in err and "Traceback" not in err


# -- negative controls of the comparison (a probe by helper 60: each plant passed every test) --
def _changed_label(traj: Trajectory, name: str) -> Trajectory:
    """``traj`` with the label ``name`` of its sample 3 changed."""
    value = getattr(traj, name)
    if name == "triggered":
        new: Any = value.copy()
        new[3] = not new[3]
    else:
        new = tuple(v + "_x" if k == 3 else v for k, v in enumerate(value))
    return dataclasses.replace(traj, **{name: new})


@pytest.mark.parametrize("name", ["qp_status", "reasons", "triggered", "qp_backup"])
def test_compare_runs_names_a_changed_label(recorded: tuple[Path, Trajectory],
                                            name: str) -> None:
    """Plant: the labels left out of the comparison (``SAMPLE_LABELS[:0]``)."""
    traj = recorded[1]
    assert compare_runs(traj, traj, prefix=False, tolerance=None)["reproduced"]
    c = compare_runs(traj, _changed_label(traj, name), prefix=False, tolerance=None)
    assert not c["reproduced"] and not c["bit_exact"] and c["mismatched"] == [name]


def test_a_recording_one_sample_short_is_not_a_whole_run(
        recorded: tuple[Path, Trajectory]) -> None:
    """Plant: ``n_rec == n_new and k_rec == k_new`` written ``<=`` (a shorter recording of a
    run that was not stopped passed as the whole run)."""
    traj = recorded[1]
    short = part_of(traj, 0, traj.sample_t.shape[0] - 1)
    assert short.termination == traj.termination and short.t_complete == traj.t_complete
    c = compare_runs(short, traj, prefix=False, tolerance=None)
    assert not c["reproduced"] and c["mismatched"] == ["length"]
    assert compare_runs(short, traj, prefix=True, tolerance=None)["reproduced"]


class _StopAfter(McapRecorder):
    """Asks the run to stop at its 9th sample (as a SIGTERM would)."""

    polls = 0

    def stop_requested(self) -> bool:
        self.polls += 1
        return self.polls > 8


def test_the_last_state_of_a_stopped_run_is_compared(recorded: tuple[Path, Trajectory],
                                                     tmp_path: Path) -> None:
    """Plant: at a stopped run's open end every grid signal skipped its last row (``n - 1 if
    open_end``), not only those of PRE_SAMPLE: a changed final state reproduced bit-exactly."""
    full = recorded[1]
    sc = scenario("drivable_hold")
    stopped = simulate(sc, "edsr", seed=0, recorder=_StopAfter(tmp_path / "stopped.mcap"))
    assert stopped.termination == Termination.STOPPED
    assert 0 < stopped.t.shape[0] < full.t.shape[0]
    ok = compare_runs(stopped, full, prefix=True, open_end=True, tolerance=None)
    assert ok["reproduced"] and ok["bit_exact"], ok
    x = stopped.x.copy()
    x[-1, 1, 0] = np.nextafter(x[-1, 1, 0], np.inf)
    c = compare_runs(dataclasses.replace(stopped, x=x), full, prefix=True, open_end=True,
                     tolerance=None)
    assert not c["reproduced"] and not c["bit_exact"] and c["mismatched"] == ["x"]
    assert c["first_diff_t"] == float(stopped.t[-1])


def test_a_finished_file_of_part_of_a_run_is_not_a_prefix(recorded: tuple[Path, Trajectory],
                                                          tmp_path: Path) -> None:
    """Plant: ``rerun`` compared every file as a prefix (``prefix = True``): a file written
    whole of the first K-5 samples, with the run's own (not stopped) termination, reproduced."""
    traj = recorded[1]
    part = part_of(traj, 0, traj.sample_t.shape[0] - 5)
    part = dataclasses.replace(part, t_end=float(part.t[-1]))  # its /outcome describes it
    assert part.termination == traj.termination != Termination.STOPPED
    path = tmp_path / "part.mcap"
    McapRecorder(path).write(part)
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 1, err
    assert out is not None and out["prefix"] is False and out["reproduced"] is False
    assert out["mismatched"] == ["length"]


@pytest.mark.parametrize("kernel", ["fast", "reference"])
@pytest.mark.parametrize("dt", ["1e-300", "5e-324"])
def test_a_run_of_a_tiny_inner_step_records_and_replays(tmp_path: Path, kernel: str,
                                                        dt: str) -> None:
    """An accepted inner step of 1e-300 s made the display strides round(0.01 / dt) ~ 1e298,
    too large for numpy's int64 (OverflowError), and 5e-324 s made 0.01 / dt inf: ``simulate
    --mcap`` was exit 3 after the run, with the file left as its temporary (a probe by helper
    101, 2026-12-25)."""
    path = tmp_path / "tiny.mcap"
    code, out, err = invoke("simulate", "--set", f"sim.inner_dt_s={dt}", "--set",
                            f"sim.ts_s={dt}", "--set", f"sim.t_final_s={dt}", "--set",
                            f"sim.kernel={kernel}", "--mcap", str(path), "--json")
    assert code == 0, err
    assert out is not None and out["termination"] == "horizon" and path.is_file()
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 0, err
    assert out is not None and out["reproduced"] is True and out["mismatched"] == []


def test_a_run_of_the_longest_horizon_records_and_replays(tmp_path: Path) -> None:
    """The scenario's horizon limit (``edsr.scenario.MAX_HORIZON_S``) is one a run file can
    time: a run that lasts it (no divergence: no attack, inputs boxed near 0) records and
    replays (a run of 2e10 s was exit 3 after the run, struct.error on the log time)."""
    from edsr.scenario import MAX_HORIZON_S

    path = tmp_path / "long.mcap"
    code, out, err = invoke(
        "simulate", "--controller", "baseline", "--set", "attack.kind=none", "--set",
        "hdv.policy=constant", "--set", "hdv.disturbance_hold=zero", "--set",
        "cav.u_min=-1e-12", "--set", "cav.u_max=1e-12", "--set", "qp.on_infeasible=hold",
        "--set", f"sim.ts_s={MAX_HORIZON_S / 2}", "--set", f"sim.inner_dt_s={MAX_HORIZON_S / 20}",
        "--set", f"sim.t_final_s={MAX_HORIZON_S}", "--mcap", str(path), "--json")
    assert code in (0, 1), err
    assert out is not None and out["termination"] == "horizon"
    assert out["t_end"] == MAX_HORIZON_S and path.is_file()
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 0, err
    assert out is not None and out["reproduced"] is True and out["mismatched"] == []
