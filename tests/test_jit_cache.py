"""The numba cache is versioned by the compiled modules' sources (edsr.jit.sources_digest).

Numba keys its cache by the file of the compiled function only: without the digest, an edit of
``edsr/compensator.py`` (eq24, inlined into ``edsr/integrate.py``'s kernel) would leave the
fast kernel running the old machine code, and a planted bug would pass ``edsr gate``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from edsr import jit


def test_digest_follows_compiled_modules_only(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = tmp_path / "edsr"
    shutil.copytree(Path(jit.__file__).parent, pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(jit, "_PACKAGE", pkg)
    before = jit.sources_digest()
    cli = pkg / "cli.py"  # no compiled function: editing it keeps the cache
    cli.write_text(cli.read_text() + "\n# a comment\n")
    assert jit.sources_digest() == before
    comp = pkg / "compensator.py"  # a compiled callee of the fast kernel: recompile all
    assert "return eps / (abs(eps)" in comp.read_text()
    comp.write_text(comp.read_text().replace("return eps / (abs(eps)", "return -eps / (abs(eps)"))
    assert jit.sources_digest() != before


@pytest.mark.skipif(not jit.AVAILABLE, reason="numba not installed")
def test_numba_cache_dir_is_the_digest() -> None:
    import numba

    assert Path(numba.config.CACHE_DIR).name == jit.sources_digest()


def test_digest_follows_modules_that_define_compiled_constants(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """fast_loop's record offsets come from trajectory.SAMPLE_SIGNALS (through edsr.layout):
    numba freezes them into the machine code, so adding a signal there must recompile, though
    neither module compiles anything itself."""
    pkg = tmp_path / "edsr"
    shutil.copytree(Path(jit.__file__).parent, pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(jit, "_PACKAGE", pkg)
    names = {p.relative_to(pkg).as_posix() for p in jit.compiled_sources()}
    assert {"trajectory.py", "layout.py", "qp/problem.py", "fast_loop.py"} <= names
    assert not {"cli.py", "recording.py", "replay_cli.py"} & names
    before = jit.sources_digest()
    traj = pkg / "trajectory.py"
    traj.write_text(traj.read_text().replace('("min_margin", ()),',
                                             '("min_margin", ()), ("foo", (2,)),'))
    assert jit.sources_digest() != before
