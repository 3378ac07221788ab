"""Files written by the commands replace the old one whole or not at all (edsr.outputs)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from edsr.outputs import replaced_atomically, write_text_atomically


def test_a_write_that_fails_midway_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "x.json"
    target.write_text("old\n")
    with pytest.raises(RuntimeError), replaced_atomically(target) as tmp:
        tmp.write_text("half of the new")
        raise RuntimeError("killed mid-write")
    assert target.read_text() == "old\n"
    assert list(tmp_path.iterdir()) == [target]
    write_text_atomically(target, "new\n")
    assert target.read_text() == "new\n" and list(tmp_path.iterdir()) == [target]


def test_a_figure_whose_drawing_fails_midway_leaves_the_old_png(tmp_path: Path,
                                                                monkeypatch: Any) -> None:
    """``edsr figures`` used to ``savefig`` onto the PNG itself: a kill or an error mid-write
    left a truncated file under the final name. Now the old PNG survives whole."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from edsr import figures

    png = tmp_path / "fig.png"
    fig = plt.figure()
    figures._save(fig, png)
    old = png.read_bytes()
    assert old.startswith(b"\x89PNG")

    def broken(self: Any, fname: Any, **kw: Any) -> None:
        Path(fname).write_bytes(b"\x89PNG truncated")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        figures._save(plt.figure(), png)
    assert png.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


def test_temporaries_are_unique_exclusive_and_never_follow_a_link(tmp_path: Path) -> None:
    """The temporary name was PATH.tmp: two commands writing the same PATH wrote one
    temporary, and one renamed the other's half-written file (or died with exit 3); a
    symlink left at PATH.tmp made the write land on the link's target."""
    from edsr.outputs import temporary_beside

    victim = tmp_path / "victim.txt"
    victim.write_text("keep\n")
    target = tmp_path / "run.mcap"
    (tmp_path / "run.mcap.tmp").symlink_to(victim)
    fd1, t1 = temporary_beside(target)
    fd2, t2 = temporary_beside(target)
    os.write(fd1, b"one")
    os.write(fd2, b"two")
    os.close(fd1)
    os.close(fd2)
    assert t1 != t2 and t1.name.startswith("run.mcap.") and t1.name.endswith(".tmp")
    assert t1.read_bytes() == b"one" and t2.read_bytes() == b"two"
    assert victim.read_text() == "keep\n"
    with replaced_atomically(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "new" and victim.read_text() == "keep\n"


@pytest.mark.parametrize("name", ["", ".", "..", "sub/"])
def test_a_path_with_no_file_name_is_bad_input(tmp_path: Path, name: str) -> None:
    """``--mcap ""`` used to write ./.tmp and end in exit 3 (os.replace onto '')."""
    from edsr.errors import OutputPathError
    from edsr.outputs import temporary_beside

    with pytest.raises(OutputPathError, match="file name"):
        temporary_beside(name if name in ("", ".", "..") else str(tmp_path) + "/" + name)
    assert list(tmp_path.iterdir()) == []


#: Placeholders for file names the file system refuses: longer than NAME_MAX, and shorter but
#: too long once the temporary's ``.XXXXXXXX.tmp`` is added (edsr.outputs.temporary_beside).
TOO_LONG, TOO_LONG_FOR_THE_TEMPORARY = "<300 bytes>", "<NAME_MAX - 5 bytes>"
_LONG_NAMED = [(*cmd, name) for cmd in (("simulate", "--mcap"), ("salvage", "any.mcap", "-o"),
                                        ("replay", "any.mcap", "--rerecord"),
                                        ("gate", "--junit"))
               for name in (TOO_LONG, TOO_LONG_FOR_THE_TEMPORARY)]


@pytest.mark.parametrize("args", [
    ("simulate", "--mcap", ""), ("simulate", "--mcap", "no-such-dir/x.mcap"),
    ("salvage", "any.mcap", "-o", ""), ("replay", "any.mcap", "--rerecord", ""),
    ("gate", "--junit", ""), ("simulate", "--mcap", "/dev/null"), *_LONG_NAMED])
def test_an_output_file_that_cannot_be_written_is_bad_input_before_any_work(
        tmp_path: Path, args: tuple[str, ...]) -> None:
    """``--mcap ""`` (and ``-o ""``, ``--rerecord ""``) ran the whole command, then ended in
    exit 3 (os.replace onto '') and left ./.tmp behind; a missing directory was named with
    field null. Now each is exit 2, naming its option, before the run. A name over NAME_MAX
    was exit 3 (ENAMETOOLONG from ``Path.is_dir``), and one that only its temporary made too
    long was exit 2 after the work (``gate --junit`` after every run), until 2026-12-25."""
    import json
    import subprocess
    import sys

    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    value = {TOO_LONG: "a" * 295 + ".mcap",
             TOO_LONG_FOR_THE_TEMPORARY: "a" * (name_max - 10) + ".mcap"}.get(args[-1], args[-1])
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}  # this
    # checkout: from tmp_path, ``-m edsr`` found the installed one (until 2026-12-25)
    proc = subprocess.run([sys.executable, "-m", "edsr", *args[:-1], value, "--json"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 2, proc.stderr
    err = json.loads(proc.stdout)["error"]
    option = args[-2]  # each case ends with the option and its value
    assert err["field"] == option and err["message"].startswith(option), err
    assert "Traceback" not in proc.stderr and list(tmp_path.iterdir()) == []
    assert "simulating" not in proc.stderr   # the gate's progress line: no run was made


def test_an_empty_output_directory_is_bad_input() -> None:
    """``--report ""`` and ``--out ""`` were the current directory (Path("") is ".")."""
    from edsr.errors import OutputPathError
    from edsr.outputs import output_dir

    with pytest.raises(OutputPathError, match="--report '' is empty") as info:
        output_dir("", "--report")
    assert info.value.field == "--report"


@pytest.mark.parametrize("kind", ["directory", "bom"])
def test_a_scenario_or_space_file_that_is_a_directory_or_has_a_bom_says_so(
        tmp_path: Path, kind: str) -> None:
    """A directory was reported as "does not exist"; a BOM as "Invalid statement (at line 1,
    column 1)"."""
    from edsr.errors import InvalidScenario
    from edsr.scenario import load_scenario
    from falsification.errors import InvalidSpace
    from falsification.spaces import load_space_file

    path = tmp_path / "x.toml"
    if kind == "directory":
        path.mkdir()
    else:
        path.write_bytes(b"\xef\xbb\xbfname = 'x'\n")
    needle = "is a directory, not a file" if kind == "directory" else "byte-order mark"
    with pytest.raises(InvalidScenario, match=needle):
        load_scenario(str(path))
    with pytest.raises(InvalidSpace, match=needle):
        load_space_file(path)
