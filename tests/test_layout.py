"""The kernels' flat layouts (edsr.layout) and their derivation from the signal declaration.

The fast kernel's per-sample record (``fast_loop.REC``) and grid signals (``integrate.SIG``)
are derived from ``edsr.trajectory``'s ``SAMPLE_SIGNALS`` / ``GRID_SIGNALS``; a signal added
there gets a column without an edit of the kernel. What no derivation can add is the code that
writes the column: :func:`test_the_fast_kernel_writes_every_declared_column` fills the buffers
with a sentinel and fails when any declared column of a reached sample or grid point is left
unwritten (planted: a sample signal ``("foo", (2,))`` added to the declaration, ``Trajectory``
and ``build`` only fails it, naming ``foo``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import edsr
from edsr import fast_loop, integrate
from edsr.layout import Layout
from edsr.scenario import load_scenario
from edsr.simulator import simulate
from edsr.trajectory import GRID_SIGNALS, SAMPLE_LABELS, SAMPLE_SIGNALS, signal_width

SENTINEL = -7.25e77


def test_layout_derives_offsets_widths_and_size() -> None:
    lay = Layout("a", ("b", 3), ("c", (2, 2)), ("d", ()))
    assert (lay.a, lay.b, lay.c, lay.d, lay.size) == (0, 1, 4, 8, 9)
    assert [lay.width(n) for n in lay.names] == [1, 3, 4, 1]
    assert lay.slice("c") == slice(4, 8) and lay.shape("c") == (2, 2) and lay.shape("d") == ()
    assert lay.extend(("e", 2)).e == 9 and lay.extend("e").size == 10
    assert Layout.of((("x", (2,)), ("y", ()), ("z", (3,))), without=("y",)).z == 2


@pytest.mark.parametrize("fields", [(("a", 1), ("a", 2)), (("a", 0),), (("_a", 1),),
                                    (("a b", 1),)])
def test_layout_rejects_duplicate_private_bad_names_and_empty_fields(
        fields: tuple[tuple[str, int], ...]) -> None:
    with pytest.raises(ValueError):
        Layout(*fields)


def test_layout_rejects_unknown_names() -> None:
    with pytest.raises(AttributeError, match="no field 'q'"):
        _ = Layout("a").q
    with pytest.raises(ValueError, match="not declared"):
        Layout.of((("x", ()),), without=("q",))


def test_record_and_signal_layouts_follow_the_declaration() -> None:
    """Every declared signal the kernel keeps is a column of the width its shape says, in the
    declaration's order; the rest is named (UNRECORDED) and the kernel's own extension is the
    labels' codes and v_ref."""
    rec, sig = fast_loop.REC, integrate.SIG
    kept = [(n, s) for n, s in SAMPLE_SIGNALS if n not in fast_loop.UNRECORDED]
    assert rec.names == (*(n for n, _ in kept), *SAMPLE_LABELS, "v_ref")
    assert all(rec.width(n) == signal_width(s) for n, s in kept)
    grid = [(n, s) for n, s in GRID_SIGNALS if n not in integrate.UNRECORDED]
    assert sig.names == tuple(n for n, _ in grid) == integrate.SIGNALS
    assert all(sig.width(n) == signal_width(s) for n, s in grid)
    assert integrate.STATE.size == integrate.N_Y
    assert set(fast_loop.LABEL_DECODERS) == set(SAMPLE_LABELS)
    # the module constants the kernels index by are the layouts' offsets
    assert (fast_loop.R_XIH, fast_loop.R_MARGIN, fast_loop.N_REC) == (rec.xi_h, rec.min_margin,
                                                                      rec.size)
    assert (integrate.S_EDOT, integrate.N_SIG) == (sig.e_dot, sig.size)


def unwritten_columns(overrides: list[str], controller: str,
                      monkeypatch: pytest.MonkeyPatch) -> dict[str, list[str]]:
    """Record / grid-signal fields that the fast kernel left at the sentinel somewhere."""
    original = fast_loop.new_buffers
    kept: dict[str, Any] = {}

    def spy(n_samples: int, inner_steps: int) -> tuple[np.ndarray, ...]:
        rec, grid, sig = original(n_samples, inner_steps)
        for a in (rec, grid, sig):
            a[:, :] = SENTINEL
        rec[:, fast_loop.R_STATUS] = fast_loop.HELD   # written only where a QP is solved
        kept.update(rec=rec, sig=sig)
        return rec, grid, sig

    monkeypatch.setattr(fast_loop, "new_buffers", spy)
    traj = simulate(load_scenario("paper", overrides), controller, seed=2)
    rec, sig = kept["rec"][:traj.steps], kept["sig"][:traj.t.shape[0]]
    return {
        "record": [n for n in fast_loop.REC.names if (rec[:, fast_loop.REC.slice(n)] == SENTINEL)
                   .any()],
        "signals": [n for n in integrate.SIG.names
                    if (sig[:, integrate.SIG.slice(n)] == SENTINEL).any()],
    }


@pytest.mark.parametrize(("controller", "overrides"), [
    ("edsr", ["sim.t_final_s=1.0"]),
    ("baseline", ["sim.t_final_s=1.0", "trigger.mode=every_sample",
                  "compensator.evaluation=hold"]),
    ("edsr", ["sim.t_final_s=1.0", "qp.backend=quadprog", "qp.on_infeasible=brake"]),
    ("edsr", ["sim.t_final_s=1.0", "qp.on_infeasible=backup"]),
    ("edsr", ["sim.t_final_s=1.0", "qp.backend=quadprog", "qp.on_infeasible=backup"]),
])
def test_the_fast_kernel_writes_every_declared_column(
        controller: str, overrides: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    assert unwritten_columns(overrides, controller, monkeypatch) == {"record": [],
                                                                     "signals": []}


def test_the_sentinel_check_sees_an_unwritten_column(monkeypatch: pytest.MonkeyPatch) -> None:
    """Negative control: a kernel that skips a column (here: the record's min_margin and the
    grid's gamma_hat reset to the sentinel after the run) is reported by name."""
    original = fast_loop._finish

    def skipping(sc: Any, lp: Any, *args: Any) -> Any:
        lp.rec[:, fast_loop.R_MARGIN] = SENTINEL
        lp.sig[:, integrate.S_GHAT] = SENTINEL
        return original(sc, lp, *args)

    monkeypatch.setattr(fast_loop, "_finish", skipping)
    got = unwritten_columns(["sim.t_final_s=0.3"], "edsr", monkeypatch)
    assert got == {"record": ["min_margin"], "signals": ["gamma_hat"]}


RAW_INDEX = re.compile(r"\b(?:prm|iprm|pprm|piprm|f|j|mem|rec|rec_row|held|y)\[\s*-?\d")


def test_no_raw_index_into_a_laid_out_buffer() -> None:
    """Offsets into the state, parameter, memory, record and held arrays are names, not
    numbers, in both kernels and eq19's bounds."""
    pkg = Path(edsr.__file__).parent
    hits = [f"{name}:{no}: {line.strip()}"
            for name in ("fast_loop.py", "integrate.py", "simulator.py", "eq19_bounds.py")
            for no, line in enumerate((pkg / name).read_text().splitlines(), 1)
            if RAW_INDEX.search(line)]
    assert hits == []
    # negative control: the pattern sees the kind of read the issue found
    assert RAW_INDEX.search("use_held = piprm[3] == 1")
    assert not RAW_INDEX.search("use_held = piprm[I_HOLD_COMP] == 1")
    assert RAW_INDEX.search("ea = y[3] - vd") and not RAW_INDEX.search("ea = y[Y_V_A] - vd")
