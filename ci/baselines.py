"""Outcome metrics of a run and the baselines file that stores them (``ci/baselines.json``).

:func:`outcome` reduces a :class:`~edsr.trajectory.Trajectory` to the numbers the gate
compares (it runs inside :func:`edsr.simulator.simulate_many`'s workers, so it is a plain
module-level function). :func:`write_baselines` stores one outcome per (case, seed) together
with the case's definition; the file is deterministic (no timestamps, keys in config order), so
``edsr gate --update`` on an unchanged tree rewrites it byte for byte. Non-finite floats
(``inf`` margins of vacuous properties, ``-inf`` of a NaN run) are stored as the strings
``"inf"``, ``"-inf"``, ``"nan"`` so that the file stays strict JSON.

Example
-------
>>> from edsr import load_scenario, simulate
>>> out = outcome(simulate(load_scenario("safe"), "edsr", seed=0))
>>> out["termination"], out["safety_robustness"], out["properties"]["forward_invariance"]["held"]
('completed', 2.0, True)
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from edsr.barriers import PAIRS, barrier_names
from edsr.outputs import write_text_atomically
from edsr.properties import PROPERTIES, check_all
from edsr.run_margins import safety_margin
from edsr.trajectory import Termination, Trajectory, summary

from .errors import BaselineError

FORMAT = "edsr-gate-baselines/1"

#: Keys of :func:`summary` kept in a baseline (wall_s and unsafe_intervals are not).
SUMMARY_KEYS = ("termination", "completed", "t_complete", "t_end", "steps", "qp_solves",
                "qp_infeasible", "qp_failures", "min_barrier", "min_barrier_by_pair",
                "min_barrier_other", "eps_range")


def outcome(traj: Trajectory) -> dict[str, Any]:
    """The metrics of one run that the gate stores and compares.

    Parameters
    ----------
    traj
        A finished run.

    Returns
    -------
    dict
        The :data:`SUMMARY_KEYS` of :func:`edsr.trajectory.summary` (termination, steps,
        t_complete, min_barrier, min_barrier_by_pair, qp_infeasible, eps_range, ...),
        ``safety_robustness`` (:func:`edsr.run_margins.safety_margin`, NaN mapped to -inf)
        and ``properties``: for each property of :data:`edsr.properties.PROPERTIES`,
        ``{"held", "margin", "detail"}`` (the detail is reported, not stored).
    """
    s = summary(traj)
    out = {k: s[k] for k in SUMMARY_KEYS}
    r = safety_margin(traj)
    out["safety_robustness"] = -math.inf if math.isnan(r) else float(r)
    out["properties"] = {name: {"held": res.held, "margin": float(res.margin),
                                "detail": res.detail}
                         for name, res in check_all(traj).items()}
    return out


def stored(metrics: dict[str, Any]) -> dict[str, Any]:
    """The part of an :func:`outcome` that goes into the baselines file (no detail text)."""
    out = {k: v for k, v in metrics.items() if k != "properties"}
    out["properties"] = {name: {"held": p["held"], "margin": p["margin"]}
                         for name, p in metrics["properties"].items()}
    return out


def _encode(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, dict):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_encode(v) for v in obj]
    return obj


_SPECIAL = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def _decode(obj: Any) -> Any:
    if isinstance(obj, str) and obj in _SPECIAL:
        return _SPECIAL[obj]
    if isinstance(obj, dict):
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


def _not_strict(token: str) -> float:
    # the writer stores "nan", "inf", "-inf" as strings; a bare NaN (a hand edit) was read
    # as a float, and a NaN baseline compared "within tolerance" of any value
    raise ValueError(f"{token} is not strict JSON (the gate writes \"nan\", \"inf\", "
                     "\"-inf\" as strings)")


def read_baselines(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a baselines file.

    Returns
    -------
    dict
        ``{case name: {"spec": {...}, "seeds": {seed (int): stored outcome}}}``.

    Raises
    ------
    BaselineError
        Missing, not JSON, or not a baselines file (the message says to run ``--update``).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(), parse_constant=_not_strict)
    except FileNotFoundError:
        raise BaselineError(f"baselines file {str(p)!r} does not exist; create it with "
                            "`edsr gate --update` and commit it", field=str(p)) from None
    except (OSError, ValueError) as exc:
        raise BaselineError(f"baselines file {str(p)!r} is unreadable ({exc}); regenerate it "
                            "with `edsr gate --update` (or restore it from git)",
                            field=str(p)) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(
            data.get("cases"), dict):
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise BaselineError(f"{str(p)!r} is not a gate baselines file (format {FORMAT!r}, "
                            f"found {found!r}); regenerate it with `edsr gate --update`",
                            field=str(p))
    cases: dict[str, Any] = {}
    try:
        for name, entry in data["cases"].items():
            cases[name] = {"spec": entry["spec"],
                           "seeds": {int(s): _decode(m) for s, m in entry["seeds"].items()}}
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BaselineError(f"{str(p)!r} has a malformed case entry ({exc!r}); regenerate it "
                            "with `edsr gate --update`", field=str(p)) from None
    for name, entry in cases.items():  # each record's shape, before any run (was exit 3 after)
        for seed, rec in entry["seeds"].items():
            why = _malformed(rec)
            if why:
                raise BaselineError(f"{str(p)!r}: case {name!r} seed {seed} {why}; regenerate "
                                    "it with `edsr gate --update` (or restore it from git)",
                                    field=str(p))
    return cases


#: Stored keys whose values are numbers (NaN and +-inf included), and the integer counts.
_NUMBERS = ("safety_robustness", "min_barrier", "t_end")
_COUNTS = ("steps", "qp_solves", "qp_infeasible", "qp_failures")
_TERMINATIONS = Termination.values()


_PAIRS = tuple(f"{i}-{j}" for i, j in PAIRS)
_OTHERS = tuple(n for n in barrier_names() if n not in _PAIRS)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _malformed(rec: Any) -> str | None:
    """Why a stored outcome is not one :func:`stored` writes, or None."""
    if not isinstance(rec, dict):
        return f"is {type(rec).__name__}, not a record"
    missing = [k for k in (*SUMMARY_KEYS, "safety_robustness", "properties") if k not in rec]
    if missing:
        return f"lacks {', '.join(missing)}"
    for k in _NUMBERS:
        if not _is_number(rec[k]):
            return f"has {k}={rec[k]!r}, not a number"
    if math.isnan(rec["safety_robustness"]):   # outcome() maps NaN to -inf: never stored
        return "has safety_robustness NaN, which the gate never stores (NaN is -inf)"
    for k in _COUNTS:
        if not isinstance(rec[k], int) or isinstance(rec[k], bool):
            return f"has {k}={rec[k]!r}, not an integer"
    if not isinstance(rec["completed"], bool):
        return f"has completed={rec['completed']!r}, not a boolean"
    if rec["termination"] not in _TERMINATIONS:
        return (f"has termination={rec['termination']!r}, not one of "
                f"{', '.join(_TERMINATIONS)}")
    if rec["t_complete"] is not None and not (_is_number(rec["t_complete"])
                                              and math.isfinite(rec["t_complete"])):
        return f"has t_complete={rec['t_complete']!r}, not a finite number or null"
    for key, names in (("min_barrier_by_pair", _PAIRS), ("min_barrier_other", _OTHERS)):
        m = rec[key]
        if not isinstance(m, dict) or set(m) != set(names) or not all(
                _is_number(v) for v in m.values()):
            return f"has a {key} that is not {{{', '.join(names)}: number}}"
    eps = rec["eps_range"]
    if not isinstance(eps, dict) or set(eps) != {"A", "B"} or not all(
            isinstance(r, list) and len(r) == 2 and all(map(_is_number, r))
            for r in eps.values()):
        return "has an eps_range that is not {A: [lo, hi], B: [lo, hi]} of numbers"
    props = rec["properties"]
    if not isinstance(props, dict) or not all(
            isinstance(v, dict) and isinstance(v.get("held"), bool) and _is_number(
                v.get("margin")) for v in props.values()):
        return "has properties that are not {name: {held: bool, margin: number}}"
    for name, v in props.items():   # what edsr.verdict.Verdict allows: held => margin >= 0,
        held, margin = v["held"], v["margin"]   # margin inf (vacuous) => held
        if (held and not margin >= 0) or (margin == math.inf and not held):
            return (f"has {name} {'held' if held else 'violated'} with margin {margin!r}, "
                    "which no verdict has (held means margin >= 0, inf means vacuous, held)")
    lacking = [name for name in PROPERTIES if name not in props]
    if lacking:   # a record stripped of one passed every check of it, --strict too
        return f"lacks the properties {', '.join(lacking)}"
    return None


def write_baselines(path: str | os.PathLike[str], cases: dict[str, Any]) -> None:
    """Write ``{case: {"spec", "seeds": {seed: outcome}}}`` atomically (temp file + rename)."""
    p = Path(path)
    doc = {"format": FORMAT,
           "written_by": "edsr gate --update (docs/GATE.md); do not edit by hand",
           "cases": {name: {"spec": entry["spec"],
                            "seeds": {str(s): stored(m) for s, m in sorted(
                                entry["seeds"].items())}}
                     for name, entry in cases.items()}}
    text = json.dumps(_encode(doc), indent=1, allow_nan=False) + "\n"
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(p, text)
