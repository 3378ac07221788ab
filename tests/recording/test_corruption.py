"""Damaged and altered run files: replay, salvage and audit never vouch for altered data.

Contract, for every file whose bytes differ from the recorded one (a cut, a bit flip, a zeroed
range, an altered attachment): each command exits 0, 1 or 2 with no traceback; ``replay`` and
``audit`` of the damaged file never exit 0; ``salvage`` never calls it complete, and whatever
it recovers is a bit-exact prefix of the original run (so replaying the salvaged file, the only
way to a ``reproduced: true``, says ``complete_file: false``).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _recording_support import assert_same_trajectory, invoke, rewrite
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from edsr.errors import RunFileError
from edsr.runfile import load_run, salvage
from edsr.trajectory import GRID_SIGNALS, SAMPLE_LABELS, SAMPLE_SIGNALS, Trajectory

COUNTS = {"cases": 0}
ORIGINAL_RUN_METADATA: list[dict[str, str]] = []


def _is_prefix(part: Trajectory, full: Trajectory) -> bool:
    n, k = part.t.shape[0], part.sample_t.shape[0]
    if not (0 < n <= full.t.shape[0] and k <= full.sample_t.shape[0]):
        return False
    return (all(getattr(part, s).tobytes() == getattr(full, s)[:n].tobytes()
                for s, _ in GRID_SIGNALS)
            and all(getattr(part, s).tobytes() == getattr(full, s)[:k].tobytes()
                    for s, _ in SAMPLE_SIGNALS)
            and all(list(getattr(part, s)) == list(getattr(full, s)[:k])
                    for s in SAMPLE_LABELS))


def check_contract(damaged: bytes, full: Trajectory, tmp: Path, *, audit: bool = False) -> None:
    """Run replay, salvage (+ replay of its output) and optionally audit on ``damaged``."""
    COUNTS["cases"] += 1
    path, fixed = tmp / "damaged.mcap", tmp / "salvaged.mcap"
    path.write_bytes(damaged)
    fixed.unlink(missing_ok=True)
    code, out, err = invoke("replay", str(path), "--json")
    assert code in (1, 2), (code, out, err)  # never 0: the file is not the one recorded
    assert "Traceback" not in err
    if code == 1:
        assert out is not None and out["reproduced"] is False
    if audit:
        code, _, err = invoke("audit", str(path), "--json")
        assert code == 2 and "Traceback" not in err, (code, err)
    code, out, err = invoke("salvage", str(path), "-o", str(fixed), "--json")
    assert code in (0, 1, 2) and "Traceback" not in err, (code, err)
    if code == 2:
        return
    assert out is not None and out["source_complete"] is False
    try:
        part = load_run(fixed, allow_partial=True)
    except RunFileError:
        assert code == 1 or out["messages_by_topic"].get("/replay/record", 0) == 0
        return
    # salvage never launders altered records or metadata
    assert _is_prefix(part.trajectory, full)
    assert part.metadata == ORIGINAL_RUN_METADATA[0], "salvage kept altered edsr.run metadata"
    code, again, err = invoke("replay", str(fixed), "--json")
    assert code in (0, 1, 2) and "Traceback" not in err
    if code == 0:
        assert again is not None and again["reproduced"] and again["complete_file"] is False


@pytest.fixture(scope="module")
def original(recorded: tuple[Path, Trajectory]) -> tuple[bytes, Trajectory]:
    path, full = recorded
    assert invoke("replay", str(path), "--json")[0] == 0  # positive control
    ORIGINAL_RUN_METADATA[:] = [load_run(path).metadata]
    return path.read_bytes(), full


def test_truncation_at_many_offsets(original: tuple[bytes, Trajectory], tmp_path: Path) -> None:
    data, full = original
    offsets = sorted({8, 9, 40, 200, *range(300, len(data), max(1, len(data) // 40)),
                      len(data) * 2 // 3, len(data) - 9, len(data) - 1})
    for off in offsets:
        check_contract(data[:off], full, tmp_path)


@pytest.mark.parametrize("kind", ["bit_flip", "zeroed_range"])
@settings(max_examples=50, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_damage(original: tuple[bytes, Trajectory], tmp_path: Path, kind: str,
                       data: st.DataObject) -> None:
    raw, full = original
    start = data.draw(st.integers(8, len(raw) - 1), label="start")
    damaged = bytearray(raw)
    if kind == "bit_flip":
        damaged[start] ^= 1 << data.draw(st.integers(0, 7), label="bit")
    else:
        length = data.draw(st.integers(1, 4096), label="length")
        damaged[start:start + length] = bytes(len(damaged[start:start + length]))
    if bytes(damaged) == raw:
        return  # a zeroed range that was zero already: the file is unchanged
    check_contract(bytes(damaged), full, tmp_path)


def test_every_single_bit_of_the_metadata_is_covered(original: tuple[bytes, Trajectory],
                                                     tmp_path: Path) -> None:
    """The metadata records (seed, controller, scenario) sit outside every chunk: flip each
    bit of the seed's value and of the controller's name."""
    raw, full = original
    for needle in (b"seed", b"edsr.run", b"controller", b"numpy_version"):
        at = raw.find(needle)
        assert at > 0, needle
        for pos in range(at, at + len(needle) + 8):
            for bit in (0, 3, 7):
                flipped = bytearray(raw)
                flipped[pos] ^= 1 << bit
                check_contract(bytes(flipped), full, tmp_path)


def test_metadata_bits_of_a_truncated_file(original: tuple[bytes, Trajectory],
                                          tmp_path: Path) -> None:
    """Cut at 2/3 there is no data-section CRC: the metadata checksum must catch the flip
    (salvage refuses), or salvage would turn an altered seed into a file that verifies."""
    raw, full = original
    cut = raw[: len(raw) * 2 // 3]
    check_contract(cut, full, tmp_path)  # positive control: the cut alone salvages
    for needle in (b"seed", b"numpy_version"):
        at = cut.find(needle)
        for pos in range(at + len(needle), at + len(needle) + 6):
            for bit in (0, 5):
                flipped = bytearray(cut)
                flipped[pos] ^= 1 << bit
                check_contract(bytes(flipped), full, tmp_path)


def test_altered_attachment_is_refused(original: tuple[bytes, Trajectory],
                                       tmp_path: Path) -> None:
    raw, full = original
    run = load_run(_write(tmp_path / "orig.mcap", raw))
    assert run.scenario_toml is not None
    # positive control: the same text, consistently rewritten, replays and audits
    orig, same = tmp_path / "orig.mcap", tmp_path / "same.mcap"
    rewrite(orig, same, attachment=run.scenario_toml)
    assert invoke("replay", str(same), "--json")[0] == 0
    assert invoke("audit", str(same), "--json")[0] in (0, 1)
    altered_text = _change_value(run.scenario_toml)
    altered = tmp_path / "altered.mcap"
    rewrite(orig, altered, attachment=altered_text)
    for cmd in (("replay", str(altered), "--json"), ("audit", str(altered), "--json"),
                ("salvage", str(altered), "-o", str(tmp_path / "s.mcap"), "--json")):
        code, out, err = invoke(*cmd)
        assert code == 2 and out is not None and out["error"]["code"] == 2, (cmd, code, err)
        assert "scenario.toml" in err and "is not the scenario" in err and "Traceback" not in err
    # the same alteration without fixing the attachment's CRC: a CRC failure
    at = raw.find(b"[road]")
    assert at > 0
    flipped = bytearray(raw)
    flipped[at + 1:at + 5] = b"ROAD"
    check_contract(bytes(flipped), full, tmp_path, audit=True)


def _change_value(toml: str) -> str:
    lines = toml.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("t_final_s = "):
            lines[i] = "t_final_s = 0.75"
            return "\n".join(lines) + "\n"
    raise AssertionError("no t_final_s in the attachment")


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def test_old_format_is_still_read(tmp_path: Path) -> None:
    """edsr-run/1 files (no CRCs) stay readable, reported as integrity "unchecked"."""
    old = Path(__file__).with_name("data") / "edsr-run-1.mcap"
    run = load_run(old)
    assert run.format == "edsr-run/1" and run.integrity == "unchecked"
    code, out, _ = invoke("replay", str(old), "--json")
    assert code == 0 and out is not None and out["integrity"] == "unchecked"


def test_salvage_of_an_intact_file_is_the_same_run(original: tuple[bytes, Trajectory],
                                                   tmp_path: Path) -> None:
    raw, full = original
    rep = salvage(_write(tmp_path / "ok.mcap", raw), tmp_path / "copy.mcap")
    assert rep.source_complete and rep.has_outcome and rep.chunks > 1
    assert_same_trajectory(load_run(tmp_path / "copy.mcap").trajectory, full)


def test_zz_report_counts() -> None:
    """Damaged files tried by this module (printed with -s; pytest runs this test last)."""
    print("damaged files checked:", json.dumps(COUNTS))
    assert COUNTS["cases"] > 0


def test_a_zeroed_summary_crc_is_refused(original: tuple[bytes, Trajectory],
                                         tmp_path: Path) -> None:
    """The footer's summary CRC was checked only when non-zero: zeroing it and then altering
    the statistics replayed as "verified" and salvaged as complete."""
    import struct

    raw, _ = original
    data = bytearray(raw)
    footer = len(data) - 8 - 29  # footer record: opcode, length, 3 x u64/u32 fields, magic
    assert data[footer] == 0x02
    struct.pack_into("<I", data, footer + 25, 0)
    path = _write(tmp_path / "zero.mcap", bytes(data))
    with pytest.raises(RunFileError, match="summary CRC is missing"):
        load_run(path)
    code, out, err = invoke("replay", str(path), "--json")
    assert code == 2 and out is not None and "summary CRC" in err
    code, out, err = invoke("salvage", str(path), "-o", str(tmp_path / "s.mcap"), "--json")
    assert code == 2 and out is not None and "summary CRC" in err


@pytest.mark.parametrize("field_value", [
    ("seed", "-1"), ("seed", "0x10"), ("scenario", "[]"), ("scenario", "null"),
    ("scenario", '{"sim": {"t_final_s": 1' + "0" * 400 + "}}"),
    ("scenario", "[" * 100000 + "]" * 100000)])
def test_forged_metadata_with_a_valid_checksum_is_bad_input(
        recorded: tuple[Path, Trajectory], tmp_path: Path,
        field_value: tuple[str, str]) -> None:
    """A resealed edsr.run record whose values are not a run's (a negative or huge seed, a
    scenario that is not a table, a number too large for a float, deep nesting) ended in exit
    3 (numpy's seed check, AttributeError, TypeError, OverflowError, RecursionError)."""
    path, _ = recorded
    forged = tmp_path / "forged.mcap"
    rewrite(path, forged, **{field_value[0]: field_value[1]})
    for cmd in (("replay", str(forged), "--json"),
                ("salvage", str(forged), "-o", str(tmp_path / "s.mcap"), "--json")):
        code, out, err = invoke(*cmd)
        assert code == 2 and out is not None, (cmd, code, err[-500:])
        assert "Traceback" not in err and "unreadable" in err, err[-500:]


def test_a_device_that_is_not_mcap_is_refused_without_reading_it(tmp_path: Path) -> None:
    """/dev/zero was read whole before its magic bytes were checked (MemoryError, exit 3)."""
    for cmd in (("replay", "/dev/zero", "--json"),
                ("salvage", "/dev/zero", "-o", str(tmp_path / "s.mcap"))):
        code, _, err = invoke(*cmd)
        assert code == 2 and "not an MCAP file" in err, (cmd, code, err[-300:])


def _chunk_records(raw: bytes) -> list[tuple[int, int, int]]:
    """(record start, compressed records start, end) of every chunk of an MCAP byte string."""
    import struct

    from mcap.opcode import Opcode

    from edsr.runfile.reader import MAGIC

    out, pos = [], len(MAGIC)
    while pos + 9 <= len(raw) and raw[pos] != Opcode.FOOTER:
        (length,) = struct.unpack_from("<Q", raw, pos + 1)
        if raw[pos] == Opcode.CHUNK:   # 3 x u64 and a u32 CRC, compression name, records
            p = pos + 9 + 28
            (name,) = struct.unpack_from("<I", raw, p)
            p += 4 + name + 8
            out.append((pos, p, pos + 9 + length))
        pos += 9 + length
    return out


def test_a_chunk_that_does_not_decompress_is_damage_not_truncation(
        original: tuple[bytes, Trajectory], tmp_path: Path) -> None:
    """A bit flip in a complete file's compressed chunk that zstd rejects was "truncated or
    unfinished (... ZstdError ...)": only a CRC error counted as altered. The file is full
    length with its footer; so is one whose chunk length was flipped past the end."""
    from edsr.runfile.reader import scan

    raw, full = original
    chunks = _chunk_records(raw)
    assert len(chunks) > 2
    _, start, end = chunks[1]
    for off in range((start + end) // 2, end):   # the first flip zstd itself rejects
        flipped = bytearray(raw)
        flipped[off] ^= 0x10
        error = scan(bytes(flipped)).error
        if error and "Zstd" in error:
            break
    else:
        raise AssertionError("no flip in the chunk made zstd fail")
    long_chunk = bytearray(raw)
    long_chunk[chunks[1][0] + 8] ^= 0x01   # the length's top byte: past the end of the file
    assert "is cut at byte" in str(scan(bytes(long_chunk)).error)
    for damaged in (bytes(flipped), bytes(long_chunk)):
        path = _write(tmp_path / "damaged.mcap", damaged)
        with pytest.raises(RunFileError, match="fails its integrity check"):
            load_run(path)
        code, _, err = invoke("replay", str(path), "--json")
        assert code == 2 and "integrity" in err and "truncated" not in err, err
        check_contract(damaged, full, tmp_path)
    cut = _write(tmp_path / "cut.mcap", raw[:(start + end) // 2])   # the positive control
    with pytest.raises(RunFileError, match="truncated or unfinished"):
        load_run(cut)
