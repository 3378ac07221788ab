"""What a run file holds: format name, lossless column layout, metadata, channel schemas.

The lossless blocks' columns are derived from the signal declarations of
:mod:`edsr.trajectory` (``GRID_SIGNALS``, ``SAMPLE_SIGNALS``); the plotted channels' JSON
schemas are written here, Foxglove's own schemas are vendored in :mod:`.foxglove`.
"""

from __future__ import annotations

import base64
import json
import math
import platform
import tomllib
import zlib
from collections.abc import Mapping
from importlib import metadata as importlib_metadata
from typing import Any

import numpy as np

from ..scenario import Scenario, scenario_from_dict
from ..trajectory import GRID_SIGNALS, SAMPLE_SIGNALS, signal_width

#: Format of the files this version writes. edsr-run/2: written as the run goes in chunks of
#: about one simulated second, data-section and chunk CRCs on, a checksum over the metadata,
#: Foxglove channels valid against the official schemas (/scene, /tf, /log).
FORMAT = "edsr-run/2"
#: Older formats still read (no CRCs: their integrity is not checked).
OLD_FORMATS = ("edsr-run/1",)
PROFILE = ""  # no ROS profile: plain JSON channels
NS = 1_000_000_000
VEHICLES = ("A", "B", "H", "U")
CAVS = ("A", "B")
STATE_FIELDS = ("x_m", "y_m", "theta_rad", "v_mps")

#: Column layout of the lossless grid block (one row per integration point), 37 float64.
GRID_COLUMNS: tuple[tuple[str, int], ...] = tuple((n, signal_width(s)) for n, s in GRID_SIGNALS)
#: Column layout of the lossless sample block (one row per sampling instant), 29 float64.
SAMPLE_COLUMNS: tuple[tuple[str, int], ...] = tuple(
    (n, signal_width(s)) for n, s in SAMPLE_SIGNALS)
GRID_WIDTH = sum(n for _, n in GRID_COLUMNS)
SAMPLE_WIDTH = sum(n for _, n in SAMPLE_COLUMNS)

RUN_METADATA = "edsr.run"
EXTRA_METADATA = "edsr.extra"
SALVAGE_METADATA = "edsr.salvage"
CHECKSUM_KEY = "checksum"
ATTACHMENT = "scenario.toml"


def ns(t_s: float) -> int:
    """Simulation time in s -> MCAP log time in ns (clamped at 0)."""
    return max(0, round(t_s * NS))


def stamp(t_s: float) -> dict[str, int]:
    """Foxglove ``time`` of a simulation time."""
    n = ns(t_s)
    return {"sec": n // NS, "nsec": n % NS}


def num(v: float) -> float | None:
    """A JSON-safe number: NaN and inf become null (Foxglove's JSON parser rejects them)."""
    return v if math.isfinite(v) else None


def b64(a: np.ndarray) -> str:
    """Little-endian float64 bytes of ``a``, base64."""
    return base64.b64encode(np.ascontiguousarray(a, dtype="<f8").tobytes()).decode("ascii")


def unb64(s: str, width: int) -> np.ndarray:
    """Inverse of :func:`b64`: rows of ``width`` float64."""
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
            # a JSON string is a TOML basic string, but for DEL, which TOML wants escaped
            return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
        if isinstance(v, list | tuple):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {type(v).__name__} as TOML")

    data = scenario.to_dict()
    lines = ["# Written by edsr.runfile: the scenario of this run, every field after overrides."]
    lines += [f"name = {value(data.pop('name'))}",
              f"description = {value(data.pop('description'))}"]
    for section, table in data.items():
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def scenario_of_toml(text: str, *, source: str) -> Scenario:
    """The scenario of a ``scenario.toml`` attachment (raises ValueError when unreadable)."""
    return scenario_from_dict(tomllib.loads(text), source=source)


def metadata_checksum(run: Mapping[str, str], extra: Mapping[str, str] | None) -> str:
    """``crc32:XXXXXXXX`` over the ``edsr.run`` record (its checksum key left out) and the
    ``edsr.extra`` record: MCAP metadata records carry no CRC of their own, and a truncated
    file has no data-section CRC, so this is what detects an altered seed or scenario there."""
    body = {"run": {k: v for k, v in run.items() if k != CHECKSUM_KEY},
            "extra": dict(extra or {})}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return f"crc32:{zlib.crc32(text.encode()):08x}"


def run_metadata(scenario: Scenario, controller: str, seed: int,
                 extra: Mapping[str, str] | None, *, display_dt_s: float,
                 scene_dt_s: float, theorem: str | None = None,
                 events: int = 1) -> dict[str, str]:
    """The ``edsr.run`` record: everything :func:`edsr.simulator.simulate` needs to re-run,
    the display spacings the derived channels were written at (replay re-renders them) and,
    when the controller declares one, the theorem it claims (``theorem``; absent from files
    written before 2026-12-25 and for a controller that declares none)."""
    run = {
        "format": FORMAT,
        "scenario": json.dumps(scenario.to_dict()),
        "scenario_name": scenario.name,
        "controller": controller,
        "seed": str(seed),
        "qp_backend": scenario.qp.backend,
        "package_version": package_version(),
        "mcap_version": importlib_metadata.version("mcap"),
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
        "display_dt_s": repr(float(display_dt_s)),
        "scene_dt_s": repr(float(scene_dt_s)),
    }
    if theorem is not None:
        run["theorem"] = theorem
    if events != 1:   # absent: the rendering of every file written before the key existed
        run[EVENTS_KEY] = str(events)
    run[CHECKSUM_KEY] = metadata_checksum(run, extra)
    return run


#: The display spacings a :class:`~edsr.runfile.McapRecorder` writes at unless told otherwise
#: (s of simulated time), and those of a file whose ``edsr.run`` does not record them (every
#: file written before 2026-12-25).
DISPLAY_DT_S = 0.01
SCENE_DT_S = 0.02


#: ``edsr.run`` key of the version of the /events, /log and /outcome messages (absent: 1).
EVENTS_KEY = "events"
#: The version a :class:`~edsr.runfile.McapRecorder` writes: 2 since 2026-12-25, when /events
#: gained ``qp_backup``, the /log trigger line "; backup LEVEL" (when a backup level ran) and
#: /outcome ``qp_failures`` (a ``misreported_*`` solve is unusable but not ``infeasible``).
#: 1: the messages of every file written before. Replay re-renders a file's derived messages
#: at the version it records (:func:`events_version`), so they stay bit-exact.
EVENTS_VERSION = 2
EVENTS_VERSIONS = (1, 2)


def events_version(run: Mapping[str, str]) -> int:
    """The version of a run file's /events, /log and /outcome messages, from its ``edsr.run``
    record (1 when it predates the key); ValueError names a version this package cannot
    render."""
    text = run.get(EVENTS_KEY)
    if text is None:
        return 1
    if text not in tuple(map(str, EVENTS_VERSIONS)):
        raise ValueError(f"edsr.run {EVENTS_KEY} must be one of "
                         f"{', '.join(map(str, EVENTS_VERSIONS))}, got {text!r} (a file of a "
                         "newer edsr-suite, or an altered one)")
    return int(text)


def display_spacings(run: Mapping[str, str]) -> tuple[float, float]:
    """``(display_dt_s, scene_dt_s)`` a run file's derived channels were written at, from its
    ``edsr.run`` record (the defaults when it predates the keys); ValueError names a key
    that is not a finite number > 0."""
    out = []
    for key, default in (("display_dt_s", DISPLAY_DT_S), ("scene_dt_s", SCENE_DT_S)):
        text = run.get(key)
        try:
            value = default if text is None else float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"edsr.run {key} must be a finite number > 0, got {text!r}")
        out.append(value)
    return out[0], out[1]


def barrier_field(name: str) -> str:
    """Plot-friendly field name of a barrier: ``A-B`` -> ``b_A_B``; others unchanged."""
    return "b_" + name.replace("-", "_") if "-" in name else name


# --------------------------------------------------------------------------- edsr.* schemas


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


_BACKUP = {"type": "string",
           "description": "backup level of qp.on_infeasible = backup after an unusable eq20 "
                          "(soft_H, soft_pairs, held, held_misreported; '' none)"}
_FAILURES = ("unusable solves of any kind: infeasible, a solver failure, or a verdict "
             "edsr.qp.checks contradicted (misreported_infeasible, misreported_optimal)")


def _vec4(desc: str) -> dict[str, Any]:
    return _obj({k: _NUM for k in STATE_FIELDS}, desc=desc)


def channel_schemas(barrier_names: tuple[str, ...], *, events_version: int = EVENTS_VERSION
                    ) -> dict[str, tuple[str, dict[str, Any]]]:
    """Topic -> (schema name, JSON schema) for every channel of a run file; ``events_version``:
    the version of /events and /outcome (:data:`EVENTS_VERSION`)."""
    from .foxglove import official_schema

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
    eps = _obj({"t_s": _NUM, "eps_A": _NUM, "eps_B": _NUM}, title="edsr.SpeedError",
               desc="Speed errors eps_i = v_i - v_d (eq22) of the two CAVs.")
    attack = _obj({"t_s": _NUM, "gamma_A": _NUM, "gamma_B": _NUM, "gamma_hat_A": _NUM,
                   "gamma_hat_B": _NUM}, title="edsr.Attack",
                  desc="Attack gamma (eq5) on each CAV's acceleration and its estimate "
                       "gamma_hat (eq24), which the compensator subtracts (eq23).")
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
                   "min_margin": _NUM_OR_NULL,
                   **({"qp_backup": _BACKUP} if events_version >= 2 else {})},
                  title="edsr.TriggerEvent", desc="One QP solve at an event time (eq21).")
    outcome = _obj({"t_s": _NUM, "termination": _STR, "t_complete": _NUM_OR_NULL,
                    "t_end": _NUM, "wall_s": _NUM, "grid_points": _INT, "samples": _INT,
                    "qp_solves": _INT, "qp_infeasible": _INT,
                    **({"qp_failures": {"type": "integer", "description": _FAILURES}}
                       if events_version >= 2 else {}),
                    "min_barrier": _NUM},
                   title="edsr.Outcome", desc="How the run ended; written last.")
    record = _obj({"k": _INT, "t_s": _NUM, "n0": _INT, "rows": _INT,
                   "grid": {"type": "string", "contentEncoding": "base64",
                            "description": "float64 little-endian rows of "
                            + ", ".join(f"{n}[{w}]" for n, w in GRID_COLUMNS)},
                   "sample": {"type": "string", "contentEncoding": "base64",
                              "description": "(empty when the run has no sample) "
                              "float64 little-endian row of "
                              + ", ".join(f"{n}[{w}]" for n, w in SAMPLE_COLUMNS)},
                   "triggered": _BOOL, "reasons": _STR, "qp_status": _STR,
                   "qp_backup": {"type": "string",
                                 "description": "backup level of qp.on_infeasible = backup "
                                                "('' none; absent in older files)"}},
                  title="edsr.ReplayRecord",
                  desc="Lossless record of one sample interval, for load_run and replay.")
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for v in VEHICLES:
        out[f"/vehicle/{v}"] = ("edsr.VehicleState", vehicle)
    for c in CAVS:
        out[f"/cav/{c}/input"] = ("edsr.CavInput", cav)
    out["/barriers"] = ("edsr.Barriers", bars)
    out["/eps"] = ("edsr.SpeedError", eps)
    out["/attack"] = ("edsr.Attack", attack)
    out["/hdv/estimate"] = ("edsr.HdvEstimate", hdv)
    out["/events"] = ("edsr.TriggerEvent", events)
    for topic, name in (("/scene", "SceneUpdate"), ("/tf", "FrameTransforms"), ("/log", "Log")):
        out[topic] = (f"foxglove.{name}", official_schema(name))
    out["/outcome"] = ("edsr.Outcome", outcome)
    out["/replay/record"] = ("edsr.ReplayRecord", record)
    return out


#: Channels whose schema is one of Foxglove's official ones (validated by the tests).
FOXGLOVE_TOPICS = ("/scene", "/tf", "/log")
