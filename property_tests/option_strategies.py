"""Strategies for runs with the model's options (docs/MODEL_CHOICES.md), for test_options.py.

:mod:`property_tests.strategies` draws the paper's model only: no compensator, CBF, CLF,
estimator or trigger option, the paper's 1 cm trigger boxes (so an event fires at every
sample) and B within 0.2 m of y = 0. Those strategies, and the HOLDS tables and pins built on
them, stay as they are; this module adds, on top of the same :class:`Case`:

* :func:`options`: one value for each option group, every group possibly at its default (the
  shrink target is the paper's model), as ``--set`` strings;
* :func:`trigger_boxes`: eq21's s_i, w and nu drawn wide enough that samples pass without an
  event (a box of ~1 m along the road is about one sample's motion at 25 m/s);
* :func:`lateral_states`: :func:`~property_tests.strategies.initial_states` with B's lateral
  position drawn across the road, [-1.5, 3.5] m, instead of within 0.2 m of 0;
* :func:`option_cases`: a :class:`Case` with all of these; the options go in ``base`` (after
  :data:`BASE`) and ``fallback``, B's lateral position in ``initial``.

The invariants such runs must meet are model-level facts, not the paper's claims (which the
main suite checks): ``property_tests/test_options.py``.
"""

from __future__ import annotations

import math
import re

from hypothesis import strategies as st

from .strategies import (
    BASE,
    FALLBACKS,
    Case,
    _grid,
    _list,
    attacks,
    hdv_behaviours,
    initial_states,
    perturbations,
    seeds,
)

#: Horizon of the invariants' runs (s): short, the options' code runs from the first sample.
HORIZON_S = 2.0
#: B's lateral position at t0 (m): from below the slow lane's centre to past the middle of
#: the road (the fast lane's centre is 4, eq3's bounds [-2, 6]).
Y_B_RANGE = (-1.5, 3.5)


def _maybe(strategy: st.SearchStrategy[tuple[str, ...]]) -> st.SearchStrategy[tuple[str, ...]]:
    """The group at its default (nothing set; the shrink target) or a drawn value."""
    return st.one_of(st.just(()), strategy)


def _choice(key: str, values: tuple[str, ...]) -> st.SearchStrategy[tuple[str, ...]]:
    """``key`` set to one of ``values`` (the first, the default, is the shrink target)."""
    return st.sampled_from(values).map(lambda v: (f"{key}={v}",))


def _pair(key: str, lo: float, hi: float, step: float) -> st.SearchStrategy[tuple[str, ...]]:
    return st.tuples(_grid(lo, hi, step), _grid(lo, hi, step)).map(
        lambda v: (f"{key}={_list(v)}",))


def _vec4(key: str, lo: tuple[float, ...], hi: tuple[float, ...], step: tuple[float, ...]
          ) -> st.SearchStrategy[tuple[str, ...]]:
    return st.tuples(*(_grid(a, b, s) for a, b, s in zip(lo, hi, step, strict=True))).map(
        lambda v: (f"{key}={_list(v)}",))


def _merge(*parts: st.SearchStrategy[tuple[str, ...]]) -> st.SearchStrategy[tuple[str, ...]]:
    return st.tuples(*parts).map(lambda groups: tuple(a for g in groups for a in g))


def compensator_options() -> st.SearchStrategy[tuple[str, ...]]:
    """eq23-eq25's options: evaluation, error signal, c, alpha, rho0, boundary layer, drift."""
    return _merge(
        _maybe(_choice("compensator.evaluation", ("continuous", "hold"))),
        _maybe(_choice("compensator.error", ("v_d", "reference_model"))),
        _maybe(_pair("compensator.c", 0.1, 5.0, 0.1)),
        _maybe(_pair("compensator.alpha", 0.01, 2.0, 0.01)),
        _maybe(_pair("compensator.rho0", 0.0, 3.0, 0.1)),
        _maybe(_pair("compensator.boundary_layer", 0.0, 2.0, 0.1)),
        _maybe(_pair("compensator.rho_drift", 0.0, 0.5, 0.05)),
    )


#: Nonempty subsets of eq19's constraint families (``cbf.enabled``), the paper's first.
CBF_FAMILIES = ('["speed", "lane", "ellipse"]', '["lane", "ellipse"]', '["speed", "ellipse"]',
                '["speed", "lane"]', '["ellipse"]')


def cbf_options(*, interval: bool = True) -> st.SearchStrategy[tuple[str, ...]]:
    """eq15/eq19's options: class-K gain, L_g sign rule, robust or nominal rows, families,
    and (``interval``) the rigorous interval enclosure, which runs on the reference kernel."""
    mins = ("corners", "interval") if interval else ("corners",)
    return _merge(
        _maybe(_grid(0.5, 8.0, 0.5).map(lambda a: (f"cbf.alpha_gain={a!r}",))),
        _maybe(_choice("cbf.lg_sign", ("exact", "previous"))),
        _maybe(_choice("cbf.robust", ("true", "false"))),
        _maybe(_choice("cbf.robust_min", mins)),
        _maybe(st.sampled_from(CBF_FAMILIES).map(lambda f: (f"cbf.enabled={f}",))),
    )


def clf_options() -> st.SearchStrategy[tuple[str, ...]]:
    """eq16's options: rate c3 and the channel split."""
    return _merge(_maybe(_grid(0.2, 5.0, 0.1).map(lambda c: (f"clf.c3={c!r}",))),
                  _maybe(_choice("clf.channels", ("split", "both"))))


def estimator_options() -> st.SearchStrategy[tuple[str, ...]]:
    """eq13/eq14's options: heading row, update rule, h(t0)."""
    return _merge(_maybe(_choice("estimator.heading_model", ("paper", "zero"))),
                  _maybe(_choice("estimator.h_update", ("match", "increment"))),
                  _maybe(_choice("estimator.init", ("paper", "match"))))


def trigger_boxes() -> st.SearchStrategy[tuple[str, ...]]:
    """eq21's thresholds wide enough that samples skip events: state boxes s_A, s_B, s_H, s_U
    of 2-10 m along the road (a sample moves a vehicle 0.75-1.75 m at 15-35 m/s, so a box
    under ~1.5 m fires at every sample), 0.1-1.5 m across, 0.02-0.3 rad, 0.3-3 m/s (any one
    component fires eq21, so most boxes must be wide in all four to skip); eq18's w up
    to 2 m, 1 m, 0.5 rad, 3 m/s and nu up to the repaired controller's (1.5-3, 0.2-4, 0.1-17,
    1-5). Every threshold is drawn, so none is the paper's 1 cm."""
    lo_s, hi_s, st_s = (2.0, 0.1, 0.02, 0.3), (10.0, 1.5, 0.3, 3.0), (0.1, 0.01, 0.005, 0.1)
    return _merge(
        *(_vec4(f"trigger.s_{i}", lo_s, hi_s, st_s) for i in "ABHU"),
        _vec4("trigger.w", (0.2, 0.1, 0.05, 0.5), (2.0, 1.0, 0.5, 3.0), (0.1, 0.05, 0.05, 0.1)),
        _vec4("trigger.nu", (0.5, 0.2, 0.1, 1.0), (3.0, 4.0, 17.0, 5.0), (0.1, 0.1, 0.1, 0.1)),
    )


def trigger_options() -> st.SearchStrategy[tuple[str, ...]]:
    """The trigger's mode and lookahead, and wide boxes (the paper's 1 cm boxes, an event at
    every sample, are the main suite's)."""
    return _merge(
        _maybe(_choice("trigger.mode", ("event", "every_sample", "never"))),
        _maybe(_choice("trigger.lookahead", ("false", "true"))),
        trigger_boxes(),
    )


def qp_options() -> st.SearchStrategy[tuple[str, ...]]:
    """eq20's options: where eq2's box applies, the steering weight, the backend."""
    return _merge(
        _maybe(_choice("qp.input_bounds", ("u_s", "saturate_applied"))),
        _maybe(st.sampled_from((1e-3, 1e-2, 1e-1)).map(lambda w: (f"qp.steer_weight={w!r}",))),
        _maybe(_choice("qp.backend", ("goldfarb_idnani", "quadprog"))),
    )


def sim_options() -> st.SearchStrategy[tuple[str, ...]]:
    """The plant integrator and stopping at the lane change."""
    return _merge(_maybe(_choice("sim.integrator", ("rk4", "euler"))),
                  _maybe(_choice("sim.stop_on_completion", ("false", "true"))))


def options(*, interval: bool = True) -> st.SearchStrategy[tuple[str, ...]]:
    """Every option group, each possibly at its default; trigger boxes drawn wide."""
    return _merge(compensator_options(), cbf_options(interval=interval), clf_options(),
                  estimator_options(), trigger_options(), qp_options(), sim_options())


_B = re.compile(r"^vehicles\.B=\[([^,]+), ([^,]+), (.+)\]$")


def _with_y_b(initial: tuple[str, ...], y_b: float) -> tuple[str, ...]:
    if not any(_B.match(item) for item in initial):
        raise ValueError(f"no vehicles.B entry in initial={initial!r}")
    return tuple(f"vehicles.B=[{m.group(1)}, {y_b!r}, {m.group(3)}]"
                 if (m := _B.match(item)) else item for item in initial)


def lateral_states() -> st.SearchStrategy[tuple[str, ...]]:
    """:func:`~property_tests.strategies.initial_states` with B's y drawn in
    :data:`Y_B_RANGE` (A, H, U, B's x, heading and speed as there)."""
    return st.tuples(initial_states(), _grid(*Y_B_RANGE, 0.01)).map(
        lambda v: _with_y_b(v[0], v[1]))


def option_cases(*, horizon_s: float = HORIZON_S, interval: bool = True
                 ) -> st.SearchStrategy[Case]:
    """A run of :class:`Case` with drawn options, wide trigger boxes, B across the road and
    a drawn ``qp.on_infeasible``; the suite's attacks, HDVs, perturbations and seeds."""
    base = (*BASE, f"sim.t_final_s={horizon_s!r}")
    return st.builds(
        Case,
        attack=attacks(t_max_s=horizon_s),
        hdv=hdv_behaviours(t_max_s=horizon_s),
        initial=lateral_states(),
        perturbation=perturbations(),
        seed=seeds(),
        base=options(interval=interval).map(lambda o: (*base, *o)),
        fallback=st.sampled_from(FALLBACKS).map(lambda f: (f"qp.on_infeasible={f}",)),
    )


def y_b(case: Case) -> float:
    """B's initial lateral position in ``case`` (m)."""
    for item in case.initial:
        m = _B.match(item)
        if m:
            return float(m.group(2))
    return math.nan
