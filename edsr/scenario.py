"""Scenario: every number of a run, as frozen, self-validating dataclasses loaded from TOML.

The paper's Section IV is ``scenarios/paper.toml``. Every value the paper leaves open is a
named field with a default (see ``docs/MODEL_CHOICES.md``); ``--set KEY=VALUE`` on the CLI
and :meth:`Scenario.with_overrides` change any field and re-validate.

Example
-------
>>> from edsr.scenario import load_scenario
>>> sc = load_scenario("paper").with_overrides(["attack.kappa=0.3"])
>>> sc.attack.kappa
(0.3, 0.3)
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from .errors import InvalidScenario
from .numerics import V_DIVERGE
from .tomlfile import read_toml

Pair = tuple[float, float]
Vec4 = tuple[float, float, float, float]

#: Where built-in scenarios live: the repository's ``scenarios/`` folder, then EDSR_SCENARIO_PATH.
SCENARIO_DIRS: tuple[Path, ...] = (Path(__file__).resolve().parent.parent / "scenarios",)


def _fail(section: str, name: str, value: object, rule: str, fix: str) -> InvalidScenario:
    return InvalidScenario(
        f"[{section}] {name} {rule}, got {name}={value!r}; {fix}"
    )


class _Section:
    """Shared validation helpers for the scenario's sections."""

    SECTION: ClassVar[str] = ""

    def _positive(self, *names: str) -> None:
        for name in names:
            for v in _as_tuple(getattr(self, name)):
                if not (math.isfinite(v) and v > 0):
                    raise _fail(self.SECTION, name, getattr(self, name), "must be finite and > 0",
                                "give a positive number")

    def _nonnegative(self, *names: str) -> None:
        for name in names:
            for v in _as_tuple(getattr(self, name)):
                if not (math.isfinite(v) and v >= 0):
                    raise _fail(self.SECTION, name, getattr(self, name), "must be finite and >= 0",
                                "give a non-negative number")

    def _finite(self, *names: str) -> None:
        for name in names:
            for v in _as_tuple(getattr(self, name)):
                if not math.isfinite(v):
                    raise _fail(self.SECTION, name, getattr(self, name), "must be finite",
                                "give a finite number (no nan or inf)")

    def _choice(self, name: str, choices: Iterable[str]) -> None:
        choices = tuple(choices)
        value = getattr(self, name)
        if value not in choices:
            raise _fail(self.SECTION, name, value, f"must be one of {list(choices)}",
                        f"pick one of {', '.join(choices)}")

    def _increasing(self, name: str) -> None:
        knots = getattr(self, name)
        if any(b <= a for a, b in itertools.pairwise(knots)):
            raise _fail(self.SECTION, name, knots, "must be strictly increasing",
                        "sort the knots")

    def _ordered(self, lo: str, hi: str) -> None:
        a, b = getattr(self, lo), getattr(self, hi)
        if not a < b:
            raise _fail(self.SECTION, lo, a, f"must be < {hi}={b!r}",
                        f"make {lo} smaller than {hi}")


def _as_tuple(v: object) -> tuple[float, ...]:
    if isinstance(v, tuple):
        out: list[float] = []
        for item in v:
            out.extend(_as_tuple(item))
        return tuple(out)
    if isinstance(v, bool) or not isinstance(v, int | float):
        return ()
    return (float(v),)


@dataclass(frozen=True, slots=True, kw_only=True)
class Road(_Section):
    """Road geometry (eq3): slow-lane centre at y=0, fast-lane centre at y=l."""

    SECTION: ClassVar[str] = "road"
    lane_width_m: float = 4.0

    def __post_init__(self) -> None:
        self._positive("lane_width_m")


@dataclass(frozen=True, slots=True, kw_only=True)
class Cav(_Section):
    """CAV parameters shared by A and B: eq1 wheelbase, eq2 bounds, eq4 ellipse margins, v_d."""

    SECTION: ClassVar[str] = "cav"
    wheelbase_m: float = 2.8
    ellipse_a: Pair = (0.6, 0.6)
    ellipse_b: Pair = (0.1, 0.1)
    u_min: float = -7.0
    u_max: float = 3.3
    phi_min: float = -math.pi / 4
    phi_max: float = math.pi / 4
    v_min: float = 15.0
    v_max: float = 35.0
    v_desired_mps: float = 30.0

    def __post_init__(self) -> None:
        self._positive("wheelbase_m", "ellipse_a", "ellipse_b", "v_min", "v_desired_mps")
        for name in ("ellipse_a", "ellipse_b"):
            if min(getattr(self, name)) < MIN_ELLIPSE_AXIS_S:
                raise _fail(self.SECTION, name, getattr(self, name),
                            f"must be >= {MIN_ELLIPSE_AXIS_S:g} s (far smaller axes make eq4's "
                            "squares (dx / (a v))^2 overflow or underflow, and a pass through "
                            "the ellipse cannot be told from a miss)",
                            "give time headways in seconds, e.g. [0.6, 0.6]")
        self._finite("u_min", "u_max", "phi_min", "phi_max", "v_max")
        self._ordered("u_min", "u_max")
        self._ordered("phi_min", "phi_max")
        self._ordered("v_min", "v_max")


@dataclass(frozen=True, slots=True, kw_only=True)
class Vehicles(_Section):
    """Initial states [x_m, y_m, theta_rad, v_mps] at t0 (Section IV); U keeps its speed."""

    SECTION: ClassVar[str] = "vehicles"
    A: Vec4 = (50.0, 4.0, 0.0, 29.0)
    B: Vec4 = (20.0, 0.0, 0.0, 25.0)
    H: Vec4 = (10.0, 4.0, 0.0, 28.0)
    U: Vec4 = (60.0, 0.0, 0.0, 20.0)

    def __post_init__(self) -> None:
        self._finite("A", "B", "H", "U")
        for name in ("A", "B"):
            v = getattr(self, name)[3]
            if not v > 0:
                raise _fail(self.SECTION, name, getattr(self, name),
                            "must have a speed (4th entry) > 0 (eq4 divides by v_i)",
                            "give a positive initial speed in m/s")
        for name in ("H", "U"):
            if getattr(self, name)[3] < 0:
                raise _fail(self.SECTION, name, getattr(self, name),
                            "must have a speed (4th entry) >= 0", "give a non-negative speed")
        for name in ("A", "B", "H", "U"):
            if getattr(self, name)[3] > V_DIVERGE:
                raise _fail(self.SECTION, name, getattr(self, name),
                            f"must have a speed (4th entry) <= {V_DIVERGE:g} m/s (a CAV that "
                            "fast is a diverged run, and a step of such a vehicle is too long "
                            "to tell a pass through an ellipse from a miss)",
                            "give a speed in m/s, e.g. 28.0")


#: Smallest eq4 axis (``cav.ellipse_a``, ``cav.ellipse_b``, s): below ~1e-154 s, (a v)^2
#: underflows at road speeds and eq4 becomes 0/0 on a vehicle's centre; 1e-100 s (3e-99 m at
#: 30 m/s) keeps every square finite for separations up to ~1e50 m. The paper's are 0.6, 0.1.
MIN_ELLIPSE_AXIS_S = 1e-100

#: Largest weight of eq20's cost (``qp.alpha_u``, ``qp.p``, ``qp.steer_weight``): the Hessian
#: holds 2 w, and products of two entries (a factorisation's) stay finite below ~6.7e153.
QP_WEIGHT_MAX = 1e150

#: Longest run (s), the horizon rounded up to whole sampling periods: a run file stamps each
#: message with a uint64 log time in nanoseconds, which ends at 2^64 ns ~ 1.8e10 s; a run
#: past it was simulated and then failed to record (exit 3). The paper's lasts 15 s.
MAX_HORIZON_S = 1e10

#: Most integration steps of one run (t_final_s / inner_dt_s): 1e7 steps of the 12 states
#: take ~1 GB per recorded array; the paper's run takes 15 000.
MAX_GRID_POINTS = 10_000_000


@dataclass(frozen=True, slots=True, kw_only=True)
class Sim(_Section):
    """Sampled-data loop: sampling period Ts, horizon T_f, plant integration, termination sigma.

    ``kernel`` picks the implementation, not the model: ``fast`` (compiled plant, exact corner
    minimum by decomposition, vertex-form QP; :mod:`edsr.fast_loop`) or ``reference`` (the
    readable Python loop of :func:`edsr.simulator.simulate_reference`).
    """

    SECTION: ClassVar[str] = "sim"
    ts_s: float = 0.05
    t_final_s: float = 15.0
    inner_dt_s: float = 0.001
    integrator: str = "rk4"
    sigma_m: float = 0.3
    stop_on_completion: bool = True
    kernel: str = "fast"

    def __post_init__(self) -> None:
        self._positive("ts_s", "t_final_s", "inner_dt_s", "sigma_m")
        self._choice("integrator", ("rk4", "euler"))
        self._choice("kernel", ("fast", "reference"))
        if self.inner_dt_s > self.ts_s:
            raise _fail(self.SECTION, "inner_dt_s", self.inner_dt_s, f"must be <= ts_s={self.ts_s}",
                        "use an inner step no longer than the sampling period")
        n = self.ts_s / self.inner_dt_s
        if not n <= MAX_GRID_POINTS:  # round(n) of an overflowed ratio would raise
            raise _fail(self.SECTION, "ts_s", self.ts_s,
                        f"gives ts_s/inner_dt_s = {n:.3g} integration steps per sample, more "
                        f"than {MAX_GRID_POINTS:.0e}", "shorten ts_s or lengthen inner_dt_s")
        if abs(n - round(n)) > 1e-9 * n:
            raise _fail(self.SECTION, "inner_dt_s", self.inner_dt_s,
                        f"must divide ts_s={self.ts_s} into a whole number of steps",
                        f"use ts_s/N, e.g. {self.ts_s / max(1, round(n))!r}")
        grid = self.t_final_s / self.inner_dt_s
        if grid > MAX_GRID_POINTS:  # a run's arrays must fit in memory: bad input, not a crash
            name = "inner_dt_s" if n > 1e4 else "t_final_s"  # the one far from its default
            raise _fail(self.SECTION, name, getattr(self, name),
                        f"gives t_final_s/inner_dt_s = {grid:.3g} integration steps, more than "
                        f"{MAX_GRID_POINTS:.0e}", "shorten t_final_s or lengthen inner_dt_s")
        end = self.n_samples * self.ts_s
        if end > MAX_HORIZON_S:  # a run file could not time its messages
            name = "ts_s" if self.ts_s > self.t_final_s else "t_final_s"
            raise _fail(self.SECTION, name, getattr(self, name),
                        f"gives a run of {end:.3g} s, longer than {MAX_HORIZON_S:.0e} s (a run "
                        "file's log times are uint64 nanoseconds, at most ~1.8e10 s)",
                        f"keep the horizon ({self.n_samples} sample(s) of ts_s) within "
                        f"{MAX_HORIZON_S:.0e} s")

    @property
    def inner_steps(self) -> int:
        return round(self.ts_s / self.inner_dt_s)

    @property
    def n_samples(self) -> int:
        """Sampling periods of the run: the horizon rounded up to whole periods (a ratio within
        1e-9 of an integer is that integer), and at least one, however short the horizon."""
        return max(1, math.ceil(self.t_final_s / self.ts_s - 1e-9))


HDV_POLICIES = ("literal", "drivable", "scripted", "constant")


@dataclass(frozen=True, slots=True, kw_only=True)
class Hdv(_Section):
    """HDV truth model (Section IV): eq1 plus uniform disturbances, and its driver policy.

    ``literal`` draws u_H, phi_H i.i.d. uniform in the ranges every Ts, as the paper says.
    ``drivable`` adds lane keeping (phi_H = -drivable_k_y (y_H - lane_y_m)
    - drivable_k_theta theta_H, clipped) on top of a random phi offset scaled by
    ``drivable_noise``. ``scripted`` plays control points
    ``script_u``/``script_phi`` (piecewise constant over ``script_knots_s``), the falsifier's hook.
    ``constant`` holds u_H = phi_H = 0. ``accel_script`` (m/s^2, one value per knot of
    ``accel_script_knots_s``, s) replaces the drivable policy's seeded acceleration draw by a
    signal, piecewise ``constant`` or ``linear`` (``accel_script_interp``) between the knots and
    held beyond them, read at each sample time, while its lane keeping steers as before.
    """

    SECTION: ClassVar[str] = "hdv"
    policy: str = "literal"
    u_range: Pair = (-1.7, 1.7)
    phi_range: Pair = (-0.2 * math.pi, 0.2 * math.pi)
    disturbance_bound: Vec4 = (0.7, 0.5, 0.5, 0.7)
    disturbance_hold: str = "sample"
    lane_y_m: float = 4.0
    drivable_k_y: float = 0.05
    drivable_k_theta: float = 0.5
    drivable_noise: float = 0.05
    script_knots_s: tuple[float, ...] = ()
    script_u: tuple[float, ...] = ()
    script_phi: tuple[float, ...] = ()
    accel_script: tuple[float, ...] = ()
    accel_script_knots_s: tuple[float, ...] = ()
    accel_script_interp: str = "constant"

    def __post_init__(self) -> None:
        self._choice("policy", HDV_POLICIES)
        self._choice("disturbance_hold", ("sample", "zero"))
        self._choice("accel_script_interp", ("constant", "linear"))
        self._finite("u_range", "phi_range", "lane_y_m", "script_knots_s", "script_u",
                     "script_phi", "accel_script", "accel_script_knots_s")
        self._check_accel_script()
        self._nonnegative("disturbance_bound", "drivable_k_y", "drivable_k_theta",
                          "drivable_noise")
        for name in ("u_range", "phi_range"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise _fail(self.SECTION, name, getattr(self, name), "must be [low, high]",
                            "put the smaller bound first")
        n = len(self.script_knots_s)
        if len(self.script_u) != n or len(self.script_phi) != n:
            raise _fail(self.SECTION, "script_u", self.script_u,
                        f"and script_phi must have one value per knot ({n} knots)",
                        "give script_knots_s, script_u and script_phi of equal length")
        if self.policy == "scripted" and n == 0:
            raise _fail(self.SECTION, "script_knots_s", self.script_knots_s,
                        "must not be empty when policy='scripted'", "give at least one knot")
        self._increasing("script_knots_s")

    def _check_accel_script(self) -> None:
        knots, values = self.accel_script_knots_s, self.accel_script
        if len(values) != len(knots):
            raise _fail(self.SECTION, "accel_script", values,
                        f"must have one value per knot ({len(knots)} accel_script_knots_s)",
                        "give accel_script and accel_script_knots_s of equal length")
        if values and self.policy != "drivable":
            raise _fail(self.SECTION, "accel_script", values,
                        f"is read by policy='drivable' only (policy={self.policy!r})",
                        "set hdv.policy=\"drivable\", or script_u with policy='scripted'")
        self._increasing("accel_script_knots_s")


@dataclass(frozen=True, slots=True, kw_only=True)
class Estimator(_Section):
    """Adaptive HDV model (eq10, eq13, eq14) choices; see docs/MODEL_CHOICES.md.

    ``init`` is h(t0): ``paper`` (Section IV, h = 0) or ``match`` (eq13's update applied at t0
    too, so f_a(xbar_H(t0)) = xdot_H(t0) and e_dot(t0+) = 0: eq18 holds at t0; docs/REPAIR.md).
    """

    SECTION: ClassVar[str] = "estimator"
    heading_model: str = "paper"
    h_update: str = "match"
    init: str = "paper"

    def __post_init__(self) -> None:
        self._choice("heading_model", ("paper", "zero"))
        self._choice("h_update", ("match", "increment"))
        self._choice("init", ("paper", "match"))


ATTACK_KINDS = ("sinusoid", "piecewise", "none")


@dataclass(frozen=True, slots=True, kw_only=True)
class Attack(_Section):
    """EU-FDI attack on the acceleration channel (eq5, Assumption 1); per-CAV pairs are (A, B).

    ``sinusoid``: gamma_i(t) = eta_i exp(kappa_i t) sin(omega_i t + phase_i) for t >= onset_i,
    which is eq30 with eta=(2, 5), omega=(5, 5), phase=(0, pi/2).
    ``piecewise``: gamma_i(t) = eta_i(t) exp(kappa_i(t) t) with eta_i(t), kappa_i(t) piecewise
    constant on ``knots_s`` (values ``eta_values_A``, ``eta_values_B``, ``kappa_values_A``,
    ``kappa_values_B``).
    ``eta_bar``/``kappa_bar`` are Assumption 1's bounds, checked by the audit, not enforced.
    """

    SECTION: ClassVar[str] = "attack"
    kind: str = "sinusoid"
    eta: Pair = (2.0, 5.0)
    kappa: Pair = (0.5, 0.5)
    omega: Pair = (5.0, 5.0)
    phase: Pair = (0.0, math.pi / 2)
    onset_s: Pair = (0.0, 0.0)
    knots_s: tuple[float, ...] = ()
    eta_values_A: tuple[float, ...] = ()
    eta_values_B: tuple[float, ...] = ()
    kappa_values_A: tuple[float, ...] = ()
    kappa_values_B: tuple[float, ...] = ()
    eta_bar: float = 5.0
    kappa_bar: float = 0.5

    def __post_init__(self) -> None:
        self._choice("kind", ATTACK_KINDS)
        self._finite("eta", "kappa", "omega", "phase", "onset_s", "knots_s", "eta_values_A",
                     "eta_values_B", "kappa_values_A", "kappa_values_B")
        self._positive("eta_bar", "kappa_bar")
        n = len(self.knots_s)
        for name in ("eta_values_A", "eta_values_B", "kappa_values_A", "kappa_values_B"):
            if len(getattr(self, name)) != n:
                raise _fail(self.SECTION, name, getattr(self, name),
                            f"must have one value per knot ({n} knots in knots_s)",
                            "give knots_s and the value lists equal lengths")
        if self.kind == "piecewise" and n == 0:
            raise _fail(self.SECTION, "knots_s", self.knots_s,
                        "must not be empty when kind='piecewise'", "give at least one knot")
        self._increasing("knots_s")


@dataclass(frozen=True, slots=True, kw_only=True)
class Trigger(_Section):
    """Event trigger (eq18, eq21): state-deviation bounds s_i, error bounds w and nu.

    ``lookahead`` (not the paper's; only with ``mode = "event"``): every condition of eq21,
    component-wise, is checked on its quantity extrapolated one sample ahead to first order
    (:func:`edsr.trigger.ahead`, |dev| + Ts |rate|), so it fires up to one sample before
    eq21 as printed, and whenever eq21 does: |e_j| + Ts |e_dot_j| >= w_j,
    |e_dot_j| + Ts |(J e_dot)_j| >= nu_j (:func:`edsr.trigger.e_dot_rate`: nonzero for x and
    y only), and |x_i - x_i(t_k)| + Ts |x_i'| >= s_i with x_i' the QP's model rate at the
    sample: eq1 under the input in force (u^s, phi of the last solve, no attack) for A and B,
    eq14's f_a(xbar) for the HDV estimate, and eq1 with zero inputs for U, which eq21 does
    not watch (reason ``state_U``, bound s_U). So, to first order, every state stays inside
    R(t_k), and e, e_dot inside w, nu, until the next check (docs/REPAIR.md).
    """

    SECTION: ClassVar[str] = "trigger"
    s_A: Vec4 = (0.01, 0.005, 0.01, 1.0)
    s_B: Vec4 = (0.01, 0.005, 0.01, 1.0)
    s_H: Vec4 = (0.01, 0.005, 0.01, 1.0)
    s_U: Vec4 = (0.01, 0.005, 0.01, 1.0)
    w: Vec4 = (0.2, 0.1, 0.1, 1.0)
    nu: Vec4 = (0.5, 0.2, 0.1, 1.0)
    mode: str = "event"
    lookahead: bool = False

    def __post_init__(self) -> None:
        self._nonnegative("s_A", "s_B", "s_H", "s_U", "w", "nu")
        self._choice("mode", ("event", "every_sample", "never"))


@dataclass(frozen=True, slots=True, kw_only=True)
class Cbf(_Section):
    """CBF constraints (eq9, eq12, eq15, eq19): class-K gain and how the robust min is formed.

    ``robust_min`` is how eq19's min over R(t_k) is formed: ``corners`` (the box's corners and
    centre, the literal recipe, not a rigorous bound) or ``interval`` (a rigorous enclosure by
    interval arithmetic, :mod:`edsr.interval`; it runs on the reference kernel).
    ``enabled`` lists the constraint families the QP carries (``speed`` eq2, ``lane`` eq3,
    ``ellipse`` eq4); dropping one is a deliberately broken controller for the quality tests.
    """

    SECTION: ClassVar[str] = "cbf"
    alpha_gain: float = 1.0
    robust: bool = True
    robust_min: str = "corners"
    lg_sign: str = "exact"
    enabled: tuple[str, ...] = ("speed", "lane", "ellipse")

    def __post_init__(self) -> None:
        self._positive("alpha_gain")
        self._choice("robust_min", ("corners", "interval"))
        self._choice("lg_sign", ("exact", "previous"))
        for fam in self.enabled:
            if fam not in ("speed", "lane", "ellipse"):
                raise _fail(self.SECTION, "enabled", self.enabled,
                            "may only list 'speed', 'lane', 'ellipse'", "remove the unknown entry")


@dataclass(frozen=True, slots=True, kw_only=True)
class Clf(_Section):
    """CLF constraints (eq16): rate c3 and which control channel each V_j constrains."""

    SECTION: ClassVar[str] = "clf"
    c3: float = 1.0
    channels: str = "split"

    def __post_init__(self) -> None:
        self._positive("c3")
        self._choice("channels", ("split", "both"))


@dataclass(frozen=True, slots=True, kw_only=True)
class Qp(_Section):
    """The QP (eq20): weights, backend, infeasibility fallback and where eq2's input box applies."""

    SECTION: ClassVar[str] = "qp"
    alpha_u: Pair = (1.0, 1.0)
    p: Vec4 = (1.0, 1.0, 100.0, 1.0)
    steer_weight: float = 1e-4
    backend: str = "goldfarb_idnani"
    on_infeasible: str = "terminate"
    input_bounds: str = "u_s"

    def __post_init__(self) -> None:
        self._positive("alpha_u", "p")
        self._nonnegative("steer_weight")
        for name in ("alpha_u", "p", "steer_weight"):
            if max(_as_tuple(getattr(self, name))) > QP_WEIGHT_MAX:
                raise _fail(self.SECTION, name, getattr(self, name),
                            f"must be <= {QP_WEIGHT_MAX:g} (eq20's Hessian holds 2 w, and a "
                            "solver multiplies its entries)",
                            "give a smaller weight (only their ratios matter)")
        self._choice("on_infeasible", ("terminate", "hold", "brake", "backup"))
        self._choice("input_bounds", ("u_s", "saturate_applied"))
        if not self.backend or not isinstance(self.backend, str):
            raise _fail(self.SECTION, "backend", self.backend, "must be a backend name",
                        "use goldfarb_idnani, quadprog, daqp, clarabel or cvxpy")


@dataclass(frozen=True, slots=True, kw_only=True)
class Compensator(_Section):
    """Attack compensator (eq23-eq25): c_i, alpha_i > 0, rho_hat_i(0), evaluation in a sample.

    ``error`` is the signal eq24 and eq25 are fed: ``v_d`` (eq22, eps = v - v_d, the paper) or
    ``reference_model`` (not the paper's: eps = v - v_ref with v_ref' = u^s, v_ref(t0) = v(t0),
    so the compensator cancels the attack and not the QP's own command; docs/REPAIR.md, F1).
    ``boundary_layer`` (m/s, not the paper's: 0) floors eq24's exp(-c t^2), so the relay is a
    linear law of slope exp(rho_hat)/boundary_layer near eps = 0 (F13); ``rho_drift`` (1/s, not
    the paper's: 0) is added to eq25's rate, rho_hat' = alpha |eps| + rho_drift, so that with
    rho_drift = kappa_bar the gain follows Assumption 1's envelope from t0 (F14).
    """

    SECTION: ClassVar[str] = "compensator"
    c: Pair = (1.0, 1.0)
    alpha: Pair = (1.0, 1.0)
    rho0: Pair = (0.0, 0.0)
    evaluation: str = "continuous"
    error: str = "v_d"
    boundary_layer: Pair = (0.0, 0.0)
    rho_drift: Pair = (0.0, 0.0)

    def __post_init__(self) -> None:
        self._positive("c", "alpha")
        self._finite("rho0")
        self._nonnegative("boundary_layer", "rho_drift")
        self._choice("evaluation", ("continuous", "hold"))
        self._choice("error", ("v_d", "reference_model"))


SECTIONS: dict[str, type[_Section]] = {
    "road": Road, "cav": Cav, "vehicles": Vehicles, "sim": Sim, "hdv": Hdv,
    "estimator": Estimator, "attack": Attack, "trigger": Trigger, "cbf": Cbf, "clf": Clf,
    "qp": Qp, "compensator": Compensator,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """A complete, validated run description. Build with :func:`load_scenario`."""

    name: str = "paper"
    description: str = ""
    road: Road = field(default_factory=Road)
    cav: Cav = field(default_factory=Cav)
    vehicles: Vehicles = field(default_factory=Vehicles)
    sim: Sim = field(default_factory=Sim)
    hdv: Hdv = field(default_factory=Hdv)
    estimator: Estimator = field(default_factory=Estimator)
    attack: Attack = field(default_factory=Attack)
    trigger: Trigger = field(default_factory=Trigger)
    cbf: Cbf = field(default_factory=Cbf)
    clf: Clf = field(default_factory=Clf)
    qp: Qp = field(default_factory=Qp)
    compensator: Compensator = field(default_factory=Compensator)

    def __post_init__(self) -> None:
        if self.qp.backend in ("goldfarb_idnani", "quadprog", "daqp") and \
                self.qp.steer_weight == 0:
            raise InvalidScenario(
                f"[qp] steer_weight=0 (eq20 as printed) leaves the steering without cost, and "
                f"backend={self.qp.backend!r} needs a strictly convex QP; set "
                "qp.backend='clarabel' or 'cvxpy', or a positive steer_weight"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (lists for tuples) that :func:`scenario_from_dict` reads back."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for sec in SECTIONS:
            obj = getattr(self, sec)
            out[sec] = {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        return out

    def with_overrides(self, assignments: Iterable[str]) -> Scenario:
        """Apply ``KEY=VALUE`` strings (``attack.kappa=0.3``) and re-validate.

        Applied in order, so a later assignment of a key replaces an earlier one (code that
        layers settings relies on it); a user's own list, ``--set`` on the command line, goes
        through :func:`distinct_assignments` first, which refuses a key given twice."""
        data = self.to_dict()
        for text in assignments:
            key, value = parse_assignment(text)
            set_path(data, key, value)
        return scenario_from_dict(data, source="--set")

    def replace(self, **sections: Any) -> Scenario:
        """Copy with whole sections replaced, e.g. ``sc.replace(attack=Attack(kind='none'))``."""
        return dataclasses.replace(self, **sections)


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE``; VALUE is read as a TOML value (numbers, lists, true), else a string."""
    if "=" not in text:
        raise InvalidScenario(
            f"--set {text!r} is not KEY=VALUE; write it as section.field=value, "
            "e.g. --set attack.kappa=0.5"
        )
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise InvalidScenario(f"--set {text!r} has an empty key; write section.field=value")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def distinct_assignments(assignments: Iterable[str]) -> tuple[str, ...]:
    """``assignments`` (``--set`` of one command line), refusing a key given twice, which
    :meth:`Scenario.with_overrides` would settle silently by taking the last."""
    given: dict[str, str] = {}
    for text in assignments:
        key, _ = parse_assignment(text)
        if key in given:
            raise InvalidScenario(
                f"--set key {key!r} is given twice ({given[key]!r}, then {text!r}); give each "
                "field once", field=key)
        given[key] = text
    return tuple(given.values())


def set_path(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``data[a][b] = value`` for key ``a.b``, rejecting keys the scenario does not have."""
    parts = key.split(".")
    if len(parts) == 1 and parts[0] in ("name", "description"):
        data[parts[0]] = value
        return
    if len(parts) != 2:
        raise InvalidScenario(
            f"--set key {key!r} must be section.field (sections: {', '.join(SECTIONS)})"
        )
    sec, name = parts
    if sec not in SECTIONS:
        raise InvalidScenario(
            f"--set key {key!r}: unknown section {sec!r}; sections are {', '.join(SECTIONS)}"
        )
    names = [f.name for f in dataclasses.fields(typing.cast(Any, SECTIONS[sec]))]
    if name not in names:
        raise InvalidScenario(
            f"--set key {key!r}: [{sec}] has no field {name!r}; its fields are {', '.join(names)}"
        )
    data.setdefault(sec, {})[name] = value


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Convert a TOML value to the annotated field type, or raise naming the field."""
    origin = typing.get_origin(tp)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidScenario(f"{where} must be a number, got {value!r}; write e.g. 1.0")
        try:
            return float(value)
        except OverflowError:  # an integer beyond the largest float (~1.8e308)
            bits = int(value).bit_length()  # only an int overflows float()
            raise InvalidScenario(f"{where} is an integer of {bits} bits, too "
                                  "large for a float (at most ~1.8e308); give a finite "
                                  "number") from None
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InvalidScenario(f"{where} must be an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise InvalidScenario(f"{where} must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise InvalidScenario(f"{where} must be a string, got {value!r}; quote it")
        return _utf8(value, where)
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            if not isinstance(value, list | tuple):
                value = [value]
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if not isinstance(value, list | tuple):
            if len(set(args)) == 1:  # a scalar broadcasts to every entry, e.g. kappa=0.5
                value = [value] * len(args)
            else:
                raise InvalidScenario(f"{where} must be a list of {len(args)} values")
        if len(value) != len(args):
            raise InvalidScenario(
                f"{where} must have {len(args)} entries, got {len(value)} ({value!r})"
            )
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args,
                                                                                   strict=True)))
    if isinstance(tp, types.UnionType):
        raise TypeError(f"unsupported field type {tp}")
    raise TypeError(f"unsupported field type {tp}")


def _utf8(text: str, where: str, field: str | None = None) -> str:
    """``text``, if it can be written as UTF-8 (a run file's scenario.toml, JSON): a byte of
    the command line that is not UTF-8 arrives as a lone surrogate such as '\\udcff'."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise InvalidScenario(f"{where} is not valid UTF-8 text ({text!r} holds "
                              f"{text[exc.start]!r} at index {exc.start}); give UTF-8 text",
                              field=field) from None
    return text


_FIELD_TYPES: dict[type, tuple[dict[str, Any], frozenset[str]]] = {}


def _field_types(cls: type[_Section]) -> tuple[dict[str, Any], frozenset[str]]:
    """(type hints, field names) of a section class, resolved once: a falsification campaign
    builds a scenario per search point, and ``typing.get_type_hints`` costs ~0.5 ms a call."""
    if cls not in _FIELD_TYPES:
        names = frozenset(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
        _FIELD_TYPES[cls] = (typing.get_type_hints(cls), names)
    return _FIELD_TYPES[cls]


def _section_from_dict(cls: type[_Section], data: Mapping[str, Any], source: str) -> _Section:
    hints, names = _field_types(cls)
    unknown = sorted(set(data) - names)
    if unknown:
        raise InvalidScenario(
            f"[{cls.SECTION}] has no field {unknown[0]!r} (in {source}); "
            f"its fields are {', '.join(sorted(names))}", field=f"{cls.SECTION}.{unknown[0]}"
        )
    kwargs = {k: _coerce(v, hints[k], f"[{cls.SECTION}] {k} (in {source})")
              for k, v in data.items()}
    try:
        return cls(**kwargs)
    except InvalidScenario as exc:
        raise InvalidScenario(f"{exc} (in {source})") from None


def scenario_from_dict(data: Mapping[str, Any], *, source: str = "<dict>") -> Scenario:
    """Build and validate a :class:`Scenario` from nested dicts (TOML layout)."""
    unknown = sorted(set(data) - set(SECTIONS) - {"name", "description"})
    if unknown:
        raise InvalidScenario(
            f"unknown scenario section [{unknown[0]}] (in {source}); "
            f"sections are {', '.join(SECTIONS)}", field=str(unknown[0])
        )
    kwargs: dict[str, Any] = {}
    for sec, cls in SECTIONS.items():
        raw = data.get(sec, {})
        if not isinstance(raw, Mapping):
            raise InvalidScenario(f"[{sec}] must be a table of fields, got {sec}={raw!r} "
                                  f"(in {source})", field=sec)
        kwargs[sec] = _section_from_dict(cls, raw, source)
    name = data.get("name", "custom")
    desc = data.get("description", "")
    for key, val in (("name", name), ("description", desc)):
        if not isinstance(val, str):
            raise InvalidScenario(f"{key} must be a string, got {key}={val!r} (in {source}); "
                                  "quote it", field=key)
        _utf8(val, f"{key} (in {source})", field=key)
    return Scenario(name=name, description=desc, **kwargs)


def builtin_scenarios() -> dict[str, Path]:
    """Built-in scenario names mapped to their TOML files."""
    dirs = list(SCENARIO_DIRS)
    extra = os.environ.get("EDSR_SCENARIO_PATH")
    if extra:
        dirs.extend(Path(p) for p in extra.split(os.pathsep) if p)
    found: dict[str, Path] = {}
    for d in dirs:
        if d.is_dir():
            for p in sorted(d.glob("*.toml")):
                found.setdefault(p.stem, p)
    return found


def load_scenario(name_or_path: str | os.PathLike[str] = "paper",
                  overrides: Iterable[str] = ()) -> Scenario:
    """Load a built-in scenario by name or a TOML file by path, then apply overrides."""
    text = str(name_or_path)
    path = Path(text)
    # A path only when it names a file or a .toml: a directory called "paper" must not shadow
    # the built-in scenario of that name.
    if not (path.suffix == ".toml" or path.is_file()):
        table = builtin_scenarios()
        if text not in table:
            raise InvalidScenario(
                f"unknown scenario {text!r}: not a file and not a built-in "
                f"(built-ins: {', '.join(table) or 'none found'}); pass a .toml path or a name",
                field="SCENARIO")
        path = table[text]
    if not path.is_file():
        what = "is a directory, not a file" if path.is_dir() else "does not exist"
        raise InvalidScenario(f"scenario file {str(path)!r} {what}; check the path",
                              field="SCENARIO")
    data = read_toml(path, what="scenario file", error=InvalidScenario)
    data.setdefault("name", path.stem)
    sc = scenario_from_dict(data, source=path.name)
    overrides = list(overrides)
    return sc.with_overrides(overrides) if overrides else sc
