"""Write a run file as the run goes: :class:`McapRecorder`.

The simulator calls :meth:`McapRecorder.progress` once per sample; every ``flush_every_s`` of
simulated time the recorder takes the finished samples since its last chunk (holding back the
newest, which may still gain the run's end point), writes their messages and closes an MCAP
chunk (zstd, with its CRC), so that a process killed at any moment leaves a ``PATH.*.tmp`` whose
complete chunks :func:`edsr.runfile.salvage` recovers. :meth:`McapRecorder.write` writes the
rest and ``/outcome``, the summary (data-section CRC on), fsyncs and renames to ``PATH``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import threading
import time
import zlib
from collections.abc import Callable, Mapping
from types import FrameType
from typing import IO, Any

import numpy as np
from mcap.writer import CompressionType, Writer

from ..barriers import barrier_names
from ..controllers.base import declared_theorem
from ..errors import OutputPathError, RunFileError
from ..outputs import temporary_beside
from ..trajectory import GRID_SIGNALS, SAMPLE_LABELS, SAMPLE_SIGNALS, Trajectory, signal_width
from ..trajectory import min_barrier as trajectory_min_barrier
from . import foxglove as fox
from .layout import (
    ATTACHMENT,
    CAVS,
    DISPLAY_DT_S,
    EVENTS_VERSION,
    EVENTS_VERSIONS,
    EXTRA_METADATA,
    GRID_WIDTH,
    PROFILE,
    RUN_METADATA,
    SAMPLE_WIDTH,
    SCENE_DT_S,
    VEHICLES,
    b64,
    barrier_field,
    channel_schemas,
    ns,
    num,
    package_version,
    run_metadata,
    scenario_toml,
)

Window = Callable[[int, int], Trajectory]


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


def part_of(traj: Trajectory, k0: int, k1: int | None = None) -> Trajectory:
    """Samples k0..k1-1 of a run (grid rows k0*M..k1*M-1; to the end when ``k1`` is None),
    times as in the whole run: what a kernel's ``window(k0, k1)`` gives during the run."""
    if k0 == 0 and k1 is None:
        return traj
    M = traj.scenario.sim.inner_steps
    n1 = None if k1 is None else k1 * M
    cut: dict[str, Any] = {n: getattr(traj, n)[k0 * M:n1] for n, _ in GRID_SIGNALS}
    cut.update({n: getattr(traj, n)[k0:k1] for n, _ in SAMPLE_SIGNALS})
    cut.update({n: getattr(traj, n)[k0:k1] for n in SAMPLE_LABELS})
    return dataclasses.replace(traj, **cut)


def grid_block(traj: Trajectory) -> np.ndarray:
    """The lossless grid rows (N, GRID_WIDTH) of a run, columns as :data:`GRID_SIGNALS`."""
    n = traj.t.shape[0]
    return np.concatenate([getattr(traj, name).reshape(n, signal_width(shape))
                           for name, shape in GRID_SIGNALS], axis=1)


def sample_block(traj: Trajectory) -> np.ndarray:
    """The lossless sample rows (K, SAMPLE_WIDTH), columns as :data:`SAMPLE_SIGNALS`."""
    k = traj.sample_t.shape[0]
    return np.concatenate([getattr(traj, name).reshape(k, signal_width(shape))
                           for name, shape in SAMPLE_SIGNALS], axis=1)


class McapRecorder:
    """Record one run to an MCAP file (pass as ``simulate(..., recorder=McapRecorder(path))``).

    Parameters
    ----------
    path
        Final file name. The file is written as ``PATH.XXXXXXXX.tmp``
        (:func:`edsr.outputs.temporary_beside`, ``tmp_path``) and renamed when complete.
    extra_metadata
        Extra key -> value pairs stored in the ``edsr.extra`` metadata record, each value as
        JSON (e.g. a falsifier's ``{"point": {...}, "robustness": -0.3}``).
    display_dt_s
        Simulated-time spacing of the plotted channels (the lossless channel keeps every
        integration point regardless).
    scene_dt_s
        Simulated-time spacing of the ``/scene`` and ``/tf`` (Foxglove 3D) messages, a
        multiple of ``display_dt_s``.
    flush_every_s
        Simulated time between chunks written during the run: a process killed mid-run
        leaves every chunk before the last flush for :func:`edsr.runfile.salvage`.
    events_version
        The version of the /events, /log and /outcome messages
        (:data:`edsr.runfile.layout.EVENTS_VERSION`, recorded in ``edsr.run``): an older one
        only to re-render a file written before (what replay does).

    Notes
    -----
    From construction until :meth:`write` returns (or :meth:`close`), SIGTERM and SIGINT are
    caught (main thread only): the simulator sees :meth:`stop_requested` and ends the run with
    termination ``"stopped"``, the file is finished, and then the signal is re-delivered to the
    handler that was installed before.
    """

    def __init__(self, path: str | os.PathLike[str], *,
                 extra_metadata: Mapping[str, Any] | None = None,
                 display_dt_s: float = DISPLAY_DT_S, scene_dt_s: float = SCENE_DT_S,
                 flush_every_s: float = 0.25, events_version: int = EVENTS_VERSION) -> None:
        self.path = os.fspath(path)
        if events_version not in EVENTS_VERSIONS:
            raise RunFileError(f"McapRecorder events_version must be one of {EVENTS_VERSIONS}, "
                               f"got events_version={events_version!r}")
        self.events_version = events_version
        self.extra_metadata = dict(extra_metadata or {})
        for name, v in (("display_dt_s", display_dt_s), ("scene_dt_s", scene_dt_s),
                        ("flush_every_s", flush_every_s)):
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise RunFileError(f"McapRecorder {name} must be a finite number > 0, "
                                   f"got {name}={v!r}")
        self.display_dt_s = float(display_dt_s)
        self.scene_dt_s = float(scene_dt_s)
        self.flush_every_s = float(flush_every_s)
        self.write_s: float | None = None  # wall time of the last write(), for benchmarks
        self.stream_s = 0.0   # wall time spent writing chunks during the run
        self.chunks_streamed = 0
        self._guard = _SignalGuard()
        try:
            fd, tmp = temporary_beside(self.path)
        except OutputPathError as exc:
            raise RunFileError(f"cannot record a run file to {self.path!r}: {exc}") from None
        except OSError as exc:
            raise RunFileError(f"cannot create run file {self.path!r}: {exc.strerror}; "
                               "check that the directory exists and is writable") from None
        self.tmp_path = os.fspath(tmp)
        self._stream: IO[bytes] | None = os.fdopen(fd, "wb")
        self._out: _Out | None = None
        self._k_written = 0       # samples whose records are on file
        self._next_k = 2          # first flush after two samples: metadata on disk early
        self._chunk_k = 1
        self._crc = (0, 0)        # running CRCs of the grid and sample rows written so far
        self._guard.arm()

    # the simulator's hooks (edsr.simulator.simulate calls them once per sample)
    def stop_requested(self) -> bool:
        """True once SIGTERM or SIGINT arrived while recording."""
        return bool(self._guard.received)

    def progress(self, k_done: int, window: Window) -> None:
        """``k_done`` samples are integrated; every ``flush_every_s`` write a chunk of them."""
        if k_done < self._next_k or self._stream is None:
            return
        wall0 = time.perf_counter()
        # hold back the newest finished sample: if the run ends now, its record gets the
        # run's end point too
        part = window(self._k_written, k_done - 1)
        out = self._begin(part)
        self._chunk_k = max(1, round(self.flush_every_s / part.scenario.sim.ts_s))
        self._emit(out, part, final=False)
        out.w.flush()   # closes the chunk and hands it to the OS: a SIGKILL keeps it
        self.chunks_streamed += 1
        self._next_k = k_done + self._chunk_k
        self.stream_s += time.perf_counter() - wall0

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
        """Write the rest of the run and ``/outcome``, then rename the file to :attr:`path`."""
        if self._stream is None:
            raise RunFileError(f"recorder for {self.path!r} was already written or closed; "
                               "make one McapRecorder per run")
        wall0 = time.perf_counter()
        stream = self._stream
        try:
            self._check_streamed(traj)
            if self._out is None:
                # a run handed over whole (no progress calls, e.g. `edsr replay --rerecord`)
                # is written in the same chunks as one recorded as it went
                for k_done in range(traj.sample_t.shape[0] + 1):
                    self.progress(k_done, lambda k0, k1: part_of(traj, k0, k1))
            out = self._begin(traj)
            self._emit(out, part_of(traj, self._k_written), final=True)
            _outcome(out, traj)
            out.w.finish()
            stream.flush()
            os.fsync(stream.fileno())
            stream.close()
            self._stream = None
            os.replace(self.tmp_path, self.path)
        except BaseException:
            stream.close()
            self._stream = None
            self._guard.disarm(redeliver=False)
            raise
        self.write_s = time.perf_counter() - wall0
        self._guard.disarm()

    # ------------------------------------------------------------------ internals

    def _check_streamed(self, traj: Trajectory) -> None:
        """The chunks written during the run hold exactly the finished run's first rows."""
        if not self._k_written:
            return
        n = self._k_written * traj.scenario.sim.inner_steps
        crc = (zlib.crc32(grid_block(traj)[:n].tobytes()),
               zlib.crc32(sample_block(traj)[:self._k_written].tobytes()))
        if crc != self._crc:
            raise RuntimeError(
                f"internal error: the rows written to {self.tmp_path!r} during the run differ "
                "from the finished run's (a kernel's window() disagrees with its Trajectory); "
                "please report it")

    def _begin(self, traj: Trajectory) -> _Out:
        """Header, metadata, attachment and channels, once, from the run's first window."""
        if self._out is not None:
            return self._out
        assert self._stream is not None
        sc = traj.scenario
        out = _Out(self._stream, traj, self.display_dt_s, self.scene_dt_s, self.events_version)
        extra = {str(k): json.dumps(v) for k, v in self.extra_metadata.items()}
        out.w.add_metadata(RUN_METADATA, run_metadata(sc, traj.controller, traj.seed,
                                                      extra or None,
                                                      display_dt_s=self.display_dt_s,
                                                      scene_dt_s=self.scene_dt_s,
                                                      # the registry of the writing process
                                                      theorem=declared_theorem(traj.controller),
                                                      events=self.events_version))
        if extra:
            out.w.add_metadata(EXTRA_METADATA, extra)
        out.w.add_attachment(create_time=0, log_time=0, name=ATTACHMENT,
                             media_type="application/toml", data=scenario_toml(sc).encode())
        out.channels(channel_schemas(barrier_names(), events_version=self.events_version))
        self._out = out
        return out

    def _emit(self, out: _Out, part: Trajectory, *, final: bool) -> None:
        """Messages of a window of the run (samples k_written.., see :func:`tail`)."""
        sc = part.scenario
        M = sc.sim.inner_steps
        N, K = part.t.shape[0], part.sample_t.shape[0]
        k0, n_base = self._k_written, self._k_written * M
        grid = grid_block(part)
        samples = sample_block(part)
        assert grid.shape[1] == GRID_WIDTH and samples.shape[1] == SAMPLE_WIDTH
        self._crc = (zlib.crc32(grid[:N if final else K * M].tobytes(), self._crc[0]),
                     zlib.crc32(samples.tobytes(), self._crc[1]))
        display = out.display(part, n_base, final)
        bounds = [(j * M, (j + 1) * M if (j < K - 1 or not final) else N) for j in range(K)]
        if final and not K:
            bounds = [(0, N)]
        for j, (n0, n1) in enumerate(bounds):
            n1 = min(n1, N)
            n0 = min(n0, n1)
            k = k0 + j
            t_k = float(part.sample_t[j]) if K else 0.0
            log_k = ns(t_k)
            out.msg("/replay/record", log_k, {
                "k": k, "t_s": t_k, "n0": n_base + n0, "rows": n1 - n0,
                "grid": b64(grid[n0:n1]),
                "sample": b64(samples[j]) if K else "",
                "triggered": bool(part.triggered[j]) if K else False,
                "reasons": part.reasons[j] if K else "",
                "qp_status": part.qp_status[j] if K else "",
                "qp_backup": part.qp_backup[j] if K else "",
            })
            if K and (part.triggered[j] or part.qp_status[j] != "held"):
                out.event(part, j, k, t_k)
            for j in display.rows(n0, n1):
                display.emit(j)
        self._k_written = k0 + K


class _Display:
    """The plotted and Foxglove messages of the grid points of one window."""

    def __init__(self, out: _Out, part: Trajectory, n_base: int, final: bool) -> None:
        self.out = out
        self.n_base = n_base
        N = part.t.shape[0]
        nn = np.arange(n_base, n_base + N)
        self.shown = nn % out.stride == 0
        self.scene_shown = nn % out.scene_stride == 0
        if final and N:
            self.shown[-1] = self.scene_shown[-1] = True
        K = part.sample_t.shape[0]
        M = part.scenario.sim.inner_steps
        self.K = K
        # only the shown grid points are converted to Python floats (one in ``stride``)
        self.idx = idx = np.flatnonzero(self.shown)
        self.k_of_n = np.minimum(idx // M, max(K - 1, 0))
        # with the previous window's last row: a crossing in the step into this window's first
        # row is marked there, which a window alone cannot see (/barriers showed 1.66 where
        # the run had -1)
        bars = part.barriers(before=out.last_state)
        if N:
            out.last_state = part.x[-1].copy()
        self.bar_rows = {barrier_field(k): v[idx].tolist() for k, v in bars.items()}
        self.bmin = (np.min(np.stack([v[idx] for v in bars.values()]), axis=0).tolist()
                     if N else [])
        self.x, self.t = part.x[idx].tolist(), part.t[idx].tolist()
        self.u_s, self.phi = part.u_s.tolist(), part.phi.tolist()
        self.gamma, self.ghat = part.gamma[idx].tolist(), part.gamma_hat[idx].tolist()
        self.uapp, self.rho = part.u_applied[idx].tolist(), part.rho_hat[idx].tolist()
        self.xbar, self.e = part.xbar_h[idx].tolist(), part.e[idx].tolist()
        self.edot, self.eps = part.e_dot[idx].tolist(), part.eps[idx].tolist()

    def rows(self, n0: int, n1: int) -> range:
        """Positions in the shown points (``emit``'s argument) of grid rows n0 <= n < n1."""
        j0, j1 = np.searchsorted(self.idx, [n0, n1])
        return range(int(j0), int(j1))

    def emit(self, j: int) -> None:
        """The messages of the j-th shown grid point."""
        out, tn = self.out, self.t[j]
        log_n = ns(tn)
        msg = out.msg
        xn = self.x[j]
        n = int(self.idx[j])
        for i, v in enumerate(VEHICLES):
            msg(f"/vehicle/{v}", log_n, {"t_s": tn, **_vec4(xn[i])})
        k = int(self.k_of_n[j])
        K = self.K
        for i, c in enumerate(CAVS):
            msg(f"/cav/{c}/input", log_n, {
                "t_s": tn, "u_s": self.u_s[k][i] if K else 0.0,
                "phi": self.phi[k][i] if K else 0.0,
                "gamma": self.gamma[j][i], "gamma_hat": self.ghat[j][i],
                "u_applied": self.uapp[j][i], "rho_hat": self.rho[j][i]})
        msg("/barriers", log_n, {"t_s": tn, "min": self.bmin[j],
                                 **{f: rows[j] for f, rows in self.bar_rows.items()}})
        msg("/eps", log_n, {"t_s": tn, "eps_A": self.eps[j][0], "eps_B": self.eps[j][1]})
        msg("/attack", log_n, {"t_s": tn, "gamma_A": self.gamma[j][0],
                               "gamma_B": self.gamma[j][1], "gamma_hat_A": self.ghat[j][0],
                               "gamma_hat_B": self.ghat[j][1]})
        msg("/hdv/estimate", log_n, {"t_s": tn, "xbar": _vec4(self.xbar[j]),
                                     "e": _vec4(self.e[j]), "e_dot": _vec4(self.edot[j])})
        if self.scene_shown[n]:
            msg("/scene", log_n, out.scene.scene(tn, xn))
            msg("/tf", log_n, out.scene.transforms(tn, xn))


def _vec4(row: list[float]) -> dict[str, float]:
    return {"x_m": row[0], "y_m": row[1], "theta_rad": row[2], "v_mps": row[3]}


#: The largest display stride (grid points between two shown ones): far more points than a run
#: has (``edsr.scenario.MAX_GRID_POINTS``), so any stride above it shows the first point only,
#: as this one does, and it fits numpy's int64. An inner step of 1e-300 s made the stride
#: round(0.01 / 1e-300) ~ 1e298 (OverflowError in ``nn % stride``), 5e-324 s made it inf.
STRIDE_MAX = 2**62


def _stride(ratio: float) -> int:
    """round(ratio), at least 1 and at most :data:`STRIDE_MAX` (inf included)."""
    return STRIDE_MAX if not ratio < STRIDE_MAX else max(1, round(ratio))


class _Out:
    """Writer plus the channel ids and JSON encoding of one run file."""

    def __init__(self, stream: IO[bytes], traj: Trajectory, display_dt_s: float,
                 scene_dt_s: float, events_version: int) -> None:
        self.events_version = events_version
        # chunks are closed by the recorder (one per flush), or at 4 MiB within a flush
        self.w = Writer(stream, compression=CompressionType.ZSTD, chunk_size=4 * 1024 * 1024,
                        enable_crcs=True, enable_data_crcs=True)
        self.w.start(profile=PROFILE, library=f"edsr-suite/{package_version()}")
        self.ids: dict[str, int] = {}
        self._dumps = json.JSONEncoder(allow_nan=False, separators=(",", ":")).encode
        sc = traj.scenario
        dt = sc.sim.inner_dt_s
        self.stride = _stride(display_dt_s / dt)
        self.scene_stride = max(self.stride,
                                self.stride * _stride(scene_dt_s / (self.stride * dt)))
        self.scene_stride = min(self.scene_stride, STRIDE_MAX)
        self.scene = fox.SceneBuilder(sc)
        self.last_state: np.ndarray | None = None  # the last grid row shown a window ago

    def channels(self, schemas: Mapping[str, tuple[str, dict[str, Any]]]) -> None:
        sids: dict[str, int] = {}
        for topic, (name, schema) in schemas.items():
            if name not in sids:
                sids[name] = self.w.register_schema(name=name, encoding="jsonschema",
                                                    data=json.dumps(schema).encode())
            self.ids[topic] = self.w.register_channel(topic=topic, message_encoding="json",
                                                      schema_id=sids[name])

    def msg(self, topic: str, log_ns: int, obj: Any) -> None:
        try:
            data = self._dumps(obj)
        except ValueError:  # a non-finite value (a diverged run): null, as NaN slacks are
            data = self._dumps(_finite(obj))
        self.w.add_message(self.ids[topic], log_time=log_ns, publish_time=log_ns,
                           data=data.encode())

    def display(self, part: Trajectory, n_base: int, final: bool) -> _Display:
        return _Display(self, part, n_base, final)

    def event(self, part: Trajectory, j: int, k: int, t_k: float) -> None:
        d = part.delta[j].tolist()
        reasons = [r for r in part.reasons[j].split(",") if r]
        status = part.qp_status[j]
        margin = num(float(part.min_margin[j]))
        log_k = ns(t_k)
        event = {
            "t_s": t_k, "k": k, "reasons": reasons, "qp_status": status,
            "solve_s": num(float(part.solve_s[j])),
            "delta": {f"delta_{i + 1}": num(v) for i, v in enumerate(d)},
            "min_margin": margin,
        }
        # version 2: the backup level that ran after an unusable eq20 (what was applied)
        backup = part.qp_backup[j] if self.events_version >= 2 else ""
        if self.events_version >= 2:
            event["qp_backup"] = backup
        self.msg("/events", log_k, event)
        level = fox.LOG_INFO if status in ("held", "optimal") else fox.LOG_WARNING
        text = (f"t={t_k:.2f} s k={k}: QP {status}; " + (f"backup {backup}; " if backup else "")
                + f"trigger {','.join(reasons) or 'none'}; "
                f"min eq19 margin {'n/a' if margin is None else f'{margin:.4g}'}")
        self.msg("/log", log_k, fox.log(t_k, level, "edsr.trigger", text))


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return num(obj)
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def _outcome(out: _Out, traj: Trajectory) -> None:
    bars = traj.barriers()
    t_end = float(traj.t[-1])
    min_barrier = trajectory_min_barrier(bars)
    record = {
        "t_s": t_end, "termination": traj.termination, "t_complete": traj.t_complete,
        "t_end": traj.t_end, "wall_s": traj.wall_s, "grid_points": int(traj.t.shape[0]),
        "samples": int(traj.sample_t.shape[0]), "qp_solves": traj.qp_solves,
        "qp_infeasible": traj.qp_infeasible,
        **({"qp_failures": traj.qp_failures} if out.events_version >= 2 else {}),
        "min_barrier": min_barrier,
    }
    out.msg("/outcome", ns(t_end), record)
    # a diverged run is never called safe, whatever its barriers were before it diverged
    verdict = ("UNSAFE" if not min_barrier >= 0 else
               "diverged, not safe" if traj.diverged else "safe")
    level = fox.LOG_INFO if verdict == "safe" else fox.LOG_ERROR
    out.msg("/log", ns(t_end), fox.log(
        t_end, level, "edsr.outcome",
        f"run ended: {traj.termination} at t={t_end:.3f} s, min barrier {min_barrier:.4g} "
        f"({verdict}), {traj.qp_solves} QP solves"))
