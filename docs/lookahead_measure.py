"""How good is ``trigger.lookahead``'s first-order e_dot prediction? (docs/MODEL_CHOICES.md)

``python3 docs/lookahead_measure.py`` (from the repository root; ``--json`` for the rows).
The lookahead fires the e_dot condition of eq21 at sample t_k when
|e_dot| + Ts |J e_dot| >= nu (:func:`edsr.trigger.e_dot_rate`: J leaves out the heading row's
drift and the steering terms). For every sample t_k of each run this compares, per component:

* ``pred`` = e_dot(t_k) + Ts J e_dot(t_k), the signed first-order prediction;
* ``held`` = e_dot at t_k + Ts with everything the lookahead holds held (the HDV's input and
  disturbance, h, no event): x_H and xbar_H integrated over the sample (RK4, 200 steps) from
  their values at t_k (xbar_H before the event's reset, x_H - e_pre);
* ``real`` = the run's e_dot_pre at t_{k+1}, where no event came at t_k (the HDV's input and
  disturbance are redrawn at t_{k+1}, which no model holding them can predict).

and counts the samples where the e_dot condition as the lookahead evaluates it differs from
the same condition with the exact one-sample change, |e_dot| + |held - e_dot| >= nu
(``flip``: "would have fired, did not" / the reverse), and of those the ones where the event
itself would differ (no other condition of the lookahead fired at t_k). Cases: the gate's
``lookahead_boxes-edsr`` (ci/gate.toml), property_tests/test_options.py's
``SKIPPING_LOOKAHEAD`` with edsr, and edsr + REPAIR (lookahead on, as edsr_repaired) on the
first ``ci`` cases
of :func:`property_tests.strategies.cases` (``--cases N``, default 12).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hypothesis import given, settings

import property_tests.conftest  # noqa: F401  (registers the ci profile)
from edsr.controllers.repaired import REPAIR
from edsr.estimator import adaptive_rates_of
from edsr.hdv import hdv_rates_of
from edsr.scenario import Scenario, load_scenario
from edsr.simulator import simulate
from edsr.trigger import e_dot_rate
from property_tests.strategies import Case, cases
from property_tests.test_options import SKIPPING_LOOKAHEAD

GATE = ["trigger.lookahead=true", "trigger.s_A=[6.0, 0.6, 0.1, 2.0]",
        "trigger.s_B=[6.0, 0.6, 0.1, 2.0]", "trigger.s_H=[6.0, 0.6, 0.1, 2.0]",
        "trigger.s_U=[4.2, 0.01, 0.02, 2.0]", "trigger.w=[0.2, 0.2, 0.1, 1.0]",
        "trigger.nu=[1.5, 3.0, 16.8, 4.8]", "qp.on_infeasible=hold", "sim.t_final_s=4.0"]
STEPS = 200


def ci_cases(n: int) -> list[Case]:
    drawn: list[Case] = []

    @settings(settings.get_profile("ci"), max_examples=n)
    @given(case=cases())
    def collect(case: Case) -> None:
        drawn.append(case)

    collect()
    return drawn[:n]


def _held_e_dot(sc: Scenario, x_h: np.ndarray, xbar: np.ndarray, h: np.ndarray,
                xi_h: np.ndarray, d: np.ndarray) -> np.ndarray:
    """e_dot at t + Ts with the HDV's input and disturbance and h held, no event (RK4)."""
    lw, ts = sc.cav.wheelbase_m, sc.sim.ts_s
    paper = sc.estimator.heading_model == "paper"

    def f(y: np.ndarray) -> np.ndarray:
        a = hdv_rates_of(y[3], y[2], xi_h[0], xi_h[1], d[0], d[1], d[2], d[3], lw)
        b = adaptive_rates_of(y[7], y[6], h[0], h[1], h[2], h[3], lw, paper)
        return np.array([*a, *b])

    y, dt = np.concatenate([x_h, xbar]).astype(float), ts / STEPS
    for _ in range(STEPS):
        k1 = f(y)
        k2 = f(y + dt / 2 * k1)
        k3 = f(y + dt / 2 * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    r = f(y)
    return r[:4] - r[4:]


def measure(name: str, sc: Scenario, controller: str, seed: int) -> dict[str, Any]:
    tr = simulate(sc, controller.split(" ")[0], seed=seed)
    M, ts, nu = sc.sim.inner_steps, sc.sim.ts_s, np.asarray(sc.trigger.nu, float)
    K = len(tr.sample_t)
    err_pred_held = np.zeros(4)
    err_zero_held = np.zeros(4)   # e_dot held constant (no drift term at all)
    err_pred_real = np.zeros(4)
    err_open = np.zeros(4)        # |pred - held| where |e_dot_q| < nu_q: the prediction decides
    late_real = 0                 # no event at t_k, e_dot's condition holds at t_{k+1}
    closest = 0.0                 # max over unfired samples of (ahead value) / nu, either way
    err_zero_real = np.zeros(4)
    recon = 0.0
    flips = {"missed": 0, "spurious": 0, "event_missed": 0, "event_spurious": 0}
    by_q = [0, 0, 0, 0]
    fired_check = 0
    samples = 0
    for k in range(1, K - 1):
        ed = tr.e_dot_pre[k]
        x_h = tr.x[k * M, 2]
        xbar = x_h - tr.e_pre[k]
        h = tr.h[k - 1]
        fa = adaptive_rates_of(xbar[3], xbar[2], *h, sc.cav.wheelbase_m,
                               sc.estimator.heading_model == "paper")
        xd = hdv_rates_of(x_h[3], x_h[2], *tr.xi_h[k], *tr.disturbance[k], sc.cav.wheelbase_m)
        recon = max(recon, float(np.max(np.abs(np.array(xd) - np.array(fa) - ed))))
        th, v = float(x_h[2]), float(x_h[3])
        drift = np.array([e_dot_rate(*map(float, ed), v, th, q) for q in range(4)])
        pred = ed + ts * drift
        held = _held_e_dot(sc, x_h, xbar, h, tr.xi_h[k], tr.disturbance[k])
        err_pred_held = np.maximum(err_pred_held, np.abs(pred - held))
        err_zero_held = np.maximum(err_zero_held, np.abs(ed - held))
        open_ = np.abs(ed) < nu
        err_open[open_] = np.maximum(err_open[open_], np.abs(pred - held)[open_])
        if not tr.triggered[k]:
            real = tr.e_dot_pre[k + 1]
            err_pred_real = np.maximum(err_pred_real, np.abs(pred - real))
            err_zero_real = np.maximum(err_zero_real, np.abs(ed - real))
            late_real += bool((np.abs(real) >= nu).any())
        samples += 1
        approx = np.abs(ed) + ts * np.abs(drift) >= nu
        exact = np.abs(ed) + np.abs(held - ed) >= nu
        for q in range(4):
            if not approx[q] and not exact[q] and nu[q] > 0:
                closest = max(closest, float(max(abs(ed[q]) + ts * abs(drift[q]),
                                                 abs(ed[q]) + abs(held[q] - ed[q])) / nu[q]))
        reasons = set(tr.reasons[k].split(",")) - {""}
        if approx.any() != ("e_dot" in reasons):
            fired_check += 1   # the recomputed condition disagrees with the run's reasons
        others = bool(reasons - {"e_dot"})
        for q in range(4):
            if approx[q] != exact[q]:
                by_q[q] += 1
        if exact.any() and not approx.any():
            flips["missed"] += 1
            flips["event_missed"] += not others
        if approx.any() and not exact.any():
            flips["spurious"] += 1
            flips["event_spurious"] += not others
    return {"case": name, "controller": controller, "seed": seed, "samples": samples,
            "events": int(tr.triggered.sum()), "nu": nu.tolist(),
            "err_pred_held": err_pred_held.tolist(), "err_zero_held": err_zero_held.tolist(),
            "err_pred_real": err_pred_real.tolist(), "err_zero_real": err_zero_real.tolist(),
            "err_open": err_open.tolist(), "late_real": late_real, "closest": closest,
            "flips": flips, "flips_by_component": by_q, "reconstruction_err": recon,
            "reason_mismatch": fired_check}


def main() -> None:
    n = int(sys.argv[sys.argv.index("--cases") + 1]) if "--cases" in sys.argv else 12
    gate = load_scenario("paper_drivable", GATE)
    rows = [measure("lookahead_boxes-edsr", gate, "edsr", 0),
            measure("SKIPPING_LOOKAHEAD", SKIPPING_LOOKAHEAD.scenario(), "edsr",
                    SKIPPING_LOOKAHEAD.seed)]
    rows += [measure("lookahead_boxes-edsr", gate, "edsr", s) for s in (1, 2, 3)]
    repaired = load_scenario("paper_drivable", REPAIR)
    rows += [measure("paper_drivable", repaired, "edsr + REPAIR", s) for s in (0, 1, 2)]
    seen: set[str] = set()
    for i, case in enumerate(ci_cases(n)):
        if repr(case) in seen:   # the derandomized draw repeats some
            continue
        seen.add(repr(case))
        rows.append(measure(f"ci case {i}", case.scenario().with_overrides(REPAIR), "edsr + REPAIR",
                            case.seed))
    if "--json" in sys.argv:
        print(json.dumps(rows, indent=1))
        return
    fmt = "[" + ", ".join(["{:.3g}"] * 4) + "]"
    for r in rows:
        print(f"{r['case']} ({r['controller']}, seed {r['seed']}): {r['samples']} samples, "
              f"{r['events']} events; max |pred - held| {fmt.format(*r['err_pred_held'])}, "
              f"|e_dot - held| {fmt.format(*r['err_zero_held'])}, |pred - real| "
              f"{fmt.format(*r['err_pred_real'])}, |pred - held| where |e_dot| < nu "
              f"{fmt.format(*r['err_open'])}; late (real) {r['late_real']}; "
              f"closest unfired / nu {r['closest']:.3f}; "
              f"flips {r['flips']} by component "
              f"{r['flips_by_component']}; check: reconstruction {r['reconstruction_err']:.1e}, "
              f"reason mismatches {r['reason_mismatch']}")
    tot = {key: sum(r["flips"][key] for r in rows) for key in rows[0]["flips"]}
    worst = np.max([r["err_pred_held"] for r in rows], axis=0)
    open_ = np.max([r["err_open"] for r in rows], axis=0)
    zero = np.max([r["err_zero_held"] for r in rows], axis=0)
    print(f"all: {sum(r['samples'] for r in rows)} samples, flips {tot}, max |pred - held| "
          f"{fmt.format(*worst)}, where |e_dot| < nu {fmt.format(*open_)}, |e_dot - held| "
          f"{fmt.format(*zero)}, late (real) {sum(r['late_real'] for r in rows)}, "
          f"closest unfired / nu "
          f"{max(r['closest'] for r in rows):.3f}")


if __name__ == "__main__":
    main()
