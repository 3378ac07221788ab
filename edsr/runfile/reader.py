"""Read a run file back: every record checked, the exact Trajectory rebuilt (:func:`load_run`).

:func:`scan` walks the file record by record (MCAP framing read here, record bodies parsed by
the ``mcap`` package) and checks everything a CRC or the format lets it check: each chunk's
CRC (required non-zero in edsr-run/2), each attachment's CRC, the data-section CRC in DataEnd
and the summary CRC in the Footer, the trailing magic. It stops quietly at the first damage and
reports it, telling a file whose bytes run out (cut, or unfinished) from one with a record that
fails its checks; :func:`load_run` then refuses the file (RunFileError, exit 2) and
:func:`edsr.runfile.salvage` keeps what came before. Above the MCAP layer, :func:`verify`
checks the ``edsr.run`` metadata's checksum and that the ``scenario.toml`` attachment is the
metadata's scenario.
"""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from typing import Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import breakup_chunk

from ..errors import RunFileError
from ..scenario import Scenario, scenario_from_dict
from ..trajectory import (
    GRID_SIGNALS,
    OUTCOME_FIELDS,
    RUN_FIELDS,
    SAMPLE_LABELS,
    SAMPLE_SIGNALS,
    Termination,
    Trajectory,
    signal_width,
)
from ..trajectory import min_barrier as trajectory_min_barrier
from .layout import (
    ATTACHMENT,
    CHECKSUM_KEY,
    EXTRA_METADATA,
    FORMAT,
    GRID_WIDTH,
    NS,
    OLD_FORMATS,
    RUN_METADATA,
    SALVAGE_METADATA,
    SAMPLE_WIDTH,
    events_version,
    metadata_checksum,
    num,
    scenario_of_toml,
    unb64,
)

MAGIC = b"\x89MCAP0\r\n"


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
    format: str = FORMAT
    #: "verified": every CRC and the metadata checksum checked; "unchecked": an edsr-run/1
    #: file, written without CRCs
    integrity: str = "verified"
    #: Every message but the lossless records, as (topic, log_time, publish_time, data) in file
    #: order: what the writer derives from the trajectory for plotting and Foxglove, and the
    #: ``/outcome``; :func:`edsr.replay.derived_mismatches` re-renders and compares them
    derived: tuple[tuple[str, int, int, bytes], ...] = ()

    @property
    def intact(self) -> bool:
        """The whole original run, as written: complete, not salvaged from a damaged file."""
        return self.complete and (self.salvage is None
                                  or self.salvage.get("source_complete") == "true")


@dataclass(slots=True)
class Scan:
    """Every complete record of an MCAP byte string, and where and why reading stopped."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    chunks: int = 0
    chunks_without_crc: int = 0
    footer: bool = False           # reached a valid footer and trailing magic
    data_crc: str = "unchecked"    # "ok", "absent" (written as 0) or "unchecked" (no DataEnd)
    summary_crc: str = "unchecked"  # the footer's: "ok", "absent" (0) or "unchecked" (no footer)
    error: str | None = None       # why reading stopped early (damage), None if it did not
    #: reading stopped because the bytes ran out (a record cut, no footer yet): a truncated or
    #: unfinished file. False when it stopped at a whole record that fails its checks (a CRC,
    #: zstd, the format), or the file still ends in a footer: it was altered or damaged
    cut: bool = False
    good_bytes: int = 0            # end of the last complete record

    def last_good(self) -> str:
        if not self.messages:
            return "no complete message"
        t = max(m.log_time for m in self.messages) / NS
        return f"last good timestamp t={t!r} s"


class _Cut(EOFError):
    """The bytes end inside a record, or before the footer or the trailing magic."""


def _ends_in_footer(data: bytes) -> bool:
    """The last bytes are a Footer record (opcode, length 20) and the trailing magic: the file
    is full length, whatever stopped the reading before."""
    at = len(data) - len(MAGIC) - 29
    return (at >= len(MAGIC) and data.endswith(MAGIC) and data[at] == Opcode.FOOTER
            and struct.unpack_from("<Q", data, at + 1)[0] == 20)


def _body(data: bytes, start: int, end: int) -> ReadDataStream:
    return ReadDataStream(BytesIO(data[start:end]))


def scan(data: bytes) -> Scan:
    """Read every complete, CRC-valid record of an MCAP byte string; stop at the first damage."""
    out = Scan()
    if not data.startswith(MAGIC):
        out.error = "bad magic bytes"
        return out
    pos = len(MAGIC)
    out.good_bytes = pos
    size = len(data)
    # A damaged file can trip any layer (record framing, CRC, zstd, UTF-8, struct): every such
    # failure means "the rest is unreadable", which is what the caller reports.
    try:
        while True:
            if pos + 9 > size:
                raise _Cut(f"record header cut at byte {pos}" if pos < size
                           else f"file ends at byte {pos} without a footer")
            opcode = data[pos]
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            start, end = pos + 9, pos + 9 + length
            if end > size:
                raise _Cut(f"record at byte {pos} (opcode {opcode:#x}, {length} bytes) "
                           f"is cut at byte {size}")
            _record(out, data, opcode, pos, start, end)
            pos = end
            out.good_bytes = pos
            if out.footer:
                if data[pos:] != MAGIC:
                    out.footer = False
                    if MAGIC.startswith(data[pos:]):
                        raise _Cut("the trailing magic is cut short")
                    raise ValueError("footer is not followed by exactly the trailing magic")
                break
    except Exception as exc:
        name = "EOFError" if isinstance(exc, _Cut) else type(exc).__name__
        out.error = f"{name}: {exc}"[:300]
        out.footer = False
        # a flipped length can also run a record past the end: a file that still ends in its
        # footer was not cut (until 2026-12-25 only an error naming a CRC counted as damage,
        # and a chunk zstd rejects was "truncated or unfinished")
        out.cut = isinstance(exc, _Cut) and not _ends_in_footer(data)
    return out


def _record(out: Scan, data: bytes, opcode: int, pos: int, start: int, end: int) -> None:
    if opcode == Opcode.HEADER:
        out.header = Header.read(_body(data, start, end))
    elif opcode == Opcode.SCHEMA:
        s = Schema.read(_body(data, start, end))
        out.schemas[s.id] = s
    elif opcode == Opcode.CHANNEL:
        c = Channel.read(_body(data, start, end))
        out.channels[c.id] = c
    elif opcode == Opcode.MESSAGE:
        out.messages.append(Message.read(_body(data, start, end), end - start))
    elif opcode == Opcode.CHUNK:
        chunk = Chunk.read(_body(data, start, end))
        if chunk.uncompressed_crc == 0:
            out.chunks_without_crc += 1
        records = breakup_chunk(chunk, validate_crc=True)
        for r in records:  # only after the whole chunk checked out
            if isinstance(r, Schema):
                out.schemas[r.id] = r
            elif isinstance(r, Channel):
                out.channels[r.id] = r
            elif isinstance(r, Message):
                out.messages.append(r)
        out.chunks += 1
    elif opcode == Opcode.METADATA:
        out.metadata.append(Metadata.read(_body(data, start, end)))
    elif opcode == Opcode.ATTACHMENT:
        a = Attachment.read(_body(data, start, end))
        (stored,) = struct.unpack_from("<I", data, end - 4)
        if stored != zlib.crc32(data[start:end - 4]):
            raise ValueError(f"attachment {a.name!r} at byte {pos} fails its CRC")
        out.attachments.append(a)
    elif opcode == Opcode.DATA_END:
        expected = DataEnd.read(_body(data, start, end)).data_section_crc
        if expected == 0:
            out.data_crc = "absent"
        elif expected != zlib.crc32(data[:pos]):
            raise ValueError(f"data-section CRC mismatch (DataEnd at byte {pos}): a record "
                             "outside the chunks (metadata, header, index) was altered")
        else:
            out.data_crc = "ok"
    elif opcode == Opcode.FOOTER:
        footer = Footer.read(_body(data, start, end))
        out.summary_crc = "absent"
        if footer.summary_crc:
            begin = footer.summary_start or pos
            if zlib.crc32(data[begin:pos + 1 + 8 + 8 + 8]) != footer.summary_crc:
                raise ValueError(f"summary CRC mismatch (footer at byte {pos})")
            out.summary_crc = "ok"
        out.footer = True
    # indexes, statistics, summary offsets, unknown opcodes: framing checked, content unused


def read_bytes(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a run file (RunFileError when missing, unreadable or not MCAP)."""
    p = os.fspath(path)
    if not p:  # open("") says "does not exist", which reads as a file that went missing
        raise RunFileError("run file '' has no file name; give the path of an .mcap file")
    try:
        with open(p, "rb") as f:
            # the magic first: /dev/zero or a huge file that is not MCAP is never read whole
            data = f.read(len(MAGIC))
            if data == MAGIC:
                data += f.read()
    except FileNotFoundError:
        raise RunFileError(f"run file {p!r} does not exist; check the path") from None
    except IsADirectoryError:
        raise RunFileError(f"run file {p!r} is a directory; pass an .mcap file") from None
    except OSError as exc:
        raise RunFileError(f"cannot read run file {p!r}: {exc.strerror}") from None
    if not data.startswith(MAGIC):
        raise RunFileError(f"{p!r} is not an MCAP file (bad magic bytes); pass a file written "
                           "by `edsr simulate --mcap`")
    return data


def _altered(p: str, what: str) -> RunFileError:
    return RunFileError(
        f"{p!r} fails its integrity check: {what}. The file was altered or damaged after it "
        "was written, so neither replay nor audit can trust it; re-record the run, or recover "
        f"the records that still check out with `edsr salvage {p} -o FIXED.mcap`")


@dataclass(frozen=True, slots=True, kw_only=True)
class Verified:
    """The ``edsr.run`` metadata of a scan, checked (:func:`verify`)."""

    run: dict[str, str]
    extra: dict[str, str]
    scenario: Scenario
    format: str
    integrity: str
    toml: str | None


def verify(p: str, sc: Scan) -> Verified:
    """Check a scan's metadata: format, checksum, the attachment against the scenario.

    Raises RunFileError (naming what failed) when the file is not an edsr run file or when
    something that the format protects does not check out.
    """
    meta = {m.name: dict(m.metadata) for m in sc.metadata}
    run = meta.get(RUN_METADATA)
    fmt = None if run is None else run.get("format")
    if run is None or fmt not in (FORMAT, *OLD_FORMATS):
        raise RunFileError(f"{p!r} is an MCAP file but not an edsr run file (no {RUN_METADATA} "
                           f"metadata of format {FORMAT!r}; found {fmt!r})")
    extra = meta.get(EXTRA_METADATA, {})
    current = fmt == FORMAT
    if current:
        if run.get(CHECKSUM_KEY) != metadata_checksum(run, extra or None):
            raise _altered(p, f"the {RUN_METADATA}/{EXTRA_METADATA} metadata does not match "
                              f"its checksum {run.get(CHECKSUM_KEY)!r}")
        if sc.chunks_without_crc:
            raise _altered(p, f"{sc.chunks_without_crc} chunk(s) carry no CRC")
        if sc.footer and sc.data_crc != "ok":
            raise _altered(p, "the data-section CRC is missing")
        if sc.footer and sc.summary_crc != "ok":  # the writer always sets it: 0 is an alteration
            raise _altered(p, "the summary CRC is missing (the footer's is 0)")
    try:
        table = json.loads(run["scenario"])
        if not isinstance(table, dict):
            raise ValueError(f"the scenario is a JSON {type(table).__name__}, not an object")
        scenario = scenario_from_dict(table, source=f"{p} metadata")
        if not (run["seed"].isascii() and run["seed"].isdigit()):  # what --seed takes: int >= 0
            raise ValueError(f"seed {run['seed'][:40]!r} is not an integer >= 0")
        if "controller" not in run:
            raise KeyError("controller")
    except (KeyError, ValueError, TypeError, OverflowError, RecursionError) as exc:
        # InvalidScenario is a ValueError; the others are values no writer of runs produces
        raise RunFileError(f"{p!r} has unreadable {RUN_METADATA} metadata: {exc}") from None
    toml = [a for a in sc.attachments if a.name == ATTACHMENT]
    # the attachment precedes the first chunk: a file cut before it holds nothing to trust
    if current and len(toml) != 1 and (sc.footer or sc.chunks):
        raise _altered(p, f"expected one {ATTACHMENT} attachment, found {len(toml)}")
    text = None
    if toml:
        try:
            text = toml[0].data.decode("utf-8")
            attached = scenario_of_toml(text, source=f"{p} attachment {ATTACHMENT}")
        except ValueError as exc:  # UnicodeDecodeError, TOMLDecodeError, InvalidScenario
            raise _altered(p, f"the {ATTACHMENT} attachment is unreadable ({exc})") from None
        if attached != scenario:
            diff = _first_difference(attached, scenario)
            raise _altered(p, f"the {ATTACHMENT} attachment is not the scenario of the "
                              f"{RUN_METADATA} metadata ({diff})")
    return Verified(run=run, extra=extra, scenario=scenario, format=str(fmt),
                    integrity="verified" if current else "unchecked", toml=text)


def _first_difference(a: Scenario, b: Scenario) -> str:
    da, db = a.to_dict(), b.to_dict()
    for sec in sorted(set(da) | set(db)):
        va, vb = da.get(sec), db.get(sec)
        if isinstance(va, dict) and isinstance(vb, dict):
            for k in sorted(set(va) | set(vb)):
                if va.get(k) != vb.get(k):
                    return f"{sec}.{k}: attachment {va.get(k)!r}, metadata {vb.get(k)!r}"
        elif va != vb:
            return f"{sec}: attachment {va!r}, metadata {vb!r}"
    return "they differ"


def load_run(path: str | os.PathLike[str], *, allow_partial: bool = False) -> RunFile:
    """Read a run file and rebuild its :class:`~edsr.trajectory.Trajectory` bit for bit.

    Parameters
    ----------
    path
        An MCAP file written by :class:`~edsr.runfile.McapRecorder` (or by
        :func:`~edsr.runfile.salvage`).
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
        timestamp), holds a record that fails a CRC or does not decode (altered or damaged),
        fails its metadata checksum, its attachment is not its scenario, it records an
        ``events`` version this package does not know, or it is not an edsr run file.
    """
    p = os.fspath(path)
    data = read_bytes(p)
    sc = scan(data)
    if not sc.footer:
        if not sc.cut:
            raise _altered(p, f"{sc.error} ({sc.last_good()})")
        raise RunFileError(
            f"{p!r} is truncated or unfinished ({sc.last_good()}; {sc.error or 'no footer'}). "
            f"Recover its complete records with `edsr salvage {p} -o FIXED.mcap`"
        )
    return decode(p, sc, allow_partial=allow_partial)


def decode(p: str, sc: Scan, *, allow_partial: bool) -> RunFile:
    """The RunFile of a scan (metadata verified, trajectory rebuilt)."""
    ver = verify(p, sc)
    run = ver.run
    try:
        # /outcome is read by this version below, and audit and replay trust what is read:
        # until 2026-12-25 only replay's re-rendering of a complete file checked it (salvage
        # copies bytes and needs no version, so verify does not check it)
        events_version(run)
    except ValueError as exc:
        raise RunFileError(f"{p!r}: {exc}; read it with the edsr-suite that wrote it "
                           f"(package_version {run.get('package_version')!r}), or re-record "
                           "the run") from None
    try:
        extra = {k: json.loads(v) for k, v in ver.extra.items()}
    except ValueError as exc:
        raise RunFileError(f"{p!r} has unreadable {EXTRA_METADATA} metadata: {exc}") from None
    topics = {cid: ch.topic for cid, ch in sc.channels.items()}
    records, outcome, derived = [], None, []
    for m in sc.messages:
        topic = topics.get(m.channel_id)
        if topic == "/replay/record":
            records.append(m)
            continue
        if topic == "/outcome":
            outcome = m
        derived.append((str(topic), m.log_time, m.publish_time, bytes(m.data)))
    meta = {m.name: dict(m.metadata) for m in sc.metadata}
    salvage_meta = meta.get(SALVAGE_METADATA)
    if not records:
        raise RunFileError(f"{p!r} holds no complete sample record ({sc.last_good()}): "
                           "nothing of the run survived; re-run it")
    partial = outcome is None
    if partial and sc.footer and salvage_meta is None and ver.format == FORMAT:
        # the writer ends every run it finishes with /outcome (a stopped one too), and only
        # edsr salvage writes a finished file without it, marked edsr.salvage: a run cut to a
        # prefix and re-sealed (a counterexample made "safe") replayed as reproduced
        raise _altered(p, "it is finished (footer) but ends without the /outcome record and "
                          f"no {SALVAGE_METADATA} record says it was salvaged")
    if partial and not allow_partial:
        raise RunFileError(f"{p!r} holds only part of a run ({sc.last_good()}, no /outcome "
                           "record): it was salvaged from a damaged file; read the prefix "
                           "with `edsr audit --partial` (allow_partial=True in Python; "
                           "`edsr replay` reads it as it is)")
    try:
        traj = _rebuild(ver.scenario, run["controller"], int(run["seed"]), records, outcome)
    except (ValueError, KeyError, TypeError) as exc:
        raise RunFileError(f"{p!r} has inconsistent replay records: {exc}") from None
    if outcome is not None:
        wrong = outcome_mismatch(json.loads(outcome.data), traj)
        if wrong:
            raise _altered(p, f"its /outcome record does not describe its records ({wrong})")
    return RunFile(path=p, trajectory=traj, metadata=run, extra=extra, scenario_toml=ver.toml,
                   complete=not partial, salvage=salvage_meta, format=ver.format,
                   integrity=ver.integrity, derived=tuple(derived))


def outcome_mismatch(o: dict[str, Any], traj: Trajectory) -> str:
    """What of a ``/outcome`` record the rebuilt trajectory contradicts ('' if nothing): the
    end time, the QP counts and the minimum barrier, which the writer takes from the run (the
    counts of grid points and samples are checked while rebuilding)."""
    t_end = float(traj.t[-1])
    expect = {"t_s": t_end, "t_end": t_end, "qp_solves": traj.qp_solves,
              "qp_infeasible": traj.qp_infeasible,
              "min_barrier": num(trajectory_min_barrier(traj.barriers()))}
    if "qp_failures" in o:   # /outcome version 2 (edsr.runfile.layout.EVENTS_VERSION)
        expect["qp_failures"] = traj.qp_failures
    for key, value in expect.items():
        if o.get(key) != value:
            return f"{key} {o.get(key)!r}, the records give {value!r}"
    return ""


def _columns(block: np.ndarray, layout: tuple[tuple[str, tuple[int, ...]], ...]
             ) -> dict[str, np.ndarray]:
    out, c, n = {}, 0, block.shape[0]
    for name, shape in layout:
        w = signal_width(shape)
        out[name] = np.ascontiguousarray(block[:, c:c + w]).reshape(n, *shape)
        c += w
    return out


def _rebuild(scenario: Scenario, controller: str, seed: int, records: list[Message],
             outcome: Message | None) -> Trajectory:
    grids, samples, trig, reasons, status, backup = [], [], [], [], [], []
    n_expected = 0
    for i, m in enumerate(sorted(records, key=lambda r: json.loads(r.data)["k"])):
        r = json.loads(m.data)
        if r["k"] != i or r["n0"] != n_expected:
            raise ValueError(f"record k={r['k']} (n0={r['n0']}) breaks the sequence at "
                             f"k={i} (n0={n_expected})")
        g = unb64(r["grid"], GRID_WIDTH)
        if g.shape[0] != r["rows"]:
            raise ValueError(f"record k={i} declares {r['rows']} rows, holds {g.shape[0]}")
        grids.append(g)
        n_expected += g.shape[0]
        if r["sample"]:
            samples.append(unb64(r["sample"], SAMPLE_WIDTH))
            trig.append(bool(r["triggered"]))
            reasons.append(str(r["reasons"]))
            status.append(str(r["qp_status"]))
            backup.append(str(r.get("qp_backup", "")))   # absent before qp.on_infeasible=backup
    G = np.concatenate(grids) if grids else np.zeros((0, GRID_WIDTH))
    S = np.concatenate(samples) if samples else np.zeros((0, SAMPLE_WIDTH))
    N, K = G.shape[0], S.shape[0]
    if N == 0:
        raise ValueError("no grid rows")
    if outcome is not None:
        o = json.loads(outcome.data)
        if o["grid_points"] != N or o["samples"] != K:
            raise ValueError(f"/outcome counts {o['grid_points']} grid points and "
                             f"{o['samples']} samples, records hold {N} and {K}")
        end = (o["termination"], o["t_complete"], float(o["t_end"]), float(o["wall_s"]))
    else:
        end = (Termination.STOPPED, None, float(G[-1, 0]), math.nan)
    values: dict[str, Any] = dict(zip(RUN_FIELDS, (scenario, controller, seed), strict=True))
    values.update(_columns(G, GRID_SIGNALS))
    values.update(_columns(S, SAMPLE_SIGNALS))
    values.update(zip(SAMPLE_LABELS, (np.array(trig, dtype=bool).reshape(K), tuple(reasons),
                                      tuple(status), tuple(backup)), strict=True))
    values.update(zip(OUTCOME_FIELDS, end, strict=True))
    return Trajectory(**values)
