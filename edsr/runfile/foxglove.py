"""Foxglove channels of a run file: ``/scene`` (SceneUpdate), ``/tf`` (FrameTransforms), ``/log``.

The schemas are Foxglove's official JSON schemas, vendored verbatim in ``foxglove_schemas/``
(MIT, see its README); every message built here is valid against them (every SceneEntity
carries all of its required primitive arrays, empty where unused).
"""

from __future__ import annotations

import json
import math
from functools import cache
from importlib import resources
from typing import Any

from ..scenario import Scenario
from .layout import VEHICLES, stamp

WORLD = "world"
_COLORS = {"A": (0.12, 0.47, 0.71), "B": (0.17, 0.63, 0.17), "H": (1.0, 0.5, 0.05),
           "U": (0.5, 0.5, 0.5)}
_CAR = (4.5, 1.8, 1.5)  # m, drawing only
_IDENT = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_ZERO = {"sec": 0, "nsec": 0}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
               "models")
#: foxglove.LogLevel values used here.
LOG_INFO, LOG_WARNING, LOG_ERROR = 2, 3, 4


@cache
def _schema_text(name: str) -> str:
    return (resources.files(__package__) / "foxglove_schemas" / f"{name}.json").read_text()


def official_schema(name: str) -> dict[str, Any]:
    """Foxglove's official JSON schema ``foxglove.NAME`` (``SceneUpdate``, ``FrameTransforms``,
    ``Log``), as vendored."""
    out: dict[str, Any] = json.loads(_schema_text(name))
    return out


def frame_of(vehicle: str) -> str:
    """The /tf child frame of a vehicle (``vehicle_A``)."""
    return f"vehicle_{vehicle}"


def _color(name: str, a: float = 1.0) -> dict[str, float]:
    r, g, b = _COLORS[name]
    return {"r": r, "g": g, "b": b, "a": a}


def _entity(stamp_: dict[str, int], ident: str, **primitives: list[dict[str, Any]]
            ) -> dict[str, Any]:
    out: dict[str, Any] = {"timestamp": stamp_, "frame_id": WORLD, "id": ident,
                           "lifetime": _ZERO, "frame_locked": False, "metadata": []}
    for p in _PRIMITIVES:
        out[p] = primitives.get(p, [])
    return out


def _quat_z(theta: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": round(math.sin(0.5 * theta), 6),
            "w": round(math.cos(0.5 * theta), 6)}


class SceneBuilder:
    """Builds ``/scene`` and ``/tf`` messages of one run from a grid row of vehicle states.

    The scene is drawn with rounded coordinates (0.1 mm): it is for the eye; the plotted
    channels carry the exact values.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        lw = scenario.road.lane_width_m
        veh = scenario.vehicles
        xs = [veh.A[0], veh.B[0], veh.H[0], veh.U[0]]
        # drawn once for the whole run, known before it starts: from behind the last vehicle
        # to where the fastest allowed speed could take the first one by T_f
        reach = abs(scenario.cav.v_max) * scenario.sim.t_final_s
        x0, x1 = min(xs) - 50.0, max(xs) + reach + 50.0
        self._road_pts = []
        for y in (-lw / 2, lw / 2, 3 * lw / 2):
            self._road_pts += [{"x": x0, "y": y, "z": 0.0}, {"x": x1, "y": y, "z": 0.0}]

    def scene(self, t_s: float, states: list[list[float]]) -> dict[str, Any]:
        """``foxglove.SceneUpdate`` at ``t_s`` from the four vehicles' [x, y, theta, v]."""
        st = stamp(t_s)
        origin = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": _IDENT}
        entities = [_entity(st, "road", lines=[{
            "type": 2, "pose": origin, "thickness": 0.15, "scale_invariant": False,
            "points": self._road_pts, "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 0.8},
            "colors": [], "indices": []}])]
        cav = self.scenario.cav
        for i, v in enumerate(VEHICLES):
            px, py, th, vel = (round(q, 4) for q in states[i])
            pose = {"position": {"x": px, "y": py, "z": _CAR[2] / 2},
                    "orientation": _quat_z(th)}
            cylinders = []
            if i < 2:  # eq4 ellipse of CAV i: axis-aligned, semi-axes a_i v_i and b_i v_i
                cylinders.append({
                    "pose": {"position": {"x": px, "y": py, "z": 0.01}, "orientation": _IDENT},
                    "size": {"x": round(2 * cav.ellipse_a[i] * vel, 4),
                             "y": round(2 * cav.ellipse_b[i] * vel, 4), "z": 0.02},
                    "bottom_scale": 1.0, "top_scale": 1.0, "color": _color(v, 0.3)})
            entities.append(_entity(
                st, frame_of(v),
                cubes=[{"pose": pose, "size": {"x": _CAR[0], "y": _CAR[1], "z": _CAR[2]},
                        "color": _color(v)}],
                cylinders=cylinders,
                texts=[{"pose": {"position": {"x": px, "y": py, "z": _CAR[2] + 1.0},
                                 "orientation": _IDENT},
                        "billboard": True, "font_size": 14.0, "scale_invariant": True,
                        "color": _color(v), "text": v}]))
        return {"deletions": [], "entities": entities}

    def transforms(self, t_s: float, states: list[list[float]]) -> dict[str, Any]:
        """``foxglove.FrameTransforms`` world -> ``vehicle_X`` (position and heading)."""
        st = stamp(t_s)
        return {"transforms": [
            {"timestamp": st, "parent_frame_id": WORLD, "child_frame_id": frame_of(v),
             "translation": {"x": states[i][0], "y": states[i][1], "z": 0.0},
             "rotation": _quat_z(states[i][2])}
            for i, v in enumerate(VEHICLES)]}


def log(t_s: float, level: int, name: str, message: str) -> dict[str, Any]:
    """A ``foxglove.Log`` message."""
    return {"timestamp": stamp(t_s), "level": level, "message": message, "name": name,
            "file": "", "line": 0}
