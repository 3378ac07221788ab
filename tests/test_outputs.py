"""Files written by the commands replace the old one whole or not at all (edsr.outputs)."""

from __future__ import annotations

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
