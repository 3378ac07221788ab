"""Hypothesis strategies for EDSR runs: attacks, HDV behaviour, initial states, perturbations.

Every strategy is a plain function returning a strategy. The parts return *override tuples*,
``("attack.kind=piecewise", "attack.knots_s=[0.0]", ...)``: the strings that
:meth:`edsr.scenario.Scenario.with_overrides` and ``edsr simulate --set`` accept, so a shrunk
counterexample is a command line. :func:`cases` combines them into a :class:`Case` (overrides
plus the HDV/disturbance seed); :func:`scenarios` maps a case to a :class:`Scenario`.

Values are drawn directly inside the paper's bounds, on a decimal grid (``_grid``), never
filtered: integers shrink toward the paper's nominal value (offset 0), so a shrunk case reads
as "the paper's scenario, except ...".

Bounds used (Section IV, Assumption 1):

* attacks: |eta_i(t)| <= eta_bar, |kappa_i(t)| <= kappa_bar (``attack.eta_bar``,
  ``attack.kappa_bar``, 5 and 0.5 for the paper);
* HDV: u_H in [-1.7, 1.7] m/s^2, phi_H in [-0.2 pi, 0.2 pi] rad, disturbances
  |eps_1..4| <= (0.7, 0.5, 0.5, 0.7). The paper's literal policy (i.i.d. phi_H every Ts) is
  inside these bounds but violates eq18 at once (lateral rate v cos(theta) phi_H jumps by up
  to ~17 m/s against nu_y = 0.2 m/s) and the QP is infeasible at t = 0.05 s; it is offered
  (:func:`literal_hdv`) but not part of the default mix (:func:`hdv_behaviours`).

Example
-------
>>> case = cases().example()            # doctest: +SKIP
>>> case.scenario().sim.t_final_s       # doctest: +SKIP
5.0
"""

from __future__ import annotations

import math
import os
import shlex
from dataclasses import dataclass, replace

from hypothesis import strategies as st

from edsr.controllers import without_forced
from edsr.scenario import Scenario, load_scenario

#: Paper values the strategies are built around (scenarios/paper.toml).
ETA_BAR = 5.0
KAPPA_BAR = 0.5
U_H_RANGE = (-1.7, 1.7)
PHI_H_MAX = 0.2 * math.pi
DISTURBANCE_BOUND = (0.7, 0.5, 0.5, 0.7)
PAPER_STATES = {"A": (50.0, 4.0, 0.0, 29.0), "B": (20.0, 0.0, 0.0, 25.0),
                "H": (10.0, 4.0, 0.0, 28.0), "U": (60.0, 0.0, 0.0, 20.0)}

#: Settings every property-test run shares: keep running after an infeasible QP (hold the last
#: input, so safety is judged on the whole horizon, not on a run cut short), do not stop at
#: the lane change (UUB is a claim for all t >= t_settle), and a 5 s horizon, long enough to
#: pass the UUB settling time (2.76 s for the paper) and short enough for CI. The main
#: property suite draws the fallback itself (:func:`fallbacks`) on top of this ``hold``.
BASE = ("qp.on_infeasible=hold", "sim.stop_on_completion=false", "sim.t_final_s=5.0")

#: Every ``qp.on_infeasible`` fallback (edsr.scenario.Qp), ``hold`` first (the shrink target).
FALLBACKS = ("hold", "terminate", "brake", "backup")

#: Environment variable naming the kernel every case runs on (``fast`` if unset): the mutation
#: harness (:mod:`property_tests.mutants`) runs the suite with ``reference`` too.
KERNEL_ENV = "EDSR_TEST_KERNEL"


def kernel_override() -> tuple[str, ...]:
    """``("sim.kernel=reference",)`` when :data:`KERNEL_ENV` asks for it, else ``()``."""
    kernel = os.environ.get(KERNEL_ENV, "fast")
    if kernel not in ("fast", "reference"):
        raise ValueError(f"{KERNEL_ENV} must be 'fast' or 'reference', got {kernel!r}")
    return () if kernel == "fast" else (f"sim.kernel={kernel}",)


def _fmt(v: float) -> str:
    return repr(float(v))


def _list(vs: tuple[float, ...] | list[float]) -> str:
    return "[" + ", ".join(_fmt(v) for v in vs) + "]"


def _grid(lo: float, hi: float, step: float = 0.001) -> st.SearchStrategy[float]:
    """Floats k * step in [lo, hi]; shrink toward the grid point nearest 0."""
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi and step > 0):
        raise ValueError(f"need finite lo <= hi and step > 0, got lo={lo!r}, hi={hi!r}, "
                         f"step={step!r}")
    k_lo, k_hi = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    if k_lo > k_hi:
        raise ValueError(f"no multiple of step={step!r} in [lo={lo!r}, hi={hi!r}]; "
                         "use a smaller step")
    return st.integers(k_lo, k_hi).map(lambda k: min(max(round(k * step, 10), lo), hi))


def _around(x0: float, half: float, step: float = 0.001) -> st.SearchStrategy[float]:
    """x0 + a grid offset in [-half, half]; shrinks toward x0 itself."""
    return _grid(-half, half, step).map(lambda d: round(x0 + d, 10))


def _check_bounds(eta_bar: float, kappa_bar: float) -> None:
    for name, v in (("eta_bar", eta_bar), ("kappa_bar", kappa_bar)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {name}={v!r}")


def _knots(t_max_s: float, max_knots: int, *, first_at_zero: bool) -> st.SearchStrategy[
        tuple[float, ...]]:
    """Strictly increasing knot times in [0, t_max_s), built from positive gaps (no filter)."""
    if max_knots < 1:
        raise ValueError(f"max_knots must be >= 1, got max_knots={max_knots!r}")
    gap_hi = max(t_max_s / max_knots, 0.1)

    @st.composite
    def build(draw: st.DrawFn) -> tuple[float, ...]:
        n = draw(st.integers(1, max_knots))
        t = 0.0 if first_at_zero else draw(_grid(0.0, gap_hi, 0.05))
        out = [t]
        for _ in range(n - 1):
            t = round(t + draw(_grid(0.05, gap_hi, 0.05)), 10)
            out.append(t)
        return tuple(out)

    return build()


# --------------------------------------------------------------------------- attacks (eq5, As. 1)


def no_attack() -> st.SearchStrategy[tuple[str, ...]]:
    """gamma = 0 (eta = 0 is inside Assumption 1); the shrink target of :func:`attacks`."""
    return st.just(("attack.kind=none",))


def constant_attacks(*, eta_bar: float = ETA_BAR, kappa_bar: float = KAPPA_BAR
                     ) -> st.SearchStrategy[tuple[str, ...]]:
    """gamma_i = eta_i exp(kappa_i t) with constant |eta_i| <= eta_bar, |kappa_i| <= kappa_bar."""
    _check_bounds(eta_bar, kappa_bar)
    eta, kap = _grid(-eta_bar, eta_bar), _grid(-kappa_bar, kappa_bar)
    return st.tuples(eta, eta, kap, kap).map(lambda v: (
        "attack.kind=piecewise", "attack.knots_s=[0.0]",
        f"attack.eta_values_A=[{_fmt(v[0])}]", f"attack.eta_values_B=[{_fmt(v[1])}]",
        f"attack.kappa_values_A=[{_fmt(v[2])}]", f"attack.kappa_values_B=[{_fmt(v[3])}]"))


def piecewise_attacks(*, eta_bar: float = ETA_BAR, kappa_bar: float = KAPPA_BAR,
                      t_max_s: float = 5.0, max_knots: int = 4
                      ) -> st.SearchStrategy[tuple[str, ...]]:
    """eta_i(t), kappa_i(t) piecewise constant (switching) within the bounds.

    The first knot may lie after 0 (the attack starts late: an onset delay).
    """
    _check_bounds(eta_bar, kappa_bar)

    @st.composite
    def build(draw: st.DrawFn) -> tuple[str, ...]:
        knots = draw(_knots(t_max_s, max_knots, first_at_zero=False))
        n = len(knots)
        vals = {name: [draw(_grid(-bar, bar)) for _ in range(n)]
                for name, bar in (("eta_values_A", eta_bar), ("eta_values_B", eta_bar),
                                  ("kappa_values_A", kappa_bar), ("kappa_values_B", kappa_bar))}
        return ("attack.kind=piecewise", f"attack.knots_s={_list(knots)}",
                *(f"attack.{k}={_list(v)}" for k, v in vals.items()))

    return build()


def sign_flip_attacks(*, eta_bar: float = ETA_BAR, kappa_bar: float = KAPPA_BAR,
                      t_max_s: float = 5.0, max_flips: int = 5
                      ) -> st.SearchStrategy[tuple[str, ...]]:
    """Fixed |eta_i| and kappa_i, the sign of eta_i flipping at each knot (bang-bang attack)."""
    _check_bounds(eta_bar, kappa_bar)

    @st.composite
    def build(draw: st.DrawFn) -> tuple[str, ...]:
        knots = draw(_knots(t_max_s, max_flips + 1, first_at_zero=True))
        out = ["attack.kind=piecewise", f"attack.knots_s={_list(knots)}"]
        for cav in "AB":
            mag = draw(_grid(0.0, eta_bar))
            sign = draw(st.sampled_from((1.0, -1.0)))
            kap = draw(_grid(-kappa_bar, kappa_bar))
            etas = [sign * mag * (-1.0) ** k for k in range(len(knots))]
            out += [f"attack.eta_values_{cav}={_list(etas)}",
                    f"attack.kappa_values_{cav}={_list([kap] * len(knots))}"]
        return tuple(out)

    return build()


def eq30_attacks(*, eta_bar: float = ETA_BAR, kappa_bar: float = KAPPA_BAR,
                 omega_max: float = 20.0, onset_max_s: float = 0.0
                 ) -> st.SearchStrategy[tuple[str, ...]]:
    """The paper's eq30 family, gamma_i = eta_i exp(kappa_i t) sin(omega_i t + phase_i) from
    onset_i, with free amplitude 0 <= eta_i <= eta_bar, rate |kappa_i| <= kappa_bar, frequency
    0 <= omega_i <= omega_max (rad/s), phase in [0, 2 pi) and onset in [0, onset_max_s]."""
    _check_bounds(eta_bar, kappa_bar)
    pair = st.tuples
    return st.tuples(
        pair(_grid(0.0, eta_bar), _grid(0.0, eta_bar)),
        pair(_grid(-kappa_bar, kappa_bar), _grid(-kappa_bar, kappa_bar)),
        pair(_grid(0.0, omega_max, 0.01), _grid(0.0, omega_max, 0.01)),
        pair(_grid(0.0, 2 * math.pi - 0.001), _grid(0.0, 2 * math.pi - 0.001)),
        pair(_grid(0.0, onset_max_s, 0.05), _grid(0.0, onset_max_s, 0.05)),
    ).map(lambda v: ("attack.kind=sinusoid", *(f"attack.{name}={_list(val)}" for name, val in
                                               zip(("eta", "kappa", "omega", "phase",
                                                    "onset_s"), v, strict=True))))


def onset_attacks(*, eta_bar: float = ETA_BAR, kappa_bar: float = KAPPA_BAR,
                  t_max_s: float = 5.0) -> st.SearchStrategy[tuple[str, ...]]:
    """eq30-family attacks that start late (onset delays up to ``t_max_s``)."""
    return eq30_attacks(eta_bar=eta_bar, kappa_bar=kappa_bar, onset_max_s=t_max_s)


def attacks(*, eta_bar: float = ETA_BAR, kappa_bar: float = KAPPA_BAR,
            t_max_s: float = 5.0) -> st.SearchStrategy[tuple[str, ...]]:
    """Any attack of Assumption 1 the suite knows: none, constant, eq30 family, onset delays,
    piecewise switching, sign flips (shrinks toward "none")."""
    return st.one_of(
        no_attack(),
        constant_attacks(eta_bar=eta_bar, kappa_bar=kappa_bar),
        eq30_attacks(eta_bar=eta_bar, kappa_bar=kappa_bar),
        onset_attacks(eta_bar=eta_bar, kappa_bar=kappa_bar, t_max_s=t_max_s),
        piecewise_attacks(eta_bar=eta_bar, kappa_bar=kappa_bar, t_max_s=t_max_s),
        sign_flip_attacks(eta_bar=eta_bar, kappa_bar=kappa_bar, t_max_s=t_max_s),
    )


# --------------------------------------------------------------------------- HDV (Section IV)


def disturbances(bound: tuple[float, float, float, float] = DISTURBANCE_BOUND
                 ) -> st.SearchStrategy[tuple[str, ...]]:
    """``hdv.disturbance_bound`` with each entry in [0, bound_j] (the paper's eps_1..eps_4);
    the draws themselves come from the run's seed."""
    return st.tuples(*(_grid(0.0, b) for b in bound)).map(
        lambda v: (f"hdv.disturbance_bound={_list(v)}",))


def _u_range(u_range: tuple[float, float]) -> st.SearchStrategy[tuple[float, float]]:
    return st.tuples(_grid(u_range[0], 0.0), _grid(0.0, u_range[1]))


def constant_hdv(*, bound: tuple[float, float, float, float] = DISTURBANCE_BOUND
                 ) -> st.SearchStrategy[tuple[str, ...]]:
    """u_H = phi_H = 0 plus bounded disturbances (the simplest HDV; the shrink target)."""
    return disturbances(bound).map(lambda d: ("hdv.policy=constant", *d))


def literal_hdv(*, u_range: tuple[float, float] = U_H_RANGE, phi_max: float = PHI_H_MAX,
                bound: tuple[float, float, float, float] = DISTURBANCE_BOUND
                ) -> st.SearchStrategy[tuple[str, ...]]:
    """The paper's random policy: u_H, phi_H i.i.d. uniform every Ts over sub-ranges of the
    paper's. Within the stated bounds, but it violates eq18 at once (see module docstring)."""
    return st.tuples(_u_range(u_range), _grid(0.0, phi_max), disturbances(bound)).map(
        lambda v: ("hdv.policy=literal", f"hdv.u_range={_list(v[0])}",
                   f"hdv.phi_range={_list((-v[1], v[1]))}", *v[2]))


def drivable_hdv(*, u_range: tuple[float, float] = U_H_RANGE, noise_max: float = 0.1,
                 bound: tuple[float, float, float, float] = DISTURBANCE_BOUND
                 ) -> st.SearchStrategy[tuple[str, ...]]:
    """The lane-keeping random policy (``hdv.policy=drivable``): random u_H over a sub-range,
    phi_H = lane keeping + ``drivable_noise`` x a uniform draw in the paper's phi range,
    clipped to it. ``noise_max`` caps that noise (0.05 is the scenario default)."""
    return st.tuples(_u_range(u_range), _grid(0.0, noise_max), disturbances(bound)).map(
        lambda v: ("hdv.policy=drivable", f"hdv.u_range={_list(v[0])}",
                   f"hdv.drivable_noise={_fmt(v[1])}", *v[2]))


def scripted_hdv(*, t_max_s: float = 5.0, max_knots: int = 4,
                 u_range: tuple[float, float] = U_H_RANGE, phi_abs_max: float = 0.01,
                 bound: tuple[float, float, float, float] = DISTURBANCE_BOUND
                 ) -> st.SearchStrategy[tuple[str, ...]]:
    """A scripted driver (``hdv.policy=scripted``): u_H, phi_H piecewise constant over knots.

    ``phi_abs_max`` (default 0.01 rad) is well inside the paper's 0.2 pi: a steering angle held
    for a whole segment turns the HDV at v phi / L_w (0.1 rad/s at 28 m/s), so larger values
    put it off the road within a second; raise it to explore that.
    """
    if not 0 <= phi_abs_max <= PHI_H_MAX:
        raise ValueError(f"phi_abs_max must be in [0, 0.2 pi], got phi_abs_max={phi_abs_max!r}")

    @st.composite
    def build(draw: st.DrawFn) -> tuple[str, ...]:
        knots = draw(_knots(t_max_s, max_knots, first_at_zero=True))
        us = [draw(_grid(*u_range)) for _ in knots]
        phis = [draw(_grid(-phi_abs_max, phi_abs_max, 0.0001)) for _ in knots]
        return ("hdv.policy=scripted", f"hdv.script_knots_s={_list(knots)}",
                f"hdv.script_u={_list(us)}", f"hdv.script_phi={_list(phis)}",
                *draw(disturbances(bound)))

    return build()


def worst_case_disturbance_hdv() -> st.SearchStrategy[tuple[str, ...]]:
    """A constant or drivable HDV with the disturbance at the paper's full bounds (0.7, 0.5,
    0.5, 0.7): the uncertainty the robust margin of eq19 exists for."""
    return st.sampled_from((("hdv.policy=constant",), ("hdv.policy=drivable",))).map(
        lambda p: (*p, f"hdv.disturbance_bound={_list(DISTURBANCE_BOUND)}"))


def hdv_behaviours(*, include_literal: bool = False, t_max_s: float = 5.0
                   ) -> st.SearchStrategy[tuple[str, ...]]:
    """Constant, drivable and scripted HDVs (and the literal one if asked), shrinking toward
    the constant HDV."""
    options = [constant_hdv(), drivable_hdv(), scripted_hdv(t_max_s=t_max_s)]
    if include_literal:
        options.append(literal_hdv())
    return st.one_of(*options)


# --------------------------------------------------------------------------- initial states


#: Offsets around the paper's initial states: (dx_m, dy_m, dtheta_rad, dv_mps) half-widths.
STATE_BOX = (5.0, 0.2, 0.02, 2.0)


def initial_states(*, box: tuple[float, float, float, float] = STATE_BOX
                   ) -> st.SearchStrategy[tuple[str, ...]]:
    """Initial states of A, B, H, U in a box around the paper's, all inside the safe set.

    Why every state in the default box is safe (no filtering needed), also for the ellipse
    margins of :func:`perturbations` (a <= 0.66, b <= 0.11): vehicles in different lanes have
    |dy| >= 4 - 2 * 0.2 = 3.6 m against b v_i <= 0.11 * 31 = 3.41 m, so b_ij >= 0.11; in the
    same lane (A-H, B-U) |dx| >= 40 - 10 = 30 m against a v_i <= 0.66 * 31 = 20.5 m; lanes:
    y in [-0.2, 4.2] inside [-2, 6]; speeds of A, B in [23, 31] inside [15, 35].
    ``tests`` in ``property_tests/test_strategies.py`` re-check this on many draws.
    """
    dx, dy, dth, dv = box

    def one(name: str) -> st.SearchStrategy[str]:
        x0 = PAPER_STATES[name]
        return st.tuples(_around(x0[0], dx, 0.01), _around(x0[1], dy),
                         _around(x0[2], dth, 0.0001), _around(x0[3], dv, 0.01)).map(
            lambda v: f"vehicles.{name}={_list(v)}")

    return st.tuples(*(one(n) for n in "ABHU"))


def perturbations() -> st.SearchStrategy[tuple[str, ...]]:
    """Small changes of the paper's parameters: ellipse margins a_i in [0.54, 0.66], b_i in
    [0.09, 0.11] (+-10 %) and the desired speed v_d in [28, 32] m/s."""
    return st.tuples(_around(0.6, 0.06), _around(0.6, 0.06), _around(0.1, 0.01),
                     _around(0.1, 0.01), _around(30.0, 2.0, 0.01)).map(lambda v: (
                         f"cav.ellipse_a={_list(v[0:2])}", f"cav.ellipse_b={_list(v[2:4])}",
                         f"cav.v_desired_mps={_fmt(v[4])}"))


# --------------------------------------------------------------------------- cases


@dataclass(frozen=True, slots=True, kw_only=True)
class Case:
    """One run to make: override groups on top of the paper's scenario, and the seed.

    ``repr`` is valid Python, so a falsifying example printed by Hypothesis can be pasted into
    an ``@example(case=...)``.
    """

    attack: tuple[str, ...] = ("attack.kind=none",)
    hdv: tuple[str, ...] = ("hdv.policy=constant", "hdv.disturbance_bound=[0.0, 0.0, 0.0, 0.0]")
    initial: tuple[str, ...] = ()
    perturbation: tuple[str, ...] = ()
    seed: int = 0
    base: tuple[str, ...] = BASE
    fallback: tuple[str, ...] = ()
    scenario_name: str = "paper"

    @property
    def overrides(self) -> tuple[str, ...]:
        """Every ``KEY=VALUE`` in application order (later ones win), and the kernel of
        :data:`KERNEL_ENV` if set."""
        return (*self.base, *self.fallback, *self.attack, *self.hdv, *self.initial,
                *self.perturbation, *kernel_override())

    def with_fallback(self, fallback: str) -> Case:
        """This case with ``qp.on_infeasible = fallback``."""
        if fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {FALLBACKS}, got fallback={fallback!r}")
        return replace(self, fallback=(f"qp.on_infeasible={fallback}",))

    def overrides_for(self, controller: object) -> tuple[str, ...]:
        """:attr:`overrides` less those of a field ``controller`` forces (``edsr_repaired``
        refuses ``qp.on_infeasible=hold``, say, which it replaces by its backup)."""
        return self.overrides if controller is None else without_forced(controller,
                                                                        self.overrides)

    def scenario(self, controller: object = None) -> Scenario:
        """The validated scenario of this case (for ``controller``: :meth:`overrides_for`)."""
        return load_scenario(self.scenario_name, self.overrides_for(controller))

    def command(self, controller: str) -> str:
        """The ``edsr simulate`` command line that reruns this case."""
        # one assignment per key, the one that wins: the CLI refuses a key given twice
        last = {o.split("=", 1)[0].strip(): o for o in self.overrides_for(controller)}
        sets = " ".join(f"--set {shlex.quote(o)}" for o in last.values())
        return (f"edsr simulate {shlex.quote(self.scenario_name)} --controller {controller} "
                f"--seed {self.seed} {sets} --json")


def fallbacks(options: tuple[str, ...] = FALLBACKS) -> st.SearchStrategy[tuple[str, ...]]:
    """``qp.on_infeasible`` drawn from ``options`` (shrinks toward the first, ``hold``)."""
    bad = [o for o in options if o not in FALLBACKS]
    if not options or bad:
        raise ValueError(f"options must be a non-empty subset of {FALLBACKS}, got "
                         f"options={options!r}")
    return st.sampled_from(options).map(lambda o: (f"qp.on_infeasible={o}",))


def seeds() -> st.SearchStrategy[int]:
    """Seeds of the HDV policy and disturbance streams (shrink toward 0)."""
    return st.integers(0, 2**16 - 1)


def cases(*, hdv: st.SearchStrategy[tuple[str, ...]] | None = None,
          attack: st.SearchStrategy[tuple[str, ...]] | None = None,
          base: tuple[str, ...] = BASE, t_max_s: float = 5.0,
          perturb: bool = True,
          fallback: st.SearchStrategy[tuple[str, ...]] | None = None
          ) -> st.SearchStrategy[Case]:
    """A whole run: attack, HDV, initial states, parameter perturbations and a seed.

    Parameters
    ----------
    hdv, attack
        Strategies of override tuples (default :func:`hdv_behaviours`, :func:`attacks`).
    base
        Overrides applied first (default :data:`BASE`).
    t_max_s
        Horizon the attack and HDV knots are spread over.
    perturb
        Include :func:`initial_states` and :func:`perturbations`.
    fallback
        Strategy of the ``qp.on_infeasible`` override applied after ``base``: default none
        (``base``'s ``hold``); :func:`fallbacks` draws every fallback (what
        ``test_properties.py`` does). The default stays ``hold`` because
        ``test_repaired.py`` (another owner) pins F11 as a strict xfail of whole-run forward
        invariance, which ``terminate`` makes vacuous (measured: it XPASSes on the 100 ci
        cases with drawn fallbacks).
    """
    empty: st.SearchStrategy[tuple[str, ...]] = st.just(())
    return st.builds(
        Case,
        attack=attacks(t_max_s=t_max_s) if attack is None else attack,
        hdv=hdv_behaviours(t_max_s=t_max_s) if hdv is None else hdv,
        initial=initial_states() if perturb else empty,
        perturbation=perturbations() if perturb else empty,
        seed=seeds(),
        base=st.just(base),
        fallback=st.just(()) if fallback is None else fallback,
    )


def scenarios(**kwargs: object) -> st.SearchStrategy[Scenario]:
    """:func:`cases` mapped to validated :class:`Scenario` objects (same keyword arguments)."""
    return cases(**kwargs).map(lambda c: c.scenario())  # type: ignore[arg-type]
