"""The promises a controller makes, as plain functions of a :class:`~edsr.trajectory.Trajectory`.

Each function checks one claim of the paper along one run and returns a
:class:`PropertyResult`, the :class:`edsr.verdict.Verdict` of the run (held, a signed margin,
the first violation time, whether it held only vacuously, a one-line detail).
They are shared by the property tests (``property_tests/``), the falsifier, the audit and the
CI gate, so they take only the trajectory and keyword options, never raise on a numerically
broken run (a NaN or an overflow is a violation, reported as data) and import nothing beyond
``edsr`` and numpy.

=======================  ==========================================================  =========
property                 claim                                                       paper
=======================  ==========================================================  =========
forward_invariance       every b_ij, lane and speed bound >= 0 on the grid           eq2-4
speed_error_uub          |eps_i| <= B_i for t >= t_settle (:func:`run_uub_bound`)    eq22, Th1
trigger_promise          |e| <= w and |e_dot| <= nu between events                   eq18, eq21
trigger_fires            an event at every sample where eq21's conditions hold       eq21
compensator_sanity       rho_hat non-decreasing, |gamma_hat| <= exp(rho_hat), finite eq24-25
qp_solutions_valid       a usable solve satisfies its own rows and input box         eq19-20
qp_feasibility           every solve at an event is usable (Theorem 1's hypothesis)  Th1
=======================  ==========================================================  =========

``trigger_fires`` is a hypothesis of the audit, not in :data:`PROPERTIES` (the gate sees a
skipped event through the run's numbers). Variants that hold where a whole property does not
(docs/FINDINGS.md): any property of the run :func:`truncated` at a time,
:func:`safe_until_infeasible` and :func:`uub_while_feasible` (up to the first unusable QP), and
``trigger_promise(traj, t_from_s=...)``.

Example
-------
>>> from edsr.scenario import load_scenario
>>> from edsr.simulator import simulate
>>> traj = simulate(load_scenario("paper", ["sim.t_final_s=0.1", "hdv.policy=constant"]),
...                 "edsr")
>>> r = forward_invariance(traj)
>>> r.held, r.first_violation_t
(True, None)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .numerics import EXP_MAX
from .run_margins import safety_margin
from .scenario import Scenario
from .trajectory import GRID_SIGNALS, SAMPLE_LABELS, SAMPLE_SIGNALS, Termination, Trajectory
from .verdict import Verdict

#: qp_status values of a solve whose solution the controller applied (QpStatus.usable; until
#: 2026-12-25 only "optimal", so an applied optimal_inaccurate solution was never checked).
OPTIMAL_STATUSES = ("optimal", "optimal_inaccurate")


@dataclass(frozen=True, slots=True, kw_only=True)
class PropertyResult(Verdict):
    """The verdict of one property on one run: an :class:`edsr.verdict.Verdict` whose
    ``margin`` is always a number.

    Attributes
    ----------
    name
        The property's name (a key of :data:`PROPERTIES`).
    held
        True when the claim holds on the whole run.
    margin
        Signed margin: >= 0 when held, < 0 when violated, ``inf`` when vacuous. The unit
        is the property's own (see each function); compare margins of one property only.
    first_violation_t
        Earliest time (s) at which the claim fails, or None.
    vacuous
        True when the claim holds only because there was nothing to check (the detail then
        starts with ``vacuous:``).
    detail
        One line for a human: which constraint or component, and by how much.
    """

    margin: float


def _run_note(traj: Trajectory) -> str:
    return f"run {traj.termination} at t_end={traj.t_end:.3f}s"


# --------------------------------------------------------------------------- safety (eq2-eq4)


def forward_invariance(traj: Trajectory, *, names: tuple[str, ...] | None = None,
                       tol: float = 0.0) -> PropertyResult:
    """Forward invariance of the safe set: every barrier b >= -tol at every grid point.

    The barriers are eq4's b_ij for the six ordered pairs, eq3's lane bounds and eq2's speed
    bounds of A and B (:func:`edsr.barriers.all_barriers`), evaluated on the integration grid,
    so a violation between two samples counts. Forward invariance is a claim about runs that
    start in the safe set; a run that starts outside it passes vacuously (margin ``inf``). A
    run that diverged or whose state became non-finite violates it (margin -inf, at the
    violation time on the grid if any, else at the end of the run): never safe.

    Parameters
    ----------
    traj
        The run.
    names
        Restrict to these barrier names (default: all).
    tol
        Allowed undershoot (same units as each barrier).

    Returns
    -------
    PropertyResult
        ``margin`` is :func:`edsr.run_margins.safety_margin` (mixed units: b_ij is
        dimensionless, lanes in m, speeds in m/s; only its sign is comparable across rows).
    """
    with np.errstate(all="ignore"):
        bars = traj.barriers()
        keys = tuple(bars) if names is None else names
        start = {k: float(bars[k][0]) for k in keys}
        if any(not (v >= 0) for v in start.values()) and not traj.diverged:
            # the barrier that is below 0 or NaN (+inf, a pair far apart, is not the culprit)
            bad = min(start, key=lambda k: -math.inf if math.isnan(start[k]) else start[k])
            return PropertyResult(name="forward_invariance", held=True, margin=math.inf,
                                  first_violation_t=None, vacuous=True,
                                  detail=f"vacuous: initial state outside the safe set "
                                         f"({bad}={start[bad]:.4g} at t=0)")
        margin = safety_margin(traj, names=keys)
        # NaN (a diverged state) compares false: it is a violation, not a pass
        below = {k: np.flatnonzero(~(bars[k] >= -tol)) for k in keys}
    if not math.isfinite(margin) and margin != math.inf:
        margin = -math.inf
    broken = {k: float(traj.t[v[0]]) for k, v in below.items() if v.size}
    mins = {k: float(np.nanmin(bars[k])) if np.isfinite(bars[k]).any() else -math.inf
            for k in keys}
    worst = min(mins, key=lambda k: mins[k])
    if traj.diverged and not broken:
        return PropertyResult(name="forward_invariance", held=False, margin=-math.inf,
                              first_violation_t=float(traj.t_end),
                              detail=f"the run diverged at t={traj.t_end:.3f}s, so it is never "
                                     f"safe (docs/MODEL_CHOICES.md, divergence); min barrier "
                                     f"before it {worst}={mins[worst]:.4g}; {_run_note(traj)}")
    if not broken:
        return PropertyResult(name="forward_invariance", held=True, margin=max(margin, 0.0),
                              first_violation_t=None,
                              detail=f"min barrier {worst}={mins[worst]:.4g}; {_run_note(traj)}")
    first = min(broken, key=lambda k: broken[k])
    return PropertyResult(name="forward_invariance", held=False, margin=min(margin, -tol),
                          first_violation_t=broken[first],
                          detail=f"{first} < 0 first at t={broken[first]:.3f}s; worst "
                                 f"{worst}={mins[worst]:.4g}; violated: "
                                 f"{', '.join(sorted(broken))}; {_run_note(traj)}")


# --------------------------------------------------------------------------- UUB (eq22, Th. 1)


@dataclass(frozen=True, slots=True, kw_only=True)
class UubBound:
    """The ultimate bound on |eps_i| and the settling time after which it is checked.

    Attributes
    ----------
    bound_mps
        (B_A, B_B): the engineering ultimate bound, m/s.
    mismatch_mps
        (A, B): the sampling-mismatch allowance in B_i, m/s: the declared s_i[3] for a
        parameter-only bound, min(s_i[3], the run's drift) for a run's
        (:func:`run_uub_bound`); 0 for the envelope gain's proved bound.
    necessary_mps
        (kappa_bar / alpha_A, kappa_bar / alpha_B): no smaller ultimate bound can hold against
        every attack of Assumption 1 (see :func:`uub_bound`).
    t_settle_s
        Time after which |eps_i| <= B_i is required.
    rationale
        How the numbers were obtained (printed in reports).
    """

    bound_mps: tuple[float, float]
    mismatch_mps: tuple[float, float]
    necessary_mps: tuple[float, float]
    t_settle_s: float
    rationale: str


def envelope_margin(scenario: Scenario) -> tuple[float, float] | None:
    """The margins m_i of the envelope gain, or None when the compensator is not one.

    The compensator dominates Assumption 1's envelope from t0 when it is fed e_c = v - v_ref
    (``compensator.error = "reference_model"``, so e_c(t0) = 0), eq25 drifts at least at
    kappa_bar (``compensator.rho_drift``), eq24 has a boundary layer and exp(rho0_i) =
    (1 + m_i) eta_bar with m_i > 0: then exp(rho_hat_i(t)) >= (1 + m_i) |gamma_i(t)| for every
    attack of Assumption 1 (claim ``repaired_envelope_dominance``).
    """
    att, comp = scenario.attack, scenario.compensator
    if comp.error != "reference_model":
        return None
    if min(comp.boundary_layer) <= 0 or min(comp.rho_drift) < att.kappa_bar:
        return None
    # exp(rho0) / eta_bar in logs: rho0 = 800 overflowed math.exp (exit 3 in the audit)
    margin = tuple(math.inf if att.eta_bar <= 0 or r - math.log(att.eta_bar) > EXP_MAX
                   else math.exp(r - math.log(att.eta_bar)) - 1.0 for r in comp.rho0)
    if min(margin) <= 0:
        return None
    return (margin[0], margin[1])


def declared_speed_mismatch(scenario: Scenario) -> tuple[float, float]:
    """(s_A[3], s_B[3]), m/s: the speed drift of CAV i since the last event that eq21 lets
    through, |v_i(t) - v_i(t_k)| < s_i[3] at every sample without an event. The cap of the
    mismatch allowance of :func:`uub_bound`."""
    tr = scenario.trigger
    return (float(tr.s_A[3]), float(tr.s_B[3]))


def realised_speed_mismatch(traj: Trajectory) -> tuple[float, float]:
    """The sampling mismatch the run had: sup over the grid of |v_i(t) - v_i(t_k)|, (A, B), m/s.

    t_k is the last event (a ``triggered`` sample: the QP was solved and eq21's reference
    state reset) strictly before t, so the value at an event sample, the end of the interval
    it closes (v is continuous; the event only resets eq21's reference), counts against the
    previous event; the run's first row is its own reference (a run with no recorded event
    drifts from v(t0)). A non-finite speed gives inf (the run diverged: no realised bound).
    Computed from the recorded grid and events only, so both kernels and a run file loaded
    with :func:`edsr.recording.load_run` give it alike.
    """
    v = traj.x[:, :2, 3]
    n_rows = v.shape[0]
    if n_rows == 0:
        return (0.0, 0.0)
    m = traj.scenario.sim.inner_steps
    rows = np.flatnonzero(traj.triggered) * m
    rows = rows[rows < n_rows]
    last = np.searchsorted(rows, np.arange(n_rows), side="left") - 1
    ref = (np.where((last >= 0)[:, None], v[rows[np.maximum(last, 0)]], v[0]) if rows.size
           else v[0])
    with np.errstate(invalid="ignore"):
        drift = np.abs(v - ref)
    drift = np.where(np.isfinite(drift), drift, np.inf)
    worst = drift.max(axis=0)
    return (float(worst[0]), float(worst[1]))


def speed_resolution(scenario: Scenario, *, speed_mps: float = 0.0) -> float:
    """The rounding of a speed the run integrates, m/s: one unit roundoff of the largest
    speed the run has (``speed_mps``, the run's largest finite |v| of A and B, given by
    :func:`run_uub_bound`) or starts from and aims at (v_d, A's and B's initial speed) per
    grid point, the worst case of the roundings that the grid's additions accumulate. The
    floor of the ultimate bound (:func:`uub_bound`): no smaller one is met in floating point.

    A declared limit such as ``cav.v_max`` is not a speed the run integrates and does not
    count (until 2026-12-25 it did: ``cav.v_max = 1e13`` made the floor 8.9 m/s on the
    paper's 4 s and hid a 7.8 m/s excess over B = 1.27 m/s)."""
    sim, cav, veh = scenario.sim, scenario.cav, scenario.vehicles
    scale = max(cav.v_desired_mps, abs(veh.A[3]), abs(veh.B[3]), speed_mps)
    return (sim.n_samples * sim.inner_steps + 1) * float(np.finfo(float).eps) * scale


def _run_speed(traj: Trajectory) -> float:
    """The largest finite |v| of A and B on the run's grid, m/s (0 for an empty run)."""
    v = np.abs(traj.x[:, :2, 3])
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else 0.0


def run_uub_bound(traj: Trajectory, *, signal: str) -> UubBound:
    """:func:`uub_bound` of the run's scenario with the mismatch the run realised
    (:func:`realised_speed_mismatch`): the bound every verdict uses (:func:`speed_error_uub`,
    the audit, the gate, the report's figures)."""
    return uub_bound(traj.scenario, signal=signal,
                     realised_mismatch=realised_speed_mismatch(traj),
                     run_speed_mps=_run_speed(traj))


def uub_bound(scenario: Scenario, *, signal: str,
              realised_mismatch: tuple[float, float] | None = None,
              run_speed_mps: float = 0.0) -> UubBound:
    """Ultimate bound and settling time of the speed error, from the scenario's parameters.

    ``signal`` is the error bounded (as :func:`speed_error_uub`'s): ``"eps"`` (v - v_d,
    Theorem 1's conclusion) or ``"compensator"`` (the error eq24 is fed). The envelope
    gain's proved bound (below) is of e_c = v - v_ref, which starts at 0; it is never given to
    eps, which starts at v(t0) - v_d (until 2026-12-24 it was, whenever a scenario had the
    repair's compensator options, and an EDSR run whose eps converged from -5 m/s was a
    "theorem counterexample" at t = 0).

    What the paper's argument gives. Theorem 1's proof bounds
    ``V' = 2 eps (u^s - gamma_hat + gamma)`` with the CLF row of eq16,
    ``2 eps u^s <= -c3 eps^2 + delta``, which only yields ``|eps| <= sqrt(delta(t)/c3)``
    pointwise, with delta the QP's own slack (not bounded a priori: the QP raises it whenever
    a CBF row forces braking); it then argues that exp(rho_hat) eventually dominates
    |gamma| outside Upsilon_i = {|eps| <= kappa_i} with a t_1 that depends on the attack's
    realisation. No finite, parameter-only bound follows, so we use an engineering bound.

    A necessary level. By eq25, rho_hat_i' = alpha_i |eps_i|. Take the constant-sign attack
    gamma_i = eta_bar exp(kappa_bar t) (allowed by Assumption 1). If |eps_i| <= E for all
    t >= t_1, then exp(rho_hat_i) grows no faster than exp(alpha_i E t), while u^s is boxed
    by eq2; for E < kappa_bar / alpha_i the attack outgrows the compensation and the net
    acceleration diverges, contradicting |eps_i| <= E. So no ultimate bound below
    ``kappa_bar / alpha_i`` can hold for every admissible attack; in steady state the *mean*
    of |eps_i| must equal kappa_bar / alpha_i (measured: 0.50 m/s for the paper's values
    under that attack, with peaks near 1.0). This matches the paper's Upsilon_i radius if its
    kappa_i is read as kappa_bar / alpha_i.

    The engineering bound. The error chatters between ~0 and a peak; a triangular profile
    with mean kappa_bar / alpha_i peaks at twice the mean. We add the sampling mismatch of
    the event-driven implementation: u^s is computed at the event t_k from eps_i(t_k) and held,
    so the CLF row of eq16 holds at t only up to eps_i(t) - eps_i(t_k) = v_i(t) - v_i(t_k),
    which eq21 keeps below s_i[3] (its state condition, :func:`declared_speed_mismatch`). The
    allowance is that mismatch as the run realised it, capped by the declaration:

        m_i = min(s_i[3], sup_t |v_i(t) - v_i(t_k)|)   (``realised_mismatch``)
        B_i = 2 kappa_bar / alpha_i + m_i                (declared: 2 * 0.5 / 1 + 1 = 2 m/s)

    Without ``realised_mismatch`` (a caller with parameters only) m_i = s_i[3]; every verdict
    passes the run's value (:func:`run_uub_bound`). Until 2026-12-25 the allowance was the
    HDV speed-estimation tolerance w_v = ``trigger.w[3]`` (eq18a), which bounds x_H - xbar_H,
    not the CAV's speed, and is not an input of a run whose events the 1 cm position boxes
    decide: w_v = 7.5 instead of 1 made a bit-identical ``theorem_counterexample`` run
    ``consistent`` (docs/AUDIT.md). A declaration can now add at most what the run drifted.

    (With the envelope gain and eq24's boundary layer of the repair, :func:`envelope_margin`,
    the bound is proved instead: B_i = max(eps_bl_i, 1) / m_i, t_settle = 0.)

    Either B_i is at least :func:`speed_resolution`, the rounding of the speeds the run
    integrates (~1e-10 m/s on the paper's 15 s; a declared limit such as v_max is no such
    speed): the errors are differences of ~30 m/s speeds, so a bound below it (B = 1.5 / m_i
    with eta_bar = 1e-20, m_i ~ 1e21) cannot be met in floating point, and a run whose error is
    0 in exact arithmetic (9.9e-14 m/s after 0.3 s) was a ``theorem_counterexample`` until
    2026-12-25. Every bound of the paper's and the repair's scenarios is far above it, so none
    of them moved.

    The settling time allows each CAV to reach v_d from its initial speed at the input bound
    and the compensator to catch up with the largest net disturbance eta_bar + max|u| at the
    rate alpha_i B'_i, B'_i = 2 kappa_bar / alpha_i + r_i with r_i the run's mismatch
    uncapped (``realised_mismatch``; s_i[3] without it), so that B'_i = B_i whenever the run
    kept within its declaration and no declared value moves the window:

        t_settle = max_i [ |eps_i(0)| / u_dir + ln(eta_bar + max(|u_min|, u_max)) / (alpha_i B'_i) ]

    with u_dir = u_max for eps_i(0) < 0 and |u_min| otherwise (paper, declared: 5/3.3 +
    ln 12/2 = 2.76 s). A smaller mismatch gives a smaller B and a later t_settle (the
    compensator's guaranteed rate alpha_i B'_i is lower).

    Parameters
    ----------
    scenario
        The run's scenario.
    signal
        ``"eps"`` or ``"compensator"`` (above).
    realised_mismatch
        (A, B) m/s, >= 0 (inf allowed): the run's :func:`realised_speed_mismatch`; default
        the declared s_i[3].
    run_speed_mps
        The run's largest finite |v| of A and B, m/s (:func:`run_uub_bound` gives it): a
        scale of :func:`speed_resolution`, the floor of B_i; default 0 (the scenario's
        initial and desired speeds only).

    Returns
    -------
    UubBound
    """
    if signal not in ("eps", "compensator"):
        raise ValueError(f"signal must be 'eps' or 'compensator', got signal={signal!r}")
    if realised_mismatch is not None and (
            len(realised_mismatch) != 2 or not all(r >= 0 for r in realised_mismatch)):
        raise ValueError(f"realised_mismatch must be two numbers >= 0 (m/s, CAVs A and B), "
                         f"got realised_mismatch={realised_mismatch!r}")
    att, cav, comp = scenario.attack, scenario.cav, scenario.compensator
    floor = speed_resolution(scenario, speed_mps=run_speed_mps)
    margin = envelope_margin(scenario) if signal == "compensator" else None
    if margin is not None:
        layer = tuple(max(max(b, 1.0) / m, floor)
                      for b, m in zip(comp.boundary_layer, margin, strict=True))
        return UubBound(bound_mps=(layer[0], layer[1]), mismatch_mps=(0.0, 0.0),
                        necessary_mps=(0.0, 0.0),
                        t_settle_s=0.0,
                        rationale="envelope gain with eq24's boundary layer: exp(rho_hat) >= "
                                  "(1 + m_i)|gamma| from t0 and B_i = max(eps_bl_i, 1) / m_i "
                                  "is forward invariant from e_c(t0) = 0, so t_settle = 0 "
                                  "(edsr.properties.uub_bound, docs/REPAIR.md)")
    declared = declared_speed_mismatch(scenario)
    realised = declared if realised_mismatch is None else tuple(
        float(r) for r in realised_mismatch)
    mismatch = tuple(min(d, r) for d, r in zip(declared, realised, strict=True))
    u_abs = max(abs(cav.u_min), abs(cav.u_max))
    necessary = tuple(att.kappa_bar / a for a in comp.alpha)
    bound = tuple(max(2.0 * n + m, floor) for n, m in zip(necessary, mismatch, strict=True))
    t_settle = 0.0
    for i, v0 in enumerate((scenario.vehicles.A[3], scenario.vehicles.B[3])):
        eps0 = v0 - cav.v_desired_mps
        u_dir = cav.u_max if eps0 < 0 else abs(cav.u_min)
        reach = abs(eps0) / u_dir if u_dir > 0 else math.inf
        # the catch-up rate with the run's mismatch uncapped: no declaration moves the window
        # (a lower s_i[3] would otherwise delay it past an early excursion on the same run)
        catch = (math.log(max(att.eta_bar + u_abs, 1.0))
                 / (comp.alpha[i] * (2.0 * necessary[i] + realised[i])))
        t_settle = max(t_settle, reach + catch)
    source = ("declared s_i[3]" if realised_mismatch is None
              else "min(s_i[3], the run's drift since the last event)")
    return UubBound(bound_mps=(bound[0], bound[1]), mismatch_mps=(mismatch[0], mismatch[1]),
                    necessary_mps=(necessary[0], necessary[1]), t_settle_s=t_settle,
                    rationale=f"B_i = 2 kappa_bar/alpha_i + m_i, m_i = {source} = "
                              f"{[round(m, 4) for m in mismatch]} m/s; t_settle = reach v_d "
                              "at the input bound + ln(eta_bar + max|u|)/(alpha_i B'_i), "
                              "B'_i with the mismatch uncapped (edsr.properties.uub_bound)")


def compensator_error(traj: Trajectory) -> np.ndarray:
    """The error eq24 and eq25 were fed on the grid, (N, 2): eps = v - v_d (eq22), or, with
    ``compensator.error = "reference_model"``, v - v_ref with v_ref(t0) = v(t0) and
    v_ref' = u^s (the input of each sample), rebuilt from the recorded u^s."""
    sc = traj.scenario
    if sc.compensator.error != "reference_model" or traj.steps == 0:
        return traj.eps
    ts = sc.sim.ts_s
    k = np.minimum((np.arange(traj.t.shape[0]) // sc.sim.inner_steps), traj.steps - 1)
    v0 = traj.x[0, :2, 3]
    steps = traj.u_s * (sc.sim.inner_steps * sc.sim.inner_dt_s)
    v_ref_k = v0 + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)[:-1]], axis=0)
    tau = (traj.t - k * ts)[:, None]
    return traj.x[:, :2, 3] - (v_ref_k[k] + traj.u_s[k] * tau)


def speed_error_uub(traj: Trajectory, *, bound_mps: tuple[float, float] | None = None,
                    t_settle_s: float | None = None, signal: str = "eps") -> PropertyResult:
    """UUB of the speed error: |eps_i(t)| <= B_i for every grid t >= t_settle, i in {A, B}.

    Parameters
    ----------
    traj
        The run.
    bound_mps, t_settle_s
        Override the defaults of :func:`run_uub_bound` (derived from the scenario and the
        run's realised sampling mismatch).
    signal
        ``"eps"`` (v - v_d, eq22, Theorem 1's conclusion) or ``"compensator"``: the error
        eq24 is fed (:func:`compensator_error`; v - v_ref for ``edsr_repaired``, whose
        Theorem 1' bounds that error, docs/REPAIR.md).

    Returns
    -------
    PropertyResult
        ``margin`` = min_i (B_i - max_{t >= t_settle} |eps_i|) in m/s; ``inf`` (vacuous) when
        the run ended before t_settle or B is not finite, or when a held ``eps`` bound is at
        least max(v_max - v_d, v_d - v_min) for both CAVs, which every run inside eq2's speed
        box meets.
    """
    ub = run_uub_bound(traj, signal=signal)   # which refuses an unknown signal
    bound = ub.bound_mps if bound_mps is None else bound_mps
    t_settle = ub.t_settle_s if t_settle_s is None else t_settle_s
    mask = traj.t >= t_settle
    if not mask.any():
        return PropertyResult(name="speed_error_uub", held=True, margin=math.inf,
                              first_violation_t=None, vacuous=True,
                              detail=f"vacuous: {_run_note(traj)} before t_settle="
                                     f"{t_settle:.3f}s")
    if not all(math.isfinite(b) for b in bound):  # e.g. alpha = 1e-309: B = 2 kappa_bar/alpha
        return PropertyResult(name="speed_error_uub", held=True, margin=math.inf,
                              first_violation_t=None, vacuous=True,
                              detail=f"vacuous: the bound B={[float(b) for b in bound]} m/s "
                                     f"is not finite, so nothing bounds the error; "
                                     f"{_run_note(traj)}")
    err = traj.eps if signal == "eps" else compensator_error(traj)
    # the details name the signal they bound: the compensator is fed eps itself unless it
    # runs on the reference model's e_c (a plain EDSR run's "compensator" signal is eps)
    label = ("e_c" if signal == "compensator"
             and traj.scenario.compensator.error == "reference_model" else "eps")
    with np.errstate(all="ignore"):
        eps = np.abs(err[mask])
        eps = np.where(np.isfinite(eps), eps, np.inf)
        excess = eps - np.asarray(bound)
        worst = excess.max(axis=0)
    i = int(np.argmax(worst))
    margin = float(-worst[i])
    # the part of B the run's sampling mismatch contributed (realised, capped by s_i[3])
    allowance = ("" if bound_mps is not None or ub.necessary_mps == (0.0, 0.0) else
                 f" (mismatch allowance {[round(m, 3) for m in ub.mismatch_mps]} m/s)")
    cav = traj.scenario.cav
    box = max(cav.v_max - cav.v_desired_mps, cav.v_desired_mps - cav.v_min)
    speed_error = signal == "eps" or traj.scenario.compensator.error != "reference_model"
    if margin >= 0 and speed_error and all(b >= box for b in bound):
        # e.g. compensator.alpha = 1e-300: B = 1e300 m/s, which every run inside eq2's speed
        # box meets; it held "consistent" until 2026-12-24 (a probe by helper 33)
        return PropertyResult(name="speed_error_uub", held=True, margin=math.inf,
                              first_violation_t=None, vacuous=True,
                              detail=f"vacuous: the bound B={[float(b) for b in bound]} m/s is "
                                     f"at least {box:.4g} m/s, the largest |eps| inside eq2's "
                                     f"speed box [{cav.v_min:g}, {cav.v_max:g}] m/s with v_d = "
                                     f"{cav.v_desired_mps:g}, so only a run that leaves it "
                                     f"could fail it (forward invariance checks that); "
                                     f"{_run_note(traj)}")
    if margin >= 0:
        return PropertyResult(name="speed_error_uub", held=True, margin=margin,
                              first_violation_t=None,
                              detail=f"max |{label}| after {t_settle:.2f}s = "
                                     f"{eps.max(axis=0).round(3).tolist()} <= "
                                     f"{[round(b, 3) for b in bound]}{allowance}; "
                                     f"{_run_note(traj)}")
    tm = traj.t[mask]
    n = int(np.flatnonzero((excess > 0).any(axis=1))[0])
    return PropertyResult(name="speed_error_uub", held=False, margin=margin,
                          first_violation_t=float(tm[n]),
                          detail=f"|{label}_{'AB'[i]}| reaches {float(eps[:, i].max()):.4g} m/s > "
                                 f"B={bound[i]:.3g}{allowance} (first excess at "
                                 f"t={float(tm[n]):.3f}s, t_settle={t_settle:.2f}s); "
                                 f"{_run_note(traj)}")


# --------------------------------------------------------------------------- trigger (eq18, eq21)


def trigger_promise(traj: Trajectory, *, include_event_samples: bool = False,
                    rtol: float = 0.0, t_from_s: float = 0.0) -> PropertyResult:
    """Between events, |e_j| <= w_j and |e_dot_j| <= nu_j (eq18), which eq21 is meant to ensure.

    Checked on every integration grid point (which includes the value right after each reset
    and the value one step before each sample), at the pre-reset value ``e_pre`` of every
    sample and at ``e_dot_pre`` of every sample at which no event fired (if the bounds are
    exceeded there, the trigger should have fired). ``e_pre`` at an event sample is e's left
    limit at t_k (e is continuous; only the reset moves it), the end of the interval between
    the events, which the grid does not hold (its last point there is one step earlier): until
    2026-12-24 it was left out, and an e of 1.01 w_v just before each event passed at 0.99.
    ``e_dot_pre`` at an event sample also contains the jump of the HDV's new input at t_k,
    which lasts no time before the reset: ``include_event_samples=True`` counts it too (the
    strictest reading).

    Parameters
    ----------
    traj
        The run.
    include_event_samples
        Also require the bounds at the pre-reset values of event samples.
    rtol
        Relative slack: the bound checked is (1 + rtol) w_j, (1 + rtol) nu_j.
    t_from_s
        Check only grid points and samples at t >= t_from_s (e.g. one sample after t0, past
        the paper's initialisation, F4).

    Returns
    -------
    PropertyResult
        ``margin`` = min over components and times of 1 - |e_j| / w_j and 1 - |e_dot_j| / nu_j
        (dimensionless: -0.5 means 50 % over the bound).
    """
    sc = traj.scenario.trigger
    w = np.asarray(sc.w, dtype=float) * (1.0 + rtol)
    nu = np.asarray(sc.nu, dtype=float) * (1.0 + rtol)
    labels = ("x", "y", "theta", "v")

    def ratio(e: np.ndarray, bound: np.ndarray) -> np.ndarray:
        """1 - |e_j| / bound_j; a bound of 0 promises e_j = 0 exactly (1 where it is, -inf
        where not: a zero bound divided by 1 instead made the check |e_j| <= 1)."""
        a = np.abs(e)
        return np.where(bound > 0, 1.0 - a / np.where(bound > 0, bound, 1.0),
                        np.where(a == 0, 1.0, -np.inf))

    checks: list[tuple[str, np.ndarray, np.ndarray]] = []  # (where, times, ratios (n, 8))
    with np.errstate(all="ignore"):
        on = traj.t >= t_from_s
        grid = np.concatenate([ratio(traj.e[on], w), ratio(traj.e_dot[on], nu)], axis=1)
        if on.any():
            checks.append(("between samples", traj.t[on], grid))
        sel = traj.sample_t >= t_from_s
        if sel.any():  # e_dot_pre of an event sample only when include_event_samples
            dot = ratio(traj.e_dot_pre[sel], nu)
            if not include_event_samples:
                dot[traj.triggered[sel]] = 1.0
            pre = np.concatenate([ratio(traj.e_pre[sel], w), dot], axis=1)
            checks.append(("at a sample", traj.sample_t[sel], pre))
    best: tuple[float, float, str, int] | None = None  # (margin, t, where, component)
    first_t: float | None = None
    for where, times, ratios in checks:
        ratios = np.where(np.isfinite(ratios), ratios, -np.inf)
        flat = int(np.argmin(ratios))
        n, j = divmod(flat, ratios.shape[1])
        m = float(ratios[n, j])
        if best is None or m < best[0]:
            best = (m, float(times[n]), where, j)
        bad = np.flatnonzero((ratios < 0).any(axis=1))
        if bad.size:
            t_bad = float(times[bad[0]])
            first_t = t_bad if first_t is None else min(first_t, t_bad)
    if best is None:
        return PropertyResult(name="trigger_promise", held=True, margin=math.inf,
                              first_violation_t=None, vacuous=True,
                              detail=f"vacuous: nothing at t >= {t_from_s:g}s; {_run_note(traj)}")
    m, t_m, where, j = best
    name = ("e_" if j < 4 else "e_dot_") + labels[j % 4]
    bound = (w if j < 4 else nu)[j % 4]
    events = int(np.count_nonzero(traj.triggered))
    text = (f"worst {name} at t={t_m:.3f}s ({where}): {1.0 - m:.3g} x its bound "
            f"{bound:.3g}; {events} events in {traj.steps} samples; {_run_note(traj)}")
    if m >= 0:
        return PropertyResult(name="trigger_promise", held=True, margin=m, first_violation_t=None,
                              detail=text)
    return PropertyResult(name="trigger_promise", held=False, margin=m, first_violation_t=first_t,
                          detail=text)


def trigger_fires(traj: Trajectory) -> PropertyResult:
    """eq21 fires at every sample at which one of its conditions holds: no sample k >= 1
    without an event has |e_j| >= w_j, |e_dot_j| >= nu_j (the pre-reset values the trigger
    saw), |x_i - x_i(t_event)| >= s_i for a CAV i or |xbar_H - xbar_H(t_event)| >= s_H, with
    t_event the last event before it (:func:`edsr.trigger.eq21_bits`, the rule both kernels
    run). ``trigger.lookahead`` fires on a superset (each quantity plus Ts times its rate), so
    the check holds for it too; ``trigger.mode = "never"``, the deliberately broken trigger,
    fails it at the first sample eq21 would have fired.

    Returns
    -------
    PropertyResult
        ``margin`` = min over the samples without an event and the conditions of
        1 - |quantity| / bound (dimensionless; <= 0: eq21 should have fired there, and a
        violation exactly at a bound, 0, is reported as -5e-324, so that the margin of a
        violated verdict is < 0 as :class:`edsr.verdict.Verdict` says); vacuous
        when every sample had an event (in the paper's setting the state conditions fire at
        every sample).
    """
    from .trigger import eq21_bits

    sc = traj.scenario.trigger
    m_steps = traj.scenario.sim.inner_steps
    bounds = [(float(sc.w[q]), float(sc.nu[q]), float(sc.s_A[q]), float(sc.s_B[q]),
               float(sc.s_H[q])) for q in range(4)]
    worst, first, where, checked = math.inf, None, "", 0
    event_row = 0
    for k in range(traj.steps):
        n = k * m_steps
        if n >= traj.t.size:
            break
        if traj.triggered[k] or k == 0:
            event_row = n
            continue
        checked += 1
        for q in range(4):
            moved = (float(traj.x[n, 0, q] - traj.x[event_row, 0, q]),
                     float(traj.x[n, 1, q] - traj.x[event_row, 1, q]),
                     float(traj.xbar_h[n, q] - traj.xbar_h[event_row, q]))
            values = (float(traj.e_pre[k, q]), float(traj.e_dot_pre[k, q]), *moved)
            fired = eq21_bits(*values, *bounds[q])
            for value, bound, label in zip(values, bounds[q],
                                           ("e", "e_dot", "x_A", "x_B", "xbar_H"), strict=True):
                r = 1.0 - abs(value) / bound if bound > 0 else -math.inf
                r = r if math.isfinite(r) or r == -math.inf else -math.inf
                if r < worst:
                    worst, where = r, f"{label}[{q}] at t={float(traj.sample_t[k]):.3f}s"
            unjudged = any(math.isnan(v) for v in values)  # a NaN is a violation, never a pass
            if (fired or unjudged) and first is None:
                first = float(traj.sample_t[k])
    events = int(np.count_nonzero(traj.triggered))
    if not checked:
        return PropertyResult(name="trigger_fires", held=True, margin=math.inf,
                              first_violation_t=None, vacuous=True,
                              detail=f"vacuous: an event at every sample ({events} of "
                                     f"{traj.steps}); {_run_note(traj)}")
    # eq21 fires at |q| >= bound, where 1 - |q| / bound is 0: a violation with margin 0
    # (held=False, margin 0.0 until 2026-12-25) reads as a pass to whoever reads the sign
    margin = worst if first is None or worst < 0 else -math.ulp(0.0)
    at_bound = " (at the bound, where eq21 fires: a violation)" if margin != worst else ""
    text = (f"worst {where}: margin {worst:.3g}{at_bound} over {checked} samples without an "
            f"event ({events} events); {_run_note(traj)}")
    return PropertyResult(name="trigger_fires", held=first is None, margin=margin,
                          first_violation_t=first, detail=text)


# --------------------------------------------------------------------------- compensator (eq24, 25)


#: Relative slack of :func:`compensator_sanity` on |gamma_hat| <= exp(rho_hat): 4 machine
#: epsilons of exp(rho_hat), 4 to 8 units in its last place (the controller's exp and numpy's
#: differ by at most 1 ulp, measured on 2e6
#: arguments in [-700, 709], 2026-12-25).
GAIN_ROUNDING = 4 * float(np.finfo(float).eps)


def compensator_sanity(traj: Trajectory, *, tol: float = 1e-9) -> PropertyResult:
    """The compensator behaves as eq24-eq25 say: rho_hat never decreases, |gamma_hat| <=
    exp(rho_hat), and no state, gain or input is NaN, infinite or diverged.

    eq25 makes rho_hat' = alpha |eps| >= 0, and eq24's factor |eps| / (|eps| + exp(-c t^2))
    is < 1, so both inequalities hold exactly for the paper's compensator (with ``hold``
    evaluation gamma_hat is bounded by exp(rho_hat(t_k)) <= exp(rho_hat(t))). A controller
    without compensation (gamma_hat = 0, rho_hat = rho0) passes trivially except for the
    finiteness part.

    Parameters
    ----------
    traj
        The run.
    tol
        Absolute slack on both inequalities. |gamma_hat| may also exceed exp(rho_hat) by
        :data:`GAIN_ROUNDING` of exp(rho_hat): once eq24's factor is exactly 1 (exp(-c t^2)
        underflowed) |gamma_hat| is the controller's exp(rho_hat), and that exp and numpy's,
        which computes the cap here, differ in the last bit (at ~5 % of arguments on an
        AVX-512 CPU); an absolute 1e-9 alone called a correct run with rho_hat >= 16 (a last
        bit > 1e-9) insane.

    Returns
    -------
    PropertyResult
        ``margin`` = min(min_t rho_hat', min_t (1 - |gamma_hat| / exp(rho_hat))) with rho_hat'
        the grid difference quotient (1/s); 0 means held with equality (a constant gain);
        -inf on a non-finite value or a diverged run.
    """
    signals = {"x": traj.x, "rho_hat": traj.rho_hat, "gamma_hat": traj.gamma_hat,
               "u_applied": traj.u_applied}
    for label, arr in signals.items():
        bad = ~np.isfinite(arr).reshape(arr.shape[0], -1).all(axis=1)
        if bad.any():
            t_bad = float(traj.t[int(np.flatnonzero(bad)[0])])
            return PropertyResult(name="compensator_sanity", held=False, margin=-math.inf,
                                  first_violation_t=t_bad,
                                  detail=f"{label} is not finite from t={t_bad:.3f}s; "
                                         f"{_run_note(traj)}")
    if traj.termination == Termination.DIVERGED:
        return PropertyResult(name="compensator_sanity", held=False, margin=-math.inf,
                              first_violation_t=traj.t_end,
                              detail=f"the state diverged (|v| > 1e6 m/s or rho_hat > 600); "
                                     f"{_run_note(traj)}")
    with np.errstate(all="ignore"):
        dt = np.diff(traj.t)
        rate = np.diff(traj.rho_hat, axis=0) / dt[:, None] if dt.size else np.zeros((0, 2))
        cap = np.exp(np.minimum(traj.rho_hat, EXP_MAX))
        ratio = 1.0 - np.abs(traj.gamma_hat) / cap
        over = np.abs(traj.gamma_hat) - cap
    m_rate = float(rate.min()) if rate.size else 0.0
    m_ratio = float(ratio.min())
    margin = min(m_rate, m_ratio)
    dec = np.flatnonzero((np.diff(traj.rho_hat, axis=0) < -tol).any(axis=1))
    exc = np.flatnonzero((over > tol + GAIN_ROUNDING * cap).any(axis=1))
    if not dec.size and not exc.size:
        return PropertyResult(name="compensator_sanity", held=True, margin=max(margin, 0.0),
                              first_violation_t=None,
                              detail=f"rho_hat in [{traj.rho_hat.min():.3g}, "
                                     f"{traj.rho_hat.max():.3g}], max |gamma_hat|/exp(rho_hat)"
                                     f" = {1.0 - m_ratio:.3g}; {_run_note(traj)}")
    parts = []
    times = []
    if dec.size:
        times.append(float(traj.t[dec[0] + 1]))
        parts.append(f"rho_hat decreases at t={times[-1]:.3f}s (min rate {m_rate:.3g}/s)")
    if exc.size:
        times.append(float(traj.t[exc[0]]))
        parts.append(f"|gamma_hat| > exp(rho_hat) at t={times[-1]:.3f}s")
    margin = margin if margin < 0 else -max(tol, 1e-300)
    return PropertyResult(name="compensator_sanity", held=False, margin=margin,
                          first_violation_t=min(times),
                          detail="; ".join(parts) + f"; {_run_note(traj)}")


# --------------------------------------------------------------------------- QP (eq19, eq20)


#: Absolute slack on eq2's input box (m/s^2 for u^s, rad for phi): solver round-off (the
#: backends put an active bound within ~1e-12 of it). One value for :func:`qp_solutions_valid`
#: and the audit's eq2 checks (``verification.audit.INPUT_TOL``); until 2026-12-25 this
#: property allowed 1e-6 and the audit 1e-7 on the same u^s.
INPUT_BOX_TOL = 1e-7


def qp_solutions_valid(traj: Trajectory, *, tol: float = 1e-6,
                       box_tol: float = INPUT_BOX_TOL) -> PropertyResult:
    """Every solve reported ``optimal`` or ``optimal_inaccurate`` (the solutions the controller
    applies) satisfies its own constraints: each robust CBF row
    (eq19, ``traj.min_margin``, the smallest left side at the applied input) is >= -tol, and
    the input lies in eq2's box [u_min, u_max] x [phi_min, phi_max] up to ``box_tol``.

    A failure here is a solver or assembly bug (or a status map that calls a bad answer
    optimal), not a control-theoretic finding.

    Parameters
    ----------
    traj
        The run.
    tol
        Absolute slack on the row values.
    box_tol
        Absolute slack on the box (:data:`INPUT_BOX_TOL`, as the audit's eq2 checks).

    Returns
    -------
    PropertyResult
        ``margin`` = min over optimal solves of min(min_margin, box slack); ``inf`` when there
        was no optimal solve.
    """
    cav = traj.scenario.cav
    idx = np.array([s in OPTIMAL_STATUSES for s in traj.qp_status], dtype=bool)
    if not idx.any():
        return PropertyResult(name="qp_solutions_valid", held=True, margin=math.inf,
                              first_violation_t=None, vacuous=True,
                              detail=f"vacuous: no optimal solve in {traj.steps} samples")
    with np.errstate(all="ignore"):
        rows = np.where(np.isnan(traj.min_margin[idx]), math.inf, traj.min_margin[idx])
        u, ph = traj.u_s[idx], traj.phi[idx]
        box = np.minimum.reduce([(u - cav.u_min).min(axis=1), (cav.u_max - u).min(axis=1),
                                 (ph - cav.phi_min).min(axis=1), (cav.phi_max - ph).min(axis=1)])
    per = np.minimum(rows, box)
    per = np.where(np.isnan(per), -math.inf, per)
    margin = float(per.min())
    times = traj.sample_t[idx]
    n_opt = int(np.count_nonzero(idx))
    # NaN (a NaN input) is a violation of the box, never a pass
    bad_at = ~(rows >= -tol) | ~(box >= -box_tol)
    if not bad_at.any():
        return PropertyResult(name="qp_solutions_valid", held=True, margin=max(margin, 0.0),
                              first_violation_t=None,
                              detail=f"{n_opt} optimal solves, min row/box value {margin:.3g}")
    bad = int(np.flatnonzero(bad_at)[0])
    which = "a CBF row" if rows[bad] < -tol else "the input box"
    return PropertyResult(name="qp_solutions_valid", held=False, margin=margin,
                          first_violation_t=float(times[bad]),
                          detail=f"optimal solve at t={float(times[bad]):.3f}s violates {which} "
                                 f"by {-float(per[bad]):.3g}; {n_opt} optimal solves")


def qp_feasibility(traj: Trajectory) -> PropertyResult:
    """Theorem 1's hypothesis: the QP of eq20 is feasible (``optimal`` or
    ``optimal_inaccurate``) at every event.

    Returns
    -------
    PropertyResult
        ``margin`` = 0 when held, -(number of unusable solves) when violated.
    """
    bad = [k for k, s in enumerate(traj.qp_status)
           if traj.triggered[k] and s not in ("optimal", "optimal_inaccurate")]
    if not bad:
        return PropertyResult(name="qp_feasibility", held=True, margin=0.0,
                              first_violation_t=None,
                              detail=f"{traj.qp_solves} solves, all usable")
    t0 = float(traj.sample_t[bad[0]])
    counts: dict[str, int] = {}
    for k in bad:
        counts[traj.qp_status[k]] = counts.get(traj.qp_status[k], 0) + 1
    by_status = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    # a misreport is a solver's verdict that edsr.qp.checks contradicted: the solve is
    # unusable (the controller applied no eq20 solution), but the hypothesis may have held
    why = ("; misreported_*: the solver's verdict was contradicted by edsr.qp.checks (a "
           "solver defect; at a misreported_infeasible one eq20 was feasible)"
           if any(s.startswith("misreported") for s in counts) else "")
    return PropertyResult(name="qp_feasibility", held=False, margin=-float(len(bad)),
                          first_violation_t=t0,
                          detail=f"{len(bad)} of {traj.qp_solves} solves unusable, first at "
                                 f"t={t0:.3f}s ({traj.qp_status[bad[0]]}); {by_status}{why}")


# --------------------------------------------------------------------------- variants that hold


def truncated(traj: Trajectory, t_end_s: float) -> Trajectory:
    """The run up to ``t_end_s`` (grid points t <= t_end_s, samples t_k <= t_end_s).

    Every property applies unchanged to the result: "safe until the first infeasible QP" is
    :func:`forward_invariance` of the run truncated there. The outcome fields (termination,
    t_end) are kept, so a detail still names how the whole run ended.
    """
    n = int(np.searchsorted(traj.t, t_end_s, side="right"))
    k = int(np.searchsorted(traj.sample_t, t_end_s, side="right"))
    cut: dict[str, object] = {name: getattr(traj, name)[:n] for name, _ in GRID_SIGNALS}
    cut.update({name: getattr(traj, name)[:k]
                for name in (*(name for name, _ in SAMPLE_SIGNALS), *SAMPLE_LABELS)})
    return dataclasses.replace(traj, **cut)  # type: ignore[arg-type]


def _until_infeasible(traj: Trajectory, check: Callable[[Trajectory], PropertyResult],
                      name: str) -> PropertyResult:
    qf = qp_feasibility(traj)
    if qf.held or qf.first_violation_t is None:
        return dataclasses.replace(check(traj), name=name)
    res = check(truncated(traj, qf.first_violation_t))
    return dataclasses.replace(res, name=name, detail=f"{res.detail} (up to the first unusable "
                                                      f"QP at t={qf.first_violation_t:.3f}s)")


def safe_until_infeasible(traj: Trajectory) -> PropertyResult:
    """:func:`forward_invariance` up to the first unusable QP (the whole run if none): what a
    CBF-QP guarantees by itself, whatever the fallback does after its hypothesis fails."""
    return _until_infeasible(traj, forward_invariance, "safe_until_infeasible")


def uub_while_feasible(traj: Trajectory) -> PropertyResult:
    """:func:`speed_error_uub` up to the first unusable QP (vacuous if that is before
    t_settle): Theorem 1's conclusion where its feasibility hypothesis held."""
    return _until_infeasible(traj, speed_error_uub, "uub_while_feasible")


#: The error the registry's ``speed_error_uub`` bounds (:func:`claimed_speed_error_uub`): what
#: a figure of that property draws its bound for (``uub_bound(scenario, signal=...)``).
CLAIMED_UUB_SIGNAL = "compensator"


def claimed_speed_error_uub(traj: Trajectory) -> PropertyResult:
    """The UUB conclusion of the theorem the run's controller claims: :func:`speed_error_uub`
    of the error its compensator is fed (``signal="compensator"``). That is eps = v - v_d for
    the paper's controllers (Theorem 1; the same arrays, so the same result as the default
    ``signal="eps"``) and e_c = v - v_ref for ``compensator.error = "reference_model"``
    (``edsr_repaired``, Theorem 1', docs/REPAIR.md), whose theorem bounds e_c and leaves
    v - v_d to the QP's soft CLF. The registry's ``speed_error_uub`` (gate, report)."""
    return speed_error_uub(traj, signal=CLAIMED_UUB_SIGNAL)


#: Every property by name, each ``f(traj) -> PropertyResult`` with default options.
#: ``speed_error_uub`` judges each controller by its own theorem's bound
#: (:func:`claimed_speed_error_uub`).
PROPERTIES: dict[str, Callable[[Trajectory], PropertyResult]] = {
    "forward_invariance": forward_invariance,
    "speed_error_uub": claimed_speed_error_uub,
    "trigger_promise": trigger_promise,
    "compensator_sanity": compensator_sanity,
    "qp_solutions_valid": qp_solutions_valid,
    "qp_feasibility": qp_feasibility,
}

#: The unit of each property's ``margin`` (as each function's docstring gives it), for a
#: reader comparing margins (``edsr report``'s properties table). ``forward_invariance``'s is
#: that of the barrier that set it (:func:`edsr.barriers.barrier_unit`).
MARGIN_UNITS: dict[str, str] = {
    "forward_invariance": "the worst barrier's (b_ij dimensionless, lane_* m, v_* m/s)",
    "speed_error_uub": "m/s",
    "trigger_promise": "1 (dimensionless: 1 - |e|/w or 1 - |e_dot|/nu of eq18)",
    "compensator_sanity": "mixed: 1/s (rho_hat's rate) or 1 (1 - |gamma_hat|/exp(rho_hat)), "
                          "the smaller",
    "qp_solutions_valid": "mixed (eq19's rows: a barrier's unit per s; eq2's box: m/s^2)",
    "qp_feasibility": "solves (-N: N solves unusable)",
}
if set(MARGIN_UNITS) != set(PROPERTIES):   # a property added without its unit
    raise AssertionError(f"MARGIN_UNITS {sorted(MARGIN_UNITS)} != PROPERTIES "
                         f"{sorted(PROPERTIES)}")


def check_all(traj: Trajectory) -> dict[str, PropertyResult]:
    """Every property of :data:`PROPERTIES` on one run, with default options."""
    return {name: fn(traj) for name, fn in PROPERTIES.items()}
