"""Recover the intact part of a damaged run file: :func:`salvage`.

Every record before the first damage (a cut, a CRC that fails, broken framing) is copied into a
new, indexed file with CRCs; a chunk is kept only whole and CRC-valid. The metadata is checked
first (:func:`edsr.runfile.reader.verify`): a file whose ``edsr.run`` checksum or
``scenario.toml`` attachment does not check out is refused, so that salvage never turns altered
data into a file that verifies.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from mcap.writer import CompressionType, Writer

from ..errors import OutputPathError, RunFileError
from ..outputs import temporary_beside
from .layout import NS, PROFILE, RUN_METADATA, SALVAGE_METADATA, package_version
from .reader import read_bytes, scan, verify


@dataclass(frozen=True, slots=True, kw_only=True)
class SalvageReport:
    """What :func:`salvage` recovered."""

    source: str
    output: str
    source_complete: bool      # the source already had a valid footer and every CRC held
    messages: int
    messages_by_topic: dict[str, int]
    chunks: int                # complete, CRC-valid chunks recovered
    last_good_t: float | None  # s, log time of the last recovered message
    recovered_bytes: int       # bytes of the source read up to the last complete record
    source_bytes: int
    has_outcome: bool          # the whole run survived (load_run reads it without allow_partial)
    error: str | None          # why reading the source stopped
    written: bool = True       # False: no sample record survived, so no file was written


#: :attr:`SalvageReport.error` of an empty source: McapRecorder creates its ``.tmp`` when it is
#: constructed and writes the first chunk after two samples, so a recording killed in between
#: leaves 0 bytes.
EMPTY = "empty: the recording was killed before its first chunk"


def salvage(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> SalvageReport:
    """Copy every complete record of a (possibly truncated) run file into a valid, indexed one.

    Parameters
    ----------
    src
        A damaged MCAP file, e.g. a ``.mcap.*.tmp`` left by a killed process.
    dst
        Where to write the repaired file (written as ``dst.XXXXXXXX.tmp``, then renamed). It
        carries an extra metadata record ``edsr.salvage`` naming the source and the last good
        timestamp.

    Returns
    -------
    SalvageReport

    Raises
    ------
    RunFileError
        ``src`` is missing or not an MCAP file, its metadata does not check out (altered),
        or ``dst`` cannot be written. An empty ``src`` is no error: the report says
        :data:`EMPTY` and ``written`` False.
    """
    s, d = os.fspath(src), os.fspath(dst)
    if os.path.abspath(s) == os.path.abspath(d):
        raise RunFileError(f"salvage output {d!r} is the input; write to another file (-o)",
                           field="-o")
    if os.path.isfile(s) and os.path.getsize(s) == 0:
        # nothing survived, as for a file cut before its first record (until 2026-12-25 this
        # was "not an MCAP file (bad magic bytes)", exit 2)
        return SalvageReport(
            source=s, output=d, source_complete=False, messages=0, messages_by_topic={},
            chunks=0, last_good_t=None, recovered_bytes=0, source_bytes=0, has_outcome=False,
            error=EMPTY, written=False)
    data = read_bytes(s)
    sc = scan(data)
    if any(m.name == RUN_METADATA for m in sc.metadata):
        verify(s, sc)  # raises on an altered edsr.run record or attachment
    elif sc.messages:  # the metadata comes first: records without it cannot be trusted
        raise RunFileError(
            f"{s!r} holds {len(sc.messages)} complete messages but no {RUN_METADATA} metadata "
            "record (it was altered, or this is not an edsr run file): nothing in it can be "
            "re-run; re-record the run")
    topic_of = {cid: ch.topic for cid, ch in sc.channels.items()}
    last = max((m.log_time for m in sc.messages), default=None)
    if not any(topic_of.get(m.channel_id) == "/replay/record" for m in sc.messages):
        # no run to replay or audit: a file would only be an MCAP that every reader refuses
        # (until 2026-12-24 one of ~600 bytes was written, exit 1)
        return SalvageReport(
            source=s, output=d, source_complete=sc.footer, messages=0, messages_by_topic={},
            chunks=sc.chunks, last_good_t=None if last is None else last / NS,
            recovered_bytes=sc.good_bytes, source_bytes=len(data), has_outcome=False,
            error=sc.error, written=False)
    try:
        fd, tmp = temporary_beside(d)
    except OutputPathError as exc:
        raise RunFileError(f"salvage output {exc}") from None
    except OSError as exc:
        raise RunFileError(f"cannot create {d!r}: {exc.strerror}; give a path in an existing, "
                           "writable directory (-o)") from None
    try:
        stream = os.fdopen(fd, "wb")
        counts: dict[str, int] = {}
        with stream:
            w = Writer(stream, compression=CompressionType.ZSTD, enable_crcs=True,
                       enable_data_crcs=True)
            w.start(profile=sc.header.profile if sc.header else PROFILE,
                    library=sc.header.library if sc.header else f"edsr-suite/{package_version()}")
            for m in sc.metadata:
                if m.name != SALVAGE_METADATA:
                    w.add_metadata(m.name, dict(m.metadata))
            w.add_metadata(SALVAGE_METADATA, {
                "source": os.path.basename(s), "source_complete": str(sc.footer).lower(),
                "last_good_log_time_ns": "" if last is None else str(last),
                "recovered_bytes": str(sc.good_bytes), "source_bytes": str(len(data)),
                "chunks": str(sc.chunks), "error": sc.error or "",
            })
            for a in sc.attachments:
                w.add_attachment(create_time=a.create_time, log_time=a.log_time, name=a.name,
                                 media_type=a.media_type, data=a.data)
            sid = {old: w.register_schema(name=sch.name, encoding=sch.encoding, data=sch.data)
                   for old, sch in sorted(sc.schemas.items())}
            cid = {old: w.register_channel(topic=ch.topic, message_encoding=ch.message_encoding,
                                           schema_id=sid.get(ch.schema_id, 0),
                                           metadata=dict(ch.metadata))
                   for old, ch in sorted(sc.channels.items())}
            for msg in sc.messages:
                if msg.channel_id not in cid:
                    continue
                w.add_message(cid[msg.channel_id], log_time=msg.log_time,
                              publish_time=msg.publish_time, data=msg.data, sequence=msg.sequence)
                topic = sc.channels[msg.channel_id].topic
                counts[topic] = counts.get(topic, 0) + 1
            w.finish()
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, d)
    finally:
        tmp.unlink(missing_ok=True)  # a failed or interrupted salvage leaves no temporary
    return SalvageReport(
        source=s, output=d, source_complete=sc.footer, messages=sum(counts.values()),
        messages_by_topic=counts, chunks=sc.chunks,
        last_good_t=None if last is None else last / NS,
        recovered_bytes=sc.good_bytes, source_bytes=len(data),
        has_outcome=counts.get("/outcome", 0) > 0, error=sc.error)
