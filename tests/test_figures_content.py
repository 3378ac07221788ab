"""What ``edsr figures`` draws (edsr.figures.write_figures), not only which files it writes.

Every series of figures 2-11 is compared with the run's own arrays, simulated again here with
the same controller and seed; every title must state how its run ended; the snapshots must be
taken at the times the module's docstring gives. Before these tests only the schema, the file
names and the atomic writes were checked: gamma_B drawn as gamma_A, the baseline's figures drawn
from the EDSR run, a seed off by one or every snapshot at t0 all passed (helper 68's plants).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from edsr import figures
from edsr.barriers import PAIRS, VEHICLE_INDEX
from edsr.errors import FigureError
from edsr.scenario import Scenario, load_scenario
from edsr.simulator import simulate
from edsr.trajectory import Trajectory

#: Short (0.5 s) but not degenerate: an attack on both CAVs (gamma_A != gamma_B), a random HDV
#: (the seed matters) and the two controllers' runs differ.
OVERRIDES = ("sim.t_final_s=0.5", "attack.kind=sinusoid", "hdv.policy=literal",
             "hdv.disturbance_hold=sample")
SEED = 3


def _scenario() -> Scenario:
    return load_scenario("safe").with_overrides(OVERRIDES)


def _draw(tmp_path: Path, monkeypatch: Any, scenario: Scenario, *, seed: int = SEED,
          runs: dict[str, Trajectory] | None = None) -> tuple[dict[str, Any], list[tuple]]:
    """Run write_figures, keeping each figure (file name -> Figure) and each simulate call.
    ``runs``: controller -> the trajectory simulate returns instead of simulating."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drawn: dict[str, Any] = {}
    calls: list[tuple] = []

    def keep(fig: Any, path: Path) -> None:
        fig.tight_layout()
        drawn[path.name] = fig

    def recording_simulate(sc: Scenario, controller: str, **kw: Any) -> Trajectory:
        calls.append((sc, controller, kw))
        if runs is not None:
            return runs[controller]
        return simulate(sc, controller, **kw)

    monkeypatch.setattr(figures, "_save", keep)
    monkeypatch.setattr(figures, "simulate", recording_simulate)
    paths = figures.write_figures(scenario, tmp_path, seed=seed)
    assert [p.name for p in paths] == list(figures.FIGURE_FILES) == list(drawn)
    monkeypatch.undo()
    for fig in drawn.values():
        fig.canvas.draw()  # the layout as saved; figures are closed by the caller
    plt.close("all")
    return drawn, calls


def _title(fig: Any) -> str:
    return str(fig.get_suptitle() or fig.axes[0].get_title())


def _lines(ax: Any) -> dict[str, Any]:
    return {ln.get_label(): ln for ln in ax.get_lines() if not ln.get_label().startswith("_")}


def _same(line: Any, t: np.ndarray, y: np.ndarray) -> None:
    np.testing.assert_array_equal(line.get_xdata(), t)
    np.testing.assert_array_equal(line.get_ydata(), y)


@pytest.fixture(scope="module")
def runs() -> dict[str, Trajectory]:
    sc = _scenario()
    out = {c: simulate(sc, c, seed=SEED) for c in ("edsr", "baseline")}
    # the plants below are caught only if the two runs and the two CAVs differ
    assert not np.array_equal(out["edsr"].x, out["baseline"].x)
    assert not np.array_equal(simulate(sc, "edsr", seed=SEED + 1).x, out["edsr"].x)
    assert not np.array_equal(out["edsr"].gamma[:, 0], out["edsr"].gamma[:, 1])
    return out


def test_write_figures_simulates_both_controllers_with_the_given_seed(
        tmp_path: Path, monkeypatch: Any, runs: dict[str, Trajectory]) -> None:
    _, calls = _draw(tmp_path, monkeypatch, _scenario())
    assert sorted((c, kw.get("seed")) for _, c, kw in calls) == [("baseline", SEED),
                                                                 ("edsr", SEED)]


def test_every_series_is_the_runs_own_array_and_every_title_its_outcome(
        tmp_path: Path, monkeypatch: Any, runs: dict[str, Trajectory]) -> None:
    drawn, _ = _draw(tmp_path, monkeypatch, _scenario())
    for name, fig in drawn.items():
        run = runs["edsr" if "_edsr_" in name else "baseline"]
        title = _title(fig)
        assert f"{run.controller}: {run.termination.value}" in title, (name, title)
        assert f"t={run.t_end:.2f} s" in title, (name, title)
        t = run.t
        if name.endswith("_attack.png"):
            lines = _lines(fig.axes[0])
            _same(lines[r"$\gamma_A$"], t, run.gamma[:, 0])
            _same(lines[r"$\gamma_B$"], t, run.gamma[:, 1])
        elif name.endswith("_speed_error.png"):
            lines = _lines(fig.axes[0])
            _same(lines[r"$\varepsilon_A$"], t, run.eps[:, 0])
            _same(lines[r"$\varepsilon_B$"], t, run.eps[:, 1])
        elif name.endswith("_lateral_speed.png"):
            lateral, speed = _lines(fig.axes[0]), _lines(fig.axes[1])
            for veh, k in VEHICLE_INDEX.items():
                _same(lateral[veh], t, run.x[:, k, 1])
                _same(speed[veh], t, run.x[:, k, 3])
        elif name.endswith("_barriers.png"):
            bars = run.barriers()
            lines = _lines(fig.axes[0])
            for i, j in PAIRS:
                _same(lines[f"$b_{{{i},{j}}}$"], t, bars[f"{i}-{j}"])
            lo = min(float(bars[f"{i}-{j}"].min()) for i, j in PAIRS)
            assert f"min {lo:.3g}" in fig.axes[0].get_title(), (name, lo)
        else:
            assert name.endswith("_snapshots.png"), name


def _snapshot_rows(run: Trajectory, name: str) -> list[int]:
    """The grid rows the docstring promises: fig 2 at t0 and t_f, fig 8 at 1.50 s and 3.69 s
    or the last time reached."""
    times = (0.0, run.t[-1]) if "_edsr_" in name else (1.50, 3.69)
    return [int(np.argmin(np.abs(run.t - min(s, run.t[-1])))) for s in times]


def test_snapshots_show_the_promised_times_positions_and_speed_scaled_ellipses(
        tmp_path: Path, monkeypatch: Any, runs: dict[str, Trajectory]) -> None:
    drawn, _ = _draw(tmp_path, monkeypatch, _scenario())
    sc = _scenario()
    for name in ("fig02_edsr_snapshots.png", "fig08_baseline_snapshots.png"):
        run = runs["edsr" if "_edsr_" in name else "baseline"]
        rows = _snapshot_rows(run, name)
        assert rows[-1] == len(run.t) - 1  # this short run: the last time reached, not t0
        for ax, n in zip(drawn[name].axes, rows, strict=True):
            x = run.x[n]
            assert ax.get_title().startswith(f"t = {run.t[n]:.2f} s"), (name, ax.get_title())
            corners = sorted(p.get_xy() for p in ax.patches)
            assert corners == sorted((x[k, 0] - 2.4, x[k, 1] - 0.9)
                                     for k in VEHICLE_INDEX.values()), name
            ellipses = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 200]
            assert len(ellipses) == 2, name
            for ln, veh in zip(ellipses, ("A", "B"), strict=True):
                k = VEHICLE_INDEX[veh]
                xs, ys = np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())
                np.testing.assert_allclose([xs.max() - x[k, 0], ys.max() - x[k, 1]],
                                           [sc.cav.ellipse_a[k] * x[k, 3],
                                            sc.cav.ellipse_b[k] * x[k, 3]], rtol=1e-3)


def test_a_diverging_run_is_drawn_on_symlog_axes(tmp_path: Path, monkeypatch: Any,
                                                 runs: dict[str, Trajectory]) -> None:
    """_symlog_if_huge: a B that flies off (y and v ~ 1e4) must not flatten the rest."""
    huge = {}
    for c, run in runs.items():
        x = run.x.copy()
        x[-1, VEHICLE_INDEX["B"], 1] = 1e4
        x[-1, VEHICLE_INDEX["B"], 3] = 1e4
        huge[c] = dataclasses.replace(run, x=x)
    drawn, _ = _draw(tmp_path, monkeypatch, _scenario(), runs=huge)
    for who in ("edsr", "baseline"):
        n = "04" if who == "edsr" else "09"
        lateral = drawn[f"fig{n}_{who}_lateral_speed.png"]
        assert [ax.get_yscale() for ax in lateral.axes] == ["symlog", "symlog"]
        n = "06" if who == "edsr" else "10"
        assert drawn[f"fig{n}_{who}_speed_error.png"].axes[0].get_yscale() == "symlog"
    # and the unmodified runs stay linear
    drawn, _ = _draw(tmp_path, monkeypatch, _scenario())
    assert drawn["fig04_edsr_lateral_speed.png"].axes[0].get_yscale() == "linear"


def test_an_error_of_ours_while_drawing_is_not_turned_into_a_figure_error(
        tmp_path: Path, monkeypatch: Any) -> None:
    """``drawable`` turns matplotlib's refusal of a run's values into FigureError (exit 2); a
    ValueError raised by our own code is a bug and stays one (exit 3)."""
    def buggy(traj: Trajectory, path: Path) -> None:
        raise ValueError("a bug of ours")

    monkeypatch.setattr(figures, "_attack", buggy)
    with pytest.raises(ValueError, match="a bug of ours") as err:
        figures.write_figures(_scenario(), tmp_path, seed=SEED)
    assert not isinstance(err.value, FigureError)


def _barrier_title(monkeypatch: Any, traj: Trajectory) -> str:
    kept: list[Any] = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: kept.append(fig))
    figures._barriers(traj, Path("unused.png"))
    title = kept[0].axes[0].get_title()
    figures._plt().close(kept[0])
    return str(title)


def test_the_barrier_title_names_a_violated_constraint(monkeypatch: Any,
                                                       runs: dict[str, Trajectory]) -> None:
    """Figures 5 and 11 were titled "safety constraints, min 0.558" on the paper_drivable
    baseline run whose v_min_B reached -3.09: the minimum was over the six eq4 pairs only.
    The title now says it is the eq4 minimum and names the worst of every constraint."""
    run = runs["baseline"]
    x = run.x.copy()
    x[-5, VEHICLE_INDEX["B"], 3] = run.scenario.cav.v_min - 3.09
    bad = dataclasses.replace(run, x=x)
    bars = bad.barriers()
    assert min(float(bars[f"{i}-{j}"].min()) for i, j in PAIRS) > 0  # the pairs look safe
    title = _barrier_title(monkeypatch, bad)
    assert "eq4 barriers b_ij: min " in title, title
    assert "all eq2-eq4: v_min_B = -3.09 < 0" in title, title
    safe_title = _barrier_title(monkeypatch, run)
    assert "< 0" not in safe_title and "all eq2-eq4: min " in safe_title, safe_title


def test_the_barrier_title_of_a_nan_constraint_says_it_is_not_safe(
        monkeypatch: Any, runs: dict[str, Trajectory]) -> None:
    run = runs["edsr"]
    x = run.x.copy()
    x[-1, VEHICLE_INDEX["A"], 1] = np.nan
    title = _barrier_title(monkeypatch, dataclasses.replace(run, x=x))
    assert "= nan" in title and "not >= 0" in title, title


def test_the_snapshots_are_asked_for_the_docstrings_times(tmp_path: Path, monkeypatch: Any,
                                                          runs: dict[str, Trajectory]) -> None:
    """A 0.5 s run reaches neither 1.50 s nor 3.69 s, so the drawn fig 8 cannot tell them
    apart: the times asked of _snapshots are checked here instead."""
    asked: dict[str, tuple[str, tuple[float, float]]] = {}

    def record(traj: Trajectory, times: tuple[float, float], path: Path) -> None:
        asked[path.name] = (traj.controller, tuple(times))

    monkeypatch.setattr(figures, "_snapshots", record)
    figures.write_figures(_scenario(), tmp_path, seed=SEED)
    assert asked == {"fig02_edsr_snapshots.png": ("edsr", (0.0, runs["edsr"].t[-1])),
                     "fig08_baseline_snapshots.png": ("baseline", (1.50, 3.69))}
