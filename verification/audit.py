"""Audit of Theorem 1 along one run: which hypotheses held, which conclusions, and a verdict.

Theorem 1 states: if the initial state is safe, the HDV estimation errors stay within eq18's
bounds and the QP of eq20 is feasible at every event, then the safe set is forward invariant
and the speed errors are uniformly ultimately bounded, for every attack of Assumption 1 with
the inputs of eq2. :func:`audit_trajectory` checks each of these along a recorded
:class:`~edsr.trajectory.Trajectory` and separates three lists:

``hypotheses``
    what the theorem states or its setting assumes (initial state safe, eq18, QP feasibility,
    Assumption 1 for the applied attack, eq2 on the applied input and on the QP's output, the
    run's controller being the theorem's: :func:`theorem_setting`).
    These alone decide the verdict.
``proof_conditions``
    the extra conditions the proof needs but the theorem does not state (a bounded CLF slack,
    the existence of t1, the repaired dominance, eq25's integral, ...; see docs/AUDIT.md and
    :mod:`verification.conditions`). They never change the verdict: a run on which every stated
    hypothesis holds and a conclusion fails is a counterexample to the theorem *as stated*,
    whether or not the proof's extra conditions held (they say where the proof breaks).
``conclusions``
    forward invariance (:func:`edsr.properties.forward_invariance`) and UUB
    (:func:`edsr.properties.speed_error_uub`, with the bound of
    :func:`edsr.properties.run_uub_bound`: the run's realised sampling mismatch).

Verdict: ``assumption_violated`` when any hypothesis failed (``violated`` names them, earliest
first), else ``theorem_counterexample`` when a conclusion failed, else ``inconclusive`` when a
conclusion held only vacuously (the run ended before it could be checked, typically UUB before
t_settle), else ``consistent``.

Example
-------
>>> from edsr.scenario import load_scenario
>>> from edsr.simulator import simulate
>>> traj = simulate(load_scenario("paper", ["sim.t_final_s=0.2"]), "edsr")
>>> report = audit_trajectory(traj)
>>> report.verdict.value, report.violated[0]
('assumption_violated', 'eq18_error_bounds')
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from edsr.attacks import EXP_MAX, AttackSignal
from edsr.controllers.repaired import RK4_STEP_BOUND
from edsr.properties import (
    INPUT_BOX_TOL,
    PropertyResult,
    compensator_error,
    compensator_sanity,
    envelope_margin,
    forward_invariance,
    qp_feasibility,
    qp_solutions_valid,
    run_uub_bound,
    speed_error_uub,
    trigger_fires,
    trigger_promise,
)
from edsr.trajectory import Termination, Trajectory
from edsr.verdict import MessageEnum, Verdict

from . import conditions as cond
from .errors import InvalidTrajectory


class AuditVerdict(MessageEnum):
    """The audit's verdict on one run; each member's ``message`` says what it means."""

    CONSISTENT = "consistent", ("every hypothesis and every conclusion held along the run, each "
                                "conclusion checked on it: the run agrees with the theorem "
                                "(evidence, not a proof)")
    THEOREM_COUNTEREXAMPLE = "theorem_counterexample", (
        "every hypothesis held but a conclusion failed: a counterexample to the theorem as "
        "stated; look at the failed conclusion and its first violation time")
    ASSUMPTION_VIOLATED = "assumption_violated", (
        "a hypothesis of the theorem failed along the run, so the theorem promises nothing "
        "here; 'violated' names the hypotheses, earliest first")
    INCONCLUSIVE = "inconclusive", (
        "every hypothesis held and no conclusion failed, but a conclusion held only vacuously "
        "(the run ended before it could be checked, e.g. UUB on a run shorter than t_settle): "
        "the run shows nothing about it; run past t_settle (sim.t_final_s, "
        "sim.stop_on_completion=false)")


VERDICTS = AuditVerdict.values()
#: The theorems a run can be audited against: the paper's, and Theorem 1' of ``edsr_repaired``
#: (docs/REPAIR.md). A controller declares its own (``theorem`` class attribute).
THEOREMS = ("theorem1", "theorem1_prime")
CAVS = ("A", "B")
#: Column of delta (eq16's V1..V4) holding each CAV's speed-CLF slack: V1 is B's, V2 is A's.
SPEED_SLACK_COLUMN = {"A": 1, "B": 0}
#: Relative slack on the attack envelope and on recorded-vs-specified gamma (float rounding).
_RTOL = 1e-9
#: Absolute slack on eq2's input box (the QP solver's feasibility tolerance is ~1e-8): the
#: property suite's, :data:`edsr.properties.INPUT_BOX_TOL`, so that qp_solutions_valid and
#: eq2_qp_input judge the same u^s alike (until 2026-12-25 that property allowed 1e-6).
INPUT_TOL = INPUT_BOX_TOL


@dataclass(frozen=True, slots=True, kw_only=True)
class Check(Verdict):
    """One hypothesis, proof condition or conclusion along one run: an
    :class:`edsr.verdict.Verdict` with the paper statement it comes from.

    Attributes
    ----------
    name
        Stable identifier (``initial_safe``, ``eq18_error_bounds``, ``t1_dominance_B``, ...).
    held
        True when it holds on the whole recorded run (vacuous passes say so in ``detail``).
    first_violation_t
        Earliest time (s) at which it failed, or None; a violation always has a time.
    source
        The equation or statement of the paper it comes from.
    detail
        One line for a human: the worst value, the parameters used.
    vacuous
        True when nothing could be checked (e.g. the run ended before the settling time).
    margin
        Not used by the audit's rows (None).
    """

    source: str

    def __post_init__(self) -> None:
        Verdict.__post_init__(self)
        if not self.held and self.first_violation_t is None:
            raise ValueError(f"{self.name}: held={self.held!r} needs first_violation_t None, "
                             f"and a violation needs a time; got {self.first_violation_t!r}")

    def to_json(self) -> dict[str, Any]:
        """The JSON row of ``edsr audit --json``."""
        return {"name": self.name, "held": self.held,
                "first_violation_t": self.first_violation_t, "source": self.source,
                "detail": self.detail, "vacuous": self.vacuous}


@dataclass(frozen=True, slots=True, kw_only=True)
class AuditParameters:
    """The numbers the audit had to choose, stated so a reader can check them.

    Attributes
    ----------
    delta_bar
        Bound on each CAV's speed-CLF slack, (A, B). Default c3 alpha_u / (4 p_j): the largest
        slack the speed-only QP ever returns (docs/AUDIT.md, step 6), the value the verified
        repair ``vdot_decrease_repaired`` uses.
    upsilon_radius_mps
        Radius of Upsilon_i = {|eps_i| <= kappa} in the paper's final step; the paper uses the
        attack's rate kappa (1/s) as a speed error, we take kappa_bar.
    t1_s
        The time from which the dominance conditions are required: the UUB settling time of
        :func:`edsr.properties.run_uub_bound` (UUB is checked from there, so that is where the
        proof needs them).
    uub_bound_mps, t_settle_s
        The UUB conclusion's bound (A, B) and settling time
        (:func:`edsr.properties.run_uub_bound`, with the run's realised sampling mismatch).
    uub_mismatch_mps
        The sampling-mismatch allowance inside that bound, (A, B): min(s_i[3], the run's
        drift since the last event) (0 for the envelope gain's proved bound).
    attack_envelope
        eta_bar exp(kappa_bar^2 / c_i) exp(-c_i t1^2 / 2), (A, B): the SOS-verified bound on
        exp(-c t^2)|gamma| at t >= t1 (claim ``attack_term_vanishes``).
    strict_eq18
        Whether eq18 was also required at the pre-reset values of event samples.
    """

    delta_bar: tuple[float, float]
    upsilon_radius_mps: float
    t1_s: float
    uub_bound_mps: tuple[float, float]
    uub_mismatch_mps: tuple[float, float]
    t_settle_s: float
    attack_envelope: tuple[float, float]
    strict_eq18: bool

    def to_json(self) -> dict[str, Any]:
        return {"delta_bar": list(self.delta_bar), "upsilon_radius_mps": self.upsilon_radius_mps,
                "t1_s": self.t1_s, "uub_bound_mps": list(self.uub_bound_mps),
                "uub_mismatch_mps": list(self.uub_mismatch_mps),
                "t_settle_s": self.t_settle_s, "attack_envelope": list(self.attack_envelope),
                "strict_eq18": self.strict_eq18}


@dataclass(frozen=True, slots=True, kw_only=True)
class AuditReport:
    """The audit of Theorem 1 along one run.

    Attributes
    ----------
    verdict
        ``consistent``, ``inconclusive``, ``theorem_counterexample`` or
        ``assumption_violated``.
    violated
        Names of the failed hypotheses, earliest first violation first.
    hypotheses, proof_conditions, conclusions, implementation
        The checks; ``implementation`` holds sanity checks of the simulator and QP
        (:func:`edsr.properties.compensator_sanity`, :func:`edsr.properties.qp_solutions_valid`)
        that tell a bug in our code apart from one in the paper; they do not affect the verdict.
    conclusion_failed_first
        Conclusions that failed strictly before the first hypothesis violation: on the prefix
        up to that time every stated hypothesis held, which is worth a look even when the
        verdict is ``assumption_violated``.
    controller, scenario, seed, termination, t_end
        The run.
    parameters
        The numbers the audit chose (:class:`AuditParameters`).
    notes
        Remarks that qualify the verdict (e.g. the theorem covers EDSR only).
    """

    verdict: AuditVerdict
    violated: tuple[str, ...]
    hypotheses: tuple[Check, ...]
    proof_conditions: tuple[Check, ...]
    conclusions: tuple[Check, ...]
    implementation: tuple[Check, ...]
    conclusion_failed_first: tuple[str, ...]
    controller: str
    scenario: str
    seed: int
    termination: str
    t_end: float
    parameters: AuditParameters
    notes: tuple[str, ...] = field(default=())
    theorem: str = "theorem1"

    def __post_init__(self) -> None:
        if self.theorem not in THEOREMS:
            raise ValueError(f"theorem must be one of {THEOREMS}, got theorem={self.theorem!r}")
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got verdict={self.verdict!r}")
        object.__setattr__(self, "verdict", AuditVerdict(self.verdict))

    def check(self, name: str) -> Check:
        """The check called ``name`` in any of the lists."""
        for c in (*self.hypotheses, *self.proof_conditions, *self.conclusions,
                  *self.implementation):
            if c.name == name:
                return c
        raise KeyError(name)

    def to_json(self) -> dict[str, Any]:
        """The object ``edsr audit --json`` prints."""
        return {
            "verdict": self.verdict.value,
            "theorem": self.theorem,
            "violated": list(self.violated),
            "hypotheses": [c.to_json() for c in self.hypotheses],
            "proof_conditions": [c.to_json() for c in self.proof_conditions],
            "conclusions": [c.to_json() for c in self.conclusions],
            "implementation": [c.to_json() for c in self.implementation],
            "conclusion_failed_first": list(self.conclusion_failed_first),
            "run": {"controller": self.controller, "scenario": self.scenario,
                    "seed": self.seed, "termination": self.termination, "t_end": self.t_end},
            "parameters": self.parameters.to_json(),
            "notes": list(self.notes),
        }


# --------------------------------------------------------------------------- helpers


def _first(t: np.ndarray, bad: Any) -> float | None:
    idx = np.flatnonzero(bad)
    return float(t[idx[0]]) if idx.size else None


def _from_property(p: PropertyResult, *, name: str, source: str) -> Check:
    return Check(name=name, held=p.held, first_violation_t=p.first_violation_t, source=source,
                 detail=p.detail, vacuous=p.vacuous)


def _min_time(*ts: float | None) -> float | None:
    vals = [t for t in ts if t is not None]
    return min(vals) if vals else None


# --------------------------------------------------------------------------- hypotheses


def initial_safe(traj: Trajectory) -> Check:
    """Every barrier of eq2-eq4 is >= 0 at the first grid point."""
    with np.errstate(all="ignore"):
        start = {k: float(v[0]) for k, v in traj.barriers().items()}
    bad = {k: v for k, v in start.items() if not v >= 0}
    t0 = float(traj.t[0])
    if not bad:
        worst = min(start, key=lambda k: start[k])
        return Check(name="initial_safe", held=True, first_violation_t=None,
                     source="Theorem 1 (x(t0) in the safe set)",
                     detail=f"min barrier at t0: {worst}={start[worst]:.4g}")
    return Check(name="initial_safe", held=False, first_violation_t=t0,
                 source="Theorem 1 (x(t0) in the safe set)",
                 detail="outside the safe set at t0: "
                        + ", ".join(f"{k}={v:.4g}" for k, v in sorted(bad.items())))


def assumption1(traj: Trajectory) -> Check:
    """Assumption 1 for the applied attack: |eta(t)| <= eta_bar, |kappa(t)| <= kappa_bar.

    The factors (eta, kappa) come from the scenario's attack (:class:`edsr.attacks.AttackSignal`)
    at every time the plant evaluated it (:func:`edsr.integrate.stage_times`: each RK4 step's
    t, t + dt/2 and t + dt, not only the grid, which missed a knot interval inside one step
    and a sinusoid aliased to the grid until 2026-12-24); kappa is irrelevant (and ignored)
    where eta = 0. The recorded gamma is also required to lie in the envelope
    |gamma(t)| <= eta_bar exp(kappa_bar t) that Assumption 1 implies, which catches a recorded
    attack that is not the scenario's.
    """
    from edsr.integrate import stage_times

    spec = traj.scenario.attack
    sig = AttackSignal(spec)
    t = traj.t
    ts = np.union1d(stage_times(traj.scenario, float(traj.t_end)), t[np.isfinite(t)])
    # (time, CAV, [eta, kappa]): eta_kappa once per stage time and CAV, not once per factor
    factors = np.array([[sig.eta_kappa(i, float(s)) for i in (0, 1)] for s in ts],
                       dtype=float).reshape(len(ts), 2, 2)
    eta = factors[:, :, 0]
    kap = np.where(eta != 0.0, factors[:, :, 1], 0.0)
    with np.errstate(all="ignore"):
        envelope = spec.eta_bar * np.exp(np.minimum(spec.kappa_bar * t, EXP_MAX))
        g = np.abs(traj.gamma)
        over_env = ~(g <= envelope[:, None] * (1 + _RTOL))
    over_eta = np.abs(eta) > spec.eta_bar * (1 + _RTOL)
    over_kap = np.abs(kap) > spec.kappa_bar * (1 + _RTOL)
    bad_stage = (over_eta | over_kap).any(axis=1)
    parts = [f"max |eta| = {np.abs(eta).max(initial=0.0):.4g} (eta_bar {spec.eta_bar:.4g})",
             f"max |kappa| = {np.abs(kap).max(initial=0.0):.4g} (kappa_bar "
             f"{spec.kappa_bar:.4g})", f"at the plant's {ts.size} stage times"]
    if over_env.any():
        n, i = np.argwhere(over_env)[0]
        parts.append(f"|gamma_{CAVS[i]}| = {g[n, i]:.4g} > eta_bar exp(kappa_bar t) = "
                     f"{envelope[n]:.4g} at t={t[n]:.3f}s")
    with np.errstate(all="ignore"):
        spec_gamma = sig.sample(t)
        dev = float(np.nanmax(np.abs(traj.gamma - spec_gamma) / (1.0 + np.abs(spec_gamma)),
                              initial=0.0))
    if dev > _RTOL:
        parts.append(f"recorded gamma differs from the scenario's attack by up to {dev:.3g} "
                     "(relative); judged on the envelope")
    firsts = [f for f in (_first(ts, bad_stage), _first(t, over_env.any(axis=1)))
              if f is not None]
    first = min(firsts) if firsts else None
    return Check(name="assumption1", held=first is None, first_violation_t=first,
                 source="Assumption 1 (eq5)", detail="; ".join(parts))


def eq2_applied_input(traj: Trajectory, *, tol: float = INPUT_TOL) -> Check:
    """eq2's input box on what the plant receives: u = u^s - gamma_hat (eq23) in
    [u_min, u_max] on the grid and the steering phi in [phi_min, phi_max] at every sample."""
    cav = traj.scenario.cav
    with np.errstate(all="ignore"):
        u = traj.u_applied
        bad_u = ~((u >= cav.u_min - tol) & (u <= cav.u_max + tol))
        ph = traj.phi
        bad_p = ~((ph >= cav.phi_min - tol) & (ph <= cav.phi_max + tol))
    first = _min_time(_first(traj.t, bad_u.any(axis=1)),
                      _first(traj.sample_t, bad_p.any(axis=1)))
    with np.errstate(all="ignore"):
        lo, hi = np.nanmin(u, axis=0, initial=np.inf), np.nanmax(u, axis=0, initial=-np.inf)
    detail = (f"applied u in A [{lo[0]:.4g}, {hi[0]:.4g}], B [{lo[1]:.4g}, {hi[1]:.4g}] vs "
              f"[{cav.u_min:.4g}, {cav.u_max:.4g}] m/s^2 (qp.input_bounds="
              f"{traj.scenario.qp.input_bounds!r})")
    if bad_p.any():
        detail += "; steering outside [phi_min, phi_max]"
    return Check(name="eq2_applied_input", held=first is None, first_violation_t=first,
                 source="eq2 on u = u^s - gamma_hat (eq23)", detail=detail)


def eq2_qp_input(traj: Trajectory, *, tol: float = INPUT_TOL) -> Check:
    """eq2's input box on the QP's output (u^s, phi) held over each sample."""
    cav = traj.scenario.cav
    with np.errstate(all="ignore"):
        u, ph = traj.u_s, traj.phi
        bad = ~((u >= cav.u_min - tol) & (u <= cav.u_max + tol)
                & (ph >= cav.phi_min - tol) & (ph <= cav.phi_max + tol))
        lo, hi = np.nanmin(u, initial=np.inf), np.nanmax(u, initial=-np.inf)
    first = _first(traj.sample_t, bad.any(axis=1))
    return Check(name="eq2_qp_input", held=first is None, first_violation_t=first,
                 source="eq2 on u^s (eq20's output)",
                 detail=f"u^s in [{lo:.4g}, {hi:.4g}] vs [{cav.u_min:.4g}, {cav.u_max:.4g}]")


def _eq18_first(traj: Trajectory) -> str:
    """Which components of eq18 fail at the first violating grid point (for the detail)."""
    sc = traj.scenario.trigger
    labels = ("x", "y", "theta", "v")
    with np.errstate(all="ignore"):
        over = np.concatenate([~(np.abs(traj.e) <= np.asarray(sc.w)),
                               ~(np.abs(traj.e_dot) <= np.asarray(sc.nu))], axis=1)
    rows = np.flatnonzero(over.any(axis=1))
    if not rows.size:
        return "on the grid eq18 holds; it fails at a pre-reset sample value"
    n = int(rows[0])
    names = [("e_" if j < 4 else "e_dot_") + labels[j % 4] for j in np.flatnonzero(over[n])]
    return f"first on the grid at t={traj.t[n]:.3f}s: {', '.join(names)}"


def hypotheses(traj: Trajectory, *, strict_eq18: bool = False,
               theorem: str = "theorem1") -> tuple[Check, ...]:
    """Theorem 1's stated hypotheses and the setting's assumptions, in a fixed order
    (``theorem`` selects the options :func:`theorem_setting` judges)."""
    eq18 = trigger_promise(traj, include_event_samples=strict_eq18)
    eq18_check = _from_property(eq18, name="eq18_error_bounds",
                                source="eq18 (|e| <= w, |e_dot| <= nu between events; eq21)")
    if not eq18.held:
        eq18_check = replace(eq18_check, detail=_eq18_first(traj) + "; " + eq18.detail)
    return (
        initial_safe(traj),
        eq18_check,
        _from_property(trigger_fires(traj), name="eq21_events",
                       source="eq21 (an event at every sample where one of its conditions "
                              "holds; the theorem's controller)"),
        _from_property(qp_feasibility(traj), name="qp_feasible",
                       source="Theorem 1 (eq20 feasible at every event)"),
        assumption1(traj),
        eq2_applied_input(traj),
        eq2_qp_input(traj),
        theorem_setting(traj, theorem=theorem),
    )


#: eq19's CBF families, one per constraint of eq2-eq4 (``cbf.enabled``): the theorem's QP has all.
CBF_FAMILIES = ("speed", "lane", "ellipse")


def _robust_rows(value: bool) -> str | None:
    return None if value else "eq15's nominal rows at the measured state, not eq19's robust rows"


def _every_family(value: tuple[str, ...]) -> str | None:
    missing = [f for f in CBF_FAMILIES if f not in value]
    return None if not missing else (f"eq19's rows for {', '.join(missing)} dropped, where the "
                                      "QP carries one for every constraint of eq2-eq4")


def _rk4(value: str) -> str | None:
    return None if value == "rk4" else (
        "not the integrator shown to converge (RK4, tests/test_simulator.py), nor the one "
        "Theorem 1''s H6 claims are about (repaired_rk4_layer_*)")


#: A judge of one option's value: None inside the setting, else why not.
_Judge = Callable[[Any], "str | None"]


def _printed(printed: Any, paper: str) -> _Judge:
    def judge(value: Any) -> str | None:
        return None if value == printed else f"the theorem's is {printed!r}: {paper}"
    return judge


def _zeros(paper: str) -> _Judge:
    def judge(value: tuple[float, ...]) -> str | None:
        return None if all(v == 0.0 for v in value) else f"the theorem's is 0: {paper}"
    return judge


#: The scenario options that replace part of the theorem's controller (eq15-eq25), the theorems
#: they leave, and the judge of a value (None inside, else why not): the departures of
#: docs/MODEL_CHOICES.md. Every other option is a parameter the paper leaves symbolic, an
#: interpretation where it is silent, or an implementation (inside); ``trigger.mode`` and
#: ``qp.on_infeasible`` are judged on the run (eq21_events, qp_feasible). Theorem 1' is about
#: the repair's compensator, which its own premises judge (envelope_gain,
#: horizon_covers_settling), so the compensator rows are Theorem 1's only.
THEOREM_SETTING: tuple[tuple[str, tuple[str, ...], _Judge], ...] = (
    ("cbf.robust", THEOREMS, _robust_rows),
    ("cbf.enabled", THEOREMS, _every_family),
    ("sim.integrator", THEOREMS, _rk4),
    ("compensator.error", ("theorem1",), _printed("v_d", "eq24-eq25 fed eq22's eps = v - v_d")),
    ("compensator.boundary_layer", ("theorem1",), _zeros("eq24 as printed")),
    ("compensator.rho_drift", ("theorem1",), _zeros("eq25 as printed")),
    ("compensator.evaluation", ("theorem1",),
     _printed("continuous", "eq23-eq25 are continuous-time laws")),
)


def theorem_setting(traj: Trajectory, *, theorem: str = "theorem1") -> Check:
    """The run's controller is the theorem's (eq15-eq25): no option of :data:`THEOREM_SETTING`
    leaves it. Until 2026-12-25 such a run (the baseline without eq4's ellipse rows, B driven
    into H) had every other hypothesis held, and a failed barrier was called a theorem
    counterexample. Fails from t0, its detail naming each option outside and its value."""
    if theorem not in THEOREMS:
        raise ValueError(f"theorem must be one of {THEOREMS}, got theorem={theorem!r}")
    sc = traj.scenario
    outside, judged = [], []
    for key, theorems, judge in THEOREM_SETTING:
        if theorem not in theorems:
            continue
        section, name = key.split(".")
        value = getattr(getattr(sc, section), name)
        judged.append(key)
        why = judge(value)
        if why is not None:
            outside.append(f"{key} = {value!r}: {why}")
    held = not outside
    detail = ("outside the theorem's controller: " + "; ".join(outside) if outside else
              f"the theorem's controller: {', '.join(judged)} as the paper's "
              "(docs/MODEL_CHOICES.md)")
    return Check(name="theorem_setting", held=held,
                 first_violation_t=None if held else float(traj.t[0]),
                 source="the theorem's controller, eq15-eq25 (eq19's robust rows for every "
                        "constraint of eq2-eq4, eq23-eq25 as printed for Theorem 1)",
                 detail=detail)


# --------------------------------------------------------------------------- proof conditions


def default_delta_bar(traj: Trajectory) -> tuple[float, float]:
    """c3 alpha_u,i / (4 p_j) per CAV: the sup of the speed-only QP's slack (docs/AUDIT.md)."""
    sc = traj.scenario
    out = []
    for i, name in enumerate(CAVS):
        out.append(sc.clf.c3 * sc.qp.alpha_u[i] / (4.0 * sc.qp.p[SPEED_SLACK_COLUMN[name]]))
    return out[0], out[1]


def slack_bound(traj: Trajectory, i: int, delta_bar: float) -> Check:
    """CAV i's speed-CLF slack delta <= delta_bar at every solve (repair, step 6 and 14)."""
    name = CAVS[i]
    d = traj.delta[:, SPEED_SLACK_COLUMN[name]]
    solved = np.isfinite(d)
    bad = solved & (d > delta_bar)
    first = _first(traj.sample_t, bad)
    dmax = float(d[solved].max()) if solved.any() else math.nan
    return Check(name=f"slack_bound_{name}", held=first is None, first_violation_t=first,
                 source="eq16 slack; repair vdot_decrease_repaired",
                 detail=f"max delta = {dmax:.4g} vs delta_bar = {delta_bar:.4g} over "
                        f"{int(solved.sum())} solves",
                 vacuous=not solved.any())


def _finite_prefix(traj: Trajectory, i: int) -> tuple[np.ndarray, ...]:
    t, eps = traj.t, traj.eps[:, i]
    rho, gam = traj.rho_hat[:, i], traj.gamma[:, i]
    ok = np.isfinite(t) & np.isfinite(eps) & np.isfinite(rho) & np.isfinite(gam)
    n = int(np.argmin(ok)) if not ok.all() else t.size
    return t[:n], eps[:n], rho[:n], gam[:n]


def _from_condition(res: cond.ConditionResult, *, name: str, source: str, cut_note: str,
                    vacuous: bool = False) -> Check:
    return Check(name=name, held=res.held, first_violation_t=res.first_violation_t,
                 source=source, detail=res.detail + cut_note, vacuous=vacuous)


#: The per-CAV proof conditions of :func:`proof_conditions`, in order (suffix _A, _B).
PER_CAV_CONDITIONS = ("rho_hat_integral", "t1_dominance", "strong_dominance",
                      "vdot_nonpositive_outside", "attack_term_decay")


def proof_conditions(traj: Trajectory, params: AuditParameters) -> tuple[Check, ...]:
    """The proof's extra conditions for each CAV (they never change the verdict)."""
    sc = traj.scenario
    out: list[Check] = []
    for i in range(len(CAVS)):
        out.append(slack_bound(traj, i, params.delta_bar[i]))
    for i, name in enumerate(CAVS):
        t, eps, rho, gam = _finite_prefix(traj, i)
        if t.size < 2:  # e.g. diverged in the first step (or NaN at t0, which raised
            # IndexError on t[-1] until 2026-12-25): forward invariance fails instead
            out.extend(Check(name=f"{cond_name}_{name}", held=True, first_violation_t=None,
                             source="proof of Theorem 1", vacuous=True,
                             detail=f"vacuous: fewer than two finite grid points ("
                                    f"{traj.termination} at t={traj.t_end:.3f}s)")
                       for cond_name in PER_CAV_CONDITIONS)
            continue
        cut = "" if t.size == traj.t.size else f"; checked up to t={t[-1]:.3f}s (then non-finite)"
        c_i, alpha_i, rho0 = sc.compensator.c[i], sc.compensator.alpha[i], sc.compensator.rho0[i]
        k, t1 = params.upsilon_radius_mps, params.t1_s
        tail = bool(t[-1] >= t1)
        onset = cond.dominance_onset(t, eps, rho, gam, kappa=k)
        onset_txt = (f"; dominance holds from t={onset:.3f}s on" if onset is not None
                     else "; dominance fails at the last grid point")
        frozen = "; rho_hat stays constant (no adaptation)" if np.ptp(rho) == 0 else ""
        out.append(_from_condition(
            cond.rho_hat_integral(t, eps, rho, gam, alpha=alpha_i, rho0=rho0),
            name=f"rho_hat_integral_{name}", source="eq25 integral (claim eq25_integral_solution)",
            cut_note=cut + frozen))
        out.append(_from_condition(
            cond.t1_dominance(t, eps, rho, gam, kappa=k, t1_s=t1),
            name=f"t1_dominance_{name}", source="after eq29 (claim t1_dominance_exists)",
            cut_note=cut + onset_txt + ("" if tail else "; vacuous: run ended before t1"),
            vacuous=not tail))
        out.append(_from_condition(
            cond.strong_dominance(t, eps, rho, gam, kappa=k, c=c_i, t1_s=t1),
            name=f"strong_dominance_{name}", source="repair (claim vdot_nonpositive_repaired)",
            cut_note=cut, vacuous=not tail))
        out.append(_from_condition(
            cond.vdot_nonpositive_outside(t, eps, rho, gam, kappa=k, t1_s=t1),
            name=f"vdot_nonpositive_outside_{name}",
            source="after eq29 (claim vdot_nonpositive_outside_upsilon)", cut_note=cut,
            vacuous=not tail))
        out.append(_from_condition(
            cond.attack_term_decay(t, eps, rho, gam, c=c_i, t_from_s=t1,
                                   bound=params.attack_envelope[i]),
            name=f"attack_term_decay_{name}", source="claim attack_term_vanishes (verified)",
            cut_note=cut, vacuous=not tail))
    return tuple(out)


# --------------------------------------------------------------------------- Theorem 1'


def theorem_of(controller: str) -> str:
    """The theorem a registered controller claims (its ``theorem`` attribute; Theorem 1 for
    any controller that does not declare one, or that is not registered)."""
    from edsr.controllers import declared_theorem

    theorem = declared_theorem(controller)
    return theorem if theorem in THEOREMS else "theorem1"


def _resolve_theorem(controller: str, recorded: str | None) -> tuple[str, str | None]:
    """The theorem to audit against and a note when it was not known: the ``recorded`` one (a
    run file's ``edsr.run`` ``theorem``, what the controller declared in the process that made
    the run) if it is one of :data:`THEOREMS`, else :func:`theorem_of` the registry here."""
    from edsr.controllers import CONTROLLERS

    if recorded in THEOREMS:
        return str(recorded), None
    theorem = theorem_of(controller)
    if recorded is not None:
        return theorem, (f"the run records theorem {recorded!r}, not one of {THEOREMS}: "
                         f"audited against {theorem}, the registry's for {controller!r}.")
    if controller not in CONTROLLERS:
        return theorem, (f"controller {controller!r} is not registered here and the run "
                         "does not record the theorem it declares (a run file written before "
                         f"2026-12-25): audited against {theorem}; register the controller "
                         "(edsr.controllers.CONTROLLERS) to audit it against its own.")
    return theorem, None


def sampled_horizon_s(traj: Trajectory, params: AuditParameters) -> float:
    """The longest horizon on which eq24, integrated with step h = ``sim.inner_dt_s``, can
    track Assumption 1's attack within the UUB bound B.

    The paper's relay (no boundary layer): its chatter is about h |gamma| / 2 <= h eta_bar
    exp(kappa_bar t) / 2, which exceeds B after ln(2 B / (h eta_bar)) / kappa_bar seconds
    (docs/AUDIT.md, sampled-data section). With the envelope gain and eq24's boundary layer
    (:func:`edsr.properties.envelope_margin`): RK4 on the layer's linear part stays stable while
    h exp(rho_hat) / eps_bl <= RK4_STEP_BOUND (claims ``repaired_rk4_layer_*``), and
    rho_hat(t) <= rho0 + (rho_drift + alpha B) t while |e_c| <= B, so the horizon is
    min_i (ln(RK4_STEP_BOUND eps_bl_i / h) - rho0_i) / (rho_drift_i + alpha_i B_i).
    """
    sc = traj.scenario
    b = min(params.uub_bound_mps)
    h, att, comp = sc.sim.inner_dt_s, sc.attack, sc.compensator
    if envelope_margin(sc) is not None:
        return min((math.log(RK4_STEP_BOUND * comp.boundary_layer[i] / h) - comp.rho0[i])
                   / (comp.rho_drift[i] + comp.alpha[i] * params.uub_bound_mps[i])
                   for i in range(2))
    return math.log(max(2.0 * b / (h * att.eta_bar), 1.0)) / att.kappa_bar


def horizon_covers_settling(traj: Trajectory, params: AuditParameters) -> Check:
    """Theorem 1''s horizon hypothesis: t_settle <= t_end (UUB is checked, never vacuous) and
    t_end <= :func:`sampled_horizon_s` (the discretized compensator can still track). With the
    envelope gain it needs eq24 evaluated continuously (RK4 at h = ``sim.inner_dt_s``, the
    claims ``repaired_rk4_layer_*``): with ``compensator.evaluation = "hold"`` it fails from
    t0 (until 2026-12-25 such a run, whose held layer goes unstable near 3.6 s, was judged a
    theorem counterexample)."""
    source = ("Theorem 1' (t_settle <= T <= sampled_horizon_s: ln(2B/(h eta_bar))"
              f"/kappa_bar, or with the envelope gain min_i (ln({RK4_STEP_BOUND:g} "
              "eps_bl/h) - rho0)/(rho_drift + alpha B), eq24 evaluated continuously)")
    sc = traj.scenario
    if sc.compensator.evaluation == "hold" and envelope_margin(sc) is not None:
        # H6's claims (repaired_rk4_layer_*) are about RK4 at h = inner_dt_s; held over a
        # sample, eq24's layer is a forward-Euler step of Ts, which no claim covers (its own
        # stability bound, Ts exp(rho_hat)/eps_bl <= 2, is passed within a few seconds)
        return Check(name="horizon_covers_settling", held=False,
                     first_violation_t=float(traj.t[0]), source=source,
                     detail=f"compensator.evaluation = 'hold': gamma_hat and rho_hat' are held "
                            f"over each sample (a step of Ts = {sc.sim.ts_s:g} s), and H6 covers "
                            f"eq24's layer integrated by RK4 at h = {sc.sim.inner_dt_s:g} s only "
                            "(evaluation = 'continuous'); run "
                            f"{traj.termination} at t_end={traj.t_end:.3f}s")
    t_max = sampled_horizon_s(traj, params)
    ok = params.t_settle_s <= traj.t_end <= t_max
    return Check(name="horizon_covers_settling", held=bool(ok),
                 first_violation_t=None if ok else float(min(traj.t_end, t_max)),
                 source=source,
                 detail=f"run {traj.termination} at t_end={traj.t_end:.3f}s; required in "
                        f"[t_settle={params.t_settle_s:.3f}s, {t_max:.3f}s]")


def hypotheses_prime(traj: Trajectory, params: AuditParameters, *,
                     strict_eq18: bool = False) -> tuple[Check, ...]:
    """Theorem 1''s hypotheses: Theorem 1's except eq2 on the applied input (which no
    compensator can meet against Assumption 1's attacks, docs/AUDIT.md point 3), plus the
    horizon, and :func:`theorem_setting` on the CBF rows and the integrator (its compensator
    options are judged by :func:`envelope_gain` and :func:`horizon_covers_settling`). eq18 with
    the estimator matched at t0 (``estimator.init = "match"``)."""
    base = {c.name: c for c in hypotheses(traj, strict_eq18=strict_eq18,
                                          theorem="theorem1_prime")}
    return (base["initial_safe"], base["eq18_error_bounds"], base["eq21_events"],
            base["qp_feasible"], base["assumption1"], base["eq2_qp_input"],
            envelope_gain(traj), horizon_covers_settling(traj, params),
            base["theorem_setting"])


def envelope_gain(traj: Trajectory) -> Check:
    """Theorem 1''s premise on the compensator against the declared attack class: e_c = v -
    v_ref fed to eq24, a boundary layer, eq25's drift rho_drift_i >= kappa_bar and exp(rho0_i)
    = (1 + m_i) eta_bar with m_i > 0 (:func:`edsr.properties.envelope_margin`). A scenario that
    declares a wider class than the repair's forced rho0 and rho_drift cover (kappa_bar 0.55, or
    eta_bar 10) breaks it; until 2026-12-24 the audit then judged the run by Theorem 1's
    formulas instead, and a run the declared class 0.5 found in violation was consistent.
    The plant must receive eq23's u = u^s - gamma_hat whole (``qp.input_bounds = "u_s"``): with
    ``saturate_applied`` e_c' = gamma - gamma_hat fails where it clips, and until 2026-12-25
    the acceptance run with it was a theorem counterexample."""
    sc = traj.scenario
    att, comp = sc.attack, sc.compensator
    margin = envelope_margin(sc)
    whole = sc.qp.input_bounds == "u_s"
    detail = (f"m = [{margin[0]:.4g}, {margin[1]:.4g}] > 0 with rho_drift = "
              f"{list(comp.rho_drift)} >= kappa_bar = {att.kappa_bar:g}"
              if margin is not None else
              f"does not hold: compensator.error = {comp.error!r}, boundary_layer = "
              f"{list(comp.boundary_layer)}, rho_drift = {list(comp.rho_drift)} against "
              f"kappa_bar = {att.kappa_bar:g}, rho0 = {list(comp.rho0)} against ln eta_bar = "
              f"{math.log(att.eta_bar) if att.eta_bar > 0 else -math.inf:.4g}")
    if not whole:
        # e_c' = gamma - gamma_hat (repaired_reference_error_dynamics) needs eq23's input
        # whole; clipped to eq2's box, the compensation is cut where the attack is large
        detail = (f"does not hold: qp.input_bounds = {sc.qp.input_bounds!r} clips eq23's "
                  "u = u^s - gamma_hat to eq2's box, so e_c' = gamma - gamma_hat fails "
                  "wherever it clips (Theorem 1' needs qp.input_bounds = 'u_s'); " + detail)
    held = margin is not None and whole
    return Check(name="envelope_gain", held=held,
                 first_violation_t=None if held else float(traj.t[0]),
                 source="Theorem 1' (rho_drift >= kappa_bar, exp(rho0) = (1 + m) eta_bar, "
                        "m > 0, eq24's boundary layer, e_c fed, eq23 applied unclipped; "
                        "docs/REPAIR.md)",
                 detail=detail)


def states_in_robust_box(traj: Trajectory) -> Check:
    """R(t_k) holds the states until the next event: |x_i - x_i(t_k)| <= s_i for A, B, U and
    |xbar_H - xbar_H(t_k+)| <= s_H on the grid (the CBF step's sampled-data condition)."""
    sc = traj.scenario
    M, K, N = sc.sim.inner_steps, traj.steps, traj.t.size
    if K == 0:
        return Check(name="states_in_robust_box", held=True, first_violation_t=None,
                     source="eq19 R(t_k), eq21", detail="vacuous: no sample", vacuous=True)
    k = np.minimum(np.arange(N) // M, K - 1)
    last = np.maximum.accumulate(np.where(traj.triggered, np.arange(K), 0))[k]
    ne = np.minimum(last * M, N - 1)
    tr = sc.trigger
    ratios = [np.abs(traj.x[:, i] - traj.x[ne, i]) / np.asarray(box)
              for i, box in ((0, tr.s_A), (1, tr.s_B), (3, tr.s_U))]
    ratios.append(np.abs(traj.xbar_h - traj.xbar_h[ne]) / np.asarray(tr.s_H))
    with np.errstate(invalid="ignore"):
        worst = np.stack(ratios, axis=1)   # (N, 4 vehicles, 4 components)
        bad = ~(worst <= 1.0)
    first = _first(traj.t, bad.reshape(N, -1).any(axis=1))
    j = np.unravel_index(int(np.nanargmax(worst)), worst.shape)
    label = ("A", "B", "U", "xbar_H")[j[1]] + "." + ("x", "y", "theta", "v")[j[2]]
    return Check(name="states_in_robust_box", held=first is None, first_violation_t=first,
                 source="eq19 R(t_k) and eq21 (trigger.lookahead)",
                 detail=f"worst {label}: {float(worst[j]):.3g} x its half-width at "
                        f"t={traj.t[j[0]]:.3f}s")


def proof_conditions_prime(traj: Trajectory, params: AuditParameters) -> tuple[Check, ...]:
    """Theorem 1''s proof conditions: R(t_k) holds the states (the CBF step), and per CAV
    eq25's integral and strong dominance on e_c = v - v_ref (claim repaired_vdot_nonpositive);
    eq2 on the applied input is reported here as data, not as a hypothesis."""
    sc = traj.scenario
    out: list[Check] = [states_in_robust_box(traj)]
    applied = eq2_applied_input(traj)
    out.append(replace(applied, source="eq2 on u = u^s - gamma_hat (data, not a hypothesis of "
                                       "Theorem 1')"))
    ec_all = compensator_error(traj)
    for i, name in enumerate(CAVS):
        t, ec = traj.t, ec_all[:, i]
        rho, gam = traj.rho_hat[:, i], traj.gamma[:, i]
        ok = np.isfinite(ec) & np.isfinite(rho) & np.isfinite(gam)
        n = int(np.argmin(ok)) if not ok.all() else t.size
        if n < 2:
            out.extend(Check(name=f"{c}_{name}", held=True, first_violation_t=None,
                             source="Theorem 1'", vacuous=True, detail="vacuous: < 2 points")
                       for c in ("rho_hat_integral", "strong_dominance"))
            continue
        t, ec, rho, gam = t[:n], ec[:n], rho[:n], gam[:n]
        tail = bool(t[-1] >= params.t1_s)
        out.append(_from_condition(
            cond.rho_hat_integral(t, ec, rho, gam, alpha=sc.compensator.alpha[i],
                                  rho0=sc.compensator.rho0[i],
                                  drift=sc.compensator.rho_drift[i]),
            name=f"rho_hat_integral_{name}", source="eq25 fed e_c", cut_note=""))
        floor = sc.compensator.boundary_layer[i]
        # with eq24's boundary layer, dominance is claimed outside the layer's bound, B_i
        radius = params.uub_bound_mps[i] if floor > 0 else params.upsilon_radius_mps
        out.append(_from_condition(
            cond.strong_dominance(t, ec, rho, gam, kappa=radius, c=sc.compensator.c[i],
                                  t1_s=params.t1_s, floor=floor),
            name=f"strong_dominance_{name}", source="claim repaired_strong_dominance",
            cut_note="", vacuous=not tail))
    return tuple(out)


def conclusions_prime(traj: Trajectory) -> tuple[Check, ...]:
    """Theorem 1''s conclusions: forward invariance, and UUB of e_c = v - v_ref."""
    return (
        _from_property(forward_invariance(traj), name="forward_invariance",
                       source="Theorem 1' (b >= 0 for all t; eq2-eq4)"),
        _from_property(speed_error_uub(traj, signal="compensator"), name="uub_compensator_error",
                       source="Theorem 1' (e_c = v - v_ref UUB; claim repaired_uub_conclusion)"),
    )


# --------------------------------------------------------------------------- the audit


def audit_parameters(traj: Trajectory, *, delta_bar: tuple[float, float] | None = None,
                     upsilon_radius_mps: float | None = None,
                     strict_eq18: bool = False, theorem: str | None = None) -> AuditParameters:
    """The audit's numbers for this run's scenario (see :class:`AuditParameters`) under
    ``theorem`` (default :func:`theorem_of` the run's controller)."""
    sc = traj.scenario
    theorem = theorem_of(traj.controller) if theorem is None else theorem
    # Theorem 1 bounds eps = v - v_d, Theorem 1' the compensator's error e_c
    # with the sampling mismatch this run realised (edsr.properties.run_uub_bound): the
    # bound speed_error_uub judges the conclusion by, not one a declaration can inflate
    ub = run_uub_bound(traj, signal="compensator" if theorem == "theorem1_prime" else "eps")
    att = sc.attack
    with np.errstate(all="ignore"):  # kappa_bar = 1e160 or t_settle = 1e300 overflowed **2
        power = np.array([att.kappa_bar * att.kappa_bar / c - c * ub.t_settle_s
                          * ub.t_settle_s / 2.0 for c in sc.compensator.c])
    power = np.where(np.isnan(power), EXP_MAX, np.minimum(power, EXP_MAX))  # inf - inf: no bound
    env = tuple(float(att.eta_bar * math.exp(p)) for p in power)
    db = default_delta_bar(traj) if delta_bar is None else delta_bar
    if any(not (d >= 0) for d in db):
        raise InvalidTrajectory(f"delta_bar must be >= 0 for both CAVs, got delta_bar={db!r}")
    return AuditParameters(
        delta_bar=(float(db[0]), float(db[1])),
        upsilon_radius_mps=float(att.kappa_bar if upsilon_radius_mps is None
                                 else upsilon_radius_mps),
        t1_s=ub.t_settle_s, uub_bound_mps=ub.bound_mps, uub_mismatch_mps=ub.mismatch_mps,
        t_settle_s=ub.t_settle_s,
        attack_envelope=(env[0], env[1]), strict_eq18=strict_eq18)


def audit_trajectory(traj: Trajectory, *, delta_bar: tuple[float, float] | None = None,
                     upsilon_radius_mps: float | None = None,
                     strict_eq18: bool = False, theorem: str | None = None) -> AuditReport:
    """Audit Theorem 1 (or the theorem the run's controller declares) along one run.

    Parameters
    ----------
    traj
        The run (from :func:`edsr.simulator.simulate` or :func:`edsr.recording.load_run`).
    delta_bar
        Slack bound per CAV (A, B) for the ``slack_bound_*`` proof conditions; default
        :func:`default_delta_bar`.
    upsilon_radius_mps
        Radius of Upsilon in the dominance conditions; default the attack's kappa_bar.
    strict_eq18
        Also require eq18 at the pre-reset values of event samples (see
        :func:`edsr.properties.trigger_promise`).
    theorem
        The theorem the controller declared where the run was made (a run file's ``edsr.run``
        ``theorem``, :attr:`edsr.runfile.RunFile.metadata`); preferred to the registry of this
        process, which may not hold a plug-in controller. Default (and for a value not in
        :data:`THEOREMS`, with a note): the registry's, :func:`theorem_of`; Theorem 1, with a
        note, for a controller not registered here.

    Returns
    -------
    AuditReport

    Raises
    ------
    verification.errors.InvalidTrajectory
        ``delta_bar`` is negative. (A run with fewer than two finite grid points, one that
        diverged in its first step, is audited: its proof conditions are vacuous and forward
        invariance fails, since a diverged run is never safe.)
    """
    theorem, unknown = _resolve_theorem(traj.controller, theorem)
    params = audit_parameters(traj, delta_bar=delta_bar, upsilon_radius_mps=upsilon_radius_mps,
                              strict_eq18=strict_eq18, theorem=theorem)
    if theorem == "theorem1_prime":
        hyps = hypotheses_prime(traj, params, strict_eq18=strict_eq18)
        proof = proof_conditions_prime(traj, params)
        concl = conclusions_prime(traj)
    else:
        hyps = hypotheses(traj, strict_eq18=strict_eq18)
        proof = proof_conditions(traj, params)
        concl = (
            _from_property(forward_invariance(traj), name="forward_invariance",
                           source="Theorem 1 (b >= 0 for all t; eq2-eq4)"),
            _from_property(speed_error_uub(traj), name="uub",
                           source="Theorem 1 (eps_i UUB; Definition 1, eq22)"),
        )
    impl = (
        _from_property(compensator_sanity(traj), name="compensator_sanity", source="eq24-eq25"),
        _from_property(qp_solutions_valid(traj), name="qp_solutions_valid", source="eq19-eq20"),
    )
    # a run stopped by a signal (or a salvaged prefix of one) ended before the run did: what
    # held on the prefix says nothing about the rest, so it is never a pass
    cut_short = traj.termination is Termination.STOPPED
    failed = sorted((c for c in hyps if not c.held),
                    key=lambda c: (c.first_violation_t if c.first_violation_t is not None
                                   else math.inf))
    violated = tuple(c.name for c in failed)
    if violated:
        verdict = AuditVerdict.ASSUMPTION_VIOLATED
    elif any(not c.held for c in concl):
        verdict = AuditVerdict.THEOREM_COUNTEREXAMPLE
    elif any(c.vacuous for c in concl) or cut_short:
        verdict = AuditVerdict.INCONCLUSIVE
    else:
        verdict = AuditVerdict.CONSISTENT
    early: tuple[str, ...] = ()
    t_hyp = failed[0].first_violation_t if failed else None
    if t_hyp is not None:
        early = tuple(c.name for c in concl
                      if c.first_violation_t is not None and c.first_violation_t < t_hyp)
    notes: list[str] = [] if unknown is None else [unknown]
    if theorem == "theorem1_prime":
        notes.append("audited against Theorem 1' (edsr_repaired, docs/REPAIR.md), not the "
                     "paper's Theorem 1: its hypotheses drop eq2 on the applied input and add "
                     "a horizon past t_settle; UUB is of e_c = v - v_ref.")
    elif traj.controller != "edsr":
        notes.append(f"Theorem 1 is about EDSR; for controller {traj.controller!r} the audit "
                     "reports the same hypotheses and conclusions, but a failed conclusion "
                     "shows what the compensation is for, not a flaw of the theorem.")
    if cut_short:
        notes.append(f"the run was stopped at t={traj.t_end:.3f}s before its end (a prefix: "
                     "a signal, or a salvaged file): the verdict is about that prefix, and "
                     "what held on it says nothing of the rest, so it is never consistent.")
    hollow = [c.name for c in concl if c.vacuous]
    if hollow and verdict is not AuditVerdict.INCONCLUSIVE:
        notes.append(f"{', '.join(hollow)} held only vacuously (the run ended before it could "
                     "be checked): the run says nothing about it.")
    if early and t_hyp is not None:
        t_c = min(c.first_violation_t for c in concl
                  if c.name in early and c.first_violation_t is not None)
        notes.append(f"{', '.join(early)} failed at t={t_c:.3f}s, before the first hypothesis "
                     f"violation ({violated[0]} at t={t_hyp:.3f}s): on that prefix every stated "
                     "hypothesis held.")
    return AuditReport(
        verdict=verdict, violated=violated, hypotheses=hyps, proof_conditions=proof,
        conclusions=concl, implementation=impl, conclusion_failed_first=early,
        controller=traj.controller, scenario=traj.scenario.name, seed=traj.seed,
        termination=traj.termination.value, t_end=float(traj.t_end), parameters=params,
        notes=tuple(notes), theorem=theorem)
