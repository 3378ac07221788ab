"""The paper's figures 2-11 for EDSR and the baseline, as PNG (the one module using matplotlib).

EDSR: fig 2 (snapshots at t0 and t_f), 3 (attack), 4 (lateral position and speed),
5 (barriers b_ij), 6 (speed errors). Baseline: fig 7 (attack), 8 (snapshots at 1.50 s and
3.69 s, or the last time reached), 9 (lateral position and speed), 10 (speed errors),
11 (barriers). Each title states how the run ended, so a short run is never mistaken for the
paper's. Figures 5 and 11 draw the six eq4 barriers b_ij; their title gives the minimum of those
and the worst of every eq2-eq4 constraint by name (``v_min_B = -3.09 < 0``), which the b_ij
curves alone do not show.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from .barriers import PAIRS, VEHICLE_INDEX
from .errors import FigureError
from .outputs import replaced_atomically
from .scenario import Scenario
from .simulator import simulate
from .trajectory import Trajectory

COLORS = {"A": "tab:green", "B": "tab:olive", "H": "gold", "U": "grey"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@contextmanager
def drawable(what: str) -> Iterator[None]:
    """Turn matplotlib's refusal of a run's values (``Axis limits cannot be NaN or Inf``,
    ``arange: cannot compute length``: a road or position near 1e308, which the scenario's
    checks allow) into FigureError naming ``what``, exit 2; an error raised elsewhere is left
    alone (a bug stays exit 3)."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # matplotlib's own overflow noise
            yield
    except (ValueError, OverflowError) as exc:
        frames = traceback.extract_tb(exc.__traceback__)
        if not any("/matplotlib/" in f.filename.replace("\\", "/") for f in frames):
            raise
        raise FigureError(f"{what} cannot be drawn: matplotlib refused the run's values "
                          f"({exc}); values near the float limit (a position, "
                          "road.lane_width_m ~ 1e308) cannot be plotted; give physical "
                          "values") from None


def _save(fig: Any, path: Path) -> None:
    fig.tight_layout()
    try:
        with replaced_atomically(path) as tmp:  # a kill mid-write leaves no truncated PNG
            fig.savefig(tmp, dpi=120, format="png")
    finally:
        _plt().close(fig)


def _symlog_if_huge(ax: Any, values: np.ndarray, limit: float) -> None:
    """A diverging run would flatten the interesting part of the plot: switch to symlog."""
    if np.nanmax(np.abs(values)) > limit:
        ax.set_yscale("symlog", linthresh=limit / 10)
        ax.set_ylabel(ax.get_ylabel() + " (symlog)")


def _outcome(traj: Trajectory) -> str:
    return f"{traj.controller}: {traj.termination} at t={traj.t_end:.2f} s"


def _attack(traj: Trajectory, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(traj.t, traj.gamma[:, 0], label=r"$\gamma_A$")
    ax.plot(traj.t, traj.gamma[:, 1], label=r"$\gamma_B$")
    ax.set(xlabel="t [s]", ylabel=r"attack [m/s$^2$]", title=f"EU-FDI attack ({_outcome(traj)})")
    ax.legend()
    ax.grid(alpha=0.3)
    _save(fig, path)


def _lateral_speed(traj: Trajectory, path: Path) -> None:
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for name, k in VEHICLE_INDEX.items():
        ax1.plot(traj.t, traj.x[:, k, 1], label=name, color=COLORS[name])
        ax2.plot(traj.t, traj.x[:, k, 3], label=name, color=COLORS[name])
    sc = traj.scenario
    ax1.axhline(sc.road.lane_width_m, ls=":", color="k", lw=0.8)
    ax2.axhspan(sc.cav.v_min, sc.cav.v_max, color="green", alpha=0.06, label="eq2 range")
    ax1.set(ylabel="y [m]", title=f"lateral position and speed ({_outcome(traj)})")
    ax2.set(xlabel="t [s]", ylabel="v [m/s]")
    _symlog_if_huge(ax1, traj.x[:, :, 1], 50.0)
    _symlog_if_huge(ax2, traj.x[:, :, 3], 200.0)
    ax1.legend(ncol=4, fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    _save(fig, path)


def _worst_constraint(bars: dict[str, np.ndarray]) -> str:
    """The worst of every barrier of eq2-eq4 (the eq4 pairs, lanes and speeds), named: the
    plotted b_ij alone can look safe while ``v_min_B`` is negative. A NaN is not >= 0."""
    mins = {name: float(v.min()) for name, v in bars.items()}  # NaN if any value is
    nan = [name for name, m in mins.items() if np.isnan(m)]
    if nan:
        return f"{nan[0]} = nan, not >= 0"
    name = min(mins, key=mins.__getitem__)
    if mins[name] < 0:
        return f"{name} = {mins[name]:.3g} < 0"
    return f"min {name} = {mins[name]:.3g} >= 0"


def _barriers(traj: Trajectory, path: Path) -> None:
    plt = _plt()
    bars = traj.barriers()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for i, j in PAIRS:
        ax.plot(traj.t, bars[f"{i}-{j}"], label=f"$b_{{{i},{j}}}$")
    ax.axhline(0.0, color="r", lw=0.8)
    lo = float(np.min([bars[f"{i}-{j}"].min() for i, j in PAIRS]))  # NaN if any is
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set(xlabel="t [s]", ylabel="b (symlog)")
    ax.set_title(f"eq4 barriers b_ij: min {lo:.3g}; all eq2-eq4: {_worst_constraint(bars)}\n"
                 f"({_outcome(traj)})", fontsize=10)
    ax.legend(ncol=3, fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)


def _speed_error(traj: Trajectory, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(traj.t, traj.eps[:, 0], label=r"$\varepsilon_A$", color=COLORS["A"])
    ax.plot(traj.t, traj.eps[:, 1], label=r"$\varepsilon_B$", color=COLORS["B"])
    ax.set(xlabel="t [s]", ylabel=r"$v - v_d$ [m/s]",
           title=f"speed tracking error ({_outcome(traj)})")
    _symlog_if_huge(ax, traj.eps, 100.0)
    ax.legend()
    ax.grid(alpha=0.3)
    _save(fig, path)


def _snapshots(traj: Trajectory, times: tuple[float, float], path: Path) -> None:
    plt = _plt()
    sc = traj.scenario
    fig, axes = plt.subplots(2, 1, figsize=(8, 4.5))
    for ax, t_req in zip(axes, times, strict=True):
        n = int(np.argmin(np.abs(traj.t - min(t_req, traj.t[-1]))))
        x = traj.x[n]
        lw = sc.road.lane_width_m
        for yline in (-lw / 2, lw / 2, 1.5 * lw):
            ax.axhline(yline, color="k", lw=0.8, ls="-" if yline != lw / 2 else "--")
        for name, k in VEHICLE_INDEX.items():
            ax.add_patch(plt.Rectangle((x[k, 0] - 2.4, x[k, 1] - 0.9), 4.8, 1.8,
                                       angle=np.degrees(x[k, 2]), rotation_point="center",
                                       color=COLORS[name], alpha=0.9))
            ax.annotate(name, (x[k, 0], x[k, 1]), ha="center", va="center", fontsize=8)
        for name in ("A", "B"):
            k = VEHICLE_INDEX[name]
            th = np.linspace(0, 2 * np.pi, 200)
            a = sc.cav.ellipse_a[k] * x[k, 3]
            b = sc.cav.ellipse_b[k] * x[k, 3]
            ax.plot(x[k, 0] + a * np.cos(th), x[k, 1] + b * np.sin(th), color=COLORS[name],
                    lw=1)
        cav_x = x[:2, 0]
        xlim = (cav_x.min() - 40, cav_x.max() + 40)
        off = [f"{name} at ({x[k, 0]:.0f}, {x[k, 1]:.0f}) m" for name, k in VEHICLE_INDEX.items()
               if not (xlim[0] <= x[k, 0] <= xlim[1] and -lw <= x[k, 1] <= 2 * lw)]
        note = f"; off-screen: {', '.join(off)}" if off else ""
        ax.set(xlim=xlim, ylim=(-lw, 2 * lw), ylabel="y [m]",
               title=f"t = {traj.t[n]:.2f} s{note}")
    axes[-1].set_xlabel("x [m]")
    fig.suptitle(f"snapshots with eq4 ellipses ({_outcome(traj)})", fontsize=10)
    _save(fig, path)


#: Figures 2-11: each file and how it is drawn from (EDSR's run, the baseline's run, path).
_PLAN: tuple[tuple[str, Callable[[Trajectory, Trajectory, Path], None]], ...] = (
    ("fig02_edsr_snapshots.png", lambda e, b, p: _snapshots(e, (0.0, e.t[-1]), p)),
    ("fig03_edsr_attack.png", lambda e, b, p: _attack(e, p)),
    ("fig04_edsr_lateral_speed.png", lambda e, b, p: _lateral_speed(e, p)),
    ("fig05_edsr_barriers.png", lambda e, b, p: _barriers(e, p)),
    ("fig06_edsr_speed_error.png", lambda e, b, p: _speed_error(e, p)),
    ("fig07_baseline_attack.png", lambda e, b, p: _attack(b, p)),
    ("fig08_baseline_snapshots.png", lambda e, b, p: _snapshots(b, (1.50, 3.69), p)),
    ("fig09_baseline_lateral_speed.png", lambda e, b, p: _lateral_speed(b, p)),
    ("fig10_baseline_speed_error.png", lambda e, b, p: _speed_error(b, p)),
    ("fig11_baseline_barriers.png", lambda e, b, p: _barriers(b, p)),
)
#: The files :func:`write_figures` writes, in order (checked before the runs by ``edsr figures``).
FIGURE_FILES = tuple(name for name, _ in _PLAN)


def write_figures(scenario: Scenario, out_dir: str | Path, *, seed: int = 0) -> list[Path]:
    """Simulate both controllers on ``scenario`` and write figures 2-11; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    edsr = simulate(scenario, "edsr", seed=seed)
    base = simulate(scenario, "baseline", seed=seed)
    paths = []
    for name, draw in _PLAN:
        path = out / name
        with drawable(name):
            draw(edsr, base, path)
        paths.append(path)
    return paths
