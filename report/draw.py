"""The report's figures, as PNG bytes to inline in the page (the report's one matplotlib module).

Every function takes the suite's own objects (a :class:`~edsr.trajectory.Trajectory`, an
:class:`~edsr.properties.UubBound`, an audit report, ...) and returns PNG bytes; nothing here
computes a verdict, it only draws what the suite computed. Figures are at most
:data:`WIDTH_IN` inches wide at :data:`DPI`, so the page's ``max-width: 100%`` images never
need more than the column.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from edsr.barriers import PAIRS, VEHICLE_INDEX, barrier_unit
from edsr.properties import UubBound, compensator_error
from edsr.trajectory import Trajectory, unsafe_intervals

WIDTH_IN = 9.0
DPI = 90
COLORS = {"A": "tab:green", "B": "tab:olive", "H": "goldenrod", "U": "grey"}
#: Colour of each QP status on the events figure; every other status (a true failure:
#: infeasible, max_iter, ...) is red. A ``misreported_*`` verdict (one edsr.qp.checks
#: contradicted) is purple: until 2026-12-25 it was red, drawn as a true infeasible solve.
STATUS_COLORS = {"optimal": "tab:green", "optimal_inaccurate": "tab:olive", "held": "lightgrey",
                 "misreported_infeasible": "tab:purple", "misreported_optimal": "tab:purple"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=DPI)
    _plt().close(fig)
    return buf.getvalue()


def _end(traj: Trajectory) -> str:
    return f"{traj.controller}: {traj.termination} at t = {traj.t_end:.2f} s"


def _symlog_if_huge(ax: Any, values: np.ndarray, limit: float) -> None:
    finite = values[np.isfinite(values)]
    if finite.size and np.abs(finite).max() > limit:
        ax.set_yscale("symlog", linthresh=limit / 10)


# --------------------------------------------------------------------------- the run


def paths(traj: Trajectory) -> bytes:
    """Every vehicle's path in the road plane (eq1 states), with the lane lines of eq3."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.8))
    lw = traj.scenario.road.lane_width_m
    for yline in (-lw / 2, lw / 2, 1.5 * lw):
        ax.axhline(yline, color="k", lw=0.8, ls="--" if yline == lw / 2 else "-")
    for name, k in VEHICLE_INDEX.items():
        x, y = traj.x[:, k, 0], traj.x[:, k, 1]
        ax.plot(x, y, color=COLORS[name], label=name, lw=1.5)
        ax.plot(x[0], y[0], "o", color=COLORS[name], ms=4)
        ax.plot(x[-1], y[-1], ">", color=COLORS[name], ms=6)
    ax.set(xlabel="x [m]", ylabel="y [m]", ylim=(-lw, 2 * lw),
           title=f"paths, o = start, > = end ({_end(traj)})")
    ax.legend(ncol=4, fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return _png(fig)


def states(traj: Trajectory) -> bytes:
    """Lateral position and speed of every vehicle over time, eq2's speed box shaded."""
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(WIDTH_IN, 3.0))
    for name, k in VEHICLE_INDEX.items():
        ax1.plot(traj.t, traj.x[:, k, 1], color=COLORS[name], label=name)
        ax2.plot(traj.t, traj.x[:, k, 3], color=COLORS[name], label=name)
    cav = traj.scenario.cav
    ax2.axhspan(cav.v_min, cav.v_max, color="green", alpha=0.07, label="eq2 box (CAVs)")
    ax1.set(xlabel="t [s]", ylabel="y [m]", title="lateral position")
    ax2.set(xlabel="t [s]", ylabel="v [m/s]", title="speed")
    _symlog_if_huge(ax1, traj.x[:, :, 1], 50.0)
    _symlog_if_huge(ax2, traj.x[:, :, 3], 200.0)
    ax1.legend(ncol=4, fontsize=8)
    ax2.legend(fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    return _png(fig)


def barrier_names(traj: Trajectory) -> list[str]:
    """The barriers in drawing order: eq4's b_ij first, then eq3's lanes and eq2's speeds."""
    bars = traj.barriers()
    pairs = [f"{i}-{j}" for i, j in PAIRS]
    return pairs + [k for k in bars if k not in pairs]


def label(name: str) -> str:
    return f"b_{name}" if "-" in name else name


def unit_words(name: str) -> str:
    """A barrier's unit as a reader's words: ``dimensionless`` (eq4's b_ij), ``m``, ``m/s``."""
    unit = barrier_unit(name)
    return "dimensionless" if unit.startswith("1 ") else unit


def unit_after(name: str) -> str:
    """:func:`unit_words` as it follows a value: ``(dimensionless)``, ``m``, ``m/s``."""
    unit = unit_words(name)
    return f"({unit})" if unit == "dimensionless" else unit


def barriers(traj: Trajectory, *, before: Trajectory | None = None,
             before_minima: Mapping[str, float] | None = None, title: str = "") -> bytes:
    """One panel per barrier over time, the unsafe intervals (b < 0) shaded red.

    Parameters
    ----------
    traj
        The run (drawn solid).
    before
        A second run drawn dashed (the recorded run of a corpus file, for the gate).
    before_minima
        Per-barrier minima of an earlier run, drawn as dotted horizontal lines (the gate's
        baselines store these numbers, not the trajectory).
    title
        Figure title (default: how the run ended).
    """
    plt = _plt()
    names = barrier_names(traj)
    bars = traj.barriers()
    old = before.barriers() if before is not None else {}
    cols = 4
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(WIDTH_IN, 1.7 * rows + 0.5), sharex=True)
    flat = np.atleast_1d(axes).ravel()
    for ax, name in zip(flat, names, strict=False):
        b = bars[name]
        for t0, t1 in unsafe_intervals(traj.t, b):
            ax.axvspan(t0, max(t1, t0 + 1e-3), color="red", alpha=0.25, lw=0)
        ax.axhline(0.0, color="red", lw=0.8)
        if name in old:
            ax.plot(before.t, old[name], color="tab:grey", lw=1.0, ls="--",  # type: ignore[union-attr]
                    label="before")
        if before_minima is not None and label(name) in before_minima:
            ax.axhline(before_minima[label(name)], color="tab:purple", lw=1.0, ls=":",
                       label="min before")
        ax.plot(traj.t, b, color="tab:blue", lw=1.2, label="now" if old or before_minima
                else None)
        lo = float(np.nanmin(b)) if np.isfinite(b).any() else -math.inf
        ax.set_title(f"{label(name)}  min {lo:.3g} {unit_after(name)}", fontsize=8,
                     color="red" if lo < 0 else "black")
        ax.tick_params(labelsize=7)
        _symlog_if_huge(ax, b, 100.0)
        ax.grid(alpha=0.3)
    for ax in flat[len(names):]:
        ax.set_visible(False)
    for ax in flat[-cols:]:
        ax.set_xlabel("t [s]", fontsize=8)
    if old or before_minima is not None:
        flat[0].legend(fontsize=6, loc="best")
    fig.suptitle(title or f"every barrier (eq2-eq4), unsafe intervals shaded ({_end(traj)})",
                 fontsize=10)
    return _png(fig)


def speed_errors(traj: Trajectory, uub: UubBound) -> bytes:
    """The error the UUB is claimed for against the bound +-B_i, checked from t_settle on
    (shaded): eps = v - v_d for the paper's controllers, e_c = v - v_ref with
    ``compensator.error = "reference_model"`` (edsr_repaired's Theorem 1';
    :func:`edsr.properties.claimed_speed_error_uub`)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(WIDTH_IN, 2.8), sharex=True)
    ref_model = traj.scenario.compensator.error == "reference_model"
    err = compensator_error(traj)
    sym, ylabel = ("e_c", "v - v_ref [m/s]") if ref_model else ("eps", "v - v_d [m/s]")
    for i, (ax, name) in enumerate(zip(axes, ("A", "B"), strict=True)):
        eps = err[:, i]
        bound = uub.bound_mps[i]
        ax.axvspan(uub.t_settle_s, max(traj.t[-1], uub.t_settle_s), color="tab:blue",
                   alpha=0.06, label="checked (t >= t_settle)")
        ax.axhline(bound, color="red", ls="--", lw=0.9, label=f"+-B = {bound:.3g} m/s")
        ax.axhline(-bound, color="red", ls="--", lw=0.9)
        ax.axvline(uub.t_settle_s, color="tab:blue", lw=0.8, ls=":")
        ax.plot(traj.t, eps, color=COLORS[name], label=f"{sym}_{name}")
        ax.set(xlabel="t [s]", ylabel=ylabel, title=f"speed error of {name}")
        _symlog_if_huge(ax, eps, 100.0)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    return _png(fig)


def events(traj: Trajectory) -> bytes:
    """Trigger events by reason (eq21) and the status of every QP solve (eq20)."""
    plt = _plt()
    reasons: list[str] = []
    for r in traj.reasons:
        for tok in filter(None, r.split(",")):
            if tok not in reasons:
                reasons.append(tok)
    rows = ["QP status", *reasons]
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.45 * len(rows) + 1.3))
    for j, tok in enumerate(reasons, start=1):
        ts = [t for t, r in zip(traj.sample_t, traj.reasons, strict=True)
              if tok in r.split(",")]
        ax.plot(ts, [j] * len(ts), "|", color="tab:blue", ms=10)
    seen: set[str] = set()
    for t, status, fired in zip(traj.sample_t, traj.qp_status, traj.triggered, strict=True):
        if not fired and status == "held":
            continue
        color = STATUS_COLORS.get(status, "red")
        ax.plot([t], [0], "s", color=color, ms=5,
                label=status if status not in seen else None)
        seen.add(status)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    ax.set_ylim(-0.7, len(rows) - 0.3)
    ax.set(xlabel="t [s]", title=f"trigger events by reason and QP status ({traj.qp_solves} "
                                  f"solves, {traj.qp_failures} unusable)")
    ax.set_xlim(-0.02 * max(traj.t_end, 0.1), traj.t_end * 1.02 + 0.01)
    ax.legend(fontsize=7, loc="upper right", ncol=4)
    ax.grid(alpha=0.3, axis="x")
    return _png(fig)


# --------------------------------------------------------------------------- properties


def margins(names: Sequence[str], values: Sequence[Sequence[float]]) -> bytes:
    """Each property's margin on every generated case (held >= 0, violated < 0).

    A margin of -inf or NaN (a run that diverged: violated, and the worst case) has no place
    on the axis: it is drawn as a red x pinned at the left limit, beyond every finite margin,
    and counted beside it (until 2026-12-25 it was not drawn at all, while the table said
    "4/4 violated, -inf"). A margin of +inf (vacuous) is counted at the right edge.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.45 * len(names) + 1.2))
    arrays = [np.asarray(vals, dtype=float) for vals in values]
    finite = np.concatenate([v[np.isfinite(v)] for v in arrays] or [np.zeros(0)])
    low = min(float(finite.min()) if finite.size else 0.0, 0.0)
    left = low - max(abs(low), 1.0)   # on the violated side of 0, left of every finite margin
    diverged = False
    for j, v in enumerate(arrays):
        jitter = (np.arange(v.size) % 5 - 2) * 0.06
        shown = np.isfinite(v)
        ok = shown & (v >= 0)
        bad = shown & (v < 0)
        lost = np.isneginf(v) | np.isnan(v)
        ax.plot(v[ok], j + jitter[ok], "o", color="tab:green", ms=4, alpha=0.7)
        ax.plot(v[bad], j + jitter[bad], "x", color="red", ms=5)
        if lost.any():
            diverged = True
            ax.plot(np.full(int(lost.sum()), left), j + jitter[lost], "x", color="red", ms=5,
                    clip_on=False)
            ax.annotate(f"{int(lost.sum())} diverged (-inf/nan)", (left, j), xytext=(8, 0),
                        textcoords="offset points", ha="left", va="center", fontsize=7,
                        color="red")
        vac = np.isposinf(v).sum()
        if vac:
            ax.annotate(f"{vac} vacuous (inf)", (1.0, j), xycoords=("axes fraction", "data"),
                        ha="right", va="center", fontsize=7, color="tab:grey")
    ax.axvline(0.0, color="red", lw=0.8)
    ax.set_xscale("symlog", linthresh=0.1)
    if diverged:
        ax.set_xlim(left=left)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set(xlabel="margin (symlog; < 0 = violated, units per property)",
           title="each property's margin on each generated case")
    ax.grid(alpha=0.3, axis="x")
    return _png(fig)


def worst_case(prop: str, traj: Trajectory, uub: UubBound) -> bytes:
    """The signal a property judges, on its worst case."""
    if prop == "speed_error_uub":
        return speed_errors(traj, uub)
    if prop in ("qp_feasibility", "qp_solutions_valid"):
        return events(traj)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 2.6))
    if prop == "trigger_promise":
        w = np.where(np.asarray(traj.scenario.trigger.w) > 0, traj.scenario.trigger.w, 1.0)
        nu = np.where(np.asarray(traj.scenario.trigger.nu) > 0, traj.scenario.trigger.nu, 1.0)
        with np.errstate(all="ignore"):
            ax.plot(traj.t, (np.abs(traj.e) / w).max(axis=1), label="max_j |e_j| / w_j")
            ax.plot(traj.t, (np.abs(traj.e_dot) / nu).max(axis=1),
                    label="max_j |e_dot_j| / nu_j")
        ax.axhline(1.0, color="red", lw=0.8, label="eq18 bound")
        ax.set_yscale("log")
        ax.set(ylabel="ratio to bound")
    elif prop == "compensator_sanity":
        cap = np.exp(np.minimum(traj.rho_hat, 700.0))  # eq24: |gamma_hat| <= exp(rho_hat)
        for i, name in enumerate("AB"):
            ax.plot(traj.t, cap[:, i], color=COLORS[name], label=f"exp(rho_hat_{name})")
            ax.plot(traj.t, np.abs(traj.gamma_hat[:, i]), color=COLORS[name], ls="--",
                    label=f"|gamma_hat_{name}|")
        _symlog_if_huge(ax, cap, 100.0)
        ax.set(ylabel="m/s^2")
    else:  # forward_invariance and anything else: the smallest barrier at each time
        bars = traj.barriers()
        stack = np.vstack([bars[k] for k in bars])
        low = np.nanmin(stack, axis=0)
        which = np.nanargmin(stack, axis=0)
        names = list(bars)
        worst = names[int(which[int(np.nanargmin(low))])]
        for t0, t1 in unsafe_intervals(traj.t, low):
            ax.axvspan(t0, max(t1, t0 + 1e-3), color="red", alpha=0.25, lw=0)
        ax.plot(traj.t, low, label="min over every barrier")
        ax.plot(traj.t, bars[worst], ls="--", lw=0.9, label=f"{label(worst)} (the worst)")
        ax.axhline(0.0, color="red", lw=0.8)
        _symlog_if_huge(ax, low, 100.0)
        ax.set(ylabel=f"barrier [{unit_words(worst)} for {label(worst)}]")
    ax.set(xlabel="t [s]", title=f"{prop} on its worst case ({_end(traj)})")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return _png(fig)


# --------------------------------------------------------------------------- falsification


def campaign(curves: Sequence[Sequence[float]], *, objective: str) -> bytes:
    """Robustness of every simulation, per run, in the order the optimizer spent them."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 3.0))
    for r, vals in enumerate(curves):
        v = np.asarray(vals, dtype=float)
        n = np.arange(1, v.size + 1)
        line = ax.plot(n, v, ".-", lw=0.8, ms=4, label=f"run {r}")[0]
        bad = np.flatnonzero(v < 0)
        if bad.size:
            ax.plot(n[bad[0]], v[bad[0]], "X", color=line.get_color(), ms=9)
    ax.axhline(0.0, color="red", lw=0.8)
    allv = np.concatenate([np.asarray(c, dtype=float) for c in curves] or [np.zeros(0)])
    _symlog_if_huge(ax, allv, 20.0)
    ax.set(xlabel="simulation", ylabel=f"robustness ({objective})",
           title="falsification: robustness against simulations spent (X = counterexample)")
    ax.legend(fontsize=7, ncol=min(len(curves), 5))
    ax.grid(alpha=0.3)
    return _png(fig)


# --------------------------------------------------------------------------- audit


def audit_timeline(groups: Sequence[tuple[str, Sequence[Any]]], t_end: float) -> bytes:
    """Every audited hypothesis, proof condition and conclusion along the run: green while it
    held, red from its first violation on."""
    plt = _plt()
    rows = [(g, c) for g, checks in groups for c in checks]
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 0.3 * len(rows) + 1.3))
    end = max(t_end, 1e-3)
    labels = []
    for j, (group, c) in enumerate(rows):
        y = len(rows) - 1 - j
        t_bad = c.first_violation_t
        green_to = end if t_bad is None else t_bad
        ax.barh(y, green_to, left=0.0, color="tab:green" if not c.vacuous else "lightgrey",
                height=0.6)
        if t_bad is not None:
            ax.barh(y, max(end - t_bad, end * 0.004), left=t_bad, color="red", height=0.6)
            ax.plot([t_bad], [y], "k|", ms=10)
        labels.append(f"{group}: {c.name}")
    ax.set_yticks(range(len(rows)), labels[::-1], fontsize=7)
    ax.set_xlim(0, end * 1.01)
    ax.set(xlabel="t [s]", title="Theorem 1 along the run: green held, red from the first "
                                  "violation, grey vacuous")
    ax.grid(alpha=0.3, axis="x")
    return _png(fig)


# --------------------------------------------------------------------------- gate


def minima(before: Mapping[str, float], after: Mapping[str, float], *, title: str) -> bytes:
    """Each constraint's minimum before (the baseline) and after (now), side by side."""
    plt = _plt()
    names = [k for k in before if k in after]
    fig, ax = plt.subplots(figsize=(WIDTH_IN, 3.0))
    x = np.arange(len(names))
    b = np.array([before[k] for k in names], dtype=float)
    a = np.array([after[k] for k in names], dtype=float)
    ax.bar(x - 0.2, np.where(np.isfinite(b), b, np.nan), 0.4, label="before (baseline)",
           color="tab:grey")
    ax.bar(x + 0.2, np.where(np.isfinite(a), a, np.nan), 0.4, label="after (now)",
           color=["red" if v < 0 else "tab:blue" for v in a])
    ax.axhline(0.0, color="red", lw=0.8)
    ax.set_xticks(x, names, rotation=60, fontsize=7, ha="right")
    _symlog_if_huge(ax, np.concatenate([b, a]), 50.0)
    ax.set(ylabel="min over the run", title=title)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    return _png(fig)
