"""Counterexample sinks: where a falsifying run is written.

A sink is anything with ``write(point, scenario, controller, seed, robustness) -> path``.
:class:`JsonSink` writes the scenario (as :meth:`Scenario.to_dict`), controller, seed, the
search point and its robustness, which is everything needed to re-simulate. :class:`McapSink`
re-simulates with ``edsr.recording`` and writes an MCAP run file (plus the JSON beside it);
:func:`default_sink` picks it for simulated objectives when ``edsr.recording`` imports.
Files are named by a hash of their content, so a resumed campaign rewrites the same name, and
are written to a temporary name and renamed.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from edsr.outputs import replaced_atomically, write_text_atomically
from edsr.scenario import Scenario
from edsr.trajectory import Termination


class CounterexampleSink(Protocol):
    """Writes one counterexample and returns the file's path."""

    def write(self, point: Mapping[str, float], scenario: Scenario, controller: str, seed: int,
              robustness: float) -> Path: ...


def _robustness(value: float) -> float | None:
    """A counterexample's robustness as JSON has it: a number, or null for -inf (the only
    non-finite value a counterexample, robustness < 0, can have; json.dumps wrote -Infinity,
    which is no JSON: a strict parser refused the file)."""
    return float(value) if math.isfinite(value) else None


def _record(point: Mapping[str, float], scenario: Scenario, controller: str, seed: int,
            robustness: float) -> dict[str, Any]:
    return {"kind": "edsr-falsification-counterexample", "controller": controller,
            "seed": int(seed), "robustness": _robustness(robustness),
            "point": {k: float(v) for k, v in point.items()}, "scenario": scenario.to_dict()}


def _stem(record: dict[str, Any]) -> str:
    digest = hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:12]
    return f"cx_{record['controller']}_{digest}"


class JsonSink:
    """Writes ``cx_<controller>_<hash>.json`` into ``out_dir``."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)

    def write(self, point: Mapping[str, float], scenario: Scenario, controller: str, seed: int,
              robustness: float) -> Path:
        rec = _record(point, scenario, controller, seed, robustness)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / (_stem(rec) + ".json")
        write_text_atomically(path, json.dumps(rec, indent=1, sort_keys=True, allow_nan=False)
                              + "\n")
        return path


class McapSink:
    """Re-simulates the counterexample into an MCAP run file (``edsr.recording.McapRecorder``)
    that ``edsr replay`` reproduces; the search point and robustness go into its ``edsr.extra``
    metadata, and the JSON record is written beside it.

    The run is recorded to a temporary ``cx_<controller>_<hash>.mcap.XXXXXXXX.tmp`` and renamed
    to ``cx_<controller>_<hash>.mcap`` only once recording returned a run that was not
    stopped; the JSON record is written (atomically) after it. A file under the
    counterexample's name is therefore always the whole counterexample: a SIGTERM while
    recording (the recorder finishes the file as ``"stopped"`` and re-delivers the signal,
    which ends the process before any clean-up here) leaves only the temporary, and the ledger
    has no row for the counterexample, so ``--resume`` records it again, whole."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self._json = JsonSink(out_dir)

    def write(self, point: Mapping[str, float], scenario: Scenario, controller: str, seed: int,
              robustness: float) -> Path:
        from .objectives import record_run

        rec = _record(point, scenario, controller, seed, robustness)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / (_stem(rec) + ".mcap")
        # a Ctrl-C while recording (KeyboardInterrupt from the recorder) or any failure leaves
        # nothing under the counterexample's name; the ledger has no row for it yet, and
        # --resume records it again, whole
        with replaced_atomically(path) as tmp:
            traj = record_run(str(tmp), scenario, controller, seed=seed,
                              extra_metadata={"point": {k: float(v) for k, v in point.items()},
                                              "robustness": _robustness(robustness)})
            if traj.termination == Termination.STOPPED:
                # a signal whose handler returned (SIGTERM's default ends the process, a
                # Ctrl-C raises): the recording is a prefix, never the counterexample, and
                # the campaign is interrupted as on a Ctrl-C
                raise KeyboardInterrupt
        self._json.write(point, scenario, controller, seed, robustness)
        return path


def default_sink(out_dir: str | Path, *, simulated: bool = True) -> CounterexampleSink:
    """MCAP (plus JSON) for simulated objectives when ``edsr.recording`` imports; JSON for
    synthetic objectives or when it does not."""
    if not simulated:
        return JsonSink(out_dir)
    try:
        importlib.import_module("edsr.recording")
    except ImportError:
        return JsonSink(out_dir)
    return McapSink(out_dir)
