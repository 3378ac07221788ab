"""MCAP run files: record a :class:`~edsr.trajectory.Trajectory`, read it back exactly, salvage it.

This is the one module of ``edsr`` that imports ``mcap``. A run file holds

* display channels (JSON encoding, JSON-schema schemas) that Foxglove plots and plays:
  ``/vehicle/{A,B,H,U}``, ``/cav/{A,B}/input``, ``/barriers``, ``/hdv/estimate``, ``/events``,
  ``/scene`` (``foxglove.SceneUpdate``: the four vehicles and the CAVs' eq4 ellipses) and
  ``/outcome``, decimated (plots every 10 ms, the scene every 20 ms of simulated time);
* the lossless channel ``/replay/record``: one message per sampling instant t_k with the raw
  float64 grid rows of that sample interval and the sample's own record, from which
  :func:`load_run` rebuilds the Trajectory bit for bit;
* metadata ``edsr.run`` (scenario JSON, controller, seed, versions) and ``edsr.extra`` (e.g. a
  falsifier's search point and robustness), and the scenario as the attachment ``scenario.toml``.

Log time is simulation time in nanoseconds from 0. The file is written to ``PATH.tmp`` and
renamed to ``PATH`` only once it is complete, so a killed process never leaves a file under the
final name; SIGTERM and Ctrl-C while recording end the run at the next sample, finish the file,
and are then re-delivered. See docs/RUN_FILES.md.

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

from __future__ import annotations

import base64
import json
import math
import os
import platform
import signal
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from io import BytesIO
from types import FrameType
from typing import IO, Any

import numpy as np
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .errors import RunFileError
from .scenario import Scenario, scenario_from_dict
from .trajectory import Trajectory

FORMAT = "edsr-run/1"
PROFILE = ""  # no ROS profile: plain JSON channels
NS = 1_000_000_000
VEHICLES = ("A", "B", "H", "U")
CAVS = ("A", "B")
STATE_FIELDS = ("x_m", "y_m", "theta_rad", "v_mps")

#: Column layout of the lossless grid block (one row per integration point), 37 float64.
GRID_COLUMNS: tuple[tuple[str, int], ...] = (
    ("t", 1), ("x", 16), ("xbar_h", 4), ("rho_hat", 2), ("gamma", 2), ("gamma_hat", 2),
    ("u_applied", 2), ("e", 4), ("e_dot", 4),
)
#: Column layout of the lossless sample block (one row per sampling instant), 29 float64.
SAMPLE_COLUMNS: tuple[tuple[str, int], ...] = (
    ("sample_t", 1), ("u_s", 2), ("phi", 2), ("delta", 4), ("h", 4), ("xi_h", 2),
    ("disturbance", 4), ("solve_s", 1), ("e_pre", 4), ("e_dot_pre", 4), ("min_margin", 1),
)
GRID_WIDTH = sum(n for _, n in GRID_COLUMNS)
SAMPLE_WIDTH = sum(n for _, n in SAMPLE_COLUMNS)


# --------------------------------------------------------------------------- helpers


def _ns(t_s: float) -> int:
    """Simulation time in s -> MCAP log time in ns (clamped at 0)."""
    return max(0, round(t_s * NS))


def _stamp(t_s: float) -> dict[str, int]:
    ns = _ns(t_s)
    return {"sec": ns // NS, "nsec": ns % NS}


def _num(v: float) -> float | None:
    """A JSON-safe number: NaN and inf become null (Foxglove's JSON parser rejects them)."""
    return v if math.isfinite(v) else None


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype="<f8").tobytes()).decode("ascii")


def _unb64(s: str, width: int) -> np.ndarray:
    raw = base64.b64decode(s.encode("ascii"), validate=True)
    if len(raw) % (8 * width):
        raise ValueError(f"block of {len(raw)} bytes is not a whole number of {width}-float rows")
    return np.frombuffer(raw, dtype="<f8").astype(np.float64).reshape(-1, width)


def package_version() -> str:
    """Installed version of edsr-suite (``"unknown"`` when run from an uninstalled tree)."""
    try:
        return importlib_metadata.version("edsr-suite")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def scenario_toml(scenario: Scenario) -> str:
    """The scenario as TOML that :func:`edsr.scenario.load_scenario` reads back identically."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ("nan" if v != v else
                                                     ("inf" if v > 0 else "-inf"))
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {type(v).__name__} as TOML")

    data = scenario.to_dict()
    lines = ["# Written by edsr.recording: the scenario of this run, every field after overrides."]
    lines += [f"name = {value(data.pop('name'))}",
              f"description = {value(data.pop('description'))}"]
    for section, table in data.items():
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- schemas


def _obj(props: Mapping[str, Any], title: str | None = None, desc: str | None = None,
         required: bool = True) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "object", "properties": dict(props)}
    if title:
        out["title"] = title
    if desc:
        out["description"] = desc
    if required:
        out["required"] = list(props)
    return out


_NUM = {"type": "number"}
# Foxglove's schema parser takes one type per field: "may be null" is said in the description.
_NUM_OR_NULL = {"type": "number", "description": "null when there is no value"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}


def _fox_time(title: str = "time") -> dict[str, Any]:
    return {"type": "object", "title": title,
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0,
                                                                "maximum": 999_999_999}}}


def _fox_xyz(title: str) -> dict[str, Any]:
    return _obj({"x": _NUM, "y": _NUM, "z": _NUM}, title=title)


def _fox_pose() -> dict[str, Any]:
    return _obj({"position": _fox_xyz("foxglove.Vector3"),
                 "orientation": _obj({"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM},
                                     title="foxglove.Quaternion")}, title="foxglove.Pose")


def _fox_color() -> dict[str, Any]:
    return _obj({"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM}, title="foxglove.Color")


def scene_update_schema() -> dict[str, Any]:
    """JSON schema of ``foxglove.SceneUpdate`` restricted to the primitives this module writes.

    Field names and types follow Foxglove's published schema (foxglove-sdk
    ``schemas/jsonschema/SceneUpdate.json``); the arrow, sphere, triangle and model
    primitive lists, which a run file never fills, are omitted.
    """
    cube = _obj({"pose": _fox_pose(), "size": _fox_xyz("foxglove.Vector3"),
                 "color": _fox_color()}, title="foxglove.CubePrimitive")
    line = _obj({
        "type": {"title": "foxglove.LineType", "description": "Drawing primitive to use",
                 "oneOf": [{"title": t, "const": i}
                           for i, t in enumerate(("LINE_STRIP", "LINE_LOOP", "LINE_LIST"))]},
        "pose": _fox_pose(), "thickness": _NUM, "scale_invariant": _BOOL,
        "points": {"type": "array", "items": _fox_xyz("foxglove.Point3")},
        "color": _fox_color(), "colors": {"type": "array", "items": _fox_color()},
        "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}},
    }, title="foxglove.LinePrimitive")
    cylinder = _obj({"pose": _fox_pose(), "size": _fox_xyz("foxglove.Vector3"),
                     "bottom_scale": _NUM, "top_scale": _NUM, "color": _fox_color()},
                    title="foxglove.CylinderPrimitive")
    text = _obj({"pose": _fox_pose(), "billboard": _BOOL, "font_size": _NUM,
                 "scale_invariant": _BOOL, "color": _fox_color(), "text": _STR},
                title="foxglove.TextPrimitive")
    kv = _obj({"key": _STR, "value": _STR}, title="foxglove.KeyValuePair")
    entity = _obj({
        "timestamp": _fox_time(), "frame_id": _STR, "id": _STR,
        "lifetime": _fox_time("duration"), "frame_locked": _BOOL,
        "metadata": {"type": "array", "items": kv},
        "cubes": {"type": "array", "items": cube},
        "cylinders": {"type": "array", "items": cylinder},
        "lines": {"type": "array", "items": line},
        "texts": {"type": "array", "items": text},
    }, title="foxglove.SceneEntity", required=False)
    deletion = _obj({"timestamp": _fox_time(),
                     "type": {"title": "foxglove.SceneEntityDeletionType",
                              "oneOf": [{"title": "MATCHING_ID", "const": 0},
                                        {"title": "ALL", "const": 1}]},
                     "id": _STR},
                    title="foxglove.SceneEntityDeletion")
    return _obj({"deletions": {"type": "array", "items": deletion},
                 "entities": {"type": "array", "items": entity}},
                title="foxglove.SceneUpdate",
                desc="An update to the entities displayed in a 3D scene")


def _vec4(desc: str) -> dict[str, Any]:
    return _obj({k: _NUM for k in STATE_FIELDS}, desc=desc)


def channel_schemas(barrier_names: tuple[str, ...]) -> dict[str, tuple[str, dict[str, Any]]]:
    """Topic -> (schema name, JSON schema) for every channel of a run file."""
    vehicle = _obj({"t_s": _NUM, **{k: _NUM for k in STATE_FIELDS}},
                   title="edsr.VehicleState", desc="State of one vehicle (eq1).")
    cav = _obj({"t_s": _NUM, "u_s": _NUM, "phi": _NUM, "gamma": _NUM, "gamma_hat": _NUM,
                "u_applied": _NUM, "rho_hat": _NUM}, title="edsr.CavInput",
               desc="QP input u_s and phi held over the sample, attack gamma (eq5), "
                    "compensation gamma_hat (eq24), applied u = u_s - gamma_hat (eq23), "
                    "adaptive gain rho_hat (eq25).")
    bars = _obj({"t_s": _NUM, "min": _NUM, **{barrier_field(n): _NUM for n in barrier_names}},
                title="edsr.Barriers", desc="Every barrier of eq2-eq4; b_i_j is the ellipse of "
                "CAV i around vehicle j (eq4). Negative = violated.")
    hdv = _obj({"t_s": _NUM, "xbar": _vec4("HDV estimate xbar_H (eq14)"),
                "e": _vec4("estimation error x_H - xbar_H"), "e_dot": _vec4("its derivative")},
               title="edsr.HdvEstimate")
    events = _obj({"t_s": _NUM, "k": _INT, "reasons": {"type": "array", "items": _STR},
                   "qp_status": _STR,
                   "solve_s": {"type": "number",
                               "description": "QP wall time; null when not timed per solve "
                                              "(the fast kernel's in-loop solver)"},
                   "delta": _obj({f"delta_{j}": _NUM_OR_NULL for j in range(1, 5)},
                                 desc="CLF slacks of eq16 (null when no solve)"),
                   "min_margin": _NUM_OR_NULL},
                  title="edsr.TriggerEvent", desc="One QP solve at an event time (eq21).")
    outcome = _obj({"t_s": _NUM, "termination": _STR, "t_complete": _NUM_OR_NULL,
                    "t_end": _NUM, "wall_s": _NUM, "grid_points": _INT, "samples": _INT,
                    "qp_solves": _INT, "qp_infeasible": _INT, "min_barrier": _NUM},
                   title="edsr.Outcome", desc="How the run ended; written last.")
    record = _obj({"k": _INT, "t_s": _NUM, "n0": _INT, "rows": _INT,
                   "grid": {"type": "string", "contentEncoding": "base64",
                            "description": "float64 little-endian rows of "
                            + ", ".join(f"{n}[{w}]" for n, w in GRID_COLUMNS)},
                   "sample": {"type": "string", "contentEncoding": "base64",
                              "description": "(empty when the run has no sample) "
                              "float64 little-endian row of "
                              + ", ".join(f"{n}[{w}]" for n, w in SAMPLE_COLUMNS)},
                   "triggered": _BOOL, "reasons": _STR, "qp_status": _STR},
                  title="edsr.ReplayRecord",
                  desc="Lossless record of one sample interval, for load_run and replay.")
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for v in VEHICLES:
        out[f"/vehicle/{v}"] = ("edsr.VehicleState", vehicle)
    for c in CAVS:
        out[f"/cav/{c}/input"] = ("edsr.CavInput", cav)
    out["/barriers"] = ("edsr.Barriers", bars)
    out["/hdv/estimate"] = ("edsr.HdvEstimate", hdv)
    out["/events"] = ("edsr.TriggerEvent", events)
    out["/scene"] = ("foxglove.SceneUpdate", scene_update_schema())
    out["/outcome"] = ("edsr.Outcome", outcome)
    out["/replay/record"] = ("edsr.ReplayRecord", record)
    return out


def barrier_field(name: str) -> str:
    """Plot-friendly field name of a barrier: ``A-B`` -> ``b_A_B``; others unchanged."""
    return "b_" + name.replace("-", "_") if "-" in name else name


# --------------------------------------------------------------------------- signals


class _SignalGuard:
    """While armed, SIGTERM and SIGINT only set a flag; disarming restores and re-delivers them.

    Handlers can only be installed from the main thread; elsewhere the guard does nothing.
    """

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, Any] = {}

    def arm(self) -> None:
        if self._previous or threading.current_thread() is not threading.main_thread():
            return
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)

    def disarm(self, *, redeliver: bool = True) -> None:
        previous, self._previous = self._previous, {}
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        if not redeliver or not self.received:
            return
        if signal.SIGTERM in self.received:
            signal.raise_signal(signal.SIGTERM)  # the previous disposition decides (default: exit)
        if signal.SIGINT in self.received:
            raise KeyboardInterrupt


# --------------------------------------------------------------------------- writer


class McapRecorder:
    """Record one run to an MCAP file (pass as ``simulate(..., recorder=McapRecorder(path))``).

    Parameters
    ----------
    path
        Final file name. The file is written as ``path + ".tmp"`` and renamed when complete.
    extra_metadata
        Extra key -> value pairs stored in the ``edsr.extra`` metadata record, each value as
        JSON (e.g. a falsifier's ``{"point": {...}, "robustness": -0.3}``).
    display_dt_s
        Simulated-time spacing of the plotted channels (the lossless channel keeps every
        integration point regardless).
    scene_dt_s
        Simulated-time spacing of the ``/scene`` (Foxglove 3D) messages, a multiple of
        ``display_dt_s``.
    flush_every_s
        Simulated time between chunk flushes, so a process killed while writing leaves a
        prefix that :func:`salvage` can recover.

    Notes
    -----
    From construction until :meth:`write` returns (or :meth:`close`), SIGTERM and SIGINT are
    caught (main thread only): the simulator sees :meth:`stop_requested` and ends the run with
    termination ``"stopped"``, the file is finished, and then the signal is re-delivered to the
    handler that was installed before.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 extra_metadata: Mapping[str, Any] | None = None,
                 display_dt_s: float = 0.01, scene_dt_s: float = 0.02,
                 flush_every_s: float = 0.25) -> None:
        self.path = os.fspath(path)
        self.tmp_path = self.path + ".tmp"
        self.extra_metadata = dict(extra_metadata or {})
        for name, v in (("display_dt_s", display_dt_s), ("scene_dt_s", scene_dt_s),
                        ("flush_every_s", flush_every_s)):
            if not (isinstance(v, int | float) and v > 0):
                raise RunFileError(f"McapRecorder {name} must be a number > 0, got {name}={v!r}")
        self.display_dt_s = float(display_dt_s)
        self.scene_dt_s = float(scene_dt_s)
        self.flush_every_s = float(flush_every_s)
        self.write_s: float | None = None  # wall time of the last write(), for benchmarks
        self._guard = _SignalGuard()
        try:
            self._stream: IO[bytes] | None = open(self.tmp_path, "wb")
        except OSError as exc:
            raise RunFileError(f"cannot create run file {self.tmp_path!r}: {exc.strerror}; "
                               "check that the directory exists and is writable") from None
        self._guard.arm()

    # the simulator's hook (edsr.simulator.simulate polls it once per sample)
    def stop_requested(self) -> bool:
        """True once SIGTERM or SIGINT arrived while recording."""
        return bool(self._guard.received)

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Abandon an unwritten recording: delete the temporary file and restore signals."""
        if self._stream is not None:
            self._stream.close()
            self._stream = None
            try:
                os.remove(self.tmp_path)
            except FileNotFoundError:
                pass
        self._guard.disarm(redeliver=False)

    def write(self, traj: Trajectory) -> None:
        """Write the whole run, then rename the temporary file to :attr:`path`."""
        if self._stream is None:
            raise RunFileError(f"recorder for {self.path!r} was already written or closed; "
                               "make one McapRecorder per run")
        wall0 = time.perf_counter()
        stream, self._stream = self._stream, None
        try:
            _write_run(stream, traj, self.extra_metadata, self.display_dt_s,
                       self.scene_dt_s, self.flush_every_s)
            stream.flush()
            os.fsync(stream.fileno())
            stream.close()
            os.replace(self.tmp_path, self.path)
        except BaseException:
            stream.close()
            self._guard.disarm(redeliver=False)
            raise
        self.write_s = time.perf_counter() - wall0
        self._guard.disarm()


class _Out:
    """Writer plus the channel ids, JSON encoding and periodic flush."""

    def __init__(self, stream: IO[bytes], flush_every_s: float) -> None:
        self.w = Writer(stream, compression=CompressionType.ZSTD)
        self.w.start(profile=PROFILE, library=f"edsr-suite/{package_version()}")
        self.ids: dict[str, int] = {}
        self.flush_every_ns = _ns(flush_every_s)
        self.next_flush = self.flush_every_ns
        self.dumps = json.JSONEncoder(allow_nan=False, separators=(",", ":")).encode

    def channels(self, schemas: Mapping[str, tuple[str, dict[str, Any]]]) -> None:
        sids: dict[str, int] = {}
        for topic, (name, schema) in schemas.items():
            if name not in sids:
                sids[name] = self.w.register_schema(name=name, encoding="jsonschema",
                                                    data=json.dumps(schema).encode())
            self.ids[topic] = self.w.register_channel(topic=topic, message_encoding="json",
                                                      schema_id=sids[name])

    def msg(self, topic: str, log_ns: int, obj: Any) -> None:
        self.w.add_message(self.ids[topic], log_time=log_ns, publish_time=log_ns,
                           data=self.dumps(obj).encode())

    def maybe_flush(self, log_ns: int) -> None:
        if log_ns >= self.next_flush:
            self.w.flush()
            self.next_flush = (log_ns // self.flush_every_ns + 1) * self.flush_every_ns


_COLORS = {"A": (0.12, 0.47, 0.71), "B": (0.17, 0.63, 0.17), "H": (1.0, 0.5, 0.05),
           "U": (0.5, 0.5, 0.5)}
_CAR = (4.5, 1.8, 1.5)  # m, drawing only


def _write_run(stream: IO[bytes], traj: Trajectory, extra: Mapping[str, Any],
               display_dt_s: float, scene_dt_s: float, flush_every_s: float) -> None:
    sc = traj.scenario
    bars = traj.barriers()
    names = tuple(bars)
    out = _Out(stream, flush_every_s)
    w = out.w
    w.add_metadata("edsr.run", {
        "format": FORMAT,
        "scenario": json.dumps(sc.to_dict()),
        "scenario_name": sc.name,
        "controller": traj.controller,
        "seed": str(traj.seed),
        "qp_backend": sc.qp.backend,
        "package_version": package_version(),
        "mcap_version": importlib_metadata.version("mcap"),
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "grid_points": str(traj.t.shape[0]),
        "samples": str(traj.sample_t.shape[0]),
    })
    if extra:
        w.add_metadata("edsr.extra", {str(k): json.dumps(v) for k, v in extra.items()})
    w.add_attachment(create_time=0, log_time=0, name="scenario.toml",
                     media_type="application/toml", data=scenario_toml(sc).encode())
    out.channels(channel_schemas(names))

    N, K = traj.t.shape[0], traj.sample_t.shape[0]
    dt = sc.sim.inner_dt_s
    M = sc.sim.inner_steps
    grid = np.concatenate([traj.t[:, None], traj.x.reshape(N, 16), traj.xbar_h, traj.rho_hat,
                           traj.gamma, traj.gamma_hat, traj.u_applied, traj.e, traj.e_dot],
                          axis=1)
    samples = np.concatenate([traj.sample_t[:, None], traj.u_s, traj.phi, traj.delta, traj.h,
                              traj.xi_h, traj.disturbance, traj.solve_s[:, None], traj.e_pre,
                              traj.e_dot_pre, traj.min_margin[:, None]], axis=1)
    assert grid.shape[1] == GRID_WIDTH and samples.shape[1] == SAMPLE_WIDTH

    # display rows, decimated; the last grid point always shown
    stride = max(1, round(display_dt_s / dt))
    shown = np.zeros(N, dtype=bool)
    shown[::stride] = True
    shown[-1] = True
    scene_shown = np.zeros(N, dtype=bool)
    scene_shown[::max(stride, stride * round(scene_dt_s / (stride * dt)))] = True
    scene_shown[-1] = True
    k_of_n = np.minimum(np.arange(N) // M, max(K - 1, 0))
    display = _display_messages(traj, bars, scene_shown, k_of_n)

    bounds = [(k * M, (k + 1) * M if k < K - 1 else N) for k in range(K)] or [(0, N)]
    for k, (n0, n1) in enumerate(bounds):
        n1 = min(n1, N)
        n0 = min(n0, n1)
        t_k = float(traj.sample_t[k]) if K else 0.0
        log_k = _ns(t_k)
        out.msg("/replay/record", log_k, {
            "k": k, "t_s": t_k, "n0": n0, "rows": n1 - n0, "grid": _b64(grid[n0:n1]),
            "sample": _b64(samples[k]) if K else "",
            "triggered": bool(traj.triggered[k]) if K else False,
            "reasons": traj.reasons[k] if K else "",
            "qp_status": traj.qp_status[k] if K else "",
        })
        if K and (traj.triggered[k] or traj.qp_status[k] != "held"):
            d = traj.delta[k].tolist()
            out.msg("/events", log_k, {
                "t_s": t_k, "k": k,
                "reasons": [r for r in traj.reasons[k].split(",") if r],
                "qp_status": traj.qp_status[k], "solve_s": _num(float(traj.solve_s[k])),
                "delta": {f"delta_{j + 1}": _num(v) for j, v in enumerate(d)},
                "min_margin": _num(float(traj.min_margin[k])),
            })
        for n in np.flatnonzero(shown[n0:n1]) + n0:
            log_n = _ns(float(traj.t[n]))
            for topic, obj in display(int(n)):
                out.msg(topic, log_n, obj)
            out.maybe_flush(log_n)

    t_end = float(traj.t[-1])
    out.msg("/outcome", _ns(t_end), {
        "t_s": t_end, "termination": traj.termination, "t_complete": traj.t_complete,
        "t_end": traj.t_end, "wall_s": traj.wall_s, "grid_points": int(N), "samples": int(K),
        "qp_solves": traj.qp_solves, "qp_infeasible": traj.qp_infeasible,
        "min_barrier": float(min(v.min() for v in bars.values())),
    })
    w.finish()


def _display_messages(traj: Trajectory, bars: Mapping[str, np.ndarray],
                      scene_shown: np.ndarray, k_of_n: np.ndarray) -> Any:
    """A function n -> [(topic, message)] for the display channels at grid point n.

    The scene is drawn with rounded coordinates (0.1 mm): it is for the eye; the plotted
    channels carry the exact values.
    """
    sc = traj.scenario
    x = traj.x.tolist()
    t = traj.t.tolist()
    bar_rows = {barrier_field(k): v.tolist() for k, v in bars.items()}
    bmin = np.min(np.stack(list(bars.values())), axis=0).tolist()
    K = traj.sample_t.shape[0]
    u_s, phi = traj.u_s.tolist(), traj.phi.tolist()
    gamma, ghat, uapp, rho = (traj.gamma.tolist(), traj.gamma_hat.tolist(),
                              traj.u_applied.tolist(), traj.rho_hat.tolist())
    xbar, e, edot = traj.xbar_h.tolist(), traj.e.tolist(), traj.e_dot.tolist()
    lw = sc.road.lane_width_m
    road_len = (float(traj.x[:, :, 0].min()) - 50.0, float(traj.x[:, :, 0].max()) + 50.0)
    ident = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    origin = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": ident}

    def color(name: str, a: float = 1.0) -> dict[str, float]:
        r, g, b = _COLORS[name]
        return {"r": r, "g": g, "b": b, "a": a}

    road_pts = []
    for y in (-lw / 2, lw / 2, 3 * lw / 2):
        road_pts += [{"x": road_len[0], "y": y, "z": 0.0}, {"x": road_len[1], "y": y, "z": 0.0}]

    zero = {"sec": 0, "nsec": 0}

    def road(stamp: dict[str, int]) -> dict[str, Any]:
        return {"timestamp": stamp, "frame_id": "world", "id": "road", "lifetime": zero,
                "frame_locked": False, "metadata": [], "cubes": [], "cylinders": [],
                "texts": [],
                "lines": [{"type": 2, "pose": origin, "thickness": 0.15,
                           "scale_invariant": False, "points": road_pts,
                           "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 0.8},
                           "colors": [], "indices": []}]}

    def vec4(row: list[float]) -> dict[str, float]:
        return {"x_m": row[0], "y_m": row[1], "theta_rad": row[2], "v_mps": row[3]}

    def at(n: int) -> list[tuple[str, Any]]:
        tn = t[n]
        msgs: list[tuple[str, Any]] = []
        for i, v in enumerate(VEHICLES):
            msgs.append((f"/vehicle/{v}", {"t_s": tn, **vec4(x[n][i])}))
        k = int(k_of_n[n])
        for i, c in enumerate(CAVS):
            msgs.append((f"/cav/{c}/input", {
                "t_s": tn, "u_s": u_s[k][i] if K else 0.0, "phi": phi[k][i] if K else 0.0,
                "gamma": gamma[n][i], "gamma_hat": ghat[n][i], "u_applied": uapp[n][i],
                "rho_hat": rho[n][i]}))
        msgs.append(("/barriers", {"t_s": tn, "min": bmin[n],
                                   **{f: rows[n] for f, rows in bar_rows.items()}}))
        msgs.append(("/hdv/estimate", {"t_s": tn, "xbar": vec4(xbar[n]), "e": vec4(e[n]),
                                       "e_dot": vec4(edot[n])}))
        if not scene_shown[n]:
            return msgs
        stamp = _stamp(tn)
        entities: list[dict[str, Any]] = [road(stamp)]
        for i, v in enumerate(VEHICLES):
            px, py, th, vel = (round(q, 4) for q in x[n][i])
            pose = {"position": {"x": px, "y": py, "z": _CAR[2] / 2},
                    "orientation": {"x": 0.0, "y": 0.0, "z": round(math.sin(0.5 * th), 6),
                                    "w": round(math.cos(0.5 * th), 6)}}
            cylinders = []
            if i < 2:  # eq4 ellipse of CAV i: axis-aligned, semi-axes a_i v_i and b_i v_i
                cylinders.append({
                    "pose": {"position": {"x": px, "y": py, "z": 0.01}, "orientation": ident},
                    "size": {"x": round(2 * sc.cav.ellipse_a[i] * vel, 4),
                             "y": round(2 * sc.cav.ellipse_b[i] * vel, 4), "z": 0.02},
                    "bottom_scale": 1.0, "top_scale": 1.0, "color": color(v, 0.3)})
            entities.append({
                "timestamp": stamp, "frame_id": "world", "id": f"vehicle_{v}",
                "lifetime": zero, "frame_locked": False, "metadata": [],
                "cubes": [{"pose": pose, "size": {"x": _CAR[0], "y": _CAR[1], "z": _CAR[2]},
                           "color": color(v)}],
                "cylinders": cylinders, "lines": [],
                "texts": [{"pose": {"position": {"x": px, "y": py, "z": _CAR[2] + 1.0},
                                    "orientation": ident},
                           "billboard": True, "font_size": 14.0, "scale_invariant": True,
                           "color": color(v), "text": v}],
            })
        msgs.append(("/scene", {"deletions": [], "entities": entities}))
        return msgs

    return at


# --------------------------------------------------------------------------- reader


@dataclass(frozen=True, slots=True, kw_only=True)
class RunFile:
    """A run file read back: the exact trajectory, its metadata and how complete the file was."""

    path: str
    trajectory: Trajectory
    metadata: dict[str, str]           # the edsr.run record (scenario is JSON text)
    extra: dict[str, Any] = field(default_factory=dict)   # edsr.extra, values decoded
    scenario_toml: str | None = None   # the attachment
    complete: bool = True              # False only for a salvaged prefix (allow_partial=True)
    salvage: dict[str, str] | None = None   # the edsr.salvage record, if any


@dataclass(slots=True)
class _Scan:
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    footer: bool = False
    error: str | None = None
    good_bytes: int = 0


def _scan(data: bytes) -> _Scan:
    """Read every complete record of an MCAP byte string; stop quietly at the first damage."""
    scan = _Scan()
    buf = BytesIO(data)
    reader = StreamReader(buf, validate_crcs=True, record_size_limit=len(data))
    try:
        for rec in reader.records:
            if isinstance(rec, Header):
                scan.header = rec
            elif isinstance(rec, Schema):
                scan.schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                scan.channels[rec.id] = rec
            elif isinstance(rec, Message):
                scan.messages.append(rec)
            elif isinstance(rec, Metadata):
                scan.metadata.append(rec)
            elif isinstance(rec, Attachment):
                scan.attachments.append(rec)
            elif isinstance(rec, Footer):
                scan.footer = True
            scan.good_bytes = buf.tell()
    # A damaged file can trip any layer (record framing, CRC, zstd/lz4, UTF-8, struct): every
    # such failure means "the rest is unreadable", which is what the caller reports.
    except Exception as exc:
        scan.error = f"{type(exc).__name__}: {exc}"[:200]
        scan.footer = False
    return scan


def _read_bytes(path: str | os.PathLike[str]) -> bytes:
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        raise RunFileError(f"run file {p!r} does not exist; check the path") from None
    except IsADirectoryError:
        raise RunFileError(f"run file {p!r} is a directory; pass an .mcap file") from None
    except OSError as exc:
        raise RunFileError(f"cannot read run file {p!r}: {exc.strerror}") from None
    if not data.startswith(b"\x89MCAP0\r\n"):
        raise RunFileError(f"{p!r} is not an MCAP file (bad magic bytes); pass a file written "
                           "by `edsr simulate --mcap`")
    return data


def _last_good(scan: _Scan) -> str:
    if not scan.messages:
        return "no complete message"
    t = max(m.log_time for m in scan.messages) / NS
    return f"last good timestamp t={t!r} s"


def load_run(path: str | os.PathLike[str], *, allow_partial: bool = False) -> RunFile:
    """Read a run file and rebuild its :class:`~edsr.trajectory.Trajectory` bit for bit.

    Parameters
    ----------
    path
        An MCAP file written by :class:`McapRecorder` (or by :func:`salvage`).
    allow_partial
        Accept a salvaged file that holds only a prefix of the run; its trajectory then has
        termination ``"stopped"`` and ``wall_s`` NaN. Without it such a file is an error.

    Returns
    -------
    RunFile

    Raises
    ------
    RunFileError
        The file is missing, not MCAP, truncated (the message names the last good
        timestamp), or not an edsr run file.
    """
    p = os.fspath(path)
    data = _read_bytes(p)
    scan = _scan(data)
    if not scan.footer:
        raise RunFileError(
            f"{p!r} is truncated or unfinished ({_last_good(scan)}; {scan.error or 'no footer'}). "
            f"Recover its complete records with `edsr salvage {p} -o FIXED.mcap`"
        )
    return _decode(p, scan, allow_partial=allow_partial)


def _decode(p: str, scan: _Scan, *, allow_partial: bool) -> RunFile:
    meta = {m.name: dict(m.metadata) for m in scan.metadata}
    run = meta.get("edsr.run")
    if run is None or run.get("format") != FORMAT:
        raise RunFileError(f"{p!r} is an MCAP file but not an edsr run file (no edsr.run "
                           f"metadata of format {FORMAT!r})")
    try:
        scenario = scenario_from_dict(json.loads(run["scenario"]), source=f"{p} metadata")
        controller = run["controller"]
        seed = int(run["seed"])
        extra = {k: json.loads(v) for k, v in meta.get("edsr.extra", {}).items()}
    except (KeyError, ValueError) as exc:  # InvalidScenario is a ValueError
        raise RunFileError(f"{p!r} has unreadable edsr.run metadata: {exc}") from None
    topics = {cid: ch.topic for cid, ch in scan.channels.items()}
    records, outcome = [], None
    for m in scan.messages:
        topic = topics.get(m.channel_id)
        if topic == "/replay/record":
            records.append(m)
        elif topic == "/outcome":
            outcome = m
    salvage_meta = meta.get("edsr.salvage")
    if not records:
        raise RunFileError(f"{p!r} holds no complete sample record ({_last_good(scan)}): "
                           "nothing of the run survived; re-run it")
    partial = outcome is None
    if partial and not allow_partial:
        raise RunFileError(f"{p!r} holds only part of a run ({_last_good(scan)}, no /outcome "
                           "record): it was salvaged from a damaged file; pass "
                           "allow_partial=True to read the prefix")
    try:
        traj = _rebuild(scenario, controller, seed, records, outcome)
    except (ValueError, KeyError, TypeError) as exc:
        raise RunFileError(f"{p!r} has inconsistent replay records: {exc}") from None
    toml_text = next((a.data.decode("utf-8", "replace") for a in scan.attachments
                      if a.name == "scenario.toml"), None)
    return RunFile(path=p, trajectory=traj, metadata=run, extra=extra, scenario_toml=toml_text,
                   complete=not partial, salvage=salvage_meta)


def _rebuild(scenario: Scenario, controller: str, seed: int, records: list[Message],
             outcome: Message | None) -> Trajectory:
    grids, samples, trig, reasons, status = [], [], [], [], []
    n_expected = 0
    for i, m in enumerate(sorted(records, key=lambda r: json.loads(r.data)["k"])):
        r = json.loads(m.data)
        if r["k"] != i or r["n0"] != n_expected:
            raise ValueError(f"record k={r['k']} (n0={r['n0']}) breaks the sequence at "
                             f"k={i} (n0={n_expected})")
        g = _unb64(r["grid"], GRID_WIDTH)
        if g.shape[0] != r["rows"]:
            raise ValueError(f"record k={i} declares {r['rows']} rows, holds {g.shape[0]}")
        grids.append(g)
        n_expected += g.shape[0]
        if r["sample"]:
            samples.append(_unb64(r["sample"], SAMPLE_WIDTH))
            trig.append(bool(r["triggered"]))
            reasons.append(str(r["reasons"]))
            status.append(str(r["qp_status"]))
    G = np.concatenate(grids) if grids else np.zeros((0, GRID_WIDTH))
    S = np.concatenate(samples) if samples else np.zeros((0, SAMPLE_WIDTH))
    N = G.shape[0]
    if N == 0:
        raise ValueError("no grid rows")

    def cols(block: np.ndarray, layout: tuple[tuple[str, int], ...]) -> dict[str, np.ndarray]:
        out, c = {}, 0
        for name, w in layout:
            out[name] = block[:, c] if w == 1 else block[:, c:c + w]
            c += w
        return out

    gc, sc_ = cols(G, GRID_COLUMNS), cols(S, SAMPLE_COLUMNS)
    if outcome is not None:
        o = json.loads(outcome.data)
        if o["grid_points"] != N or o["samples"] != S.shape[0]:
            raise ValueError(f"/outcome counts {o['grid_points']} grid points and "
                             f"{o['samples']} samples, records hold {N} and {S.shape[0]}")
        termination, t_complete = o["termination"], o["t_complete"]
        t_end, wall_s = float(o["t_end"]), float(o["wall_s"])
    else:
        termination, t_complete, t_end, wall_s = "stopped", None, float(G[-1, 0]), math.nan
    K = S.shape[0]
    return Trajectory(
        scenario=scenario, controller=controller, seed=seed,
        t=np.ascontiguousarray(gc["t"]), x=np.ascontiguousarray(gc["x"]).reshape(N, 4, 4),
        xbar_h=gc["xbar_h"].copy(), rho_hat=gc["rho_hat"].copy(), gamma=gc["gamma"].copy(),
        gamma_hat=gc["gamma_hat"].copy(), u_applied=gc["u_applied"].copy(), e=gc["e"].copy(),
        e_dot=gc["e_dot"].copy(),
        sample_t=np.ascontiguousarray(sc_["sample_t"]), u_s=sc_["u_s"].copy(),
        phi=sc_["phi"].copy(), delta=sc_["delta"].copy(), h=sc_["h"].copy(),
        xi_h=sc_["xi_h"].copy(),
        disturbance=sc_["disturbance"].copy(), triggered=np.array(trig, dtype=bool).reshape(K),
        reasons=tuple(reasons), qp_status=tuple(status),
        solve_s=np.ascontiguousarray(sc_["solve_s"]), e_pre=sc_["e_pre"].copy(),
        e_dot_pre=sc_["e_dot_pre"].copy(), min_margin=np.ascontiguousarray(sc_["min_margin"]),
        termination=termination, t_complete=t_complete, t_end=t_end, wall_s=wall_s,
    )


# --------------------------------------------------------------------------- salvage


@dataclass(frozen=True, slots=True, kw_only=True)
class SalvageReport:
    """What :func:`salvage` recovered."""

    source: str
    output: str
    source_complete: bool      # the source already had a valid footer
    messages: int
    messages_by_topic: dict[str, int]
    last_good_t: float | None  # s, log time of the last recovered message
    recovered_bytes: int       # bytes of the source read up to the last complete record
    source_bytes: int
    has_outcome: bool          # the whole run survived (load_run reads it without allow_partial)
    error: str | None          # why reading the source stopped


def salvage(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> SalvageReport:
    """Copy every complete record of a (possibly truncated) run file into a valid, indexed one.

    Parameters
    ----------
    src
        A damaged MCAP file, e.g. a ``.mcap.tmp`` left by a killed process.
    dst
        Where to write the repaired file (written as ``dst.tmp``, then renamed). It carries an
        extra metadata record ``edsr.salvage`` naming the source and the last good timestamp.

    Returns
    -------
    SalvageReport

    Raises
    ------
    RunFileError
        ``src`` is missing or not an MCAP file, or ``dst`` cannot be written.
    """
    s, d = os.fspath(src), os.fspath(dst)
    if os.path.abspath(s) == os.path.abspath(d):
        raise RunFileError(f"salvage output {d!r} is the input; write to another file (-o)")
    data = _read_bytes(s)
    scan = _scan(data)
    tmp = d + ".tmp"
    try:
        stream = open(tmp, "wb")
    except OSError as exc:
        raise RunFileError(f"cannot create {tmp!r}: {exc.strerror}") from None
    counts: dict[str, int] = {}
    with stream:
        w = Writer(stream, compression=CompressionType.ZSTD)
        w.start(profile=scan.header.profile if scan.header else PROFILE,
                library=scan.header.library if scan.header else f"edsr-suite/{package_version()}")
        for m in scan.metadata:
            if m.name != "edsr.salvage":
                w.add_metadata(m.name, dict(m.metadata))
        last = max((m.log_time for m in scan.messages), default=None)
        w.add_metadata("edsr.salvage", {
            "source": os.path.basename(s), "source_complete": str(scan.footer).lower(),
            "last_good_log_time_ns": "" if last is None else str(last),
            "recovered_bytes": str(scan.good_bytes), "source_bytes": str(len(data)),
            "error": scan.error or "",
        })
        for a in scan.attachments:
            w.add_attachment(create_time=a.create_time, log_time=a.log_time, name=a.name,
                             media_type=a.media_type, data=a.data)
        sid = {old: w.register_schema(name=sc.name, encoding=sc.encoding, data=sc.data)
               for old, sc in sorted(scan.schemas.items())}
        cid = {old: w.register_channel(topic=ch.topic, message_encoding=ch.message_encoding,
                                       schema_id=sid.get(ch.schema_id, 0),
                                       metadata=dict(ch.metadata))
               for old, ch in sorted(scan.channels.items())}
        for msg in scan.messages:
            if msg.channel_id not in cid:
                continue
            w.add_message(cid[msg.channel_id], log_time=msg.log_time,
                          publish_time=msg.publish_time, data=msg.data, sequence=msg.sequence)
            topic = scan.channels[msg.channel_id].topic
            counts[topic] = counts.get(topic, 0) + 1
        w.finish()
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(tmp, d)
    return SalvageReport(
        source=s, output=d, source_complete=scan.footer, messages=sum(counts.values()),
        messages_by_topic=counts, last_good_t=None if last is None else last / NS,
        recovered_bytes=scan.good_bytes, source_bytes=len(data),
        has_outcome=counts.get("/outcome", 0) > 0, error=scan.error)
